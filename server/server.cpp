#include "server/server.h"

#include <algorithm>
#include <cstdio>
#include <ctime>
#include <iostream>

#include "proto/framing.h"
#include "server/http_files.h"
#include "server/session.h"

namespace mocast::server {

namespace asio = boost::asio;
using boost::system::error_code;

void ServerOptions::default_log(const std::string& line) {
  // One write per line so lines of concurrent sessions never interleave.
  static std::mutex mutex;
  const std::time_t t = std::time(nullptr);
  char stamp[32];
  std::strftime(stamp, sizeof(stamp), "%Y-%m-%d %H:%M:%S", std::localtime(&t));
  std::lock_guard lock(mutex);
  std::fprintf(stderr, "%s mocast-server: %s\n", stamp, line.c_str());
}

void ServerShared::log(const std::string& line) const {
  if (options.log) options.log(line);
}

std::chrono::steady_clock::duration ServerShared::watchdog_period() const {
  const auto shortest = std::min({options.handshake_timeout, options.frame_timeout, options.write_timeout,
                                  options.idle_timeout});
  return std::clamp<std::chrono::steady_clock::duration>(shortest / 4, 10ms, 1s);
}

double ServerShared::pacing_quantum_seconds() const {
  constexpr double kBase = 0.010, kMax = 1.0, kWakeupsPerSecond = 10000;
  return std::clamp(double(open_sessions.load(std::memory_order_relaxed)) / kWakeupsPerSecond, kBase, kMax);
}

void ServerShared::session_closed(uint64_t id, const std::string& reason, uint64_t) {
  std::lock_guard lock(mutex);
  if (sessions.erase(id)) --open_sessions;
  // Kept for tests and stats only: bounded so a long-running server does not grow.
  if (close_reasons.size() >= 1000) close_reasons.erase(close_reasons.begin(), close_reasons.begin() + 500);
  close_reasons.push_back(reason);
}

bool ServerShared::acquire_address(const std::string& address) {
  if (options.max_sessions_per_address == 0) return true;
  std::lock_guard lock(mutex);
  size_t& count = per_address[address];
  if (count >= options.max_sessions_per_address) return false;
  ++count;
  return true;
}

void ServerShared::release_address(const std::string& address) {
  if (options.max_sessions_per_address == 0) return;
  std::lock_guard lock(mutex);
  auto it = per_address.find(address);
  if (it != per_address.end() && --it->second == 0) per_address.erase(it);
}

bool ServerShared::acquire_slow_slot() {
  const size_t reserved = options.reserved();
  const size_t allowed = options.max_sessions > reserved ? options.max_sessions - reserved : 0;
  size_t now = slow_sessions.load();
  do {
    if (now >= allowed) return false;
  } while (!slow_sessions.compare_exchange_weak(now, now + 1));
  return true;
}

bool ServerShared::acquire_read_buffer(size_t bytes) {
  size_t now = read_buffer_bytes.load();
  do {
    if (now + bytes > options.max_read_buffer_bytes) return false;
  } while (!read_buffer_bytes.compare_exchange_weak(now, now + bytes));
  return true;
}

Server::Server(const Catalog& catalog, ServerOptions options)
    : acceptor_(io_), signals_(io_) {
  shared_.catalog = &catalog;
  shared_.work = &work_;
  shared_.options = std::move(options);
  const double global = double(shared_.options.server_bandwidth_bps) / 8.0;
  shared_.global_bucket.set_rate(global, pacing_slice_bytes(global));
  wire::ServerMessage reply;
  for (const auto& item : catalog.items()) *reply.mutable_catalog()->add_entries() = item->entry();
  shared_.catalog_frame = wire::encode_frame(reply);
}

Server::~Server() {
  if (started_) stop();
}

uint16_t Server::http_port() const { return http_ ? http_->port() : 0; }

std::string Server::endpoint() const { return shared_.options.listen + ":" + std::to_string(port_); }

Status Server::start() {
  error_code ec;
  const asio::ip::address address = asio::ip::make_address(shared_.options.listen, ec);
  if (ec) return make_error(ErrorCode::kUsage, "bad listen address '" + shared_.options.listen + "'");
  const asio::ip::tcp::endpoint endpoint(address, shared_.options.port);
  acceptor_.open(endpoint.protocol(), ec);
  if (!ec) acceptor_.set_option(asio::socket_base::reuse_address(true), ec);
  if (!ec) acceptor_.bind(endpoint, ec);
  if (!ec) acceptor_.listen(asio::socket_base::max_listen_connections, ec);
  // Only for the synchronous accepts that drain the backlog (accept_next); async_accept is
  // unaffected.
  if (!ec) acceptor_.non_blocking(true, ec);
  if (ec) {
    return make_error(ErrorCode::kIo, "cannot listen on " + shared_.options.listen + ":" +
                                          std::to_string(shared_.options.port) + ": " + ec.message());
  }
  port_ = acceptor_.local_endpoint().port();
  if (shared_.options.http_port >= 0) {
    http_ = std::make_unique<HttpFileServer>(*shared_.catalog, io_);
    MOCAST_RETURN_IF_ERROR(http_->start(shared_.options.listen, uint16_t(shared_.options.http_port)));
  }
  accept_next();
  started_ = true;
  const int n = std::max(1, shared_.options.threads);
  for (int i = 0; i < n; ++i) threads_.emplace_back([this] { io_.run(); });
  return {};
}

void Server::handle_signals() {
  signals_.add(SIGINT);
  signals_.add(SIGTERM);
  signals_.async_wait([this](error_code ec, int signal) {
    if (ec) return;
    shared_.log(std::string("signal ") + (signal == SIGINT ? "SIGINT" : "SIGTERM") + ": shutting down");
    request_stop();
  });
}

void Server::accept_next() {
  // Each session gets its own strand: handlers of one session never run concurrently, those of
  // different sessions do.
  acceptor_.async_accept(asio::make_strand(io_), [this](error_code ec, asio::ip::tcp::socket socket) {
    if (ec) {
      if (ec == asio::error::operation_aborted || !acceptor_.is_open()) return;
      shared_.log("accept error: " + ec.message());
      // Out of descriptors and the like: keep accepting, the condition is usually transient.
      accept_next();
      return;
    }
    add_session(std::move(socket));
    // An accept handler waits a whole turn of the io_context (every due timer and write of the
    // open sessions), so one connection per handler caps connection set-up at a few dozen a
    // second once thousands of sessions stream; take what else is queued, up to a batch.
    constexpr int kAcceptBatch = 64;
    for (int i = 1; i < kAcceptBatch; ++i) {
      asio::ip::tcp::socket next(asio::make_strand(io_));
      acceptor_.accept(next, ec);
      if (ec) break;  // would_block: the backlog is empty (other errors: async_accept reports them)
      add_session(std::move(next));
    }
    accept_next();
  });
}

void Server::add_session(asio::ip::tcp::socket socket) {
  const uint64_t id = next_id_++;  // accept handlers are serialised: one accept at a time
  auto session = std::make_shared<Session>(std::move(socket), shared_, id);
  size_t active;
  {
    std::lock_guard lock(shared_.mutex);
    active = shared_.sessions.size();
    shared_.sessions[id] = session;
    ++shared_.open_sessions;
  }
  ++shared_.accepted;
  if (active >= shared_.options.max_sessions) {
    session->refuse("too many sessions (" + std::to_string(active) + ")");
  } else if (!session->admit_address()) {
    session->refuse("too many sessions from this address (" +
                    std::to_string(shared_.options.max_sessions_per_address) + ")");
  } else {
    session->start();
  }
}

void Server::request_stop() {
  {
    std::lock_guard lock(stop_mutex_);
    if (stop_requested_) return;
    stop_requested_ = true;
  }
  asio::post(io_, [this] {
    error_code ec;
    acceptor_.close(ec);
    if (http_) http_->stop();
    signals_.cancel(ec);
    std::vector<std::shared_ptr<Session>> sessions;
    {
      std::lock_guard lock(shared_.mutex);
      for (auto& [id, weak] : shared_.sessions) {
        if (auto s = weak.lock()) sessions.push_back(s);
      }
    }
    for (auto& s : sessions) s->shutdown();
  });
  stop_cv_.notify_all();
}

void Server::wait() {
  {
    std::unique_lock lock(stop_mutex_);
    stop_cv_.wait(lock, [this] { return stop_requested_; });
    if (joined_) return;
    joined_ = true;
  }
  // Sessions flush their SHUTTING_DOWN error and close; the io_context then runs out of work.
  // A session stuck on a client that does not read is cut off after the grace period.
  const auto deadline = std::chrono::steady_clock::now() + 2s;
  while (std::chrono::steady_clock::now() < deadline) {
    {
      std::lock_guard lock(shared_.mutex);
      if (shared_.sessions.empty()) break;
    }
    std::this_thread::sleep_for(10ms);
  }
  io_.stop();
  for (auto& t : threads_) t.join();
  threads_.clear();
  work_.join();  // a KG table being computed finishes; its reply is dropped with io_
}

void Server::stop() {
  request_stop();
  wait();
}

ServerStats Server::stats() const {
  ServerStats s;
  s.sessions_accepted = shared_.accepted;
  s.bytes_written = shared_.bytes_written;
  s.slow_sessions = shared_.slow_sessions;
  s.read_buffer_bytes = shared_.read_buffer_bytes;
  std::lock_guard lock(shared_.mutex);
  s.sessions_active = shared_.sessions.size();
  s.close_reasons = shared_.close_reasons;
  return s;
}

}  // namespace mocast::server
