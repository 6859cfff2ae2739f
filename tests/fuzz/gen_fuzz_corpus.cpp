// Writes the fuzzers' seed corpus at run time (never committed): valid .mocast files and CONN
// streams made by the current encoder, so the fuzzers start from inputs that get deep into the
// decoder instead of failing at the magic.
//
//   gen_fuzz_corpus <decoder-corpus-dir> <connectivity-corpus-dir> [<reader-corpus-root>]
//
// With the third argument it also writes seeds for the reader and protocol targets into
// <root>/{obj,md2,md3,gltf,pc2,protocol}: the 6 x 6 grid as an OBJ frame (and polygon and
// negative-index variants), a PC2, an MD2 and an MD3 (two surfaces) written here byte by byte,
// a glTF and a GLB with one morph target (tests/gltf_fixtures.h), and framed server messages
// (Welcome, a base packet in two parts, a chunk, EndOfStream, Error). Each file is read back
// by its reader first.
//
// Inputs are kept small so that one decode is fast under ASan + UBSan (where Eigen runs some
// 30 times slower than in a release build): tests/grid_fixture.h's grid, 6 x 6 over 6 frames
// and 5 x 5 over 10, whose motion changes half way (two kinds of frames for the temporal
// clustering), in segments of at most 16 vertices; every seed is at most ~1.2 KB. An 8 x 8 grid
// beside them reached no more edges (cov 2759 against 2758 in 20,000 runs) at 1.4 times the
// CPU per run. The built-in sample (about 2900 vertices at its smallest) decodes in ~0.3 s
// under the sanitizers even cut to 8 frames, so it is a seed only with MOCAST_FUZZ_SAMPLE=1: a
// corpus holding it fuzzes at a few runs a second. The encoder variants below give seeds whose
// sections differ by type: several clusters and segments (MAPS), many CHNK sections, no VORD,
// a coarse RDTB.
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "codec/connectivity.h"
#include "codec/encoder.h"
#include "common/animation.h"
#include "common/formats/obj_sequence.h"
#include "common/io.h"
#include "common/sample.h"
#include "tests/gltf_fixtures.h"
#include "tests/grid_fixture.h"
#ifdef MOCAST_HAVE_PROTO
#include "proto/framing.h"
#include "proto/mocast.pb.h"
#endif

namespace {

bool write(const std::filesystem::path& path, const std::vector<uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
  return bool(out);
}

// Little-endian byte output for the hand-written model files.
struct Bytes {
  std::vector<uint8_t> data;
  void i32(int32_t v) {
    for (int i = 0; i < 4; ++i) data.push_back(uint8_t(uint32_t(v) >> (8 * i)));
  }
  void i16(int16_t v) {
    data.push_back(uint8_t(uint16_t(v)));
    data.push_back(uint8_t(uint16_t(v) >> 8));
  }
  void f32(float v) {
    int32_t bits;
    std::memcpy(&bits, &v, 4);
    i32(bits);
  }
  void text(const std::string& s, size_t width) {
    for (size_t i = 0; i < width; ++i) data.push_back(i < s.size() ? uint8_t(s[i]) : 0);
  }
};

// Quake II MD2 (common/formats/md2.cpp): no skins, texcoords or GL commands.
std::vector<uint8_t> md2_file(const mocast::Animation& a) {
  const int32_t n = int32_t(a.num_vertices), t = int32_t(a.num_triangles()), f = int32_t(a.num_frames);
  const int32_t frame_size = 40 + 4 * n, ofs_tris = 68, ofs_frames = ofs_tris + 12 * t;
  const int32_t end = ofs_frames + f * frame_size;
  Bytes b;
  b.text("IDP2", 4);
  for (int32_t v : {8, 0, 0, frame_size, 0, n, 0, t, 0, f, 68, 68, ofs_tris, ofs_frames, end, end}) b.i32(v);
  for (int32_t i = 0; i < t; ++i) {
    for (int c = 0; c < 3; ++c) b.i16(int16_t(a.triangles[size_t(3 * i + c)]));
    for (int c = 0; c < 3; ++c) b.i16(0);
  }
  for (int32_t k = 0; k < f; ++k) {
    for (int c = 0; c < 3; ++c) b.f32(0.1f);  // scale
    for (int c = 0; c < 3; ++c) b.f32(-1.0f);  // translate
    b.text("frame" + std::to_string(k), 16);
    for (int32_t v = 0; v < n; ++v) {
      for (int c = 0; c < 3; ++c) b.data.push_back(uint8_t(std::clamp(a.frame(uint32_t(k))[3 * v + c] * 10 + 10, 0.0f, 255.0f)));
      b.data.push_back(0);  // normal index
    }
  }
  return b.data;
}

// Quake III MD3 (common/formats/md3.cpp): the triangles split over two surfaces, no tags,
// shaders or texcoords.
std::vector<uint8_t> md3_file(const mocast::Animation& a) {
  const int32_t n = int32_t(a.num_vertices), f = int32_t(a.num_frames);
  const int32_t t_all = int32_t(a.num_triangles()), t_first = t_all / 2;
  Bytes b;
  b.text("IDP3", 4);
  b.i32(15);
  b.text("grid", 64);
  for (int32_t v : {0, f, 0, 2, 0, 108, 108, 108, 0}) b.i32(v);  // flags .. ofs_eof (patched)
  for (int s = 0; s < 2; ++s) {
    const int32_t t = s == 0 ? t_first : t_all - t_first, first = s == 0 ? 0 : t_first;
    const int32_t ofs_tris = 108, ofs_xyz = ofs_tris + 12 * t, ofs_end = ofs_xyz + 8 * n * f;
    b.text("IDP3", 4);
    b.text("surface" + std::to_string(s), 64);
    for (int32_t v : {0, f, 0, n, t, ofs_tris, ofs_tris, ofs_tris, ofs_xyz, ofs_end}) b.i32(v);
    for (int32_t i = 0; i < 3 * t; ++i) b.i32(int32_t(a.triangles[size_t(3 * first + i)]));
    for (int32_t k = 0; k < f; ++k)
      for (int32_t v = 0; v < n; ++v) {
        for (int c = 0; c < 3; ++c) b.i16(int16_t(a.frame(uint32_t(k))[3 * v + c] * 64));
        b.i16(0);
      }
  }
  const int32_t eof = int32_t(b.data.size());
  std::memcpy(b.data.data() + 104, &eof, 4);
  return b.data;
}

#ifdef MOCAST_HAVE_PROTO
std::vector<uint8_t> framed(const std::vector<mocast::wire::ServerMessage>& messages) {
  std::vector<uint8_t> out = {17};  // fuzz_protocol: the first byte sets the read size
  for (const auto& m : messages) {
    const std::string f = mocast::wire::encode_frame(m);
    out.insert(out.end(), f.begin(), f.end());
  }
  return out;
}
#endif

// Writes `bytes` to <root>/<kind>/<name> and checks that its reader takes it (protocol seeds
// are not checked). -1 on failure.
int reader_seed(const std::filesystem::path& root, const std::string& kind, const std::string& name,
                const std::vector<uint8_t>& bytes, const std::string& connectivity = "") {
  std::filesystem::create_directories(root / kind);
  const std::filesystem::path path = root / kind / name;
  if (!write(path, bytes)) return -1;
  if (kind == "protocol") return 1;
  mocast::ReadOptions options;
  options.connectivity_obj = connectivity;
  const auto anim = mocast::read_animation(path.string(), options);
  if (!anim.ok()) {
    std::fprintf(stderr, "gen_fuzz_corpus: seed %s does not read: %s\n", path.c_str(), anim.status().to_string().c_str());
    return -1;
  }
  return 1;
}

int write_reader_seeds(const std::filesystem::path& root, const mocast::Animation& grid) {
  int written = 0;
  auto add = [&](int n) {
    if (n < 0) return false;
    written += n;
    return true;
  };
  auto as_bytes = [](const std::string& s) { return std::vector<uint8_t>(s.begin(), s.end()); };
  const std::string obj = mocast::formats::obj_text(grid.frame(0), grid.num_vertices, grid.triangles, "grid");
  if (!add(reader_seed(root, "obj", "grid.obj", as_bytes(obj))) ||
      !add(reader_seed(root, "obj", "polygons.obj",
                       as_bytes("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/1 4/1\nf -1 -2 -3\n"))))
    return -1;
  // PC2: the grid's 36 points with 6 frames (fuzz_reader's connectivity has 36 vertices).
  const std::filesystem::path pc2_dir = root / "pc2";
  std::filesystem::create_directories(pc2_dir);
  if (!mocast::write_animation(grid, (pc2_dir / "grid.pc2").string(), mocast::WriteOptions{true}).ok()) return -1;
  std::filesystem::remove(pc2_dir / "grid.obj");  // the fuzzer supplies connectivity itself
  {
    const std::string conn = (root / "grid-connectivity.obj").string();
    write(conn, as_bytes(obj));
    mocast::ReadOptions o;
    o.connectivity_obj = conn;
    if (!mocast::read_animation((pc2_dir / "grid.pc2").string(), o).ok()) return -1;
    std::filesystem::remove(conn);
    ++written;
  }
  if (!add(reader_seed(root, "md2", "grid.md2", md2_file(grid))) || !add(reader_seed(root, "md3", "grid.md3", md3_file(grid))) ||
      !add(reader_seed(root, "gltf", "morph.gltf", as_bytes(mocast::test::one_target_morph_gltf(1.0f).dump()))) ||
      !add(reader_seed(root, "gltf", "morph.glb", as_bytes(mocast::test::glb_of(mocast::test::one_target_morph_gltf(1.0f).dump())))))
    return -1;
#ifdef MOCAST_HAVE_PROTO
  using mocast::wire::ServerMessage;
  ServerMessage welcome, base0, base1, chunk, end, error;
  welcome.mutable_welcome()->set_protocol_version(mocast::wire::kProtocolVersion);
  welcome.mutable_welcome()->set_max_frame_bytes(mocast::wire::kMaxFrameBytes);
  const std::string payload(300 * 1024, 'x');
  for (auto [m, part] : {std::pair{&base0, 0u}, std::pair{&base1, 1u}}) {
    m->mutable_base()->set_total_bytes(payload.size());
    m->mutable_base()->set_part(part);
    m->mutable_base()->set_part_count(2);
    const size_t from = part * mocast::wire::kMaxPartBytes;
    m->mutable_base()->set_data(payload.substr(from, part == 0 ? mocast::wire::kMaxPartBytes : std::string::npos));
  }
  chunk.mutable_chunk()->set_index(1);
  chunk.mutable_chunk()->set_total_bytes(5);
  chunk.mutable_chunk()->set_part_count(1);
  chunk.mutable_chunk()->set_data("abcde");
  end.mutable_end()->set_reason(mocast::wire::EndOfStream::COMPLETE);
  error.mutable_error()->set_code(mocast::wire::Error::OVERLOADED);
  error.mutable_error()->set_message("too many sessions");
  if (!add(reader_seed(root, "protocol", "stream", framed({welcome, base0, base1, chunk, end}))) ||
      !add(reader_seed(root, "protocol", "error", framed({welcome, error}))))
    return -1;
  // Small ones too: the big base packet makes every run copy 300 KB.
  base0.mutable_base()->set_total_bytes(3);
  base0.mutable_base()->set_part_count(1);
  base0.mutable_base()->set_data("abc");
  if (!add(reader_seed(root, "protocol", "small", framed({welcome, base0, chunk, end})))) return -1;
#endif
  return written;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3 && argc != 4) {
    std::fprintf(stderr, "usage: gen_fuzz_corpus <decoder-corpus-dir> <connectivity-corpus-dir> [<reader-corpus-root>]\n");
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
  std::vector<std::pair<std::string, mocast::Animation>> animations = {{"grid", mocast::test::wave_grid(6, 6)},
                                                                      {"grid5", mocast::test::wave_grid(5, 10)}};
  const char* with_sample = std::getenv("MOCAST_FUZZ_SAMPLE");
  if (with_sample && std::string(with_sample) == "1") animations.push_back({"sample", mocast::make_sample_animation(so)});

  // Option sets that reach different parts of the format: several clusters and segments,
  // size-cut chunks (many CHNK sections), no VORD section, a coarse target.
  struct Variant {
    const char* name;
    mocast::EncodeOptions options;
  };
  std::vector<Variant> variants;
  {
    // Segments of at most 16 vertices (the analysis' default minimum): every decode rebuilds every
    // segment's basis with a dense eigensolve, cubic in the segment's size.
    mocast::EncodeOptions o;
    o.analysis.max_segment_size = 16;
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
  if (argc == 4) {
    const int reader_seeds = write_reader_seeds(argv[3], mocast::test::wave_grid(6, 6));
    if (reader_seeds < 0) return 2;
    written += reader_seeds;
  }
  std::printf("gen_fuzz_corpus: %d seed files written (%d encodes failed)\n", written, failed);
  return written > 0 && failed == 0 ? 0 : 2;
}
