// bench_spiht: throughput of the SPIHT block coder with the range coder (encode + decode).
//
//   bench_spiht [--blocks B] [--size n]
//
// Codes B blocks (default 20) of n (default 2000) coefficients x 3 channels, a decaying
// spectrum N(0, (8000/(1+i))^2) per channel, every plane, each block through its own range
// coder, and prints coded decisions (encoder and decoder counted separately) per second of
// wall time. Exit code 1 for a usage error, 2 if a block does not decode to its coefficients.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include "codec/spiht.h"
#include "common/timer.h"

int main(int argc, char** argv) {
  int blocks = 20;
  uint32_t n = 2000;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--blocks" && i + 1 < argc) {
      blocks = std::atoi(argv[++i]);
    } else if (arg == "--size" && i + 1 < argc) {
      n = uint32_t(std::strtoul(argv[++i], nullptr, 10));
    } else {
      std::fprintf(stderr, "usage: bench_spiht [--blocks B] [--size n]\n");
      return 1;
    }
  }
  if (blocks < 1 || n < 1) {
    std::fprintf(stderr, "bench_spiht: --blocks and --size must be at least 1\n");
    return 1;
  }
  uint64_t decisions = 0;
  double seconds = 0;
  for (int b = 0; b < blocks; ++b) {
    std::mt19937 rng(500u + uint32_t(b));
    std::normal_distribution<double> normal(0.0, 1.0);
    std::vector<int32_t> v(size_t(n) * 3);
    for (uint32_t i = 0; i < n; ++i)
      for (size_t c = 0; c < 3; ++c) v[size_t(i) * 3 + c] = int32_t(std::lround(normal(rng) * 8000.0 / (1.0 + i)));
    const int top = mocast::spiht_top_plane(v.data(), n, 3);
    mocast::Stopwatch clock;
    mocast::SpihtEncoder encoder(v.data(), n, 3);
    mocast::RangeEncoder out(mocast::kSpihtContextCount);
    for (int p = top; p >= 0; --p) encoder.encode_plane(p, out);
    const uint64_t coded = out.decisions();
    const std::vector<uint8_t> bytes = out.finish();
    mocast::SpihtDecoder decoder(n, 3);
    mocast::RangeDecoder in(bytes.data(), bytes.size(), mocast::kSpihtContextCount);
    for (int p = top; p >= 0; --p) decoder.decode_plane(p, in);
    std::vector<int32_t> rec(v.size());
    decoder.reconstruct(rec.data());
    seconds += clock.seconds();
    decisions += 2 * coded;
    if (rec != v) {
      std::fprintf(stderr, "bench_spiht: block %d does not decode to its coefficients\n", b);
      return 2;
    }
  }
  std::printf("spiht range-coded encode+decode: %.1f M decisions/s (%d blocks of %u x 3)\n",
              double(decisions) / seconds / 1e6, blocks, n);
  return 0;
}
