// The mocast streaming server (proto/mocast.proto): one Boost.Asio io_context on a small
// thread pool, one Session per connection (server/session.h).
//
// Usage: make a Catalog (server/catalog.h), construct a Server, start() it, then wait() (which
// returns after request_stop(), or SIGINT/SIGTERM when handle_signals() was called) or stop().
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <utility>  // before Asio: Boost 1.74 awaitable.hpp uses std::exchange without it under C++20
#include <boost/asio.hpp>

#include "common/status.h"
#include "server/catalog.h"
#include "server/token_bucket.h"

namespace mocast::server {

using namespace std::chrono_literals;

struct ServerOptions {
  std::string listen = "127.0.0.1";
  uint16_t port = 0;            // 0: a free port (see Server::port())
  int http_port = -1;           // >= 0: also serve the catalog's files as HTTP byte ranges (0: a free port)
  int threads = 2;              // io_context threads
  uint64_t server_bandwidth_bps = 0;  // cap on all sessions together; 0 = none
  // Deadlines. A client must send Hello within handshake_timeout; a frame must arrive whole
  // within frame_timeout of its first byte; a write that does not complete within
  // write_timeout, or bytes in the socket's send queue that the client does not acknowledge for
  // as long (a client that stopped reading), close the session; a session with no stream
  // running and no message for idle_timeout is closed.
  std::chrono::milliseconds handshake_timeout = 5s;
  std::chrono::milliseconds frame_timeout = 10s;
  std::chrono::milliseconds write_timeout = 10s;
  std::chrono::milliseconds idle_timeout = 120s;
  // The stream is produced only while less than stream_queue_bytes wait to be written;
  // control replies are always queued, but a session whose queue passes max_queue_bytes (a
  // client sending requests without reading the answers) is closed.
  size_t stream_queue_bytes = 64 * 1024;  // small, so Stop and new settings act within ~one part
  size_t max_queue_bytes = 4 * 1024 * 1024;
  size_t max_sessions = 4096;   // beyond: Error{OVERLOADED} and close
  // Hostile clients (README, "Limits"). A session may not ask for less than min_bandwidth_bps
  // (Subscribe/UpdateSettings refused), and a stream that delivers less than half of it over a
  // rate_window (a client that reads a byte a second) is closed; no session outlives
  // max_session_time (0: no limit). At most max_sessions_per_address sessions come from one
  // client address (0: no limit). Of max_sessions, reserved_sessions slots are kept for "fast"
  // sessions: streaming uncapped or at fast_bandwidth_bps or more, or connected for less than
  // the handshake timeout; a slow session (a lower cap, or no stream for longer than that)
  // beyond max_sessions - reserved_sessions is closed with Error{OVERLOADED}. -1: a tenth of
  // max_sessions. The frame bodies being received by all sessions together hold at most
  // max_read_buffer_bytes; a session's buffer grows with what has arrived, never with what a
  // length prefix announces.
  uint64_t min_bandwidth_bps = 16000;
  std::chrono::milliseconds rate_window = 30s;
  std::chrono::milliseconds max_session_time = 3600s;
  size_t max_sessions_per_address = 256;
  int64_t reserved_sessions = -1;
  uint64_t fast_bandwidth_bps = 256000;
  size_t max_read_buffer_bytes = 64u << 20;
  size_t reserved() const {
    return reserved_sessions >= 0 ? size_t(reserved_sessions) : max_sessions / 10;
  }
  int socket_send_buffer = 0;   // SO_SNDBUF of session sockets; 0 = the OS default (tests shrink it)
  // Where log lines go (one per session event); default: stderr. Empty function = silent.
  std::function<void(const std::string&)> log = default_log;
  static void default_log(const std::string& line);
};

// Counters for tests and the operator.
struct ServerStats {
  uint64_t sessions_accepted = 0;
  uint64_t sessions_active = 0;
  uint64_t slow_sessions = 0;      // counted against max_sessions - reserved_sessions
  uint64_t read_buffer_bytes = 0;  // frame bodies being received, all sessions
  uint64_t bytes_written = 0;
  std::vector<std::string> close_reasons;  // of the last (up to 1000) closed sessions, in order
};

class Session;
class HttpFileServer;

// What sessions share: read-only catalog and options, the server-wide bucket, logging, stats.
struct ServerShared {
  const Catalog* catalog = nullptr;
  ServerOptions options;
  SharedTokenBucket global_bucket;
  std::string catalog_frame;  // the Catalog reply, framed once
  // Where sessions run work too long for an I/O thread (a frame-skipping KG table: a SPIHT
  // decode of the whole file), so other sessions never wait for it. Owned by the Server.
  boost::asio::thread_pool* work = nullptr;
  std::chrono::steady_clock::time_point started = std::chrono::steady_clock::now();

  // How often each session checks its deadlines: a quarter of the shortest one, within
  // [10 ms, 1 s] (one wake-up per second per session with the default deadlines).
  std::chrono::steady_clock::duration watchdog_period() const;
  // Pacing quantum of capped sessions now (codec/stream_policy.h pacing_slice_bytes): 10 ms,
  // lengthened when many sessions are open so that all their paced writes together stay near
  // 10,000 a second (100 ms at 1,000 sessions, 1 s from 10,000 on): on loopback each write
  // costs a pass through both TCP stacks, and the writes are what a server of many sessions
  // spends its CPU on.
  double pacing_quantum_seconds() const;

  void log(const std::string& line) const;
  void session_closed(uint64_t id, const std::string& reason, uint64_t bytes);
  // Sessions admitted per client address (max_sessions_per_address): acquire is false, and
  // counts nothing, when the address is at its limit.
  bool acquire_address(const std::string& address);
  void release_address(const std::string& address);
  // A session turning slow takes a slow slot: false (nothing taken) when all
  // max_sessions - reserved are taken.
  bool acquire_slow_slot();
  void release_slow_slot() { --slow_sessions; }
  // Bytes of frame bodies held while being received: false (nothing taken) past the cap.
  bool acquire_read_buffer(size_t bytes);
  void release_read_buffer(size_t bytes) { read_buffer_bytes -= bytes; }
  void add_bytes(uint64_t n) { bytes_written += n; }

  mutable std::mutex mutex;
  std::map<uint64_t, std::weak_ptr<Session>> sessions;
  std::vector<std::string> close_reasons;
  std::atomic<uint64_t> accepted{0};
  std::atomic<size_t> open_sessions{0};  // == sessions.size(), read without the lock
  std::map<std::string, size_t> per_address;  // admitted sessions per client address (under mutex)
  std::atomic<size_t> slow_sessions{0};
  std::atomic<size_t> read_buffer_bytes{0};
  std::atomic<uint64_t> bytes_written{0};
};

class Server {
 public:
  // `catalog` must outlive the server.
  Server(const Catalog& catalog, ServerOptions options);
  ~Server();  // stop()
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  // Binds and listens, then runs the io_context threads. kIo when the address cannot be bound.
  Status start();
  uint16_t port() const { return port_; }
  std::string endpoint() const;  // "127.0.0.1:PORT"
  uint16_t http_port() const;    // the HTTP file server's port (0 when not serving HTTP)

  // SIGINT and SIGTERM request a stop (call before start()).
  void handle_signals();
  // Thread-safe, idempotent, returns at once: closes the acceptor and tells every session to
  // end (Error{SHUTTING_DOWN}).
  void request_stop();
  // Blocks until a stop was requested, then until the threads finish (sessions get a short
  // grace period to flush, then the io_context is stopped). Not from an io thread.
  void wait();
  // request_stop() + wait().
  void stop();

  ServerStats stats() const;

 private:
  void accept_next();
  void add_session(boost::asio::ip::tcp::socket socket);

  ServerShared shared_;
  boost::asio::io_context io_;
  boost::asio::thread_pool work_{1};  // after io_: its jobs post back to io_, so it goes first
  boost::asio::ip::tcp::acceptor acceptor_;
  std::unique_ptr<HttpFileServer> http_;  // ServerOptions::http_port
  boost::asio::signal_set signals_;
  std::vector<std::thread> threads_;
  uint16_t port_ = 0;
  uint64_t next_id_ = 1;
  std::mutex stop_mutex_;
  std::condition_variable stop_cv_;
  bool stop_requested_ = false;
  bool joined_ = false;
  bool started_ = false;
};

}  // namespace mocast::server
