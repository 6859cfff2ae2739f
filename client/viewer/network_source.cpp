#include "client/viewer/network_source.h"

#include <algorithm>
#include <chrono>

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
  std::unique_ptr<NetworkSource> s(new NetworkSource());
  s->host_ = host;
  s->port_ = port;
  s->name_ = name;
  s->settings_ = to_client(settings);
  s->timeout_ = timeout;
  s->client_ = std::make_unique<client::StreamClient>();
  const std::string where = host + ":" + std::to_string(port);
  if (Status c = s->client_->connect(host, port, timeout); !c.ok()) {
    return make_error(c.code(), "cannot reach the server " + where + ": " + c.message());
  }
  // Asking the catalog first turns an unknown name into a message that says what is there,
  // instead of a bare server error after the window is up.
  StatusOr<std::vector<wire::CatalogEntry>> catalog = s->client_->list_catalog(timeout);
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
  MOCAST_RETURN_IF_ERROR(s->client_->subscribe(name, s->settings_).with_context(where));
  NetworkSource* self = s.get();
  s->thread_ = std::thread([self] { self->run(); });
  return s;
}

NetworkSource::~NetworkSource() {
  quit_ = true;
  if (thread_.joinable()) thread_.join();
}

void NetworkSource::push(SourceEvent event, uint32_t epoch) {
  std::lock_guard lock(mutex_);
  events_.emplace_back(epoch, std::move(event));
}

Status NetworkSource::reconnect(uint32_t resume) {
  bytes_before_ += client_->payload_bytes();
  bytes_now_ = 0;
  client_->close();
  MOCAST_RETURN_IF_ERROR(client_->connect(host_, port_, timeout_));
  return client_->subscribe(name_, settings_, resume);
}

void NetworkSource::run() {
  uint32_t delivered = 0;  // payloads of the current stream: the resume point after a drop
  uint32_t chunk_count = 0;
  bool run_ended = false;  // an EndOfStream came: the server waits for Continue
  bool dead = false;       // a fatal error: only restart() revives the source
  int reconnects = 0;
  uint32_t epoch = 0;
  auto fail = [&](const std::string& message) {
    SourceEvent e;
    e.kind = SourceEvent::Kind::kError;
    e.fatal = true;
    e.message = message;
    push(std::move(e), epoch);
    dead = true;
    client_->close();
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
        case Command::Kind::kStop:
          if (client_->connected()) s = client_->stop();
          break;
        case Command::Kind::kContinue:
          if (dead) break;
          run_ended = false;
          // An idle server may have closed a stopped session: reconnect where we were.
          s = client_->connected() ? client_->continue_stream() : reconnect(delivered);
          break;
        case Command::Kind::kSettings:
          if (c.target_kg) settings_.target_kg = *c.target_kg;
          if (c.bandwidth_bps) settings_.bandwidth_bps = *c.bandwidth_bps;
          if (client_->connected()) s = client_->update_settings(c.target_kg, std::nullopt, c.bandwidth_bps);
          break;
        case Command::Kind::kRestart:
          epoch = c.epoch;
          settings_.k1 = std::max(1u, c.k1);
          settings_.k2 = std::max(1u, c.k2);
          // A fresh connection: the old subscription's frames must not reach the new decoder.
          delivered = 0;
          run_ended = false;
          dead = false;
          reconnects = 0;
          resubscribing_ = true;
          s = reconnect(0);
          resubscribing_ = false;
          break;
      }
      if (!s.ok()) fail("lost the server " + host_ + ":" + std::to_string(port_) + ": " + s.message());
    }
    if (dead || !client_->connected()) {
      std::this_thread::sleep_for(20ms);
      continue;
    }
    StatusOr<client::StreamEvent> next = client_->next_event(20ms);
    bytes_now_ = client_->payload_bytes();
    if (!next.ok()) {
      const Status& s = next.status();
      const bool more = chunk_count == 0 || delivered < chunk_count;
      if (s.code() == ErrorCode::kIo && run_ended) continue;  // reconnect on Continue
      if (s.code() == ErrorCode::kIo && more && reconnects < 5) {
        ++reconnects;
        std::this_thread::sleep_for(std::chrono::milliseconds(100 << std::min(reconnects, 4)));
        if (reconnect(delivered).ok()) continue;
      }
      fail(s.code() == ErrorCode::kIo ? "lost the server " + host_ + ":" + std::to_string(port_) + ": " + s.message()
                                      : s.to_string());
      continue;
    }
    client::StreamEvent& ev = *next;
    SourceEvent out;
    switch (ev.kind) {
      case client::StreamEvent::Kind::kNone:
        continue;
      case client::StreamEvent::Kind::kBase:
        out.kind = SourceEvent::Kind::kBase;
        delivered = 1;
        break;
      case client::StreamEvent::Kind::kChunk:
        out.kind = SourceEvent::Kind::kChunk;
        out.chunk_index = ev.chunk_index;
        delivered = ev.chunk_index + 1;
        break;
      case client::StreamEvent::Kind::kEnd:
        out.kind = SourceEvent::Kind::kEnd;
        out.message = reason_text(ev.end.reason());
        out.complete = ev.end.reason() == wire::EndOfStream::COMPLETE;
        if (out.complete) chunk_count = ev.end.next_chunk();
        run_ended = true;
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
  client_->close();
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

std::string NetworkSource::description() const {
  return host_ + ":" + std::to_string(port_) + " / " + name_ + (resubscribing_ ? " (reconnecting)" : "");
}

}  // namespace mocast::viewer
