// The exporters of common/io.h (glTF/GLB morph targets, MDD, USDA) on a decoded mocast stream:
// the GLB reads back through the project's own glTF reader within float rounding of the
// decode, MDD and USDA are checked field by field, no writer replaces a file without overwrite,
// and `mocast decode -o x.glb|x.mdd|x.usda` / `mocast convert` write them.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <cctype>
#include <sstream>
#include <string>
#include <vector>

#include "codec/decoder.h"
#include "codec/encoder.h"
#include "common/io.h"
#include "common/metrics.h"
#include "common/sample.h"
#include "tests/fixtures.h"

namespace fs = std::filesystem;
using namespace mocast;

namespace {

std::string scratch(const std::string& name) { return test::scratch_folder("export", name); }

using test::read_bytes;
const Animation& sample() { return test::walker48(); }

const std::vector<uint8_t>& sample_file() {
  static const std::vector<uint8_t> file = [] {
    EncodeOptions o;
    o.threads = 2;
    auto encoded = encode_animation(sample(), o);
    REQUIRE(encoded.ok());
    return *encoded;
  }();
  return file;
}

// The decode of the base packet only: coarse, so any mix-up of frames would show.
const Animation& coarse_decode() {
  static const Animation anim = [] {
    DecodeLimits limits;
    limits.max_chunks = 1;
    auto decoded = decode_file(sample_file(), limits);
    REQUIRE(decoded.ok());
    return *decoded;
  }();
  return anim;
}

uint32_t be32(const std::vector<uint8_t>& b, size_t at) {
  return uint32_t(b[at]) << 24 | uint32_t(b[at + 1]) << 16 | uint32_t(b[at + 2]) << 8 | b[at + 3];
}
float be_f32(const std::vector<uint8_t>& b, size_t at) {
  const uint32_t u = be32(b, at);
  float f;
  std::memcpy(&f, &u, 4);
  return f;
}

double max_abs_difference(const std::vector<float>& a, const std::vector<float>& b) {
  double d = 0;
  for (size_t i = 0; i < a.size(); ++i) d = std::max(d, double(std::fabs(a[i] - b[i])));
  return d;
}

int run(const std::string& command) {
  const int status = std::system((command + " >/dev/null 2>&1").c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

const std::string kMocast = std::string(MOCAST_BINARY_DIR) + "/codec/cli/mocast";

}  // namespace

TEST_CASE("export: a GLB of a decoded stream reads back within float rounding", "[export]") {
  const Animation& decoded = coarse_decode();
  const std::string dir = scratch("glb");
  const std::string path = dir + "/coarse.glb";
  REQUIRE(write_animation(decoded, path).ok());

  ReadOptions read;
  read.gltf_frame_rate = decoded.frame_rate;
  auto back = read_animation(path, read);
  REQUIRE(back.ok());
  REQUIRE(back->num_frames == decoded.num_frames);
  REQUIRE(back->num_vertices == decoded.num_vertices);
  CHECK(back->triangles == decoded.triangles);
  // Frame k is stored as base + (frame k - base) in float32: the one rounding of the delta and
  // the one of the sum bound the error by 2 ulp of the largest magnitude involved.
  double max_abs = 0, max_err = 0;
  for (size_t i = 0; i < decoded.positions.size(); ++i) {
    max_abs = std::max(max_abs, double(std::fabs(decoded.positions[i])));
    max_err = std::max(max_err, double(std::fabs(back->positions[i] - decoded.positions[i])));
  }
  const double bound = 4.0 * std::ldexp(max_abs, -23);
  INFO("max error " << max_err << ", bound " << bound);
  CHECK(max_err <= bound);
  // The same KG against the original as the decode itself (4 decimals, as RDTB is checked).
  CHECK(std::fabs(kg_error(sample(), *back) - kg_error(sample(), decoded)) < 1e-4);
  // The coarse and the full decode differ by far more than the bound: the check has teeth.
  auto full = decode_file(sample_file());
  REQUIRE(full.ok());
  CHECK(max_abs_difference(full->positions, decoded.positions) > 100 * bound);

  // .gltf writes JSON with the buffer embedded, and reads back the same.
  REQUIRE(write_animation(decoded, dir + "/coarse.gltf").ok());
  auto text = read_animation(dir + "/coarse.gltf", read);
  REQUIRE(text.ok());
  CHECK(text->positions == back->positions);

  // Never over an existing file without overwrite; the file is left as it was.
  const std::vector<uint8_t> before = read_bytes(path);
  CHECK(write_animation(*full, path).code() == ErrorCode::kExists);
  CHECK(read_bytes(path) == before);
  REQUIRE(write_animation(*full, path, WriteOptions{true}).ok());
  CHECK(read_bytes(path) != before);
}

TEST_CASE("export: MDD is big-endian counts, frame times and positions", "[export]") {
  const Animation& decoded = coarse_decode();
  const std::string path = scratch("mdd") + "/coarse.mdd";
  REQUIRE(write_animation(decoded, path).ok());
  const std::vector<uint8_t> b = read_bytes(path);
  const uint32_t f = decoded.num_frames, n = decoded.num_vertices;
  REQUIRE(b.size() == 8 + size_t(f) * 4 + size_t(f) * n * 12);
  CHECK(be32(b, 0) == f);
  CHECK(be32(b, 4) == n);
  CHECK(be_f32(b, 8) == 0.0f);
  CHECK(be_f32(b, 8 + 4 * (f - 1)) == Approx((f - 1) / decoded.frame_rate).epsilon(1e-6));
  const size_t positions = 8 + size_t(f) * 4;
  bool exact = true;
  for (size_t i = 0; i < decoded.positions.size(); ++i) {
    exact = exact && be_f32(b, positions + 4 * i) == decoded.positions[i];
  }
  CHECK(exact);
  CHECK(write_animation(decoded, path).code() == ErrorCode::kExists);
}

TEST_CASE("export: USDA has one points sample per frame with the exact floats", "[export]") {
  const Animation& decoded = coarse_decode();
  const std::string path = scratch("usda") + "/coarse.usda";
  REQUIRE(write_animation(decoded, path).ok());
  std::ifstream in(path);
  const std::string text((std::istreambuf_iterator<char>(in)), {});
  REQUIRE(text.rfind("#usda 1.0\n", 0) == 0);
  CHECK(text.find("def Mesh \"" + decoded.name + "\"") != std::string::npos);
  CHECK(text.find("endTimeCode = " + std::to_string(decoded.num_frames - 1) + "\n") != std::string::npos);

  // Each "k: [(x, y, z), ...]," line: frames in order, N points each, the values exact.
  // (Parsed by hand: std::regex recurses per character and overflows the stack on such lines.)
  std::istringstream lines(text);
  std::string line;
  uint32_t frames = 0;
  bool exact = true;
  const std::string indent = "        ";
  while (std::getline(lines, line)) {
    if (line.rfind(indent, 0) != 0 || line.size() < indent.size() + 4 || !std::isdigit(static_cast<unsigned char>(line[indent.size()]))) continue;
    const char* p = line.c_str() + indent.size();
    char* end = nullptr;
    REQUIRE(std::strtoul(p, &end, 10) == frames);
    REQUIRE(std::strncmp(end, ": [", 3) == 0);
    p = end + 3;
    uint32_t v = 0;
    while (*p == '(') {
      REQUIRE(v < decoded.num_vertices);
      const float* want = decoded.vertex(frames, v);
      ++p;
      for (int axis = 0; axis < 3; ++axis) {
        const float got = std::strtof(p, &end);
        exact = exact && got == want[axis];
        p = end;
        if (axis < 2) { REQUIRE(std::strncmp(p, ", ", 2) == 0); p += 2; }
      }
      REQUIRE(*p == ')');
      ++p;
      ++v;
      if (std::strncmp(p, ", ", 2) == 0) p += 2;
    }
    CHECK(std::string(p) == "],");
    CHECK(v == decoded.num_vertices);
    ++frames;
  }
  CHECK(frames == decoded.num_frames);
  CHECK(exact);
  // faceVertexIndices holds the triangles.
  const std::string key = "int[] faceVertexIndices = [";
  const size_t at = text.find(key) + key.size();
  REQUIRE(at != std::string::npos + key.size());
  CHECK(std::count(text.begin() + long(at), text.begin() + long(text.find(']', at)), ',') + 1 ==
        long(decoded.triangles.size()));
  CHECK(write_animation(decoded, path).code() == ErrorCode::kExists);
}

TEST_CASE("export: mocast decode -o and convert write GLB, MDD and USDA, never over a file without --force", "[export]") {
  const std::string dir = scratch("cli");
  const std::string stream = dir + "/sample.mocast";
  {
    std::ofstream out(stream, std::ios::binary);
    out.write(reinterpret_cast<const char*>(sample_file().data()), std::streamsize(sample_file().size()));
  }
  for (const char* ext : {".glb", ".mdd", ".usda"}) {
    const std::string out = dir + "/base" + ext;
    CHECK(run(kMocast + " decode " + stream + " --chunks 0 -o " + out) == 0);
    const std::vector<uint8_t> first = read_bytes(out);
    CHECK(!first.empty());
    CHECK(run(kMocast + " decode " + stream + " -o " + out) == 2);
    CHECK(read_bytes(out) == first);
    CHECK(run(kMocast + " decode " + stream + " -o " + out + " --force") == 0);
    CHECK(read_bytes(out) != first);
    CHECK(run(kMocast + " convert " + stream + " " + dir + "/converted" + ext) == 0);
    CHECK(read_bytes(dir + "/converted" + ext) == read_bytes(out));
  }
  ReadOptions read;
  read.gltf_frame_rate = coarse_decode().frame_rate;
  auto glb = read_animation(dir + "/base.glb", read);
  REQUIRE(glb.ok());
  CHECK(glb->num_frames == sample().num_frames);
}
