// Hostile inputs and failing outputs (issue 17): the readers' limits (JSON depth, baked
// frames, positions), inputs that are not regular files, atomic writes under a real write
// failure, exceptions out of the thread pool, and the programs' exit code on out-of-memory.
//
// A full disk is simulated with RLIMIT_FSIZE (`ulimit -f`): the kernel fails write() with
// EFBIG past the limit exactly as it fails it with ENOSPC on a full file system, without root
// or a small tmpfs. SIGXFSZ is ignored so the write returns the error instead of killing.
#include <catch2/catch.hpp>

#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <new>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "codec/connectivity.h"
#include "codec/container.h"
#include "codec/decoder.h"
#include "codec/encoder.h"
#include "codec/input.h"
#include "codec/mesh_graph.h"
#include "codec/stream_header.h"
#include "common/atomic_file.h"
#include "common/bytes.h"
#include "common/io.h"
#include "common/limits.h"
#include "common/sample.h"
#include "common/thread_pool.h"
#include "common/zstd.h"
#include "tests/gltf_fixtures.h"
#include "tests/grid_fixture.h"

namespace fs = std::filesystem;
using namespace mocast;
using Clock = std::chrono::steady_clock;

namespace {

std::string scratch(const std::string& name) {
  const fs::path dir = fs::path(MOCAST_BINARY_DIR) / "test-tmp" / "hostile" / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir.string();
}

void write_text(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

template <class T>
std::string code_of(const StatusOr<T>& r) {
  return r.ok() ? "ok" : error_code_name(r.status().code());
}
std::string code_of(const Status& s) { return error_code_name(s.code()); }

// Files in `dir` whose names mark them as temporary (".<name>.tmp-XXXXXX").
std::vector<std::string> temporaries(const std::string& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().filename().string().find(".tmp-") != std::string::npos) out.push_back(e.path().string());
  }
  return out;
}

// The JSON text with `depth` nested arrays put into asset.extras.
std::string with_deep_extras(const nlohmann::json& j, size_t depth) {
  std::string text = j.dump();
  const std::string asset = "\"asset\":{";
  const size_t at = text.find(asset);
  REQUIRE(at != std::string::npos);
  text.insert(at + asset.size(), "\"extras\":" + std::string(depth, '[') + std::string(depth, ']') + ",");
  return text;
}

// Runs `command` through /bin/sh; returns its exit code (128 + signal when killed).
int run_shell(const std::string& command) {
  const int status = std::system(command.c_str());
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

const std::string kMocast = std::string(MOCAST_BINARY_DIR) + "/codec/cli/mocast";

// Applies a file size limit to this process for the scope (writes past it fail with EFBIG).
struct FileSizeLimit {
  rlimit old{};
  void (*old_handler)(int) = nullptr;
  explicit FileSizeLimit(rlim_t bytes) {
    getrlimit(RLIMIT_FSIZE, &old);
    old_handler = std::signal(SIGXFSZ, SIG_IGN);
    rlimit limited = old;
    limited.rlim_cur = bytes;
    REQUIRE(setrlimit(RLIMIT_FSIZE, &limited) == 0);
  }
  ~FileSizeLimit() {
    setrlimit(RLIMIT_FSIZE, &old);
    std::signal(SIGXFSZ, old_handler);
  }
};

Animation big_animation() {
  SampleOptions o;
  o.walk_frames = 48;
  o.idle_frames = 0;
  o.walk_again_frames = 0;
  return make_sample_animation(o);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Readers
// ---------------------------------------------------------------------------------------------

TEST_CASE("hostile: JSON nesting depth is counted outside strings", "[hostile]") {
  CHECK(json_nesting_depth("") == 0);
  CHECK(json_nesting_depth("{\"a\":[1,[2]]}") == 3);
  CHECK(json_nesting_depth("{\"a\":\"[[[[{{{{\"}") == 1);
  CHECK(json_nesting_depth("{\"a\\\"[[[\":[]}") == 2);  // an escaped quote does not end the string
  CHECK(json_nesting_depth("]]]]][[") == 2);            // malformed: never negative
  CHECK(json_nesting_depth(std::string(100000, '[')) == 100000);
}

TEST_CASE("hostile: deeply nested glTF JSON is refused before parsing, in .glb and .gltf", "[hostile]") {
  const std::string dir = scratch("deep-json");
  const nlohmann::json j = test::one_target_morph_gltf(1.0f);
  write_text(dir + "/fine.glb", test::glb_of(with_deep_extras(j, 20)));
  write_text(dir + "/deep.glb", test::glb_of(with_deep_extras(j, 100000)));
  write_text(dir + "/deep.gltf", with_deep_extras(j, 100000));
  CHECK(code_of(read_animation(dir + "/fine.glb")) == "ok");
  for (const std::string name : {"deep.glb", "deep.gltf"}) {
    const auto start = Clock::now();
    auto r = read_animation(dir + "/" + name);
    CHECK(Clock::now() - start < std::chrono::seconds(2));
    CHECK(code_of(r) == "limit");
    CHECK(r.status().message().find("100002 levels deep") != std::string::npos);
  }
  // The program exits 2 with the message (it died of a stack overflow before).
  CHECK(run_shell(kMocast + " info " + dir + "/deep.glb 2>" + dir + "/err.txt") == 2);
  CHECK(read_text(dir + "/err.txt").find("levels deep") != std::string::npos);
}

TEST_CASE("hostile: a glTF animation's duration x fps is capped before baking, and the cap can be raised",
          "[hostile]") {
  const std::string dir = scratch("long-gltf");
  write_text(dir + "/long.gltf", test::one_target_morph_gltf(1e6f).dump());
  const auto start = Clock::now();
  auto r = read_animation(dir + "/long.gltf");
  CHECK(Clock::now() - start < std::chrono::seconds(2));
  REQUIRE(code_of(r) == "limit");
  CHECK(r.status().message().find("30000001 frames") != std::string::npos);
  CHECK(r.status().message().find("--max-frames") != std::string::npos);

  write_text(dir + "/short.gltf", test::one_target_morph_gltf(100.0f).dump());  // 3001 frames
  CHECK(code_of(read_animation(dir + "/short.gltf")) == "ok");
  ReadOptions strict;
  strict.limits.max_frames = 1000;
  CHECK(code_of(read_animation(dir + "/short.gltf", strict)) == "limit");
  ReadOptions small_memory;
  small_memory.limits.max_position_bytes = 3001 * 36 - 1;
  auto memory = read_animation(dir + "/short.gltf", small_memory);
  CHECK(code_of(memory) == "limit");
  CHECK(memory.status().message().find("108036 bytes") != std::string::npos);

  // From the command line: refused with the number; raised by --max-frames.
  CHECK(run_shell(kMocast + " info " + dir + "/short.gltf --max-frames 1000 2>" + dir + "/err.txt") == 2);
  CHECK(read_text(dir + "/err.txt").find("3001 frames, more than the limit of 1000") != std::string::npos);
  CHECK(run_shell(kMocast + " info " + dir + "/short.gltf --max-frames 4000 >/dev/null") == 0);
}

TEST_CASE("hostile: PC2, MD2-style counts and OBJ sequences meet the same limits", "[hostile]") {
  const std::string dir = scratch("counts");
  const Animation anim = big_animation();
  REQUIRE(write_animation(anim, dir + "/walk.pc2").ok());
  REQUIRE(write_animation(anim, dir + "/walk").ok());
  ReadOptions strict;
  strict.limits.max_frames = 10;
  for (const std::string input : {"walk.pc2", "walk"}) {
    auto r = read_animation(dir + "/" + input, strict);
    CHECK(code_of(r) == "limit");
    CHECK(r.status().message().find("48 frames") != std::string::npos);
  }
  // A 32-byte PC2 header announcing 2^31 - 1 samples of 2^31 - 1 points: refused at once.
  std::string header("POINTCACHE2\0", 12);
  auto i32 = [&header](int32_t v) { header.append(reinterpret_cast<const char*>(&v), 4); };
  i32(1);
  i32(INT32_MAX);
  i32(0);
  i32(0x3F800000);
  i32(INT32_MAX);
  write_text(dir + "/huge.pc2", header);
  CHECK(code_of(read_animation(dir + "/huge.pc2")) == "limit");
}

TEST_CASE("hostile: inputs that are not regular files are refused without blocking", "[hostile]") {
  const std::string dir = scratch("fifo");
  for (const std::string name : {"in.obj", "in.mocast", "in.glb", "noext"}) {
    const std::string path = dir + "/" + name;
    REQUIRE(::mkfifo(path.c_str(), 0600) == 0);
    CHECK_FALSE(is_mocast_file(path));
    auto r = load_animation(path);
    CHECK(code_of(r) == "io");
    CHECK(r.status().message().find("not a regular file") != std::string::npos);
    CHECK(code_of(read_file_bytes(path)) == "io");
  }
  auto missing = load_animation(dir + "/missing.mocast");
  CHECK(code_of(missing) == "io");
  CHECK(missing.status().message().find("no such file") != std::string::npos);
  CHECK(run_shell(kMocast + " info " + dir + "/missing.mocast 2>" + dir + "/err.txt") == 2);
  CHECK(read_text(dir + "/err.txt").find("no such file") != std::string::npos);
}

// ---------------------------------------------------------------------------------------------
// Outputs
// ---------------------------------------------------------------------------------------------

TEST_CASE("hostile: an output that cannot be completed leaves the old file and no fragment", "[hostile]") {
  const std::string dir = scratch("atomic");
  const Animation anim = big_animation();  // a .pc2 of 48 frames x 12 bytes x N, ~ 700 KB
  const std::string pc2 = dir + "/out.pc2";
  write_text(pc2, "the user's old file");
  write_text(dir + "/out.obj", "the user's old connectivity");

  CHECK(code_of(write_animation(anim, pc2)) == "exists");
  {
    const FileSizeLimit limit(64 * 1024);
    const Status s = write_animation(anim, pc2, WriteOptions{true});
    CHECK(code_of(s) == "io");
    CHECK(s.message().find("File too large") != std::string::npos);
  }
  CHECK(read_text(pc2) == "the user's old file");
  CHECK(read_text(dir + "/out.obj") == "the user's old connectivity");
  CHECK(temporaries(dir).empty());

  // A new OBJ folder: nothing at all is left.
  {
    const FileSizeLimit limit(64 * 1024);
    CHECK(code_of(write_animation(anim, dir + "/frames")) == "io");
  }
  CHECK_FALSE(fs::exists(dir + "/frames"));
  CHECK(temporaries(dir).empty());

  // An existing OBJ folder replaced with --force: the old frames stay when a frame fails.
  REQUIRE(write_animation(anim, dir + "/frames").ok());
  const std::string first = read_text(dir + "/frames/frame_0001.obj");
  Animation moved = anim;
  for (float& v : moved.positions) v += 1.0f;
  {
    const FileSizeLimit limit(32 * 1024);  // a frame is ~ 40 KB
    CHECK(code_of(write_animation(moved, dir + "/frames", WriteOptions{true})) == "io");
  }
  CHECK(read_text(dir + "/frames/frame_0001.obj") == first);
  CHECK(temporaries(dir + "/frames").empty());
  // Without the limit it goes through and replaces every frame.
  REQUIRE(write_animation(moved, dir + "/frames", WriteOptions{true}).ok());
  CHECK(read_text(dir + "/frames/frame_0001.obj") != first);

  // The same from the program, as in the issue: `decode --force` onto an existing .pc2 on a
  // "full disk" keeps the original; `encode` leaves no partial file and never touches one of
  // the user's.
  REQUIRE(run_shell(kMocast + " encode sample: -o " + dir + "/s.mocast >/dev/null") == 0);
  write_text(dir + "/d.pc2", "old pc2");
  write_text(dir + "/d.obj", "old obj");
  CHECK(run_shell("trap '' XFSZ; ulimit -f 64; exec " + kMocast + " decode " + dir + "/s.mocast -o " + dir +
                  "/d.pc2 --force 2>" + dir + "/err.txt") == 2);
  CHECK(read_text(dir + "/err.txt").find("cannot write") != std::string::npos);
  CHECK(read_text(dir + "/d.pc2") == "old pc2");
  CHECK(read_text(dir + "/d.obj") == "old obj");
  write_text(dir + "/e.mocast", "old encode");
  write_text(dir + "/e.mocast.partial", "the user's own file");
  CHECK(run_shell("trap '' XFSZ; ulimit -f 4; exec " + kMocast + " encode sample: -o " + dir +
                  "/e.mocast --force >/dev/null 2>&1") == 2);
  CHECK(read_text(dir + "/e.mocast") == "old encode");
  CHECK(read_text(dir + "/e.mocast.partial") == "the user's own file");
  CHECK(temporaries(dir).empty());
}

TEST_CASE("hostile: AtomicFile refuses a file that appears meanwhile and cleans up when dropped", "[hostile]") {
  const std::string dir = scratch("atomic-race");
  const std::string path = dir + "/x.csv";
  {
    auto file = AtomicFile::create(path, false);
    REQUIRE(file.ok());
    REQUIRE(file->write("new").ok());
    write_text(path, "appeared");
    CHECK(code_of(file->commit()) == "exists");
  }
  CHECK(read_text(path) == "appeared");
  CHECK(temporaries(dir).empty());
  {
    auto dropped = AtomicFile::create(dir + "/y.csv", false);
    REQUIRE(dropped.ok());
    REQUIRE(dropped->write("half").ok());
    CHECK(fs::exists(dropped->temporary_path()));
  }
  CHECK_FALSE(fs::exists(dir + "/y.csv"));
  CHECK(temporaries(dir).empty());
  CHECK(code_of(AtomicFile::create(dir, true)) == "io");  // a folder
}

// ---------------------------------------------------------------------------------------------
// Out of memory
// ---------------------------------------------------------------------------------------------

TEST_CASE("hostile: an exception in a pool thread reaches the caller", "[hostile]") {
  ThreadPool pool(3);
  bool caught = false;
  try {
    pool.parallel_for(64, 1, [](size_t begin, size_t, int) {
      if (begin == 37) throw std::bad_alloc();
    });
  } catch (const std::bad_alloc&) {
    caught = true;
  }
  CHECK(caught);
  // The pool still works afterwards.
  std::vector<int> hits(100, 0);
  pool.parallel_for(100, 1, [&](size_t b, size_t e, int) {
    for (size_t i = b; i < e; ++i) hits[i] = 1;
  });
  CHECK(std::count(hits.begin(), hits.end(), 1) == 100);
}

TEST_CASE("hostile: out of memory is exit 2 with a message, not SIGABRT", "[hostile]") {
  const std::string dir = scratch("oom");
  // 30,000,001 frames of 3 vertices (1.08 GB), allowed by --max-frames, under a 600 MB
  // address-space limit.
  write_text(dir + "/long.gltf", test::one_target_morph_gltf(1e6f).dump());
  const int code = run_shell("ulimit -v 600000; exec " + kMocast + " info " + dir +
                             "/long.gltf --max-frames 100000000 --max-memory 8GiB 2>" + dir + "/err.txt");
  CHECK(code == 2);
  CHECK(read_text(dir + "/err.txt").find("out of memory") != std::string::npos);
}

// ---------------------------------------------------------------------------------------------
// The .mocast decoder on forged files (format 3.0): values no encoder produces, sections
// rewritten and laid out again with write_container so that every offset and CRC is right and
// the forged value reaches the check meant for it.
// ---------------------------------------------------------------------------------------------

namespace {

std::vector<uint8_t> encode_grid(uint32_t side, uint32_t frames, uint32_t max_segment = 256, int segments = 0) {
  EncodeOptions o;
  o.analysis.max_segment_size = max_segment;
  o.analysis.segments = segments;
  o.analysis.clusters = 1;
  auto encoded = encode_animation(test::wave_grid(side, frames), o);
  REQUIRE(encoded.ok());
  return *encoded;
}

using Sections = std::vector<std::pair<uint32_t, std::vector<uint8_t>>>;

Sections sections_of(const std::vector<uint8_t>& file) {
  auto index = read_container_index(file.data(), file.size());
  REQUIRE(index.ok());
  Sections out;
  for (const SectionEntry& e : index->sections)
    out.push_back({e.type, std::vector<uint8_t>(file.begin() + std::ptrdiff_t(e.offset),
                                                file.begin() + std::ptrdiff_t(e.offset + e.length))});
  return out;
}

std::vector<uint8_t>& section(Sections& sections, uint32_t type) {
  for (auto& [t, bytes] : sections)
    if (t == type) return bytes;
  FAIL("no section " << section_name(type));
  throw std::logic_error("unreachable");
}

StreamHeader meta_of(Sections& sections) {
  const std::vector<uint8_t>& bytes = section(sections, kSectionMeta);
  auto h = read_meta(bytes.data(), bytes.size());
  REQUIRE(h.ok());
  return *h;
}

// The file with its META rewritten by `edit` (offsets and CRCs right).
template <class Edit>
std::vector<uint8_t> with_meta(const std::vector<uint8_t>& file, Edit edit) {
  Sections sections = sections_of(file);
  StreamHeader h = meta_of(sections);
  edit(h);
  section(sections, kSectionMeta) = write_meta(h);
  return write_container(sections);
}

// Consistent maps for a header whose every cluster holds `per_cluster` segments of equal size
// (the last takes the rest) in one group of one mode: what a decoder must refuse or build.
StreamMaps forged_maps(const StreamHeader& h, uint32_t per_cluster) {
  StreamMaps m;
  m.cluster_of_frame.resize(h.num_frames);
  std::vector<uint32_t> frames(h.clusters, 0);
  for (uint32_t f = 0; f < h.num_frames; ++f) ++frames[m.cluster_of_frame[f] = f % h.clusters];
  const uint32_t size = h.num_vertices / per_cluster;
  for (uint32_t c = 0; c < h.clusters; ++c) {
    std::vector<uint32_t> labels(h.num_vertices);
    for (uint32_t v = 0; v < h.num_vertices; ++v) labels[v] = std::min(v / size, per_cluster - 1);
    m.labels.push_back(std::move(labels));
    m.group_of_segment.push_back(std::vector<uint32_t>(per_cluster, 0));
    m.group_classes.push_back(MotionClass(2));
    m.scale_codes.push_back({0});
    m.block_top_plane.resize(m.block_top_plane.size() + temporal_level_count(frames[c]) + per_cluster, 0);
  }
  return m;
}

// The mesh MAPS is coded against: CONN decoded with META's counts.
VertexAdjacency coded_adjacency(const std::vector<uint8_t>& conn, const StreamHeader& h) {
  auto decoded = decode_connectivity(conn.data(), conn.size(), h.num_vertices, h.num_triangles);
  REQUIRE(decoded.ok());
  return build_vertex_adjacency(h.num_vertices, decoded->triangles);
}

struct Outcome {
  int exit_code = 0;
  double seconds = 0;
  std::string message;
};

// `mocast <command> file ...` under a 1 GB address-space limit.
Outcome run_mocast(const std::string& dir, const std::string& command, const std::string& file,
                   const std::string& rest = "") {
  const auto start = Clock::now();
  Outcome o;
  o.exit_code = run_shell("ulimit -v 1000000; exec timeout 60 " + kMocast + " " + command + " " + file + " " + rest +
                          " >/dev/null 2>" + dir + "/err.txt");
  o.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  o.message = read_text(dir + "/err.txt");
  return o;
}

// decode_file and `mocast info` / `mocast decode` all refuse `file` with `code`, quickly, with
// a message naming `words`; nothing is written.
void check_refused(const std::string& name, const std::vector<uint8_t>& file, ErrorCode code, const std::string& words) {
  INFO(name);
  const auto start = Clock::now();
  auto decoded = decode_file(file);
  CHECK(code_of(decoded) == error_code_name(code));
  if (!decoded.ok()) CHECK_THAT(decoded.status().message(), Catch::Contains(words));
  CHECK(std::chrono::duration<double>(Clock::now() - start).count() < 2.0);
  const std::string dir = scratch("forged-" + name);
  write_text(dir + "/in.mocast", std::string(file.begin(), file.end()));
  for (const std::string command : {"info", "decode"}) {
    INFO(command);
    const Outcome o = run_mocast(dir, command, dir + "/in.mocast", command == "decode" ? "-o " + dir + "/out.pc2" : "");
    CHECK(o.exit_code == 2);
    CHECK_THAT(o.message, Catch::Contains(words));
    CHECK(o.seconds < 5.0);
  }
  CHECK_FALSE(fs::exists(dir + "/out.pc2"));
}

}  // namespace

TEST_CASE("hostile .mocast: quantisation steps, boxes and frame rates no encoder writes are refused",
          "[hostile][decoder]") {
  const std::vector<uint8_t> file = encode_grid(6, 6);
  REQUIRE(decode_file(file).ok());
  // The case: a step of 1e29 decoded (exit 0) to positions of magnitude 1.7e32.
  check_refused("step-1e29", with_meta(file, [](StreamHeader& h) { h.step = 1e29; }), ErrorCode::kCorrupt, "step");
  check_refused("step-nan", with_meta(file, [](StreamHeader& h) { h.step = std::nan(""); }), ErrorCode::kCorrupt, "step");
  check_refused("step-negative", with_meta(file, [](StreamHeader& h) { h.step = -1; }), ErrorCode::kCorrupt, "step");
  check_refused("step-zero", with_meta(file, [](StreamHeader& h) { h.step = 0; }), ErrorCode::kCorrupt, "step");
  check_refused("box-nan", with_meta(file, [](StreamHeader& h) { h.box_max[1] = std::nanf(""); }), ErrorCode::kCorrupt,
                "bounding box");
  check_refused("box-inf", with_meta(file, [](StreamHeader& h) { h.box_min[0] = -INFINITY; }), ErrorCode::kCorrupt,
                "bounding box");
  check_refused("box-inverted", with_meta(file, [](StreamHeader& h) { std::swap(h.box_min[2], h.box_max[2]); }),
                ErrorCode::kCorrupt, "bounding box");
  check_refused("box-1e31", with_meta(file, [](StreamHeader& h) { h.box_max[0] = 1e31f; }), ErrorCode::kCorrupt,
                "bounding box");
  check_refused("fps-inf", with_meta(file, [](StreamHeader& h) { h.frame_rate = INFINITY; }), ErrorCode::kCorrupt,
                "frame rate");
}

TEST_CASE("hostile .mocast: a step within a widened box still decodes inside the box plus its margin",
          "[hostile][decoder]") {
  // A box of 1e29 admits a step of 1e29: every position must still be finite and within the
  // declared box widened by kBoxMargin of its diagonal.
  const std::vector<uint8_t> file = encode_grid(6, 6);
  StreamHeader forged;
  const auto bad = with_meta(file, [&](StreamHeader& h) {
    h.box_max = {1e29f, 1e29f, 1e29f};
    h.step = 1e29;
    forged = h;
  });
  auto decoded = decode_file(bad);
  REQUIRE(decoded.ok());
  const float margin = float(kBoxMargin * forged.box_diagonal());
  bool inside = true;
  for (size_t i = 0; i < decoded->positions.size(); ++i) {
    const float x = decoded->positions[i];
    inside = inside && std::isfinite(x) && x >= forged.box_min[i % 3] - margin && x <= forged.box_max[i % 3] + margin;
  }
  CHECK(inside);
}

TEST_CASE("hostile .mocast: cluster counts the frames cannot hold are refused", "[hostile][decoder]") {
  const std::vector<uint8_t> file = encode_grid(6, 6);
  check_refused("clusters-over-frames", with_meta(file, [](StreamHeader& h) { h.clusters = h.num_frames + 1; }),
                ErrorCode::kCorrupt, "cluster count");
  check_refused("clusters-zero", with_meta(file, [](StreamHeader& h) { h.clusters = 0; }), ErrorCode::kCorrupt,
                "cluster count");
  // More clusters than the MAPS section has labels for (META and MAPS disagree).
  check_refused("clusters-beyond-maps", with_meta(file, [](StreamHeader& h) { h.clusters = h.num_frames; }),
                ErrorCode::kCorrupt, "MAPS");
}

TEST_CASE("hostile .mocast: segments beyond the format's bound are refused before any basis is built",
          "[hostile][decoder]") {
  // One segment of 1089 vertices (33 x 33), and about the 3,000 and 30,000 (which cost
  // seconds or aborted): the grid's META, CONN of a 55 x 55 or 174 x 174 grid, MAPS consistent
  // with them (MAPS is coded against CONN's mesh).
  for (uint32_t side : {33u, 55u, 174u}) {
    const uint32_t n = side * side;
    Sections sections = sections_of(encode_grid(6, 6));
    StreamHeader h = meta_of(sections);
    const std::vector<uint32_t> triangles = test::wave_grid(side, 1).triangles;
    h.num_vertices = n;
    h.num_triangles = uint32_t(triangles.size() / 3);
    section(sections, kSectionMeta) = write_meta(h);
    section(sections, kSectionConnectivity) = encode_connectivity(triangles, n).bytes;
    section(sections, kSectionMaps) =
        write_maps(forged_maps(h, 1), coded_adjacency(section(sections, kSectionConnectivity), h));
    check_refused("segment-" + std::to_string(n), write_container(sections), ErrorCode::kLimit,
                  "a segment of " + std::to_string(n) + " vertices");
  }
}

TEST_CASE("hostile .mocast: the largest segment the format allows decodes in bounded time", "[hostile][decoder]") {
  // 32 x 32 = 1024 = kMaxSegmentVertices, coded as one segment: the dense eigensolve a decoder
  // must accept (release build: well under a second; the bound leaves room for a loaded CI).
  const std::vector<uint8_t> file = encode_grid(32, 4, kMaxSegmentVertices, 1);
  Sections sections = sections_of(file);
  const std::vector<uint8_t>& maps_bytes = section(sections, kSectionMaps);
  const StreamHeader h = meta_of(sections);
  auto maps = read_maps(maps_bytes.data(), maps_bytes.size(), h,
                        coded_adjacency(section(sections, kSectionConnectivity), h));
  REQUIRE(maps.ok());
  REQUIRE(maps->labels.size() == 1);
  REQUIRE(*std::max_element(maps->labels[0].begin(), maps->labels[0].end()) == 0);
  const auto start = Clock::now();
  auto decoded = decode_file(file);
  const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
  REQUIRE(decoded.ok());
  CHECK(decoded->num_vertices == 1024);
  CHECK(seconds < 10.0);
}

TEST_CASE("hostile .mocast: many clusters of many vertices cost no more than the size limits allow",
          "[hostile][decoder]") {
  // A few KB of MAPS can claim 4,096 clusters x 2^19 vertices = 8 GB of
  // segment labels. The CLI's size limits (N x F, --max-memory) must refuse it from META alone,
  // before MAPS is read, and say which limit and flag.
  Sections sections = sections_of(encode_grid(6, 6));
  StreamHeader h = meta_of(sections);
  h.num_vertices = 1u << 19;
  h.num_frames = 4096;
  h.clusters = 4096;
  section(sections, kSectionMeta) = write_meta(h);
  // MAPS: 4 KB of noise (write_maps would need the 8 GB of labels itself); the limits must
  // refuse the file before MAPS is read.
  std::mt19937 noise(5);
  std::vector<uint8_t> maps(4096);
  for (uint8_t& byte : maps) byte = uint8_t(noise());
  section(sections, kSectionMaps) = maps;
  const std::vector<uint8_t> file = write_container(sections);
  CHECK(file.size() < 64 * 1024);
  const std::string dir = scratch("forged-clusters");
  write_text(dir + "/in.mocast", std::string(file.begin(), file.end()));
  for (const std::string command : {"info", "decode"}) {
    INFO(command);
    const Outcome o = run_mocast(dir, command, dir + "/in.mocast", command == "decode" ? "-o " + dir + "/out.pc2" : "");
    CHECK(o.exit_code == 2);
    CHECK_THAT(o.message, Catch::Contains("--max-memory") || Catch::Contains("--max-frames"));
    CHECK(o.seconds < 5.0);
  }
}
