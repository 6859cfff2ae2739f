#include "client/stream_client.h"

#include <utility>  // before Asio: Boost 1.74 awaitable.hpp uses std::exchange without it under C++20
#include <boost/asio.hpp>

#include "proto/framing.h"

namespace mocast::client {

namespace asio = boost::asio;
using asio::ip::tcp;
using boost::system::error_code;
using Clock = std::chrono::steady_clock;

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
  ServerReader reader;
  uint64_t payload_bytes_at_connect = 0;
  Clock::time_point last_receive = Clock::now();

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
    reader.reset();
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
    size_t room = 0;
    uint8_t* into = reader.prepare(64 * 1024, &room);
    bool done = false;
    error_code result;
    size_t got = 0;
    socket.async_read_some(asio::buffer(into, room), [&](error_code ec, size_t n) {
      result = ec;
      got = n;
      done = true;
    });
    run_until(done, deadline);
    reader.commit(got);  // a cancelled read may still have delivered bytes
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

  // One complete message, if buffered. A bad frame is kParse and drops the connection.
  StatusOr<bool> take_message(wire::ServerMessage* out) {
    StatusOr<bool> got = reader.take_message(out);
    if (!got.ok()) drop();
    return got;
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
    return server_error_status(e);
  }
};

StreamClient::StreamClient() : impl_(std::make_unique<Impl>()) {}
StreamClient::~StreamClient() { close(); }

bool StreamClient::connected() const { return impl_->is_connected; }
void StreamClient::close() {
  if (impl_->is_connected) impl_->drop();
}
uint64_t StreamClient::payload_bytes() const { return impl_->reader.payload_bytes() - impl_->payload_bytes_at_connect; }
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
  m.reader.reset();
  m.payload_bytes_at_connect = m.reader.payload_bytes();
  m.last_receive = Clock::now();

  MOCAST_RETURN_IF_ERROR(m.write_frame(wire::encode_frame(hello_message("mocast-client")), deadline));
  wire::ServerMessage reply;
  MOCAST_ASSIGN_OR_RETURN(const bool got, m.next_message(&reply, deadline));
  if (!got) {
    m.drop();
    return make_error(ErrorCode::kIo, "no handshake reply from " + where);
  }
  if (Status s = check_welcome(reply, where); !s.ok()) {
    m.drop();
    return s;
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
      return server_error_status(reply.error());
    }
    return make_error(ErrorCode::kInvalid, "a stream message arrived while waiting for the catalog");
  }
}

Status StreamClient::subscribe(const std::string& name, const StreamSettings& settings, uint32_t resume_from_chunk) {
  impl_->reader.restart_payload();
  return send(subscribe_message(name, settings, resume_from_chunk));
}

Status StreamClient::stop() { return send(stop_message()); }

Status StreamClient::continue_stream() { return send(continue_message()); }

Status StreamClient::update_settings(std::optional<double> target_kg, std::optional<uint64_t> byte_budget,
                                     std::optional<uint64_t> bandwidth_bps) {
  return send(update_settings_message(target_kg, byte_budget, bandwidth_bps));
}

StatusOr<StreamEvent> StreamClient::next_event(std::chrono::milliseconds timeout) {
  Impl& m = *impl_;
  const auto deadline = Clock::now() + timeout;
  while (true) {
    wire::ServerMessage message;
    MOCAST_ASSIGN_OR_RETURN(const bool got, m.next_message(&message, deadline));
    if (!got) return StreamEvent{};
    StatusOr<StreamEvent> event = m.reader.to_event(message);
    if (!event.ok()) {
      m.drop();
      return event.status();
    }
    if (event->kind != StreamEvent::Kind::kNone) return event;
  }
}

}  // namespace mocast::client
