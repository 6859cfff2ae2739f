// Streaming over HTTP range requests from a real nginx (scripts/nginx_serve.sh: an unprivileged
// nginx with a temporary config on a free loopback port, started and stopped by each test),
// against the TCP protocol from an in-process mocast-server and a local decode: bitwise equal
// payloads and reconstructions, the same stops, frame skipping, resuming after nginx is killed
// mid-stream, and every error case with its message and exit code (mocast-fetch run as a
// program). Fails when nginx is missing: scripts/setup.sh installs it.
#if __has_include("proto/mocast.pb.h")  // built only with the server or the viewer (proto/)

#include <catch2/catch.hpp>

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <utime.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include <utility>  // before Asio: Boost 1.74 awaitable.hpp uses std::exchange without it under C++20
#include <boost/asio.hpp>

#include "client/fetch.h"
#include "client/http_stream.h"
#include "codec/chunk_filter.h"
#include "codec/decoder.h"
#include "codec/encoder.h"
#include "codec/format_version.h"
#include "common/sample.h"
#include "server/catalog.h"
#include "server/server.h"
#include "tests/nginx_fixture.h"
#include "tests/streaming_fixtures.h"

using namespace mocast;
using namespace std::chrono_literals;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using namespace mocast::test;

namespace {

// The golden file of the format in use, and the streaming tests' sample encode.
const std::vector<uint8_t>& golden_file() {
  static const std::vector<uint8_t> file = read_bytes(golden_path(format_version_string()));
  return file;
}

const std::vector<uint8_t>& sample_file() { return test::stream_sample_file(); }

const server::Catalog& catalog() {
  static const server::Catalog c = [] {
    server::Catalog cat;
    for (const auto& [name, file] : {std::pair{"walker48", &golden_file()}, std::pair{"sample", &sample_file()}}) {
      auto item = server::CatalogItem::make(name, *file);
      REQUIRE(item.ok());
      cat.add(std::move(item).value());
    }
    return cat;
  }();
  return c;
}

// nginx with the golden file and the sample, and the sample once more without Range support.
struct TestNginx : Nginx {
  TestNginx()
      : Nginx({{"walker48.mocast", &golden_file()}, {"sample.mocast", &sample_file()},
               {"norange/sample.mocast", &sample_file()}}) {}
};

client::FetchOptions http_options(const std::string& url) {
  client::FetchOptions o;
  o.url = url;
  o.max_reconnects = 5;
  o.stall_timeout = 5s;
  o.decoder_threads = 2;
  return o;
}

client::FetchOptions tcp_options(uint16_t port, const std::string& name) {
  client::FetchOptions o;
  o.port = port;
  o.name = name;
  o.max_reconnects = 3;
  o.stall_timeout = 5s;
  o.decoder_threads = 2;
  return o;
}

Animation local_decode(const std::vector<uint8_t>& file, const FrameSkip& skip = {}) {
  DecodeLimits limits;
  limits.options.skip = skip;
  auto decoded = decode_file(file, limits);
  REQUIRE(decoded.ok());
  return std::move(decoded).value();
}

// Every payload of an HTTP stream with `settings`, in order, then the end event.
std::vector<client::StreamEvent> http_events(const std::string& url, const client::StreamSettings& settings) {
  client::HttpChunkStream s(url);
  REQUIRE(s.start(settings, 0).ok());
  std::vector<client::StreamEvent> events;
  for (int i = 0; i < 1000; ++i) {
    auto e = s.next_event(200ms);
    INFO((e.ok() ? "" : e.status().to_string()));
    REQUIRE(e.ok());
    if (e->kind == client::StreamEvent::Kind::kNone) continue;
    events.push_back(std::move(e).value());
    if (events.back().kind == client::StreamEvent::Kind::kEnd) break;
  }
  REQUIRE(!events.empty());
  REQUIRE(events.back().kind == client::StreamEvent::Kind::kEnd);
  return events;
}

struct Run {
  int code = -1;
  std::string out, err;
};

Run run_fetch(const TestNginx& ng, const std::vector<std::string>& args, std::chrono::milliseconds limit = 30s) {
  std::vector<std::string> argv{std::string(MOCAST_BINARY_DIR) + "/client/mocast-fetch"};
  argv.insert(argv.end(), args.begin(), args.end());
  const std::string out = (ng.dir() / "fetch.out").string();
  Run r;
  r.code = wait_exit(spawn(argv, out), limit);
  r.out = slurp(out);
  r.err = slurp(out + ".err");
  return r;
}

}  // namespace

TEST_CASE("http: a full stream from nginx equals the TCP stream and the local decode, bitwise", "[http]") {
  TestNginx ng;
  server::Server srv(catalog(), quiet_options());
  REQUIRE(srv.start().ok());
  for (const std::string name : {"walker48", "sample"}) {
    INFO(name);
    const std::vector<uint8_t>& file = name == "sample" ? sample_file() : golden_file();
    auto http = client::fetch(http_options(ng.url(name + ".mocast")));
    INFO((http.ok() ? "" : http.status().to_string()));
    REQUIRE(http.ok());
    auto tcp = client::fetch(tcp_options(srv.port(), name));
    REQUIRE(tcp.ok());
    CHECK(http->reason == wire::EndOfStream::COMPLETE);
    CHECK(http->arrivals.size() == tcp->arrivals.size());
    CHECK(http->bytes == tcp->bytes);
    CHECK(http->bytes == file.size());
    for (size_t i = 0; i < std::min(http->arrivals.size(), tcp->arrivals.size()); ++i) {
      CHECK(http->arrivals[i].kg_reported == tcp->arrivals[i].kg_reported);
    }
    const Animation local = local_decode(file);
    CHECK(same_positions(reconstruct(*http), local));
    CHECK(same_positions(reconstruct(*tcp), local));
    // Header and index in one request, then the rest of the base and one per chunk.
    const uint64_t base = catalog().find(name)->base_bytes();
    CHECK(http->transport.requests == 1 + (base > 4096 ? 1 : 0) + (http->arrivals.size() - 1));
  }
}

TEST_CASE("http: the quality target and the byte budget stop at the same chunk as over TCP", "[http]") {
  TestNginx ng;
  server::Server srv(catalog(), quiet_options());
  REQUIRE(srv.start().ok());
  const server::CatalogItem& item = *catalog().find("sample");
  const auto& rd = item.rd_table();
  REQUIRE(rd.size() >= 6);
  std::vector<client::StreamSettings> cases(3);
  cases[0].target_kg = (rd[3].kg_error + rd[4].kg_error) / 2;  // met after chunk 4
  cases[1].byte_budget = rd[5].end_byte + 10;                   // chunk 6 does not fit
  cases[2].byte_budget = item.base_bytes() - 1;                 // not even the base
  for (const client::StreamSettings& s : cases) {
    INFO("target " << s.target_kg << " budget " << s.byte_budget);
    client::FetchOptions h = http_options(ng.url("sample.mocast"));
    h.settings = s;
    client::FetchOptions t = tcp_options(srv.port(), "sample");
    t.settings = s;
    auto http = client::fetch(h);
    auto tcp = client::fetch(t);
    REQUIRE(http.ok());
    REQUIRE(tcp.ok());
    CHECK(http->reason == tcp->reason);
    CHECK(http->reason != wire::EndOfStream::COMPLETE);
    CHECK(http->bytes == tcp->bytes);
    CHECK(http->arrivals.size() == tcp->arrivals.size());
    if (s.byte_budget > 0) CHECK(http->bytes <= s.byte_budget);
  }

  // With frame skipping a range client reports and stops at the file's recorded KG (it does
  // not fetch the skipped lanes whose energy a server adds, client/http_stream.h): the first
  // chunk whose RDTB value meets the target, with that value reported.
  client::FetchOptions h = http_options(ng.url("sample.mocast"));
  h.settings.target_kg = cases[0].target_kg;
  h.settings.k1 = 2;
  h.settings.k2 = 4;
  auto http = client::fetch(h);
  REQUIRE(http.ok());
  CHECK(http->reason == wire::EndOfStream::QUALITY_REACHED);
  REQUIRE(http->arrivals.size() == 5);  // base and chunks 1..4
  for (size_t i = 0; i < http->arrivals.size(); ++i) CHECK(http->arrivals[i].kg_reported == rd[i].kg_error);
}

TEST_CASE("http: k1/k2 fetch only the lanes received, rebuilt bitwise as the server's ChunkFilter sends them",
          "[http]") {
  TestNginx ng;
  const server::CatalogItem& item = *catalog().find("sample");
  for (const FrameSkip skip : {FrameSkip{2, 4}, FrameSkip{4, 8}, FrameSkip{3, 2}, FrameSkip{1, 16}}) {
    INFO("k1 " << skip.k1 << " k2 " << skip.k2);
    client::StreamSettings settings;
    settings.k1 = skip.k1;
    settings.k2 = skip.k2;
    const std::vector<client::StreamEvent> events = http_events(ng.url("sample.mocast"), settings);
    REQUIRE(events.size() == item.chunk_count() + 1);
    CHECK(events[0].payload == std::vector<uint8_t>(sample_file().begin(), sample_file().begin() + item.base_bytes()));
    uint64_t sent = 0;
    for (uint32_t c = 1; c < item.chunk_count(); ++c) {
      CHECK(events[c].chunk_index == c);
      CHECK(events[c].payload == *item.chunk_payload(c, skip));
      sent += events[c].payload.size();
    }
    CHECK(sent < sample_file().size() - item.base_bytes());  // the skipped lanes stayed on the server

    auto r = client::fetch([&] {
      client::FetchOptions o = http_options(ng.url("sample.mocast"));
      o.settings = settings;
      return o;
    }());
    REQUIRE(r.ok());
    CHECK(same_positions(reconstruct(*r), local_decode(sample_file(), skip)));
  }
}

TEST_CASE("http: mocast-server --http serves the catalog as byte ranges, as nginx does", "[http]") {
  server::ServerOptions o = quiet_options();
  o.http_port = 0;
  server::Server srv(catalog(), o);
  REQUIRE(srv.start().ok());
  REQUIRE(srv.http_port() != 0);
  const std::string url = "http://127.0.0.1:" + std::to_string(srv.http_port()) + "/sample.mocast";
  const server::CatalogItem& item = *catalog().find("sample");
  for (const FrameSkip skip : {FrameSkip{}, FrameSkip{2, 4}}) {
    client::StreamSettings settings;
    settings.k1 = skip.k1;
    settings.k2 = skip.k2;
    const std::vector<client::StreamEvent> events = http_events(url, settings);
    REQUIRE(events.size() == item.chunk_count() + 1);
    for (uint32_t c = 1; c < item.chunk_count(); ++c) CHECK(events[c].payload == *item.chunk_payload(c, skip));
    client::FetchOptions f = http_options(url);
    f.settings = settings;
    auto r = client::fetch(f);
    REQUIRE(r.ok());
    CHECK(same_positions(reconstruct(*r), local_decode(sample_file(), skip)));
  }
  auto missing = client::fetch(http_options("http://127.0.0.1:" + std::to_string(srv.http_port()) + "/nope.mocast"));
  REQUIRE_FALSE(missing.ok());
  CHECK(missing.status().message().find("HTTP 404") != std::string::npos);
}

TEST_CASE("http: a fetch whose nginx is killed mid-stream resumes to the same result", "[http]") {
  TestNginx ng;
  client::FetchOptions o = http_options(ng.url("sample.mocast"));
  o.settings.bandwidth_bps = 500'000;  // client-paced, so the stream is still running when nginx dies
  std::atomic<int> arrived{0};
  o.on_payload = [&](const client::ChunkArrival&, ProgressiveDecoder&) { ++arrived; };
  StatusOr<client::FetchResult> result = make_error(ErrorCode::kIo, "not run");
  std::thread fetcher([&] { result = client::fetch(o); });
  const auto deadline = Clock::now() + 20s;
  while (arrived < 3 && Clock::now() < deadline) std::this_thread::sleep_for(5ms);
  const int before = arrived;
  ng.stop();
  std::this_thread::sleep_for(300ms);  // the client finds nothing listening and backs off
  ng.start();
  fetcher.join();
  INFO((result.ok() ? "" : result.status().to_string()));
  REQUIRE(before >= 3);
  REQUIRE(result.ok());
  CHECK(before < int(catalog().find("sample")->chunk_count()));
  CHECK(result->reconnects >= 1);
  CHECK(result->reason == wire::EndOfStream::COMPLETE);
  REQUIRE(result->arrivals.size() == catalog().find("sample")->chunk_count());
  for (size_t i = 0; i < result->arrivals.size(); ++i) CHECK(result->arrivals[i].index == i);
  CHECK(same_positions(reconstruct(*result), local_decode(sample_file())));
}

TEST_CASE("http: mocast-fetch over HTTP writes what it gets over TCP and reports errors with exit code 2",
          "[http]") {
  TestNginx ng;
  // A good fetch: exit 0, the summary names the requests.
  Run ok = run_fetch(ng, {ng.url("sample.mocast"), "--json", "--out", (ng.dir() / "out.pc2").string()});
  INFO(ok.err);
  CHECK(ok.code == 0);
  CHECK(ok.out.find("\"reason\":\"complete\"") != std::string::npos);
  CHECK(fs::exists(ng.dir() / "out.pc2"));
  // --out never overwrites without --force.
  Run again = run_fetch(ng, {ng.url("sample.mocast"), "--out", (ng.dir() / "out.pc2").string()});
  CHECK(again.code == 2);
  CHECK(again.err.find("exists") != std::string::npos);

  // A URL with a sequence name is a usage error.
  CHECK(run_fetch(ng, {ng.url("sample.mocast"), "sample"}).code == 1);

  struct Case {
    std::string url, message;
  };
  write_bytes(ng.root() / "notes.mocast", std::vector<uint8_t>(5000, 'x'));
  std::vector<uint8_t> cut(sample_file().begin(), sample_file().begin() + ptrdiff_t(sample_file().size() * 3 / 4));
  write_bytes(ng.root() / "cut.mocast", cut);
  const std::vector<Case> cases = {
      {ng.url("missing.mocast"), "HTTP 404"},
      {ng.url("norange/sample.mocast"), "ignored the Range request"},
      {ng.url("notes.mocast"), "is not a mocast stream"},
      {ng.url("cut.mocast"), "truncated"},
      {"http://127.0.0.1:" + std::to_string(free_port()) + "/sample.mocast", "cannot reach"},
  };
  for (const Case& c : cases) {
    Run r = run_fetch(ng, {c.url, "--retries", "1"});
    INFO(c.url << ": " << r.err);
    CHECK(r.code == 2);
    CHECK(r.err.find(c.message) != std::string::npos);
  }

  // The file changes while a slow fetch runs: its ETag no longer matches.
  // (The progress lines on stdout tell when the base is in: the --log file appears only when
  // the fetch ends, common/atomic_file.h.)
  const fs::path target = ng.root() / "sample.mocast";
  std::vector<std::string> argv{std::string(MOCAST_BINARY_DIR) + "/client/mocast-fetch", ng.url("sample.mocast"),
                                "--bandwidth", "400k"};
  const std::string out = (ng.dir() / "changed.out").string();
  const pid_t pid = spawn(argv, out);
  const auto deadline = Clock::now() + 20s;
  while (slurp(out).find("base ") == std::string::npos && Clock::now() < deadline) std::this_thread::sleep_for(10ms);
  REQUIRE(slurp(out).find("base ") != std::string::npos);  // the base arrived
  utimbuf times{1000000000, 1000000000};
  REQUIRE(utime(target.c_str(), &times) == 0);  // nginx's ETag is mtime-size
  const int code = wait_exit(pid, 30s);
  const std::string err = slurp(out + ".err");
  INFO(err);
  CHECK(code == 2);
  CHECK(err.find("the file changed between requests") != std::string::npos);
}

#endif  // proto built
