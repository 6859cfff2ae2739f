// bench_decode: wall time and page faults of decoding a whole .mocast file (decode_file: parse,
// GFT bases, SPIHT, synthesis of every frame), the way `mocast decode` does before it writes.
//
//   bench_decode <file.mocast> [--repeat R] [--json]
//
// Reads the file, then decodes it R times (default 1) in this process and prints one line per
// decode: milliseconds and the minor page faults it took (getrusage). The first decode of a
// process is the cold one (first-touch faults, fresh allocations); the later ones are warm.
// scripts/cold_decode.py runs it in fresh processes for the cold figure. Exit code 1 for a
// usage error, 2 when the file cannot be read or decoded.
#include <sys/resource.h>

#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "codec/decoder.h"
#include "common/io.h"
#include "common/timer.h"

namespace {

long minor_faults() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_minflt;
}

}  // namespace

int main(int argc, char** argv) {
  std::string path;
  int repeat = 1;
  bool json = false;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--repeat" && i + 1 < argc) {
      repeat = std::atoi(argv[++i]);
    } else if (arg == "--json") {
      json = true;
    } else if (path.empty() && !arg.empty() && arg[0] != '-') {
      path = arg;
    } else {
      path.clear();
      break;
    }
  }
  if (path.empty() || repeat < 1) {
    std::fprintf(stderr, "usage: bench_decode <file.mocast> [--repeat R >= 1] [--json]\n");
    return 1;
  }
  const auto file = mocast::read_file_bytes(path);
  if (!file.ok()) {
    std::fprintf(stderr, "bench_decode: %s\n", file.status().to_string().c_str());
    return 2;
  }
  if (json) std::printf("[");
  for (int r = 0; r < repeat; ++r) {
    const long faults_before = minor_faults();
    mocast::Stopwatch clock;
    mocast::DecodeSummary summary;
    const auto decoded = mocast::decode_file(*file, {}, &summary);
    const double ms = clock.milliseconds();
    const long faults = minor_faults() - faults_before;
    if (!decoded.ok()) {
      std::fprintf(stderr, "bench_decode: %s: %s\n", path.c_str(), decoded.status().to_string().c_str());
      return 2;
    }
    if (json) {
      std::printf("%s{\"ms\": %.3f, \"minor_faults\": %ld, \"basis_ms\": %.3f, \"spiht_ms\": %.3f}", r ? ", " : "", ms,
                  faults, 1e3 * summary.times.basis_s, 1e3 * summary.times.spiht_s);
    } else {
      std::printf("decode %d: %.1f ms, %ld minor faults (bases %.1f ms, SPIHT %.1f ms), %u vertices x %u frames\n",
                  r + 1, ms, faults, 1e3 * summary.times.basis_s, 1e3 * summary.times.spiht_s, decoded->num_vertices,
                  decoded->num_frames);
    }
  }
  if (json) std::printf("]\n");
  return 0;
}
