// mocast-server: serves encoded mesh animations over the mocast protocol (proto/mocast.proto).
#include <cstdio>
#include <iostream>
#include <string>
#include <tuple>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/rate.h"
#include "server/catalog.h"
#include "server/server.h"
#include "common/main_guard.h"

static int main_body(int argc, char** argv) {
  using namespace mocast;
  CLI::App app{"mocast-server: stream progressive mesh animations (.mocast) to many clients"};
  server::ServerOptions options;
  std::vector<std::string> inputs;
  std::string server_bandwidth;
  int threads = 0;
  double write_timeout_s = 10, idle_timeout_s = 120;
  bool quiet = false;
  app.add_option("--listen", options.listen, "Address to listen on")->capture_default_str();
  app.add_option("--port", options.port, "TCP port; 0 picks a free one (printed on the first line)")->capture_default_str();
  app.add_option("--http", options.http_port,
                 "Also serve the catalog's files as HTTP byte ranges on this port (0: a free one), "
                 "for range clients (mocast-fetch http://...)")->check(CLI::Range(0, 65535));
  app.add_option("--threads", options.threads, "io_context threads")->capture_default_str()->check(CLI::Range(1, 64));
  app.add_option("--encode-threads", threads, "Threads for encoding inputs at start (0 = all cores)");
  app.add_option("--server-bandwidth", server_bandwidth, "Cap on all sessions together, bits/s (k/M/G suffixes)");
  app.add_option("--write-timeout", write_timeout_s, "Seconds a write may stall before the session is closed")
      ->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--idle-timeout", idle_timeout_s, "Seconds a session may sit idle")->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--max-sessions", options.max_sessions, "Sessions served at once; beyond, Error{OVERLOADED}")
      ->capture_default_str()->check(CLI::Range(1, 1000000));
  std::string min_bandwidth = "16k", fast_bandwidth = "256k";
  double max_session_s = 3600, rate_window_s = 30;
  app.add_option("--min-bandwidth", min_bandwidth,
                 "Smallest bandwidth cap a session may ask for, bits/s; a stream delivering less than half of it "
                 "over --rate-window is closed (0: no minimum)")->capture_default_str();
  app.add_option("--rate-window", rate_window_s, "Seconds over which a stream's delivered rate is measured")
      ->capture_default_str()->check(CLI::Range(1.0, 3600.0));
  app.add_option("--max-session-time", max_session_s, "Seconds a session may last (0: no limit)")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  app.add_option("--max-per-address", options.max_sessions_per_address,
                 "Sessions from one client address at once (0: no limit)")->capture_default_str();
  app.add_option("--reserved-sessions", options.reserved_sessions,
                 "Slots of --max-sessions that slow sessions (a cap below --fast-bandwidth, or no stream) "
                 "cannot take; -1: a tenth")->capture_default_str()->check(CLI::Range(int64_t(-1), int64_t(1000000)));
  app.add_option("--fast-bandwidth", fast_bandwidth, "Cap from which a session may use the reserved slots, bits/s")
      ->capture_default_str();
  app.add_option("--max-read-buffer", options.max_read_buffer_bytes,
                 "Bytes all sessions together may hold of frames being received")
      ->capture_default_str()->transform(CLI::AsSizeValue(false));
  app.add_flag("-q,--quiet", quiet, "No per-session log lines");
  std::string save_dir;
  bool force = false;
  app.add_option("--save", save_dir, "Folder where inputs encoded at start are also saved as <name>.mocast");
  app.add_flag("-f,--force", force, "Let --save replace existing files");
  app.add_option("inputs", inputs,
                 "Encoded .mocast files, folders of them, or input animations to encode at start "
                 "(any format `mocast info` reads, or sample:). Nothing: the built-in sample.");
  CLI11_PARSE(app, argc, argv);

  if (!server_bandwidth.empty()) {
    const auto rate = parse_rate(server_bandwidth);
    if (!rate) {
      std::cerr << "mocast-server: bad --server-bandwidth '" << server_bandwidth << "' (e.g. 100M)\n";
      return 1;
    }
    options.server_bandwidth_bps = *rate;
  }
  for (auto [text, out, flag] : {std::tuple{&min_bandwidth, &options.min_bandwidth_bps, "--min-bandwidth"},
                                 std::tuple{&fast_bandwidth, &options.fast_bandwidth_bps, "--fast-bandwidth"}}) {
    const auto rate = parse_rate(*text);
    if (!rate) {
      std::cerr << "mocast-server: bad " << flag << " '" << *text << "' (e.g. 16k)\n";
      return 1;
    }
    *out = *rate;
  }
  options.rate_window = std::chrono::milliseconds(int64_t(rate_window_s * 1000));
  options.max_session_time = std::chrono::milliseconds(int64_t(max_session_s * 1000));
  options.write_timeout = std::chrono::milliseconds(int64_t(write_timeout_s * 1000));
  options.idle_timeout = std::chrono::milliseconds(int64_t(idle_timeout_s * 1000));
  if (quiet) options.log = nullptr;

  server::LoadOptions load;
  load.threads = threads;
  load.save_dir = save_dir;
  load.overwrite = force;
  load.progress = [](const std::string& line) { std::cerr << "mocast-server: " << line << std::endl; };
  StatusOr<server::Catalog> catalog = server::load_catalog(inputs, load);
  if (!catalog.ok()) {
    std::cerr << "mocast-server: " << catalog.status().to_string() << "\n";
    return catalog.status().code() == ErrorCode::kUsage ? 1 : 2;
  }

  server::Server srv(*catalog, options);
  srv.handle_signals();
  if (Status s = srv.start(); !s.ok()) {
    std::cerr << "mocast-server: " << s.to_string() << "\n";
    return 2;
  }
  // First line of stdout, flushed: scripts and tests read the port from it.
  std::printf("listening on %s\n", srv.endpoint().c_str());
  if (options.http_port >= 0) std::printf("http on %s:%u\n", options.listen.c_str(), unsigned(srv.http_port()));
  std::fflush(stdout);
  std::cerr << "mocast-server: serving " << catalog->items().size() << " sequence(s): " << catalog->names() << std::endl;
  srv.wait();
  const server::ServerStats stats = srv.stats();
  std::cerr << "mocast-server: stopped after " << stats.sessions_accepted << " session(s), " << stats.bytes_written
            << " bytes written" << std::endl;
  return 0;
}

int main(int argc, char** argv) {
  return mocast::run_guarded("mocast-server", [&] { return main_body(argc, argv); });
}
