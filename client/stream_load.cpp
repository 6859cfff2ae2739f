// mocast-stream-load: many concurrent clients streaming one sequence for a bounded time, over
// HTTP range requests (--url, e.g. from nginx) or the mocast protocol (--host/--port/--name), with
// the same client code (client/chunk_stream.h) either way. Each client runs sessions back to
// back until the time is up; a session is a new client: connect, header and index (HTTP), the
// base and every chunk, without decoding (the point is the server). Prints sessions completed,
// failed, payload throughput and requests; scripts/http_load.py adds the serving process's CPU.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>

#include "client/chunk_stream.h"
#include "client/http_stream.h"
#include "common/rate.h"
#include "common/main_guard.h"

using namespace mocast;
using Clock = std::chrono::steady_clock;

static int main_body(int argc, char** argv) {
  CLI::App app{"mocast-stream-load: concurrent streaming clients over HTTP ranges or the mocast protocol"};
  std::string url, host = "127.0.0.1", name = "sample", rate_text = "1M";
  uint16_t port = 0;
  int clients = 500;
  double seconds = 10;
  app.add_option("--url", url, "http(s):// URL of a .mocast file (HTTP mode)");
  app.add_option("--host", host, "mocast-server address (TCP mode)")->capture_default_str();
  app.add_option("--port", port, "mocast-server port (TCP mode)");
  app.add_option("--name", name, "Sequence (TCP mode)")->capture_default_str();
  app.add_option("--clients", clients, "Concurrent clients")->capture_default_str()->check(CLI::Range(1, 5000));
  app.add_option("--seconds", seconds, "Run time; sessions running then finish")->capture_default_str()
      ->check(CLI::Range(0.5, 600.0));
  app.add_option("--bandwidth", rate_text, "Cap per client, bits/s (k/M/G); 0 = none. HTTP: paced by the client; "
                                           "TCP: by the server")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  const auto rate = parse_rate(rate_text);
  if (!rate) {
    std::fprintf(stderr, "mocast-stream-load: bad --bandwidth '%s'\n", rate_text.c_str());
    return 1;
  }
  if (url.empty() == (port == 0)) {
    std::fprintf(stderr, "mocast-stream-load: give --url (HTTP) or --port (TCP)\n");
    return 1;
  }
  client::StreamSettings settings;
  settings.bandwidth_bps = *rate;

  std::atomic<uint64_t> completed{0}, failed{0}, payload{0}, requests{0}, header_bytes{0};
  std::mutex mutex;
  std::string first_failure;
  const auto start = Clock::now();
  const auto end = start + std::chrono::milliseconds(int64_t(seconds * 1000));
  // Sessions still running at the end finish; a hard limit bounds a stuck one.
  const auto hard_end = end + std::chrono::seconds(60);
  std::vector<std::thread> threads;
  threads.reserve(size_t(clients));
  for (int i = 0; i < clients; ++i) {
    threads.emplace_back([&] {
      while (Clock::now() < end) {
        std::unique_ptr<client::ChunkStream> s;
        if (!url.empty()) {
          s = std::make_unique<client::HttpChunkStream>(url, std::chrono::seconds(10), std::chrono::seconds(15));
        } else {
          s = std::make_unique<client::TcpChunkStream>(host, port, name, std::chrono::seconds(10));
        }
        Status status = s->start(settings, 0);
        bool done = false;
        while (status.ok() && !done && Clock::now() < hard_end) {
          StatusOr<client::StreamEvent> e = s->next_event(std::chrono::milliseconds(500));
          if (!e.ok()) {
            status = e.status();
          } else if (e->kind == client::StreamEvent::Kind::kEnd) {
            done = e->end.reason() == wire::EndOfStream::COMPLETE;
            if (!done) status = make_error(ErrorCode::kInvalid, "ended before the last chunk");
          } else if (e->kind == client::StreamEvent::Kind::kError) {
            status = make_error(ErrorCode::kInvalid, e->error.message());
          } else {
            payload += e->payload.size();
          }
        }
        if (status.ok() && !done) status = make_error(ErrorCode::kIo, "not finished within the hard limit");
        const client::TransportStats t = s->stats();
        requests += t.requests;
        header_bytes += t.header_bytes;
        s->close();
        if (status.ok()) {
          ++completed;
        } else {
          ++failed;
          std::lock_guard lock(mutex);
          if (first_failure.empty()) first_failure = status.to_string();
        }
      }
    });
  }
  for (std::thread& t : threads) t.join();
  const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
  std::printf("mode                    %s\n", url.empty() ? "tcp (mocast protocol)" : "http (range requests)");
  std::printf("clients                 %d\n", clients);
  std::printf("cap per client          %.3f Mbit/s\n", double(*rate) / 1e6);
  std::printf("run time                %.1f s (requested %.1f s)\n", elapsed, seconds);
  std::printf("sessions completed      %llu\n", (unsigned long long)completed.load());
  std::printf("sessions failed         %llu\n", (unsigned long long)failed.load());
  std::printf("aggregate throughput    %.2f Mbit/s payload\n", double(payload.load()) * 8 / elapsed / 1e6);
  std::printf("requests                %llu (%.1f per session), %llu header bytes\n", (unsigned long long)requests.load(),
              double(requests.load()) / double(std::max<uint64_t>(1, completed + failed)),
              (unsigned long long)header_bytes.load());
  if (!first_failure.empty()) std::printf("first failure           %s\n", first_failure.c_str());
  return failed == 0 ? 0 : 2;
}

int main(int argc, char** argv) {
  return mocast::run_guarded("mocast-stream-load", [&] { return main_body(argc, argv); });
}
