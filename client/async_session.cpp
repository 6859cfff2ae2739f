#include "client/async_session.h"

#include "proto/framing.h"

namespace mocast::client {

namespace asio = boost::asio;
using asio::ip::tcp;
using boost::system::error_code;

std::shared_ptr<AsyncSession> AsyncSession::create(asio::any_io_executor executor, AsyncOptions options,
                                                   Handlers handlers) {
  return std::shared_ptr<AsyncSession>(new AsyncSession(std::move(executor), std::move(options), std::move(handlers)));
}

AsyncSession::AsyncSession(asio::any_io_executor executor, AsyncOptions options, Handlers handlers)
    : socket_(executor),
      connect_timer_(executor),
      options_(std::move(options)),
      handlers_(std::move(handlers)),
      reader_(options_.keep_payloads) {}

size_t AsyncSession::buffered_bytes() const {
  size_t n = reader_.buffer_capacity();
  for (const auto& w : writes_) n += w.capacity();
  return n;
}

void AsyncSession::connect(const tcp::endpoint& server) {
  where_ = server.address().to_string() + ":" + std::to_string(server.port());
  connecting_ = true;
  error_code ec;
  socket_.open(server.protocol(), ec);
  if (!ec && options_.local_address) socket_.bind(tcp::endpoint(*options_.local_address, 0), ec);
  if (ec) {
    finish(make_error(ErrorCode::kIo, "cannot open a socket to " + where_ + ": " + ec.message()));
    return;
  }
  connect_timer_.expires_after(options_.connect_timeout);
  connect_timer_.async_wait([self = shared_from_this()](error_code e) {
    if (e || !self->connecting_ || self->closed_) return;
    self->finish(make_error(ErrorCode::kIo, "cannot connect to " + self->where_ + ": timed out"));
  });
  socket_.async_connect(server, [self = shared_from_this()](error_code e) {
    if (self->closed_) return;
    if (e) {
      self->finish(make_error(ErrorCode::kIo, "cannot connect to " + self->where_ + ": " + e.message()));
      return;
    }
    error_code ignored;
    self->socket_.set_option(tcp::no_delay(true), ignored);
    self->send(hello_message(self->options_.software));
    self->read_next();
  });
}

void AsyncSession::subscribe(const std::string& name, const StreamSettings& settings, uint32_t resume_from_chunk) {
  reader_.restart_payload();
  send(subscribe_message(name, settings, resume_from_chunk));
}
void AsyncSession::stop() { send(stop_message()); }
void AsyncSession::continue_stream() { send(continue_message()); }
void AsyncSession::update_settings(std::optional<double> target_kg, std::optional<uint64_t> byte_budget,
                                   std::optional<uint64_t> bandwidth_bps) {
  send(update_settings_message(target_kg, byte_budget, bandwidth_bps));
}
void AsyncSession::list_catalog() {
  wire::ClientMessage m;
  m.mutable_list_catalog();
  send(m);
}

void AsyncSession::send(const wire::ClientMessage& message) {
  if (closed_) return;
  writes_.push_back(wire::encode_frame(message));
  write_next();
}

void AsyncSession::write_next() {
  if (writing_ || closed_ || writes_.empty() || !socket_.is_open()) return;
  writing_ = true;
  asio::async_write(socket_, asio::buffer(writes_.front()), [self = shared_from_this()](error_code e, size_t) {
    self->writing_ = false;
    if (self->closed_) return;
    if (e) {
      self->finish(make_error(ErrorCode::kIo, "send to " + self->where_ + " failed: " + e.message()));
      return;
    }
    self->writes_.pop_front();
    self->write_next();
  });
}

void AsyncSession::read_next() {
  size_t room = 0;
  uint8_t* into = reader_.prepare(options_.read_bytes, &room);
  socket_.async_read_some(asio::buffer(into, room), [self = shared_from_this()](error_code e, size_t n) {
    if (self->closed_) return;
    if (n > 0) self->reader_.commit(n);  // bytes that came with an error are still whole bytes
    if (e) {
      self->finish(make_error(ErrorCode::kIo, e == asio::error::eof
                                                  ? "the server closed the connection"
                                                  : "receive from " + self->where_ + " failed: " + e.message()));
      return;
    }
    self->on_read(n);
  });
}

void AsyncSession::on_read(size_t) {
  while (!closed_) {
    wire::ServerMessage message;
    StatusOr<bool> got = reader_.take_message(&message);
    if (!got.ok()) return finish(got.status());
    if (!*got) break;
    if (connecting_) {
      if (Status s = check_welcome(message, where_); !s.ok()) return finish(s);
      connecting_ = false;
      connected_ = true;
      connect_timer_.cancel();
      if (handlers_.on_connected) handlers_.on_connected(Status());
      continue;
    }
    StatusOr<StreamEvent> event = reader_.to_event(message);
    if (!event.ok()) return finish(event.status());
    if (event->kind != StreamEvent::Kind::kNone && handlers_.on_event) handlers_.on_event(*event);
  }
  if (!closed_) read_next();
}

void AsyncSession::close() {
  if (closed_) return;
  finish(Status());
}

void AsyncSession::finish(const Status& status) {
  if (closed_) return;
  closed_ = true;
  error_code ec;
  connect_timer_.cancel();
  socket_.shutdown(tcp::socket::shutdown_both, ec);
  socket_.close(ec);
  writes_.clear();
  reader_.reset();
  if (connecting_) {
    connecting_ = false;
    // A close() before the Welcome still reports: the caller asked for a connection.
    if (handlers_.on_connected) {
      handlers_.on_connected(status.ok() ? make_error(ErrorCode::kIo, "closed before the handshake finished") : status);
    }
  } else if (connected_) {
    if (handlers_.on_closed) handlers_.on_closed(status);
  }
  // Handlers often hold their owner, which holds this session: drop them to break the cycle,
  // later, because the one running now may be what called close().
  asio::post(socket_.get_executor(), [self = shared_from_this()] { self->handlers_ = {}; });
}

}  // namespace mocast::client
