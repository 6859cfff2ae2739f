// Writes the fuzzers' seed corpus at run time (never committed): valid .mocast files and CONN
// streams made by the current encoder, so the fuzzers start from inputs that get deep into the
// decoder instead of failing at the magic.
//
//   gen_fuzz_corpus <decoder-corpus-dir> <connectivity-corpus-dir>
//
// Inputs are kept small so that one decode is fast under ASan + UBSan (where Eigen runs some
// 30 times slower than in a release build): grids of 6 x 6 and 12 x 12 vertices whose motion
// changes half way (two kinds of frames for the temporal clustering), about 150 runs a second;
// and, because it is the animation the project's tests know, the built-in sample (about 2900
// vertices, its smallest) cut to 8 frames with segments of at most 32 vertices, in two variants
// only: it decodes in ~0.3 s under the sanitizers (with 16 frames and segments of 128, 4 s),
// so a corpus made mostly of it fuzzes at a few runs a second.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "codec/connectivity.h"
#include "codec/encoder.h"
#include "common/animation.h"
#include "common/sample.h"

namespace {

mocast::Animation grid_wave(uint32_t side, uint32_t frames) {
  mocast::Animation a;
  a.name = "grid";
  a.source_format = "sample";
  a.num_vertices = side * side;
  a.num_frames = frames;
  a.allocate_positions();
  for (uint32_t f = 0; f < frames; ++f)
    for (uint32_t y = 0; y < side; ++y)
      for (uint32_t x = 0; x < side; ++x) {
        float* p = a.frame(f) + size_t(y * side + x) * 3;
        p[0] = float(x);
        p[1] = float(y);
        // A travelling wave, then (second half) a slower one across the other axis.
        p[2] = f < frames / 2 ? 0.5f * std::sin(0.9f * float(x) + 0.6f * float(f)) * std::cos(0.4f * float(y))
                              : 0.3f * std::sin(0.5f * float(y) - 0.3f * float(f));
      }
  for (uint32_t y = 0; y + 1 < side; ++y)
    for (uint32_t x = 0; x + 1 < side; ++x) {
      const uint32_t v = y * side + x;
      a.triangles.insert(a.triangles.end(), {v, v + 1, v + side, v + 1, v + side + 1, v + side});
    }
  return a;
}

bool write(const std::filesystem::path& path, const std::vector<uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
  return bool(out);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: gen_fuzz_corpus <decoder-corpus-dir> <connectivity-corpus-dir>\n");
    return 1;
  }
  const std::filesystem::path dec_dir = argv[1], conn_dir = argv[2];
  std::filesystem::create_directories(dec_dir);
  std::filesystem::create_directories(conn_dir);

  mocast::SampleOptions so;
  so.walk_frames = 4;
  so.idle_frames = 2;
  so.walk_again_frames = 2;
  so.gait_period = 4;
  const std::vector<std::pair<std::string, mocast::Animation>> animations = {
      {"grid", grid_wave(6, 6)}, {"grid12", grid_wave(12, 12)}, {"sample", mocast::make_sample_animation(so)}};

  // Option sets that reach different parts of the format: several clusters and segments,
  // size-cut chunks (many CHNK sections), no VORD section, a coarse target.
  struct Variant {
    const char* name;
    mocast::EncodeOptions options;
  };
  std::vector<Variant> variants;
  {
    mocast::EncodeOptions o;
    o.analysis.max_segment_size = 32;
    variants.push_back({"default", o});
    o.analysis.clusters = 2;
    o.analysis.segments = 3;
    variants.push_back({"k2s3", o});
    o.chunk_bytes = 64;
    variants.push_back({"chunk64", o});
    o.chunk_bytes = 0;
    o.store_vertex_order = false;
    variants.push_back({"novord", o});
    o.store_vertex_order = true;
    o.target_kg = 5;
    variants.push_back({"kg5", o});
  }
  int written = 0, failed = 0;
  for (const auto& [name, anim] : animations) {
    for (const Variant& v : variants) {
      // The slow sample: only the default and the many-chunk layout.
      if (name == "sample" && std::string(v.name) != "default" && std::string(v.name) != "chunk64") continue;
      auto encoded = mocast::encode_animation(anim, v.options);
      if (!encoded.ok()) {
        std::fprintf(stderr, "gen_fuzz_corpus: %s/%s: %s\n", name.c_str(), v.name,
                     encoded.status().to_string().c_str());
        ++failed;
        continue;
      }
      written += write(dec_dir / (name + "-" + v.name + ".mocast"), *encoded);
    }
    // Connectivity seeds: mode byte 0 (decode) + a real CONN stream.
    std::vector<uint8_t> conn = {0};
    const auto enc = mocast::encode_connectivity(anim.triangles, anim.num_vertices);
    conn.insert(conn.end(), enc.bytes.begin(), enc.bytes.end());
    written += write(conn_dir / (name + ".conn"), conn);
  }
  // Round-trip seeds: mode byte 1, vertex-count byte, then three bytes per triangle.
  const std::vector<std::pair<std::string, std::vector<uint8_t>>> soups = {
      {"tetrahedron", {1, 3, 0, 1, 2, 0, 3, 1, 1, 3, 2, 2, 3, 0}},
      {"bowtie", {1, 4, 0, 1, 2, 0, 3, 4}},  // two fans meeting at vertex 0
      {"nonmanifold-edge", {1, 4, 0, 1, 2, 1, 0, 3, 0, 1, 4}},
      {"degenerate-duplicate", {1, 2, 0, 0, 1, 0, 1, 2, 0, 1, 2}},
  };
  for (const auto& [name, bytes] : soups) written += write(conn_dir / (name + ".soup"), bytes);
  std::printf("gen_fuzz_corpus: %d seed files written (%d encodes failed)\n", written, failed);
  return written > 0 && failed == 0 ? 0 : 2;
}
