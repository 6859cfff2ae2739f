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

#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <new>
#include <stdexcept>
#include <string>
#include <vector>

#include "codec/input.h"
#include "common/atomic_file.h"
#include "common/io.h"
#include "common/limits.h"
#include "common/sample.h"
#include "common/thread_pool.h"
#include "tests/gltf_fixtures.h"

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
