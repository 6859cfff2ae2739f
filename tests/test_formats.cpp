// Readers and writers of common/io.h: the shared data's counts (data/README.md), malformed
// inputs (each with its specific error and no crash), and exact round trips.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "common/formats/gltf.h"
#include "common/formats/md3.h"
#include "common/formats/obj_sequence.h"
#include "common/io.h"
#include "tests/fixtures.h"
#include "tests/gltf_fixtures.h"

namespace fs = std::filesystem;
using namespace mocast;

namespace {

const std::string kData = MOCAST_DATA_DIR;
const std::string kObjData = MOCAST_TEST_DATA_DIR;

// A fresh, empty scratch folder per test under the build tree.
std::string scratch(const std::string& name) { return test::scratch_folder("formats", name); }

using test::read_bytes;

void write_bytes(const std::string& path, const uint8_t* data, size_t size) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(data), std::streamsize(size));
}

void write_text(const std::string& path, const std::string& text) {
  write_bytes(path, reinterpret_cast<const uint8_t*>(text.data()), text.size());
}

template <class T>
std::string code_name(const StatusOr<T>& result) {
  return error_code_name(result.status().code());
}
std::string code_name(const Status& status) { return error_code_name(status.code()); }

bool bitwise_equal(const std::vector<float>& a, const std::vector<float>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

// A small animation with awkward floats: subnormal, negative zero, huge, many digits.
Animation awkward_animation() {
  Animation anim;
  anim.name = "awkward";
  anim.num_vertices = 4;
  anim.num_frames = 3;
  anim.allocate_positions();
  const float values[] = {0.1f, -0.0f, 1e-40f, 1.1e38f, 1.0f / 3.0f, -123456.789f,
                          7e-8f, 2.0f, -1.0f, 16777217.0f, 0.3f, 1e-10f};
  for (size_t i = 0; i < anim.positions.size(); ++i) {
    anim.positions[i] = values[i % 12] * float(1 + i / 12);
  }
  anim.triangles = {0, 1, 2, 0, 2, 3};
  return anim;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Format names and detection
// ---------------------------------------------------------------------------------------------

TEST_CASE("formats: format names and detection by extension, folder and magic", "[formats]") {
  CHECK(std::string(format_name(AnimationFormat::kObjSequence)) == "obj-sequence");
  CHECK(std::string(format_name(AnimationFormat::kGltf)) == "gltf");
  const std::string dir = scratch("detect");
  CHECK(detect_format(dir) == AnimationFormat::kObjSequence);
  CHECK(detect_format(dir + "/mesh_*.obj") == AnimationFormat::kObjSequence);
  CHECK(detect_format("x.MD2") == AnimationFormat::kMd2);
  CHECK(detect_format("x.md3") == AnimationFormat::kMd3);
  CHECK(detect_format("x.glb") == AnimationFormat::kGltf);
  CHECK(detect_format("x.gltf") == AnimationFormat::kGltf);
  CHECK(detect_format("x.pc2") == AnimationFormat::kPc2);
  CHECK(detect_format("x.mocast") == AnimationFormat::kMocast);
  CHECK(detect_format(dir + "/missing.xyz") == AnimationFormat::kUnknown);
  write_text(dir + "/model.bin", std::string("IDP3") + std::string(20, '\0'));
  CHECK(detect_format(dir + "/model.bin") == AnimationFormat::kMd3);

  auto unknown = read_animation(dir + "/notes.txt");
  CHECK(code_name(unknown) == "io");
  write_text(dir + "/notes.txt", "hello");
  CHECK(code_name(read_animation(dir + "/notes.txt")) == "unsupported");
}

// ---------------------------------------------------------------------------------------------
// The shared data: counts of data/README.md
// ---------------------------------------------------------------------------------------------

namespace {

struct Expected {
  std::string path;
  std::string format;
  std::string name;
  uint32_t vertices;
  size_t triangles;
  uint32_t frames;
  float frame_rate;
};

void check_counts(const Expected& e) {
  INFO(e.path);
  auto anim = read_animation(e.path);
  REQUIRE(anim.ok());
  CHECK(anim->source_format == e.format);
  CHECK(anim->name == e.name);
  CHECK(anim->num_vertices == e.vertices);
  CHECK(anim->num_triangles() == e.triangles);
  CHECK(anim->num_frames == e.frames);
  CHECK(anim->frame_rate == e.frame_rate);
  CHECK(validate(*anim).ok());
}

}  // namespace

TEST_CASE("formats: every OBJ sequence matches the README counts", "[formats][data]") {
  const std::vector<Expected> table = {
      {kObjData + "/chickenCrossing", "obj-sequence", "chickenCrossing", 3030, 5664, 400, 30},
      {kObjData + "/pcow", "obj-sequence", "pcow", 2904, 5804, 204, 30},
      {kObjData + "/pdance", "obj-sequence", "pdance", 7061, 14118, 201, 30},
      {kObjData + "/horse-gallop", "obj-sequence", "horse-gallop", 8431, 16843, 48, 30},
      {kObjData + "/samba", "obj-sequence", "samba", 9971, 19938, 175, 30},
  };
  for (const Expected& e : table) check_counts(e);
}

TEST_CASE("formats: MD2 and MD3 files match the README counts", "[formats][data]") {
  const std::vector<Expected> table = {
      {kData + "/md3/sergei_upper.md3", "md3", "sergei_upper", 954, 1220, 218, 15},
      {kData + "/md3/sergei_lower.md3", "md3", "sergei_lower", 533, 794, 218, 15},
      {kData + "/md3/sergei_head.md3", "md3", "sergei_head", 590, 538, 218, 15},
      {kData + "/md2/faerie.md2", "md2", "faerie", 366, 654, 198, 10},
      {kData + "/md2/sydney.md2", "md2", "sydney", 342, 679, 198, 10},
  };
  for (const Expected& e : table) check_counts(e);
}

TEST_CASE("formats: OBJ frames come in natural order and ReadOptions set the frame rate", "[formats][data]") {
  ReadOptions options;
  options.default_frame_rate = 25.0f;
  auto all = read_animation(kObjData + "/samba", options);
  REQUIRE(all.ok());
  CHECK(all->frame_rate == 25.0f);
  // mesh_0100.obj is frame 100, read alone through a pattern.
  auto one = read_animation(kObjData + "/samba/mesh_010?.obj", options);
  REQUIRE(one.ok());
  CHECK(one->num_frames == 10);
  CHECK(one->name == "samba");
  CHECK(std::equal(one->frame(0), one->frame(0) + 3 * one->num_vertices, all->frame(100)));
  // pcow is 1.obj ... 204.obj: frame 9 must be 10.obj, not 100.obj.
  auto cow = read_animation(kObjData + "/pcow");
  auto ten = formats::read_obj_file(kObjData + "/pcow/10.obj");
  REQUIRE(cow.ok());
  REQUIRE(ten.ok());
  CHECK(std::equal(ten->positions.begin(), ten->positions.end(), cow->frame(9)));
}

TEST_CASE("formats: reading is deterministic", "[formats][data]") {
  auto a = read_animation(kObjData + "/pdance");
  auto b = read_animation(kObjData + "/pdance");
  REQUIRE(a.ok());
  REQUIRE(b.ok());
  CHECK(bitwise_equal(a->positions, b->positions));
  CHECK(a->triangles == b->triangles);
}

TEST_CASE("formats: MD3 surfaces: merged and one by one", "[formats][data]") {
  const std::string path = kData + "/md3/sergei_head.md3";
  auto surfaces = formats::list_md3_surfaces(path);
  REQUIRE(surfaces.ok());
  REQUIRE(surfaces->size() == 2);
  CHECK((*surfaces)[0].name == "h_face");
  CHECK((*surfaces)[0].num_vertices == 209);
  CHECK((*surfaces)[0].num_triangles == 316);
  CHECK((*surfaces)[1].name == "h_hairs");
  CHECK((*surfaces)[1].num_vertices == 381);
  CHECK((*surfaces)[1].num_triangles == 222);

  ReadOptions options;
  auto merged = read_animation(path, options);
  options.md3_surface = 0;
  auto face = read_animation(path, options);
  options.md3_surface = 1;
  auto hairs = read_animation(path, options);
  REQUIRE(merged.ok());
  REQUIRE(face.ok());
  REQUIRE(hairs.ok());
  CHECK(face->num_vertices == 209);
  CHECK(face->num_triangles() == 316);
  CHECK(hairs->num_vertices == 381);
  CHECK(hairs->num_triangles() == 222);
  CHECK(merged->num_frames == 218);
  CHECK(hairs->num_frames == 218);
  // The merged mesh is surface 0 then surface 1 with indices offset by 209.
  for (uint32_t f = 0; f < merged->num_frames; f += 37) {
    CHECK(std::equal(face->frame(f), face->frame(f) + 3 * 209, merged->frame(f)));
    CHECK(std::equal(hairs->frame(f), hairs->frame(f) + 3 * 381, merged->frame(f) + 3 * 209));
  }
  for (size_t i = 0; i < hairs->triangles.size(); ++i) {
    REQUIRE(merged->triangles[face->triangles.size() + i] == hairs->triangles[i] + 209);
  }
  options.md3_surface = 2;
  auto missing = read_animation(path, options);
  CHECK(code_name(missing) == "usage");
}

// ---------------------------------------------------------------------------------------------
// glTF: counts, bake rule, exact key poses (checked against an independent GLB parse)
// ---------------------------------------------------------------------------------------------

namespace {

// Just enough GLB reading to check the reader independently: the JSON and float accessors.
struct Glb {
  nlohmann::json json;
  std::vector<uint8_t> bin;

  explicit Glb(const std::string& path) {
    const std::vector<uint8_t> bytes = read_bytes(path);
    uint32_t json_length = 0, bin_length = 0;
    std::memcpy(&json_length, bytes.data() + 12, 4);
    json = nlohmann::json::parse(bytes.begin() + 20, bytes.begin() + 20 + json_length);
    const size_t bin_start = 20 + json_length;
    std::memcpy(&bin_length, bytes.data() + bin_start, 4);
    bin.assign(bytes.begin() + std::ptrdiff_t(bin_start + 8),
               bytes.begin() + std::ptrdiff_t(bin_start + 8 + bin_length));
  }

  std::vector<float> floats(int accessor, int components) const {
    const nlohmann::json& a = json["accessors"][accessor];
    const nlohmann::json& view = json["bufferViews"][a["bufferView"].get<int>()];
    const size_t stride = view.value("byteStride", size_t(4 * components));
    const size_t start = view.value("byteOffset", size_t(0)) + a.value("byteOffset", size_t(0));
    std::vector<float> out;
    for (size_t i = 0; i < a["count"].get<size_t>(); ++i) {
      for (int c = 0; c < components; ++c) {
        float v;
        std::memcpy(&v, bin.data() + start + i * stride + 4 * size_t(c), 4);
        out.push_back(v);
      }
    }
    return out;
  }
};

}  // namespace

TEST_CASE("formats: glTF morph animations: counts, frame rule and exact key poses", "[formats][data]") {
  struct Case {
    std::string file;
    uint32_t vertices;
    size_t triangles;
    size_t keys;
  };
  for (const Case& c : {Case{"Horse", 796, 984, 16}, Case{"Flamingo", 337, 542, 15},
                        Case{"Parrot", 497, 626, 13}}) {
    const std::string path = kData + "/gltf-morph/" + c.file + ".glb";
    INFO(path);
    const Glb glb(path);
    const nlohmann::json& prim = glb.json["meshes"][0]["primitives"][0];
    const std::vector<float> base = glb.floats(prim["attributes"]["POSITION"].get<int>(), 3);
    std::vector<std::vector<float>> targets;
    for (const auto& t : prim["targets"]) targets.push_back(glb.floats(t["POSITION"].get<int>(), 3));
    const nlohmann::json& sampler = glb.json["animations"][0]["samplers"][0];
    const std::vector<float> times = glb.floats(sampler["input"].get<int>(), 1);
    const std::vector<float> weights = glb.floats(sampler["output"].get<int>(), 1);
    REQUIRE(times.size() == c.keys);
    REQUIRE(weights.size() == c.keys * targets.size());

    for (float fps : {10.0f, 30.0f, 24.0f}) {
      INFO("fps " << fps);
      ReadOptions options;
      options.gltf_frame_rate = fps;
      auto anim = read_animation(path, options);
      REQUIRE(anim.ok());
      CHECK(anim->source_format == "gltf");
      CHECK(anim->name == c.file);
      CHECK(anim->frame_rate == fps);
      CHECK(anim->num_vertices == c.vertices);
      CHECK(anim->num_triangles() == c.triangles);
      const uint32_t expected_frames = uint32_t(std::floor(double(times.back()) * fps + 1e-4)) + 1;
      CHECK(anim->num_frames == expected_frames);
      CHECK(formats::gltf_baked_frame_count(times.back(), fps) == expected_frames);
      if (fps == 24.0f) continue;  // 24 fps frames fall between the 10 keys/s
      // Frame f is at key k when f / fps == k / 10.
      const uint32_t step = uint32_t(fps / 10.0f);
      for (size_t k = 0; k < times.size(); ++k) {
        std::vector<float> expected = base;
        for (size_t t = 0; t < targets.size(); ++t) {
          const float w = weights[k * targets.size() + t];
          if (w == 0.0f) continue;
          for (size_t i = 0; i < expected.size(); ++i) expected[i] += w * targets[t][i];
        }
        const uint32_t f = uint32_t(k) * step;
        REQUIRE(f < anim->num_frames);
        CHECK(std::memcmp(anim->frame(f), expected.data(), expected.size() * 4) == 0);
      }
    }
  }
}

namespace {

// One triangle with two targets (+x and +y) and keys at t = 0, 1, 2 with weights
// (0,0) (1,0) (0,1): a hand-checkable weights animation.
std::string tiny_morph_gltf(const std::string& interpolation, bool with_animation) {
  std::vector<float> floats = {0, 0, 0, 1, 0, 0, 0, 1, 0,   // base
                               1, 0, 0, 1, 0, 0, 1, 0, 0,   // target 0
                               0, 1, 0, 0, 1, 0, 0, 1, 0,   // target 1
                               0, 1, 2,                     // times
                               0, 0, 1, 0, 0, 1};           // weights
  std::vector<uint8_t> bytes(floats.size() * 4);
  std::memcpy(bytes.data(), floats.data(), bytes.size());
  nlohmann::json j;
  j["asset"] = {{"version", "2.0"}};
  j["buffers"] = {{{"byteLength", bytes.size()},
                   {"uri", "data:application/octet-stream;base64," + test::base64(bytes)}}};
  j["bufferViews"] = {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", 108}},
                      {{"buffer", 0}, {"byteOffset", 108}, {"byteLength", 36}}};
  auto vec3 = [](int offset) {
    return nlohmann::json{{"bufferView", 0}, {"byteOffset", offset}, {"componentType", 5126},
                          {"count", 3}, {"type", "VEC3"}, {"min", {0, 0, 0}}, {"max", {1, 1, 0}}};
  };
  j["accessors"] = {vec3(0), vec3(36), vec3(72),
                    {{"bufferView", 1}, {"byteOffset", 0}, {"componentType", 5126}, {"count", 3},
                     {"type", "SCALAR"}, {"min", {0}}, {"max", {2}}},
                    {{"bufferView", 1}, {"byteOffset", 12}, {"componentType", 5126}, {"count", 6},
                     {"type", "SCALAR"}}};
  j["meshes"] = {{{"primitives", {{{"attributes", {{"POSITION", 0}}},
                                   {"targets", {{{"POSITION", 1}}, {{"POSITION", 2}}}}}}}}};
  j["nodes"] = {{{"mesh", 0}}};
  j["scenes"] = {{{"nodes", {0}}}};
  if (with_animation) {
    j["animations"] = {{{"channels", {{{"sampler", 0}, {"target", {{"node", 0}, {"path", "weights"}}}}}},
                        {"samplers", {{{"input", 3}, {"output", 4}, {"interpolation", interpolation}}}}}};
  }
  return j.dump();
}

}  // namespace

TEST_CASE("formats: glTF weights are baked with LINEAR and STEP interpolation", "[formats]") {
  const std::string dir = scratch("gltf-tiny");
  ReadOptions options;
  options.gltf_frame_rate = 4.0f;  // frames at t = 0, 0.25, ... 2: 9 frames

  write_text(dir + "/linear.gltf", tiny_morph_gltf("LINEAR", true));
  auto linear = read_animation(dir + "/linear.gltf", options);
  REQUIRE(linear.ok());
  CHECK(linear->num_frames == 9);
  CHECK(linear->num_vertices == 3);
  CHECK(linear->triangles == std::vector<uint32_t>{0, 1, 2});
  CHECK(linear->vertex(2, 0)[0] == 0.5f);   // t = 0.5: w = (0.5, 0)
  CHECK(linear->vertex(4, 0)[0] == 1.0f);   // key 1: base + target 0
  CHECK(linear->vertex(6, 0)[0] == 0.5f);   // t = 1.5: w = (0.5, 0.5)
  CHECK(linear->vertex(6, 0)[1] == 0.5f);
  CHECK(linear->vertex(8, 1)[0] == 1.0f);   // key 2: base + target 1
  CHECK(linear->vertex(8, 1)[1] == 1.0f);

  write_text(dir + "/step.gltf", tiny_morph_gltf("STEP", true));
  auto step = read_animation(dir + "/step.gltf", options);
  REQUIRE(step.ok());
  CHECK(step->vertex(2, 0)[0] == 0.0f);  // still key 0
  CHECK(step->vertex(6, 0)[0] == 1.0f);  // key 1 holds until t = 2
  CHECK(step->vertex(6, 0)[1] == 0.0f);

  write_text(dir + "/cubic.gltf", tiny_morph_gltf("CUBICSPLINE", true));
  CHECK(code_name(read_animation(dir + "/cubic.gltf", options)) == "unsupported");

  write_text(dir + "/still.gltf", tiny_morph_gltf("LINEAR", false));
  auto still = read_animation(dir + "/still.gltf", options);
  CHECK(code_name(still) == "unsupported");
  CHECK(still.status().message().find("no morph-target weights animation") != std::string::npos);

  options.gltf_frame_rate = 0.0f;
  CHECK(code_name(read_animation(dir + "/linear.gltf", options)) == "usage");
}

// ---------------------------------------------------------------------------------------------
// Malformed binary files: truncated, bad magic, bad version, bad indices
// ---------------------------------------------------------------------------------------------

namespace {

// Every prefix length in a coarse sweep (all of the first `dense` bytes, then ~80 more)
// must fail with kTruncated and a message naming the file.
void check_truncations(const std::string& source, const std::string& dir, const std::string& ext,
                       size_t dense) {
  const std::vector<uint8_t> bytes = read_bytes(source);
  REQUIRE(bytes.size() > dense);
  std::vector<size_t> lengths;
  for (size_t n = 0; n < dense; ++n) lengths.push_back(n);
  for (size_t n = dense; n < bytes.size(); n += bytes.size() / 80 + 1) lengths.push_back(n);
  lengths.push_back(bytes.size() - 1);
  const std::string path = dir + "/cut" + ext;
  for (size_t n : lengths) {
    write_bytes(path, bytes.data(), n);
    auto result = read_animation(path);
    INFO("prefix of " << n << " bytes: " << result.status().to_string());
    REQUIRE_FALSE(result.ok());
    CHECK(code_name(result) == "truncated");
    CHECK(result.status().message().find("cut" + ext) != std::string::npos);
  }
}

void patch_i32(std::vector<uint8_t>& bytes, size_t offset, int32_t value) {
  std::memcpy(bytes.data() + offset, &value, 4);
}

}  // namespace

TEST_CASE("formats: truncated MD2, MD3 and GLB files fail cleanly", "[formats][data]") {
  const std::string dir = scratch("truncated");
  check_truncations(kData + "/md2/faerie.md2", dir, ".md2", 80);
  check_truncations(kData + "/md3/sergei_head.md3", dir, ".md3", 120);
  check_truncations(kData + "/gltf-morph/Horse.glb", dir, ".glb", 40);
}

TEST_CASE("formats: MD2 header and triangle errors", "[formats][data]") {
  const std::string dir = scratch("md2-bad");
  const std::vector<uint8_t> original = read_bytes(kData + "/md2/faerie.md2");
  const std::string path = dir + "/bad.md2";

  std::vector<uint8_t> bytes = original;
  bytes[0] = 'X';
  write_bytes(path, bytes.data(), bytes.size());
  CHECK(code_name(read_animation(path)) == "parse");

  bytes = original;
  patch_i32(bytes, 4, 7);
  write_bytes(path, bytes.data(), bytes.size());
  CHECK(code_name(read_animation(path)) == "version");

  bytes = original;
  patch_i32(bytes, 40, -1);  // num_frames
  write_bytes(path, bytes.data(), bytes.size());
  auto negative = read_animation(path);
  CHECK(code_name(negative) == "parse");
  CHECK(negative.status().message().find("num_frames") != std::string::npos);

  bytes = original;
  patch_i32(bytes, 40, 1 << 30);  // num_frames far beyond the file
  write_bytes(path, bytes.data(), bytes.size());
  CHECK(code_name(read_animation(path)) == "truncated");

  bytes = original;
  int32_t ofs_tris;
  std::memcpy(&ofs_tris, bytes.data() + 52, 4);
  const int16_t bad_index = 30000;
  std::memcpy(bytes.data() + ofs_tris + 2, &bad_index, 2);
  write_bytes(path, bytes.data(), bytes.size());
  auto bad = read_animation(path);
  CHECK(code_name(bad) == "invalid");
  CHECK(bad.status().message().find("offset " + std::to_string(ofs_tris + 2)) != std::string::npos);
}

TEST_CASE("formats: MD3 header and surface errors", "[formats][data]") {
  const std::string dir = scratch("md3-bad");
  const std::vector<uint8_t> original = read_bytes(kData + "/md3/sergei_head.md3");
  const std::string path = dir + "/bad.md3";

  std::vector<uint8_t> bytes = original;
  patch_i32(bytes, 4, 16);
  write_bytes(path, bytes.data(), bytes.size());
  CHECK(code_name(read_animation(path)) == "version");

  bytes = original;
  int32_t ofs_surfaces;
  std::memcpy(&ofs_surfaces, bytes.data() + 100, 4);
  patch_i32(bytes, size_t(ofs_surfaces) + 80, 1 << 28);  // surface 0 num_verts
  write_bytes(path, bytes.data(), bytes.size());
  auto huge = read_animation(path);
  CHECK(code_name(huge) == "truncated");
  CHECK(huge.status().message().find("surface 0") != std::string::npos);

  bytes = original;
  patch_i32(bytes, size_t(ofs_surfaces) + 72, 5);  // surface 0 num_frames
  write_bytes(path, bytes.data(), bytes.size());
  CHECK(code_name(read_animation(path)) == "invalid");

  bytes = original;
  int32_t ofs_triangles;
  std::memcpy(&ofs_triangles, bytes.data() + ofs_surfaces + 88, 4);
  patch_i32(bytes, size_t(ofs_surfaces + ofs_triangles), 209);  // one past surface 0's vertices
  write_bytes(path, bytes.data(), bytes.size());
  CHECK(code_name(read_animation(path)) == "invalid");
}

TEST_CASE("formats: GLB with a broken JSON chunk or version", "[formats][data]") {
  const std::string dir = scratch("glb-bad");
  const std::vector<uint8_t> original = read_bytes(kData + "/gltf-morph/Horse.glb");
  const std::string path = dir + "/bad.glb";

  std::vector<uint8_t> bytes = original;
  patch_i32(bytes, 4, 1);
  write_bytes(path, bytes.data(), bytes.size());
  CHECK(code_name(read_animation(path)) == "version");

  bytes = original;
  std::memset(bytes.data() + 20, '#', 16);  // the JSON chunk no longer parses
  write_bytes(path, bytes.data(), bytes.size());
  auto garbage = read_animation(path);
  CHECK(code_name(garbage) == "parse");

  bytes = original;
  patch_i32(bytes, 12, int32_t(bytes.size()));  // JSON chunk longer than the file
  write_bytes(path, bytes.data(), bytes.size());
  CHECK(code_name(read_animation(path)) == "truncated");
}

// ---------------------------------------------------------------------------------------------
// OBJ: parsing rules and errors with file and line
// ---------------------------------------------------------------------------------------------

TEST_CASE("formats: OBJ parsing: index forms, negative indices, ignored lines, fan triangulation", "[formats]") {
  const std::string dir = scratch("obj-parse");
  write_text(dir + "/1.obj",
             "# comment\r\n"
             "o thing\n"
             "v 0 0 0\n"
             "vn 0 0 1\n"
             "vt 0.5 0.5\n"
             "v 1 0 0 1.0\n"  // a w component is ignored
             "v\t1 1 +0\n"
             "v 0 1 0\n"
             "f 1/1/1 2/2/2 3/3/3\r\n"
             "f -4//1 -2//1 -1//1\n"
             "s off\n"
             "v 0.5 2 0\n"
             "f 1 2 3 5 4\n");  // a pentagon: 3 triangles fanned around vertex 1
  auto anim = read_animation(dir);
  REQUIRE(anim.ok());
  CHECK(anim->num_vertices == 5);
  CHECK(anim->num_frames == 1);
  CHECK(anim->triangles == std::vector<uint32_t>{0, 1, 2, 0, 2, 3, 0, 1, 2, 0, 2, 4, 0, 4, 3});
  CHECK(anim->name == "obj-parse");
  CHECK(anim->source_format == "obj-sequence");
  CHECK(anim->vertex(0, 4)[1] == 2.0f);
}

TEST_CASE("formats: OBJ errors name the file and the line", "[formats]") {
  const std::string dir = scratch("obj-errors");
  const std::string good = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";

  SECTION("index out of range") {
    write_text(dir + "/1.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n");
    auto r = read_animation(dir);
    CHECK(code_name(r) == "invalid");
    CHECK(r.status().message().find("1.obj line 4") != std::string::npos);
  }
  SECTION("relative index out of range") {
    write_text(dir + "/1.obj", "v 0 0 0\nf -1 -2 -3\n");
    auto r = read_animation(dir);
    CHECK(code_name(r) == "invalid");
    CHECK(r.status().message().find("line 2") != std::string::npos);
  }
  SECTION("index zero and malformed numbers") {
    write_text(dir + "/1.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n");
    CHECK(code_name(read_animation(dir)) == "invalid");
    write_text(dir + "/1.obj", "v 0 0 0\nv 1 zero 0\n");
    auto r = read_animation(dir);
    CHECK(code_name(r) == "parse");
    CHECK(r.status().message().find("line 2") != std::string::npos);
    write_text(dir + "/1.obj", "v 0 0 0\nv 1 0\n");
    CHECK(code_name(read_animation(dir)) == "parse");
    write_text(dir + "/1.obj", "v 0 0 0\nv 1 0 nan\n");
    CHECK(code_name(read_animation(dir)) == "parse");
    write_text(dir + "/1.obj", "v 0 0 0\nv 1 0 0\nf 1 2\n");
    CHECK(code_name(read_animation(dir)) == "parse");
  }
  SECTION("a later frame with another vertex count") {
    write_text(dir + "/1.obj", good);
    write_text(dir + "/2.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 9 9 9\nf 1 2 3\n");
    auto r = read_animation(dir);
    CHECK(code_name(r) == "invalid");
    CHECK(r.status().message().find("2.obj line 4") != std::string::npos);
  }
  SECTION("a later frame with other faces") {
    write_text(dir + "/1.obj", good);
    write_text(dir + "/2.obj", good);
    write_text(dir + "/10.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n\nf 1 3 2\n");
    auto r = read_animation(dir);
    CHECK(code_name(r) == "invalid");
    CHECK(r.status().message().find("10.obj line 5") != std::string::npos);
  }
  SECTION("the first failing frame is reported, whatever the threads do") {
    write_text(dir + "/1.obj", good);
    for (int i = 2; i <= 40; ++i) write_text(dir + "/" + std::to_string(i) + ".obj", good);
    write_text(dir + "/17.obj", "v 0 0 0\n");
    write_text(dir + "/30.obj", "v 0 0 0\n");
    for (int repeat = 0; repeat < 5; ++repeat) {
      auto r = read_animation(dir);
      CHECK(r.status().message().find("17.obj") != std::string::npos);
    }
  }
  SECTION("an empty folder, a folder without .obj, a missing folder, no pattern match") {
    auto empty = read_animation(dir);
    CHECK(code_name(empty) == "io");
    CHECK(empty.status().message().find("no .obj files") != std::string::npos);
    write_text(dir + "/readme.txt", "not a frame");
    CHECK(code_name(read_animation(dir)) == "io");
    CHECK(code_name(read_animation(dir + "/missing")) == "io");
    CHECK(code_name(read_animation(dir + "/missing/*.obj")) == "io");
    CHECK(code_name(read_animation(dir + "/mesh_*.obj")) == "io");
  }
}

TEST_CASE("formats: OBJ natural order and patterns", "[formats]") {
  const std::string dir = scratch("obj-order");
  for (int i : {1, 2, 10, 11, 100}) {
    write_text(dir + "/f" + std::to_string(i) + ".obj",
               "v " + std::to_string(i) + " 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\n");
  }
  write_text(dir + "/other.obj", "v 0 0 0\n");  // excluded by the pattern below
  auto anim = read_animation(dir + "/f*.obj");
  REQUIRE(anim.ok());
  REQUIRE(anim->num_frames == 5);
  const float expected[] = {1, 2, 10, 11, 100};
  for (uint32_t f = 0; f < 5; ++f) CHECK(anim->vertex(f, 0)[0] == expected[f]);
  CHECK(formats::natural_less("mesh_0009.obj", "mesh_0010.obj"));
  CHECK(formats::natural_less("9.obj", "10.obj"));
  CHECK_FALSE(formats::natural_less("10.obj", "9.obj"));
  CHECK(formats::natural_less("a.obj", "b.obj"));
}

// ---------------------------------------------------------------------------------------------
// Writers and round trips
// ---------------------------------------------------------------------------------------------

TEST_CASE("formats: OBJ write then read is exact, and the writer refuses to overwrite", "[formats]") {
  const std::string dir = scratch("obj-write");
  const Animation anim = awkward_animation();
  const std::string out = dir + "/seq";
  REQUIRE(write_animation(anim, out).ok());
  CHECK(fs::exists(out + "/frame_0001.obj"));
  CHECK(fs::exists(out + "/frame_0003.obj"));
  auto back = read_animation(out);
  REQUIRE(back.ok());
  CHECK(bitwise_equal(back->positions, anim.positions));
  CHECK(back->triangles == anim.triangles);
  CHECK(back->name == "seq");

  CHECK(code_name(write_animation(anim, out)) == "exists");
  Animation shorter = anim;
  shorter.num_frames = 2;
  shorter.positions.resize(2 * 4 * 3);
  REQUIRE(write_animation(shorter, out, WriteOptions{true}).ok());
  auto replaced = read_animation(out);
  REQUIRE(replaced.ok());
  CHECK(replaced->num_frames == 2);  // the stale frame_0003.obj was removed

  CHECK(code_name(write_animation(anim, dir + "/x.md2")) == "unsupported");
  Animation broken = anim;
  broken.triangles.push_back(99);
  CHECK(code_name(write_animation(broken, dir + "/broken")) == "invalid");
}

TEST_CASE("formats: PC2 write then read is exact, connectivity and malformed caches", "[formats]") {
  const std::string dir = scratch("pc2");
  const Animation anim = awkward_animation();
  const std::string path = dir + "/awk.pc2";
  REQUIRE(write_animation(anim, path).ok());
  CHECK(fs::exists(dir + "/awk.obj"));
  auto back = read_animation(path);
  REQUIRE(back.ok());
  CHECK(back->source_format == "pc2");
  CHECK(back->name == "awk");
  CHECK(back->num_frames == 3);
  CHECK(bitwise_equal(back->positions, anim.positions));
  CHECK(back->triangles == anim.triangles);
  CHECK(code_name(write_animation(anim, path)) == "exists");
  fs::remove(path);
  CHECK(code_name(write_animation(anim, path)) == "exists");  // the .obj is still there
  REQUIRE(write_animation(anim, path, WriteOptions{true}).ok());

  const std::vector<uint8_t> bytes = read_bytes(path);
  write_bytes(dir + "/cut.pc2", bytes.data(), bytes.size() - 4);
  ReadOptions with_obj;
  with_obj.connectivity_obj = dir + "/awk.obj";
  CHECK(code_name(read_animation(dir + "/cut.pc2", with_obj)) == "truncated");
  write_bytes(dir + "/cut.pc2", bytes.data(), 20);
  CHECK(code_name(read_animation(dir + "/cut.pc2", with_obj)) == "truncated");

  write_bytes(dir + "/alone.pc2", bytes.data(), bytes.size());
  auto alone = read_animation(dir + "/alone.pc2");
  CHECK(code_name(alone) == "io");
  CHECK(alone.status().message().find("alone.obj") != std::string::npos);
  auto explicit_obj = read_animation(dir + "/alone.pc2", with_obj);
  CHECK(explicit_obj.ok());

  write_text(dir + "/small.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  ReadOptions small;
  small.connectivity_obj = dir + "/small.obj";
  CHECK(code_name(read_animation(path, small)) == "invalid");

  std::vector<uint8_t> wrong_version = bytes;
  patch_i32(wrong_version, 12, 2);
  write_bytes(dir + "/v2.pc2", wrong_version.data(), wrong_version.size());
  CHECK(code_name(read_animation(dir + "/v2.pc2", with_obj)) == "version");
}

TEST_CASE("formats: pcow: OBJ -> PC2 -> read and OBJ -> OBJ -> read are exact", "[formats][data]") {
  const std::string dir = scratch("pcow-roundtrip");
  auto cow = read_animation(kObjData + "/pcow");
  REQUIRE(cow.ok());

  REQUIRE(write_animation(*cow, dir + "/pcow.pc2").ok());
  auto cache = read_animation(dir + "/pcow.pc2");
  REQUIRE(cache.ok());
  CHECK(cache->num_frames == 204);
  CHECK(bitwise_equal(cache->positions, cow->positions));
  CHECK(cache->triangles == cow->triangles);

  REQUIRE(write_animation(*cow, dir + "/pcow").ok());
  auto again = read_animation(dir + "/pcow");
  REQUIRE(again.ok());
  CHECK(again->name == "pcow");
  CHECK(bitwise_equal(again->positions, cow->positions));
  CHECK(again->triangles == cow->triangles);
}
