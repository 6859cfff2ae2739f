#include "client/viewer/network_source.h"

#include <algorithm>
#include <chrono>

#include "client/http_stream.h"

namespace mocast::viewer {

using namespace std::chrono_literals;

namespace {

client::StreamSettings to_client(const SourceSettings& s) {
  client::StreamSettings c;
  c.target_kg = s.target_kg;
  c.bandwidth_bps = s.bandwidth_bps;
  c.k1 = std::max(1u, s.k1);
  c.k2 = std::max(1u, s.k2);
  return c;
}

const char* reason_text(wire::EndOfStream::Reason r) {
  switch (r) {
    case wire::EndOfStream::COMPLETE: return "complete";
    case wire::EndOfStream::QUALITY_REACHED: return "quality reached";
    case wire::EndOfStream::BUDGET_REACHED: return "byte budget reached";
    case wire::EndOfStream::STOPPED_BY_CLIENT: return "stopped by the viewer";
    default: return "ended";
  }
}

}  // namespace

StatusOr<std::unique_ptr<NetworkSource>> NetworkSource::connect(const std::string& host, uint16_t port,
                                                                const std::string& name,
                                                                const SourceSettings& settings,
                                                                std::chrono::milliseconds timeout) {
  auto tcp = std::make_unique<client::TcpChunkStream>(host, port, name, timeout);
  const std::string where = host + ":" + std::to_string(port);
  if (Status c = tcp->connect(); !c.ok()) {
    return make_error(c.code(), "cannot reach the server " + where + ": " + c.message());
  }
  // Asking the catalog first turns an unknown name into a message that says what is there,
  // instead of a bare server error after the window is up.
  StatusOr<std::vector<wire::CatalogEntry>> catalog = tcp->client().list_catalog(timeout);
  if (!catalog.ok()) return catalog.status().with_context(where);
  std::string names;
  bool found = false;
  for (const wire::CatalogEntry& e : *catalog) {
    names += (names.empty() ? "" : ", ") + e.name();
    found = found || e.name() == name;
  }
  if (!found) {
    return make_error(ErrorCode::kInvalid, "unknown sequence '" + name + "' on " + where + " (it serves: " +
                                               (names.empty() ? "nothing" : names) + ")");
  }
  return begin(std::move(tcp), where + " / " + name, settings);
}

StatusOr<std::unique_ptr<NetworkSource>> NetworkSource::open_url(const std::string& url,
                                                                 const SourceSettings& settings,
                                                                 std::chrono::milliseconds timeout) {
  return begin(std::make_unique<client::HttpChunkStream>(url, timeout), url, settings);
}

StatusOr<std::unique_ptr<NetworkSource>> NetworkSource::begin(std::unique_ptr<client::ChunkStream> transport,
                                                              std::string label, const SourceSettings& settings) {
  std::unique_ptr<NetworkSource> s(new NetworkSource());
  s->label_ = std::move(label);
  s->settings_ = to_client(settings);
  s->transport_ = transport.get();
  client::ResumeOptions resume;
  resume.retry_first_connect = false;  // an unreachable server is reported before the window opens
  s->stream_ = std::make_unique<client::ResumingStream>(std::move(transport), resume);
  MOCAST_RETURN_IF_ERROR(s->stream_->start(s->settings_).with_context(s->label_));
  NetworkSource* self = s.get();
  s->thread_ = std::thread([self] { self->run(); });
  return s;
}

NetworkSource::~NetworkSource() {
  quit_ = true;
  transport_->interrupt();
  if (thread_.joinable()) thread_.join();
}

void NetworkSource::push(SourceEvent event, uint32_t epoch) {
  std::lock_guard lock(mutex_);
  events_.emplace_back(epoch, std::move(event));
}

void NetworkSource::run() {
  bool dead = false;  // a fatal error: only restart() revives the source
  uint32_t epoch = 0;
  auto fail = [&](const Status& s) {
    SourceEvent e;
    e.kind = SourceEvent::Kind::kError;
    e.fatal = true;
    e.message = s.code() == ErrorCode::kIo ? "lost " + stream_->where() + ": " + s.message() : s.to_string();
    push(std::move(e), epoch);
    dead = true;
    stream_->close();
  };
  while (!quit_) {
    std::deque<Command> commands;
    {
      std::lock_guard lock(mutex_);
      commands.swap(commands_);
    }
    for (const Command& c : commands) {
      Status s;
      switch (c.kind) {
        case Command::Kind::kStop: s = stream_->stop(); break;
        case Command::Kind::kContinue:
          if (!dead) s = stream_->continue_stream();
          break;
        case Command::Kind::kSettings: s = stream_->update_settings(c.target_kg, c.bandwidth_bps); break;
        case Command::Kind::kRestart:
          epoch = c.epoch;
          settings_.k1 = std::max(1u, c.k1);
          settings_.k2 = std::max(1u, c.k2);
          bytes_before_ += stream_->payload_bytes();
          bytes_now_ = 0;
          dead = false;
          resubscribing_ = true;
          s = stream_->start(settings_);  // a fresh connection: nothing of the old stream reaches the new decoder
          resubscribing_ = false;
          break;
      }
      if (c.kind == Command::Kind::kSettings) {
        if (c.target_kg) settings_.target_kg = *c.target_kg;
        if (c.bandwidth_bps) settings_.bandwidth_bps = *c.bandwidth_bps;
      }
      if (!s.ok()) fail(s);
    }
    if (dead) {
      std::this_thread::sleep_for(20ms);
      continue;
    }
    StatusOr<client::StreamEvent> next = stream_->next_event(20ms);
    bytes_now_ = stream_->payload_bytes();
    if (!next.ok()) {
      if (!quit_) fail(next.status());
      continue;
    }
    client::StreamEvent& ev = *next;
    SourceEvent out;
    switch (ev.kind) {
      case client::StreamEvent::Kind::kNone:
        continue;
      case client::StreamEvent::Kind::kBase:
        out.kind = SourceEvent::Kind::kBase;
        break;
      case client::StreamEvent::Kind::kChunk:
        out.kind = SourceEvent::Kind::kChunk;
        out.chunk_index = ev.chunk_index;
        break;
      case client::StreamEvent::Kind::kEnd:
        out.kind = SourceEvent::Kind::kEnd;
        out.message = reason_text(ev.end.reason());
        out.complete = ev.end.reason() == wire::EndOfStream::COMPLETE;
        break;
      case client::StreamEvent::Kind::kError:
        out.kind = SourceEvent::Kind::kError;
        out.message = "server: " + ev.error.message();
        break;
    }
    out.payload = std::move(ev.payload);
    out.kg_after = ev.kg_after;
    push(std::move(out), epoch);
  }
  stream_->close();
}

std::vector<SourceEvent> NetworkSource::poll() {
  std::lock_guard lock(mutex_);
  std::vector<SourceEvent> out;
  for (auto& [epoch, event] : events_) {
    if (epoch == epoch_) out.push_back(std::move(event));
  }
  events_.clear();
  return out;
}

uint64_t NetworkSource::bytes_received() const { return bytes_before_ + bytes_now_; }

void NetworkSource::stop() {
  std::lock_guard lock(mutex_);
  commands_.push_back(Command{Command::Kind::kStop, {}, {}});
}

void NetworkSource::resume() {
  std::lock_guard lock(mutex_);
  commands_.push_back(Command{Command::Kind::kContinue, {}, {}});
}

void NetworkSource::update_settings(std::optional<double> target_kg, std::optional<uint64_t> bandwidth_bps) {
  std::lock_guard lock(mutex_);
  commands_.push_back(Command{Command::Kind::kSettings, target_kg, bandwidth_bps});
}

void NetworkSource::restart(uint32_t k1, uint32_t k2) {
  std::lock_guard lock(mutex_);
  ++epoch_;  // everything of the old stream, queued or still to come, is dropped
  commands_.push_back(Command{Command::Kind::kRestart, {}, {}, k1, k2, epoch_});
}

std::string NetworkSource::description() const { return label_ + (resubscribing_ ? " (reconnecting)" : ""); }

}  // namespace mocast::viewer
