// mocast-fetch: the headless client. Receives a sequence progressively from a mocast-server
// (host:port name) or a static .mocast file on a web server (http[s]://host[:port]/path/name.mocast,
// by range requests), logs every payload's arrival, writes the final reconstruction, and
// compares it with the original on request.
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>

#include <CLI/CLI.hpp>

#include "client/fetch.h"
#include "client/http_stream.h"
#include "codec/input.h"
#include "common/atomic_file.h"
#include "common/io.h"
#include "common/metrics.h"
#include "common/rate.h"
#include "common/main_guard.h"

namespace {

const char* reason_name(mocast::wire::EndOfStream::Reason reason) {
  using R = mocast::wire::EndOfStream;
  switch (reason) {
    case R::COMPLETE: return "complete";
    case R::QUALITY_REACHED: return "quality_reached";
    case R::BUDGET_REACHED: return "budget_reached";
    case R::STOPPED_BY_CLIENT: return "stopped_by_client";
    default: return "unspecified";
  }
}

int exit_code(const mocast::Status& s) { return s.code() == mocast::ErrorCode::kUsage ? 1 : 2; }

}  // namespace

static int main_body(int argc, char** argv) {
  using namespace mocast;
  CLI::App app{"mocast-fetch: receive a mesh animation progressively from a mocast-server (host:port name)\n"
               "or a .mocast file on any web server by range requests (http://host[:port]/path/name.mocast)"};
  std::string endpoint, name, bandwidth, out, log_path, original;
  client::FetchOptions options;
  bool list = false, quiet = false, force = false, json = false;
  app.add_option("server", endpoint, "host:port of a mocast-server, or the http(s):// URL of a .mocast file")->required();
  app.add_option("name", name, "Catalog name of the sequence (with host:port)");
  app.add_option("--target-kg", options.settings.target_kg, "Stop once the recorded KG error (percent) is at most this")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--budget", options.settings.byte_budget, "Byte budget of the payload (base + chunks)");
  app.add_option("--k1", options.settings.k1, "Frame skipping of gentle segments")->check(CLI::Range(1, 1 << 16));
  app.add_option("--k2", options.settings.k2, "Frame skipping of steady segments")->check(CLI::Range(1, 1 << 16));
  app.add_option("--bandwidth", bandwidth, "Bandwidth cap in bits/s, suffixes k/M/G (e.g. 4.49M)");
  app.add_option("--out", out, "Write the reconstruction: a folder of OBJ frames, or a .pc2 file");
  app.add_flag("-f,--force", force, "Overwrite --out and --log");
  app.add_option("--log", log_path, "CSV of payload arrivals");
  app.add_option("--original", original, "The original animation, for the true KG error");
  app.add_option("--retries", options.max_reconnects, "Reconnect attempts after a dropped connection")
      ->capture_default_str()->check(CLI::Range(0, 100));
  app.add_flag("--list", list, "Print the server's catalog and exit");
  app.add_flag("-q,--quiet", quiet, "No line per payload");
  app.add_flag("--json", json, "Summary as one JSON object");
  CLI11_PARSE(app, argc, argv);

  const bool http = client::is_http_url(endpoint);
  if (http) {
    if (list || !name.empty()) {
      std::cerr << "mocast-fetch: a URL names one file: no sequence name and no --list with " << endpoint << "\n";
      return 1;
    }
    options.url = endpoint;
    name = client::url_sequence_name(endpoint);
  } else {
    auto host_port = client::parse_host_port(endpoint);
    if (!host_port.ok()) {
      std::cerr << "mocast-fetch: " << host_port.status().message() << " (or an http:// URL)\n";
      return 1;
    }
    options.host = host_port->first;
    options.port = host_port->second;
  }
  if (!bandwidth.empty()) {
    const auto rate = parse_rate(bandwidth);
    if (!rate) {
      std::cerr << "mocast-fetch: bad --bandwidth '" << bandwidth << "' (e.g. 4.49M, 500k)\n";
      return 1;
    }
    options.settings.bandwidth_bps = *rate;
  }

  if (list) {
    client::StreamClient c;
    if (Status s = c.connect(options.host, options.port); !s.ok()) {
      std::cerr << "mocast-fetch: " << s.message() << "\n";
      return exit_code(s);
    }
    auto catalog = c.list_catalog();
    if (!catalog.ok()) {
      std::cerr << "mocast-fetch: " << catalog.status().message() << "\n";
      return 2;
    }
    std::printf("%-24s %8s %6s %10s %10s %6s %10s\n", "name", "vertices", "frames", "bytes", "base", "chunks", "final KG%");
    for (const auto& e : *catalog) {
      const double kg = e.rd_table().empty() ? 0 : e.rd_table(e.rd_table_size() - 1).kg_error();
      std::printf("%-24s %8u %6u %10llu %10llu %6u %10.4f\n", e.name().c_str(), e.num_vertices(), e.num_frames(),
                  (unsigned long long)e.bytes(), (unsigned long long)e.base_bytes(), e.chunk_count(), kg);
    }
    return 0;
  }
  if (name.empty()) {
    std::cerr << "mocast-fetch: a sequence name is needed (or --list)\n";
    return 1;
  }
  std::error_code fs_error;
  if (!out.empty() && !force && std::filesystem::exists(out, fs_error) &&
      !(std::filesystem::is_directory(out, fs_error) && std::filesystem::is_empty(out, fs_error))) {
    // Checked before any transfer: a long fetch must not end in a refusal.
    std::cerr << "mocast-fetch: " << out << " exists (use --force to overwrite)\n";
    return 2;
  }
  options.name = name;

  // The log goes to a temporary file beside it, renamed into place when the fetch ends (also
  // when it failed): never over an existing file without --force, never a fragment.
  std::optional<AtomicFile> csv;
  Status csv_status;
  if (!log_path.empty()) {
    StatusOr<AtomicFile> created = AtomicFile::create(log_path, force);
    if (!created.ok()) {
      std::cerr << "mocast-fetch: --log: " << created.status().to_string() << "\n";
      return 2;
    }
    csv.emplace(std::move(created).value());
    csv_status = csv->write("chunk,arrival_ms,decoded_ms,bytes,kg_reported,significant_fraction,connection\n");
  }
  const auto finish_log = [&]() -> bool {
    if (!csv) return true;
    if (csv_status.ok()) csv_status = csv->commit();
    csv.reset();
    if (csv_status.ok()) return true;
    std::cerr << "mocast-fetch: --log: " << csv_status.to_string() << "\n";
    return false;
  };
  options.on_payload = [&](const client::ChunkArrival& a, ProgressiveDecoder&) {
    if (csv && csv_status.ok()) {
      std::ostringstream line;
      line << a.index << ',' << a.arrival_ms << ',' << a.decoded_ms << ',' << a.bytes << ',' << a.kg_reported << ','
           << a.significant_fraction << ',' << a.connection << '\n';
      csv_status = csv->write(line.str());
    }
    if (!quiet && !json) {
      std::printf("%s %3u  t=%9.1f ms  decoded=%9.1f ms  bytes=%10llu  kg=%.4f%%%s\n", a.index == 0 ? "base " : "chunk",
                  a.index, a.arrival_ms, a.decoded_ms, (unsigned long long)a.bytes, double(a.kg_reported),
                  a.connection ? "  (after reconnect)" : "");
      std::fflush(stdout);
    }
  };

  StatusOr<client::FetchResult> fetched = client::fetch(options);
  const bool log_ok = finish_log();
  if (!fetched.ok()) {
    std::cerr << "mocast-fetch: " << fetched.status().message() << "\n";
    return 2;
  }
  if (!log_ok) return 2;
  client::FetchResult& r = *fetched;
  double true_kg = -1;
  if (r.decoder.is_open() && (!out.empty() || !original.empty())) {
    Animation anim;
    r.decoder.reconstruct(anim);
    if (!out.empty()) {
      WriteOptions write;
      write.overwrite = force;
      if (Status s = write_animation(anim, out, write); !s.ok()) {
        std::cerr << "mocast-fetch: " << s.to_string() << "\n";
        return 2;
      }
    }
    if (!original.empty()) {
      StatusOr<Animation> orig = load_animation(original);
      if (!orig.ok()) {
        std::cerr << "mocast-fetch: " << orig.status().to_string() << "\n";
        return 2;
      }
      StatusOr<ErrorMeasures> m = compare_animations(*orig, anim);
      if (!m.ok()) {
        std::cerr << "mocast-fetch: cannot compare with " << original << ": " << m.status().message() << "\n";
        return 2;
      }
      true_kg = m->kg_error;
    }
  }
  const float reported = r.arrivals.empty() ? 0.0f : r.arrivals.back().kg_reported;
  const uint32_t chunks = r.decoder.is_open() ? r.decoder.chunks_received() : 0;
  if (json) {
    std::printf("{\"name\":\"%s\",\"reason\":\"%s\",\"bytes\":%llu,\"chunks\":%u,\"reconnects\":%u,\"total_ms\":%.1f,"
                "\"kg_reported\":%.6f,\"kg_true\":%.6f,\"requests\":%llu,\"header_bytes\":%llu,\"body_bytes\":%llu}\n",
                name.c_str(), reason_name(r.reason), (unsigned long long)r.bytes, chunks, r.reconnects, r.total_ms,
                double(reported), true_kg, (unsigned long long)r.transport.requests,
                (unsigned long long)r.transport.header_bytes, (unsigned long long)r.transport.body_bytes);
  } else {
    std::printf("%s: %s, %u chunks, %llu bytes, %.1f ms, reported KG %.4f%%", name.c_str(), reason_name(r.reason), chunks,
                (unsigned long long)r.bytes, r.total_ms, double(reported));
    if (true_kg >= 0) std::printf(", true KG %.4f%%", true_kg);
    if (r.reconnects) std::printf(", %u reconnects", r.reconnects);
    if (http) {
      std::printf(", %llu requests, %llu header bytes", (unsigned long long)r.transport.requests,
                  (unsigned long long)r.transport.header_bytes);
    }
    std::printf("\n");
  }
  return 0;
}

int main(int argc, char** argv) {
  return mocast::run_guarded("mocast-fetch", [&] { return main_body(argc, argv); });
}
