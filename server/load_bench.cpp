// mocast-load-bench: many concurrent throttled sessions against a running mocast-server, for a
// bounded time, through the client library's AsyncSession (client/async_session.h). Each
// session connects, subscribes with its own bandwidth cap, counts the payload bytes until
// EndOfStream, records achieved / cap, and subscribes again on the same connection until the
// time is up. Prints sessions completed, failures, aggregate throughput, the achieved/cap
// distribution and the generator's own CPU and memory (so a reader can see it was not the
// bottleneck); scripts/load_bench.py adds the server's CPU and memory. It does not decode, so
// with --per-session (each session's rate and the arrival of its base packet and of a KG mark)
// it also measures a shaped link's share per viewer without decoders competing for the CPU
// (scripts/shared_link.py).
#include <sys/resource.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>

#include "client/async_session.h"
#include "common/rate.h"
#include "common/main_guard.h"

namespace asio = boost::asio;
using asio::ip::tcp;
using boost::system::error_code;
using Clock = std::chrono::steady_clock;
using mocast::client::AsyncSession;
using mocast::client::StreamEvent;

namespace {

// What one io thread's sessions add up to (each thread has its own: no locks).
struct Totals {
  uint64_t sessions_completed = 0;
  uint64_t sessions_failed = 0;
  uint64_t connect_failed = 0;
  uint64_t unfinished = 0;  // still streaming when the hard stop came
  uint64_t payload_bytes = 0;
  std::vector<double> rate_ratio;  // achieved / cap of each completed capped session
  std::vector<double> rate_mbps;   // achieved rate of each completed session
  std::map<std::string, uint64_t> errors;  // message -> count
  int finished_clients = 0;
  // With --per-session: each completed session's rate and when its base and its KG mark arrived.
  struct SessionRecord {
    double mbps, base_ms, kg_ms;  // kg_ms < 0: the mark was never reached
  };
  std::vector<SessionRecord> records;
};

// Sessions connected right now and at most, over all threads.
std::atomic<int> g_connected{0}, g_peak_connected{0};

struct Config {
  tcp::endpoint server;
  std::string name;
  Clock::time_point end;
  std::chrono::milliseconds connect_timeout{10000};
  std::vector<asio::ip::address> sources;  // empty: the OS picks the source address
  double kg_mark = -1;  // >= 0: record per session (Totals::records) when KG <= kg_mark arrived
  bool once = false;    // each client streams once instead of until the end of the run
};

// One thread: an io_context, its clients, and the connects it lets run at once.
struct Worker {
  asio::io_context io;
  Totals totals;
  int clients = 0;
  int pending_connects = 0;
  int max_pending_connects = 256;  // well below the listen backlog (4096): no SYN retries
  std::vector<std::function<void()>> waiting;  // clients whose connect has not started yet
  void connect_more() {
    while (pending_connects < max_pending_connects && !waiting.empty()) {
      auto start = std::move(waiting.back());
      waiting.pop_back();
      ++pending_connects;
      start();
    }
  }
};

class BenchClient : public std::enable_shared_from_this<BenchClient> {
 public:
  BenchClient(Worker& worker, const Config& config, uint64_t cap, size_t index)
      : worker_(worker), config_(config), cap_(cap), index_(index) {}

  void start() {
    mocast::client::AsyncOptions options;
    options.keep_payloads = false;  // counts bytes only: the point is the server
    options.read_bytes = 4096;
    options.connect_timeout = config_.connect_timeout;
    options.software = "mocast-load-bench";
    if (!config_.sources.empty()) options.local_address = config_.sources[index_ % config_.sources.size()];
    mocast::client::AsyncSession::Handlers h;
    auto self = shared_from_this();
    h.on_connected = [self](const mocast::Status& s) { self->on_connected(s); };
    h.on_event = [self](StreamEvent& e) { self->on_event(e); };
    h.on_closed = [self](const mocast::Status& s) { self->on_closed(s); };
    session_ = AsyncSession::create(worker_.io.get_executor(), options, std::move(h));
    session_->connect(config_.server);
  }

  // At the hard stop: a session still streaming is counted, then dropped.
  void abandon() {
    if (streaming_) ++worker_.totals.unfinished;
    streaming_ = false;
    done_ = true;
    if (session_) session_->close();
  }

 private:
  void on_connected(const mocast::Status& s) {
    --worker_.pending_connects;
    worker_.connect_more();
    if (!s.ok()) {
      ++worker_.totals.connect_failed;
      ++worker_.totals.errors["connect: " + s.message()];
      return finished();
    }
    const int now = ++g_connected;
    int peak = g_peak_connected.load();
    while (now > peak && !g_peak_connected.compare_exchange_weak(peak, now)) {
    }
    subscribe();
  }
  void subscribe() {
    mocast::client::StreamSettings settings;
    settings.bandwidth_bps = cap_;
    session_->subscribe(config_.name, settings);
    started_ = Clock::now();
    bytes_ = 0;
    base_ms_ = kg_ms_ = -1;
    streaming_ = true;
  }
  double ms_since_start() const { return std::chrono::duration<double, std::milli>(Clock::now() - started_).count(); }
  void on_event(StreamEvent& e) {
    Totals& t = worker_.totals;
    switch (e.kind) {
      case StreamEvent::Kind::kBase:
      case StreamEvent::Kind::kChunk:
        bytes_ += e.payload_bytes;
        if (config_.kg_mark >= 0) {
          if (e.kind == StreamEvent::Kind::kBase) base_ms_ = ms_since_start();
          if (kg_ms_ < 0 && e.kg_after <= config_.kg_mark) kg_ms_ = ms_since_start();
        }
        break;
      case StreamEvent::Kind::kEnd: {
        const double s = std::chrono::duration<double>(Clock::now() - started_).count();
        ++t.sessions_completed;
        t.payload_bytes += bytes_;
        streaming_ = false;
        if (s > 0) t.rate_mbps.push_back(double(bytes_) * 8 / s / 1e6);
        if (s > 0 && cap_ > 0) t.rate_ratio.push_back(double(bytes_) * 8 / s / double(cap_));
        if (config_.kg_mark >= 0 && s > 0) t.records.push_back({double(bytes_) * 8 / s / 1e6, base_ms_, kg_ms_});
        if (config_.once || Clock::now() >= config_.end) {
          done_ = true;
          session_->close();
        } else {
          subscribe();
        }
        break;
      }
      case StreamEvent::Kind::kError:
        ++t.errors["server: " + e.error.message()];
        ++t.sessions_failed;
        streaming_ = false;
        done_ = true;
        session_->close();
        break;
      case StreamEvent::Kind::kNone: break;
    }
  }
  void on_closed(const mocast::Status& s) {
    Totals& t = worker_.totals;
    --g_connected;
    if (!done_) {
      ++t.sessions_failed;
      t.payload_bytes += bytes_;
      ++t.errors[s.ok() ? std::string("closed") : s.message()];
    }
    finished();
  }
  void finished() {
    session_.reset();
    if (++worker_.totals.finished_clients == worker_.clients) worker_.io.stop();
  }

  Worker& worker_;
  const Config& config_;
  uint64_t cap_;
  size_t index_;
  std::shared_ptr<AsyncSession> session_;
  Clock::time_point started_;
  uint64_t bytes_ = 0;
  double base_ms_ = -1, kg_ms_ = -1;
  bool streaming_ = false;
  bool done_ = false;
};

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[size_t(std::clamp(p, 0.0, 1.0) * double(v.size() - 1) + 0.5)];
}

double cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + double(u.ru_utime.tv_usec + u.ru_stime.tv_usec) * 1e-6;
}

long rss_kib(const char* key) {
  FILE* f = std::fopen("/proc/self/status", "r");
  if (!f) return 0;
  char line[256];
  long v = 0;
  while (std::fgets(line, sizeof line, f)) {
    if (std::strncmp(line, key, std::strlen(key)) == 0) v = std::atol(line + std::strlen(key) + 1);
  }
  std::fclose(f);
  return v;
}

}  // namespace

static int main_body(int argc, char** argv) {
  CLI::App app{"mocast-load-bench: concurrent throttled sessions against a mocast-server"};
  std::string host = "127.0.0.1", name = "sample", rate_text = "1M";
  uint16_t port = 0;
  int clients = 200, threads = 1, sources = 0, max_pending = 256;
  double seconds = 10, spread = 0.5, grace = 30, kg_mark = -1;
  bool json = false, once = false;
  app.add_option("--host", host, "Server address (loopback)")->capture_default_str();
  app.add_option("--port", port, "Server port")->required();
  app.add_option("--name", name, "Sequence to fetch")->capture_default_str();
  app.add_option("--clients", clients, "Concurrent sessions")->capture_default_str()->check(CLI::Range(1, 100000));
  app.add_option("--seconds", seconds, "Run time; sessions running then finish")->capture_default_str()
      ->check(CLI::Range(0.5, 600.0));
  app.add_option("--bandwidth", rate_text, "Cap per session, bits/s (k/M/G); 0: no cap")->capture_default_str();
  app.add_option("--spread", spread, "Caps spread evenly over (1-s)x..(1+s)x of --bandwidth")
      ->capture_default_str()->check(CLI::Range(0.0, 0.9));
  app.add_option("--threads", threads, "Generator threads (one io_context each)")->capture_default_str()
      ->check(CLI::Range(1, 16));
  app.add_option("--sources", sources, "Spread sessions over this many loopback source addresses from 127.0.1.0 "
                                       "(0: the OS picks)")->capture_default_str()->check(CLI::Range(0, 60000));
  app.add_option("--max-pending-connects", max_pending, "Connects in flight per thread")->capture_default_str()
      ->check(CLI::Range(1, 10000));
  app.add_option("--grace", grace, "Seconds sessions still running at the end may take to finish")
      ->capture_default_str()->check(CLI::Range(0.0, 600.0));
  app.add_option("--per-session", kg_mark, "With --json: list every completed session (Mbit/s, ms to its base "
                                          "packet and to the first payload with KG <= this, percent)")
      ->check(CLI::NonNegativeNumber);
  app.add_flag("--once", once, "Each client streams the sequence once (all start together) instead of until "
                               "--seconds have passed");
  app.add_flag("--json", json, "Figures as one JSON object");
  CLI11_PARSE(app, argc, argv);
  const auto rate = mocast::parse_rate(rate_text);
  if (!rate) {
    std::fprintf(stderr, "mocast-load-bench: bad --bandwidth '%s'\n", rate_text.c_str());
    return 1;
  }
  error_code ec;
  Config config;
  config.server = tcp::endpoint(asio::ip::make_address(host, ec), port);
  if (ec) {
    std::fprintf(stderr, "mocast-load-bench: bad --host '%s'\n", host.c_str());
    return 1;
  }
  config.name = name;
  config.kg_mark = kg_mark;
  config.once = once;
  for (int i = 0; i < sources; ++i) {
    // 127.0.1.0 onwards: distinct loopback sources, away from the server's 127.0.0.1.
    const uint32_t v = (127u << 24) | (uint32_t(256 + i) & 0xFFFFFFu);
    config.sources.push_back(asio::ip::address_v4(v));
  }

  std::vector<std::unique_ptr<Worker>> workers;
  for (int t = 0; t < threads; ++t) {
    workers.push_back(std::make_unique<Worker>());
    workers.back()->max_pending_connects = max_pending;
  }
  const auto start = Clock::now();
  config.end = start + std::chrono::milliseconds(int64_t(seconds * 1000));
  std::vector<std::shared_ptr<BenchClient>> all;
  all.reserve(size_t(clients));
  for (int i = 0; i < clients; ++i) {
    const double f = clients > 1 ? 1 - spread + 2 * spread * double(i) / double(clients - 1) : 1.0;
    Worker& w = *workers[size_t(i % threads)];
    ++w.clients;
    auto c = std::make_shared<BenchClient>(w, config, uint64_t(double(*rate) * f), size_t(i));
    all.push_back(c);
    w.waiting.push_back([c] { c->start(); });
  }
  const double cpu0 = cpu_seconds();
  std::vector<std::thread> running;
  for (auto& wp : workers) {
    Worker* w = wp.get();
    running.emplace_back([w, &config, grace, &all, threads, index = running.size()] {
      // Bounded: sessions that run past the end get the grace period, then everything stops.
      asio::steady_timer hard_stop(w->io, config.end + std::chrono::milliseconds(int64_t(grace * 1000)));
      hard_stop.async_wait([&](error_code e) {
        if (e) return;
        for (size_t i = index; i < all.size(); i += size_t(threads)) all[i]->abandon();
        // Closed sessions post their last handlers; then nothing is left and run() returns.
        asio::post(w->io, [w] { w->io.stop(); });
      });
      asio::post(w->io, [w] { w->connect_more(); });
      if (w->clients == 0) return;
      w->io.run();
    });
  }
  for (auto& t : running) t.join();
  const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
  const double cpu = cpu_seconds() - cpu0;

  Totals sum;
  for (auto& w : workers) {
    const Totals& t = w->totals;
    sum.sessions_completed += t.sessions_completed;
    sum.sessions_failed += t.sessions_failed;
    sum.connect_failed += t.connect_failed;
    sum.unfinished += t.unfinished;
    sum.payload_bytes += t.payload_bytes;
    sum.rate_ratio.insert(sum.rate_ratio.end(), t.rate_ratio.begin(), t.rate_ratio.end());
    sum.rate_mbps.insert(sum.rate_mbps.end(), t.rate_mbps.begin(), t.rate_mbps.end());
    for (const auto& [m, n] : t.errors) sum.errors[m] += n;
    sum.records.insert(sum.records.end(), t.records.begin(), t.records.end());
  }
  const auto& r = sum.rate_ratio;
  const auto& mb = sum.rate_mbps;
  const double mbps = double(sum.payload_bytes) * 8 / elapsed / 1e6;
  const long rss = rss_kib("VmRSS"), hwm = rss_kib("VmHWM");
  const bool ok = sum.sessions_failed == 0 && sum.connect_failed == 0 && sum.unfinished == 0;
  if (json) {
    std::printf("{\"clients\":%d,\"cap_bps\":%llu,\"spread\":%.3f,\"seconds\":%.3f,\"sessions_completed\":%llu,"
                "\"sessions_failed\":%llu,\"connect_failed\":%llu,\"unfinished\":%llu,\"peak_connected\":%d,"
                "\"payload_bytes\":%llu,\"payload_mbps\":%.3f,\"ratio_min\":%.4f,\"ratio_p10\":%.4f,\"ratio_median\":%.4f,"
                "\"ratio_p90\":%.4f,\"ratio_max\":%.4f,\"session_mbps_min\":%.4f,\"session_mbps_median\":%.4f,"
                "\"session_mbps_max\":%.4f,\"generator_cpu_s\":%.3f,\"generator_rss_kib\":%ld,"
                "\"generator_peak_rss_kib\":%ld,\"threads\":%d,\"errors\":{",
                clients, (unsigned long long)*rate, spread, elapsed, (unsigned long long)sum.sessions_completed,
                (unsigned long long)sum.sessions_failed, (unsigned long long)sum.connect_failed,
                (unsigned long long)sum.unfinished, g_peak_connected.load(), (unsigned long long)sum.payload_bytes, mbps, percentile(r, 0), percentile(r, 0.1),
                percentile(r, 0.5), percentile(r, 0.9), percentile(r, 1), percentile(mb, 0), percentile(mb, 0.5),
                percentile(mb, 1), cpu, rss, hwm, threads);
    bool first = true;
    for (const auto& [m, n] : sum.errors) {
      std::string quoted;
      for (char c : m) quoted += (c == '"' || c == '\\') ? ' ' : c;
      std::printf("%s\"%s\":%llu", first ? "" : ",", quoted.c_str(), (unsigned long long)n);
      first = false;
    }
    std::printf("}");
    if (kg_mark >= 0) {
      std::printf(",\"sessions\":[");
      for (size_t i = 0; i < sum.records.size(); ++i) {
        const auto& rec = sum.records[i];
        std::printf("%s{\"mbps\":%.4f,\"base_ms\":%.1f,\"kg_ms\":%.1f}", i ? "," : "", rec.mbps, rec.base_ms,
                    rec.kg_ms);
      }
      std::printf("]");
    }
    std::printf("}\n");
    return ok ? 0 : 2;
  }
  std::printf("clients                 %d (peak %d connected at once)\n", clients, g_peak_connected.load());
  if (*rate > 0) {
    std::printf("cap per session         %.3f Mbit/s nominal (%.2fx..%.2fx)\n", double(*rate) / 1e6, 1 - spread,
                1 + spread);
  } else {
    std::printf("cap per session         none\n");
  }
  std::printf("run time                %.1f s (requested %.1f s)\n", elapsed, seconds);
  std::printf("sessions completed      %llu\n", (unsigned long long)sum.sessions_completed);
  std::printf("sessions failed         %llu (+ %llu connects failed, %llu unfinished at the hard stop)\n",
              (unsigned long long)sum.sessions_failed, (unsigned long long)sum.connect_failed,
              (unsigned long long)sum.unfinished);
  for (const auto& [m, n] : sum.errors) std::printf("  %6llu x %s\n", (unsigned long long)n, m.c_str());
  std::printf("aggregate throughput    %.2f Mbit/s payload\n", mbps);
  if (*rate > 0) {
    std::printf("achieved/cap per session  min %.3f  p10 %.3f  median %.3f  p90 %.3f  max %.3f  (n=%zu)\n",
                percentile(r, 0), percentile(r, 0.1), percentile(r, 0.5), percentile(r, 0.9), percentile(r, 1),
                r.size());
  }
  std::printf("achieved per session    min %.3f  median %.3f  max %.3f Mbit/s\n", percentile(mb, 0), percentile(mb, 0.5),
              percentile(mb, 1));
  std::printf("generator               %.2f s CPU over %.1f s (%.0f %% of one core), %d thread(s), RSS %.1f MiB "
              "(peak %.1f)\n",
              cpu, elapsed, 100 * cpu / elapsed, threads, double(rss) / 1024, double(hwm) / 1024);
  return ok ? 0 : 2;
}

int main(int argc, char** argv) {
  return mocast::run_guarded("mocast-load-bench", [&] { return main_body(argc, argv); });
}
