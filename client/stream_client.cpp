#include "client/stream_client.h"

#include <utility>  // before Asio: Boost 1.74 awaitable.hpp uses std::exchange without it under C++20
#include <boost/asio.hpp>

#include "proto/framing.h"

namespace mocast::client {

namespace asio = boost::asio;
using asio::ip::tcp;
using boost::system::error_code;
using Clock = std::chrono::steady_clock;

namespace {

// Largest payload a client assembles: beyond this a server is misbehaving (the codec's own
// limits put real files far below).
constexpr uint64_t kMaxPayloadBytes = uint64_t(1) << 31;

ErrorCode map_server_error(wire::Error::Code code) {
  switch (code) {
    case wire::Error::VERSION_MISMATCH: return ErrorCode::kVersion;
    case wire::Error::MALFORMED:
    case wire::Error::FRAME_TOO_LARGE: return ErrorCode::kParse;
    case wire::Error::TIMEOUT:
    case wire::Error::OVERLOADED:
    case wire::Error::SHUTTING_DOWN: return ErrorCode::kIo;  // worth a retry
    default: return ErrorCode::kInvalid;
  }
}

}  // namespace

StatusOr<std::pair<std::string, uint16_t>> parse_host_port(const std::string& text) {
  const size_t colon = text.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == text.size()) {
    return make_error(ErrorCode::kUsage, "expected host:port, got '" + text + "'");
  }
  std::string host = text.substr(0, colon);
  if (host.size() > 2 && host.front() == '[' && host.back() == ']') host = host.substr(1, host.size() - 2);
  int port = 0;
  try {
    size_t used = 0;
    port = std::stoi(text.substr(colon + 1), &used);
    if (used != text.size() - colon - 1) port = -1;
  } catch (...) {
    port = -1;
  }
  if (port <= 0 || port > 65535) return make_error(ErrorCode::kUsage, "bad port in '" + text + "'");
  return std::make_pair(host, uint16_t(port));
}

struct StreamClient::Impl {
  asio::io_context io;
  tcp::socket socket{io};
  bool is_connected = false;
  std::vector<uint8_t> rx;  // received, not yet parsed
  size_t rx_start = 0;
  uint64_t payload_bytes = 0;
  Clock::time_point last_receive = Clock::now();

  // Reassembly of the payload in progress.
  bool assembling = false;
  bool assembling_base = false;
  uint32_t assembling_index = 0;
  uint64_t assembling_total = 0;
  uint32_t next_part = 0, part_count = 0;
  std::vector<uint8_t> buffer;

  // Runs the io_context until `done` or the deadline; on the deadline the socket's operations
  // are cancelled and their handlers run (so `done` is true either way on return).
  bool run_until(const bool& done, Clock::time_point deadline) {
    io.restart();
    io.poll();
    while (!done) {
      if (io.run_one_until(deadline) == 0 && !done) {
        if (Clock::now() < deadline) {
          io.restart();  // ran out of work early; cannot happen with an operation pending
          continue;
        }
        error_code ec;
        socket.cancel(ec);
        io.restart();
        while (!done) io.run_one();
        return false;
      }
    }
    return true;
  }

  void drop() {
    error_code ec;
    socket.shutdown(tcp::socket::shutdown_both, ec);
    socket.close(ec);
    is_connected = false;
    rx.clear();
    rx_start = 0;
    assembling = false;
  }

  Status write_frame(const std::string& frame, Clock::time_point deadline) {
    if (!is_connected) return make_error(ErrorCode::kIo, "not connected");
    bool done = false;
    error_code result;
    asio::async_write(socket, asio::buffer(frame), [&](error_code ec, size_t) {
      result = ec;
      done = true;
    });
    const bool in_time = run_until(done, deadline);
    if (!in_time || result) {
      drop();
      return make_error(ErrorCode::kIo, in_time ? "send failed: " + result.message() : "send timed out");
    }
    return {};
  }

  // Reads at least one byte. kNone-like outcome (timeout) is reported through *timed_out.
  Status read_more(Clock::time_point deadline, bool* timed_out) {
    *timed_out = false;
    if (!is_connected) return make_error(ErrorCode::kIo, "not connected");
    if (rx_start > 0 && rx_start == rx.size()) {
      rx.clear();
      rx_start = 0;
    }
    uint8_t chunk[64 * 1024];
    bool done = false;
    error_code result;
    size_t got = 0;
    socket.async_read_some(asio::buffer(chunk), [&](error_code ec, size_t n) {
      result = ec;
      got = n;
      done = true;
    });
    run_until(done, deadline);
    rx.insert(rx.end(), chunk, chunk + got);  // a cancelled read may still have delivered bytes
    if (got > 0) {
      last_receive = Clock::now();
      return {};
    }
    if (result == asio::error::operation_aborted) {
      *timed_out = true;
      return {};
    }
    drop();
    if (result == asio::error::eof) return make_error(ErrorCode::kIo, "the server closed the connection");
    return make_error(ErrorCode::kIo, "receive failed: " + result.message());
  }

  // One complete message out of rx, if there is one. A bad frame is kParse.
  StatusOr<bool> take_message(wire::ServerMessage* out) {
    const size_t have = rx.size() - rx_start;
    if (have < wire::kFrameHeaderBytes) return false;
    const uint32_t length = wire::decode_frame_length(rx.data() + rx_start);
    if (length > wire::kMaxFrameBytes) {
      drop();
      return make_error(ErrorCode::kParse, "the server sent a frame of " + std::to_string(length) + " bytes");
    }
    if (have < wire::kFrameHeaderBytes + length) return false;
    const bool parsed = out->ParseFromArray(rx.data() + rx_start + wire::kFrameHeaderBytes, int(length));
    rx_start += wire::kFrameHeaderBytes + length;
    if (!parsed || out->body_case() == wire::ServerMessage::BODY_NOT_SET) {
      drop();
      return make_error(ErrorCode::kParse, "the server sent a frame that is not a ServerMessage");
    }
    return true;
  }

  // Waits for the next message; false on timeout.
  StatusOr<bool> next_message(wire::ServerMessage* out, Clock::time_point deadline) {
    while (true) {
      MOCAST_ASSIGN_OR_RETURN(const bool got, take_message(out));
      if (got) return true;
      bool timed_out = false;
      MOCAST_RETURN_IF_ERROR(read_more(deadline, &timed_out));
      if (timed_out) return false;
    }
  }

  Status fatal_error(const wire::Error& e) {
    drop();
    return make_error(map_server_error(e.code()), "server: " + e.message());
  }

  // Adds one part; true when the payload is complete.
  StatusOr<bool> add_part(bool base, uint32_t index, uint64_t total, uint32_t part, uint32_t count,
                          const std::string& data) {
    if (part == 0) {
      if (total > kMaxPayloadBytes || count != wire::part_count(total)) {
        drop();
        return make_error(ErrorCode::kParse, "inconsistent payload size from the server");
      }
      assembling = true;
      assembling_base = base;
      assembling_index = index;
      assembling_total = total;
      next_part = 0;
      part_count = count;
      buffer.clear();
      buffer.reserve(size_t(total));
    }
    if (!assembling || base != assembling_base || index != assembling_index || part != next_part ||
        total != assembling_total || count != part_count || buffer.size() + data.size() > total) {
      drop();
      return make_error(ErrorCode::kParse, "payload parts out of order from the server");
    }
    buffer.insert(buffer.end(), data.begin(), data.end());
    if (++next_part < part_count) return false;
    if (buffer.size() != total) {
      drop();
      return make_error(ErrorCode::kParse, "payload parts do not add up to the announced size");
    }
    assembling = false;
    payload_bytes += total;
    return true;
  }
};

StreamClient::StreamClient() : impl_(std::make_unique<Impl>()) {}
StreamClient::~StreamClient() { close(); }

bool StreamClient::connected() const { return impl_->is_connected; }
void StreamClient::close() {
  if (impl_->is_connected) impl_->drop();
}
uint64_t StreamClient::payload_bytes() const { return impl_->payload_bytes; }
Clock::time_point StreamClient::last_receive_time() const { return impl_->last_receive; }

Status StreamClient::connect(const std::string& host, uint16_t port, std::chrono::milliseconds timeout) {
  close();
  Impl& m = *impl_;
  const auto deadline = Clock::now() + timeout;
  const std::string where = host + ":" + std::to_string(port);
  error_code ec;
  tcp::resolver resolver(m.io);
  const auto endpoints = resolver.resolve(host, std::to_string(port), ec);
  if (ec) return make_error(ErrorCode::kIo, "cannot resolve " + host + ": " + ec.message());
  m.socket = tcp::socket(m.io);
  bool done = false;
  error_code result;
  asio::async_connect(m.socket, endpoints, [&](error_code e, const tcp::endpoint&) {
    result = e;
    done = true;
  });
  if (!m.run_until(done, deadline)) {
    m.drop();
    return make_error(ErrorCode::kIo, "cannot connect to " + where + ": timed out");
  }
  if (result) {
    m.drop();
    return make_error(ErrorCode::kIo, "cannot connect to " + where + ": " + result.message());
  }
  m.socket.set_option(tcp::no_delay(true), ec);
  m.is_connected = true;
  m.payload_bytes = 0;
  m.last_receive = Clock::now();

  wire::ClientMessage hello;
  hello.mutable_hello()->set_protocol_version(wire::kProtocolVersion);
  hello.mutable_hello()->set_software("mocast-client");
  MOCAST_RETURN_IF_ERROR(m.write_frame(wire::encode_frame(hello), deadline));
  wire::ServerMessage reply;
  MOCAST_ASSIGN_OR_RETURN(const bool got, m.next_message(&reply, deadline));
  if (!got) {
    m.drop();
    return make_error(ErrorCode::kIo, "no handshake reply from " + where);
  }
  if (reply.has_error()) return m.fatal_error(reply.error());
  if (!reply.has_welcome()) {
    m.drop();
    return make_error(ErrorCode::kParse, where + " did not answer the handshake with Welcome");
  }
  if (reply.welcome().protocol_version() != wire::kProtocolVersion) {
    m.drop();
    return make_error(ErrorCode::kVersion, "server speaks protocol " +
                                               std::to_string(reply.welcome().protocol_version()) + ", we speak " +
                                               std::to_string(wire::kProtocolVersion));
  }
  return {};
}

Status StreamClient::send(const wire::ClientMessage& message, std::chrono::milliseconds timeout) {
  return impl_->write_frame(wire::encode_frame(message), Clock::now() + timeout);
}

StatusOr<std::vector<wire::CatalogEntry>> StreamClient::list_catalog(std::chrono::milliseconds timeout) {
  const auto deadline = Clock::now() + timeout;
  wire::ClientMessage request;
  request.mutable_list_catalog();
  MOCAST_RETURN_IF_ERROR(impl_->write_frame(wire::encode_frame(request), deadline));
  while (true) {
    wire::ServerMessage reply;
    MOCAST_ASSIGN_OR_RETURN(const bool got, impl_->next_message(&reply, deadline));
    if (!got) return make_error(ErrorCode::kIo, "no catalog within the timeout");
    if (reply.has_catalog()) {
      return std::vector<wire::CatalogEntry>(reply.catalog().entries().begin(), reply.catalog().entries().end());
    }
    if (reply.has_error()) {
      if (reply.error().fatal()) return impl_->fatal_error(reply.error());
      return make_error(map_server_error(reply.error().code()), "server: " + reply.error().message());
    }
    return make_error(ErrorCode::kInvalid, "a stream message arrived while waiting for the catalog");
  }
}

Status StreamClient::subscribe(const std::string& name, const StreamSettings& settings, uint32_t resume_from_chunk) {
  wire::ClientMessage m;
  wire::Subscribe* s = m.mutable_subscribe();
  s->set_name(name);
  s->set_target_kg(settings.target_kg);
  s->set_byte_budget(settings.byte_budget);
  s->set_k1(settings.k1);
  s->set_k2(settings.k2);
  s->set_bandwidth_bps(settings.bandwidth_bps);
  s->set_resume_from_chunk(resume_from_chunk);
  impl_->assembling = false;
  return send(m);
}

Status StreamClient::stop() {
  wire::ClientMessage m;
  m.mutable_stop();
  return send(m);
}

Status StreamClient::continue_stream() {
  wire::ClientMessage m;
  m.mutable_continue_stream();
  return send(m);
}

Status StreamClient::update_settings(std::optional<double> target_kg, std::optional<uint64_t> byte_budget,
                                     std::optional<uint64_t> bandwidth_bps) {
  wire::ClientMessage m;
  wire::UpdateSettings* u = m.mutable_update_settings();
  if (target_kg) u->set_target_kg(*target_kg);
  if (byte_budget) u->set_byte_budget(*byte_budget);
  if (bandwidth_bps) u->set_bandwidth_bps(*bandwidth_bps);
  return send(m);
}

StatusOr<StreamEvent> StreamClient::next_event(std::chrono::milliseconds timeout) {
  Impl& m = *impl_;
  const auto deadline = Clock::now() + timeout;
  while (true) {
    wire::ServerMessage message;
    MOCAST_ASSIGN_OR_RETURN(const bool got, m.next_message(&message, deadline));
    if (!got) return StreamEvent{};
    StreamEvent event;
    switch (message.body_case()) {
      case wire::ServerMessage::kBase: {
        const wire::BasePacket& b = message.base();
        MOCAST_ASSIGN_OR_RETURN(const bool complete,
                                m.add_part(true, 0, b.total_bytes(), b.part(), b.part_count(), b.data()));
        if (!complete) continue;
        event.kind = StreamEvent::Kind::kBase;
        event.kg_after = b.kg_after();
        event.payload = std::move(m.buffer);
        m.buffer = {};
        return event;
      }
      case wire::ServerMessage::kChunk: {
        const wire::Chunk& c = message.chunk();
        MOCAST_ASSIGN_OR_RETURN(const bool complete,
                                m.add_part(false, c.index(), c.total_bytes(), c.part(), c.part_count(), c.data()));
        if (!complete) continue;
        event.kind = StreamEvent::Kind::kChunk;
        event.chunk_index = c.index();
        event.kg_after = c.kg_after();
        event.significant_fraction = c.significant_fraction();
        event.payload = std::move(m.buffer);
        m.buffer = {};
        return event;
      }
      case wire::ServerMessage::kEnd:
        m.assembling = false;
        event.kind = StreamEvent::Kind::kEnd;
        event.end = message.end();
        return event;
      case wire::ServerMessage::kError:
        if (message.error().fatal()) return m.fatal_error(message.error());
        event.kind = StreamEvent::Kind::kError;
        event.error = message.error();
        return event;
      case wire::ServerMessage::kCatalog:
        continue;  // a late answer to list_catalog: nothing to deliver
      default:
        m.drop();
        return make_error(ErrorCode::kParse, "unexpected message from the server");
    }
  }
}

}  // namespace mocast::client
