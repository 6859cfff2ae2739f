// AsyncSession: one mocast protocol connection (client/protocol.h) driven by Boost.Asio
// callbacks, for programs that run many sessions on a few threads (the load generator) or own
// an io_context already. StreamClient is the blocking driver of the same protocol code.
//
// Threading: every handler of a session runs on the executor it was created with, and its
// public methods must be called there too (from a handler, or posted). With a multi-threaded
// io_context give each session a strand; with one thread per io_context nothing more is needed.
#pragma once

#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include <utility>  // before Asio: Boost 1.74 awaitable.hpp uses std::exchange without it under C++20
#include <boost/asio.hpp>

#include "client/protocol.h"
#include "common/status.h"

namespace mocast::client {

using namespace std::chrono_literals;

struct AsyncOptions {
  std::chrono::milliseconds connect_timeout = 5s;  // TCP connect and the Welcome together
  bool keep_payloads = true;      // false: events carry payload sizes only (client/protocol.h)
  size_t read_bytes = 16 * 1024;  // bytes asked of each read (the buffer grows to whole frames)
  // Bind to this address before connecting (a loopback load generator spreads its sessions over
  // 127.0.0.0/8 source addresses this way). Unset: the OS chooses.
  std::optional<boost::asio::ip::address> local_address;
  std::string software = "mocast-async-client";  // Hello.software, for the server's log
};

class AsyncSession : public std::enable_shared_from_this<AsyncSession> {
 public:
  struct Handlers {
    // Exactly once after connect(): ok once the Welcome arrived, otherwise why not (kIo for the
    // network or the timeout, kVersion, kParse); after an error nothing else is called.
    std::function<void(const Status&)> on_connected;
    // Each complete event: kBase, kChunk, kEnd, or a non-fatal kError.
    std::function<void(StreamEvent&)> on_event;
    // Exactly once after a successful connect, when the connection ends: the error (kIo when
    // the network failed or the server closed, kParse for bad frames, a fatal server Error
    // mapped as client/protocol.h says), or ok when close() was called.
    std::function<void(const Status&)> on_closed;
  };

  static std::shared_ptr<AsyncSession> create(boost::asio::any_io_executor executor, AsyncOptions options,
                                              Handlers handlers);
  AsyncSession(const AsyncSession&) = delete;
  AsyncSession& operator=(const AsyncSession&) = delete;

  // Connects and sends Hello; on_connected reports the outcome. Call once.
  void connect(const boost::asio::ip::tcp::endpoint& server);

  // Requests; each is queued behind earlier ones (at most one write in flight). Ignored once
  // the session is closed.
  void subscribe(const std::string& name, const StreamSettings& settings, uint32_t resume_from_chunk = 0);
  void stop();
  void continue_stream();
  void update_settings(std::optional<double> target_kg, std::optional<uint64_t> byte_budget,
                       std::optional<uint64_t> bandwidth_bps);
  void list_catalog();  // the Catalog reply is not an event (StreamClient::list_catalog is the API for it)
  void send(const wire::ClientMessage& message);

  // Closes the connection; on_closed(ok) follows if the session was connected. Idempotent.
  void close();

  bool connected() const { return connected_ && !closed_; }
  // Payload bytes of complete payloads received.
  uint64_t payload_bytes() const { return reader_.payload_bytes(); }
  // Bytes this session holds for buffering (receive buffer and queued requests).
  size_t buffered_bytes() const;

 private:
  AsyncSession(boost::asio::any_io_executor executor, AsyncOptions options, Handlers handlers);
  void read_next();
  void on_read(size_t n);
  void write_next();
  void finish(const Status& status);  // ends the session with on_connected(error) or on_closed

  boost::asio::ip::tcp::socket socket_;
  boost::asio::steady_timer connect_timer_;
  AsyncOptions options_;
  Handlers handlers_;
  ServerReader reader_;
  std::deque<std::string> writes_;
  bool writing_ = false;
  bool connecting_ = false;   // connect() called, Welcome not yet in
  bool connected_ = false;    // Welcome in
  bool closed_ = false;
  std::string where_;
};

}  // namespace mocast::client
