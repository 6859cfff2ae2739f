// mocast-load-bench: many concurrent throttled clients against a running mocast-server on
// loopback, for a bounded time. Each client connects, subscribes with its own bandwidth cap,
// counts the payload bytes until EndOfStream, records the achieved rate, and subscribes again
// on the same connection until the time is up. Prints sessions completed, aggregate
// throughput and how far each session's achieved rate is from its cap. It does not decode
// (the point is the server); scripts/load_bench.py adds the server's CPU and memory.
#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <utility>  // before Asio: Boost 1.74 awaitable.hpp uses std::exchange without it under C++20
#include <boost/asio.hpp>
#include <CLI/CLI.hpp>

#include "proto/framing.h"
#include "proto/mocast.pb.h"
#include "proto/rate.h"

namespace asio = boost::asio;
using asio::ip::tcp;
using boost::system::error_code;
using Clock = std::chrono::steady_clock;

namespace {

struct Totals {
  int clients_active = 0;
  std::function<void()> all_done;  // called when the last client has finished
  uint64_t sessions_completed = 0;
  uint64_t sessions_failed = 0;
  uint64_t payload_bytes = 0;
  std::vector<double> rate_ratio;  // achieved / cap of each completed session
};

class BenchClient : public std::enable_shared_from_this<BenchClient> {
 public:
  BenchClient(asio::io_context& io, tcp::endpoint server, std::string name, uint64_t cap, Clock::time_point end,
              Totals& totals)
      : socket_(io), server_(server), name_(std::move(name)), cap_(cap), end_(end), totals_(totals) {}

  void start() {
    socket_.async_connect(server_, [self = shared_from_this()](error_code ec) {
      if (ec) return self->fail();
      self->socket_.set_option(tcp::no_delay(true), ec);
      mocast::wire::ClientMessage hello;
      hello.mutable_hello()->set_protocol_version(mocast::wire::kProtocolVersion);
      self->send(hello);
      self->subscribe();
      self->read_header();
    });
  }

 private:
  void send(const mocast::wire::ClientMessage& m) {
    // Client messages are tiny and rare: one write each, kept alive by the shared string.
    auto frame = std::make_shared<std::string>(mocast::wire::encode_frame(m));
    asio::async_write(socket_, asio::buffer(*frame), [frame](error_code, size_t) {});
  }
  void subscribe() {
    mocast::wire::ClientMessage m;
    m.mutable_subscribe()->set_name(name_);
    m.mutable_subscribe()->set_bandwidth_bps(cap_);
    send(m);
    started_ = Clock::now();
    bytes_ = 0;
  }
  void read_header() {
    asio::async_read(socket_, asio::buffer(header_), [self = shared_from_this()](error_code ec, size_t) {
      if (ec) return self->fail();
      const uint32_t length = mocast::wire::decode_frame_length(self->header_.data());
      if (length > mocast::wire::kMaxFrameBytes) return self->fail();
      self->body_.resize(length);
      asio::async_read(self->socket_, asio::buffer(self->body_), [self](error_code e, size_t) {
        if (e) return self->fail();
        self->on_message();
      });
    });
  }
  void on_message() {
    mocast::wire::ServerMessage m;
    if (!m.ParseFromArray(body_.data(), int(body_.size()))) return fail();
    if (m.has_base()) bytes_ += m.base().data().size();
    if (m.has_chunk()) bytes_ += m.chunk().data().size();
    if (m.has_error()) return fail();
    if (m.has_end()) {
      const double s = std::chrono::duration<double>(Clock::now() - started_).count();
      ++totals_.sessions_completed;
      totals_.payload_bytes += bytes_;
      if (s > 0 && cap_ > 0) totals_.rate_ratio.push_back(double(bytes_) * 8 / s / double(cap_));
      if (Clock::now() >= end_) return finish();
      subscribe();
    }
    read_header();
  }
  void fail() {
    if (Clock::now() < end_) ++totals_.sessions_failed;
    totals_.payload_bytes += bytes_;
    finish();
  }
  void finish() {
    error_code ec;
    socket_.close(ec);
    if (--totals_.clients_active == 0 && totals_.all_done) totals_.all_done();
  }

  tcp::socket socket_;
  tcp::endpoint server_;
  std::string name_;
  uint64_t cap_;
  Clock::time_point end_;
  Totals& totals_;
  std::array<uint8_t, 4> header_{};
  std::vector<uint8_t> body_;
  Clock::time_point started_;
  uint64_t bytes_ = 0;
};

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[size_t(std::clamp(p, 0.0, 1.0) * double(v.size() - 1) + 0.5)];
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"mocast-load-bench: concurrent throttled clients against a mocast-server"};
  std::string host = "127.0.0.1", name = "sample", rate_text = "1M";
  uint16_t port = 0;
  int clients = 200;
  double seconds = 10;
  app.add_option("--host", host, "Server address (loopback)")->capture_default_str();
  app.add_option("--port", port, "Server port")->required();
  app.add_option("--name", name, "Sequence to fetch")->capture_default_str();
  app.add_option("--clients", clients, "Concurrent clients")->capture_default_str()->check(CLI::Range(1, 5000));
  app.add_option("--seconds", seconds, "Run time; sessions running then finish")->capture_default_str()
      ->check(CLI::Range(0.5, 600.0));
  app.add_option("--bandwidth", rate_text, "Cap per client, bits/s (k/M/G); clients spread over 0.5x..1.5x of it")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  const auto rate = mocast::wire::parse_rate(rate_text);
  if (!rate || *rate == 0) {
    std::fprintf(stderr, "mocast-load-bench: bad --bandwidth '%s'\n", rate_text.c_str());
    return 1;
  }
  error_code ec;
  const tcp::endpoint server(asio::ip::make_address(host, ec), port);
  if (ec) {
    std::fprintf(stderr, "mocast-load-bench: bad --host '%s'\n", host.c_str());
    return 1;
  }

  asio::io_context io;
  Totals totals;
  const auto start = Clock::now();
  const auto end = start + std::chrono::milliseconds(int64_t(seconds * 1000));
  totals.clients_active = clients;
  for (int i = 0; i < clients; ++i) {
    // Caps spread evenly over [0.5, 1.5] x the nominal rate: the server must honour each one.
    const double f = clients > 1 ? 0.5 + double(i) / double(clients - 1) : 1.0;
    std::make_shared<BenchClient>(io, server, name, uint64_t(double(*rate) * f), end, totals)->start();
  }
  // Bounded: sessions that run past the end get a grace period, then everything stops.
  asio::steady_timer hard_stop(io, end + std::chrono::seconds(30));
  hard_stop.async_wait([&](error_code) { io.stop(); });
  totals.all_done = [&] { hard_stop.cancel(); };
  io.run();  // one thread: the clients share Totals without locks
  const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();

  std::printf("clients                 %d\n", clients);
  std::printf("cap per client          %.3f Mbit/s nominal (0.5x..1.5x)\n", double(*rate) / 1e6);
  std::printf("run time                %.1f s (requested %.1f s)\n", elapsed, seconds);
  std::printf("sessions completed      %llu\n", (unsigned long long)totals.sessions_completed);
  std::printf("sessions failed         %llu\n", (unsigned long long)totals.sessions_failed);
  std::printf("aggregate throughput    %.2f Mbit/s payload\n", double(totals.payload_bytes) * 8 / elapsed / 1e6);
  const auto& r = totals.rate_ratio;
  std::printf("achieved/cap per session  min %.3f  p10 %.3f  median %.3f  p90 %.3f  max %.3f  (n=%zu)\n",
              percentile(r, 0), percentile(r, 0.1), percentile(r, 0.5), percentile(r, 0.9), percentile(r, 1), r.size());
  return totals.sessions_failed == 0 ? 0 : 2;
}
