// libFuzzer targets for the animation readers of common/io.h, one binary per format: the same
// source compiled with MOCAST_FUZZ_FORMAT = 1 OBJ, 2 MD2, 3 MD3, 4 glTF/GLB, 5 PC2 (see
// tests/fuzz/CMakeLists.txt). OBJ text goes straight to the parser; the binary formats are
// written to a file in a private folder under /dev/shm (the readers take paths) and read with
// read_animation under small limits, so a mutant that declares a large animation is refused by
// the limits rather than allocated. Beyond "no crash, no sanitizer report": what a reader
// returns passes validate().
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>

#include "common/animation.h"
#include "common/formats/obj_sequence.h"
#include "common/io.h"

namespace {

std::string folder;

[[noreturn]] void fail(const char* what) {
  std::fprintf(stderr, "fuzz_reader: %s\n", what);
  std::abort();
}

void write_file(const std::string& path, const uint8_t* data, size_t size) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), std::streamsize(size));
}

mocast::ReadOptions options() {
  mocast::ReadOptions o;
  o.limits.max_frames = 4096;
  o.limits.max_position_bytes = 64u << 20;
  o.connectivity_obj = folder + "/connectivity.obj";
  return o;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  folder = "/dev/shm/mocast-fuzz-reader-" + std::to_string(::getpid());
  std::filesystem::create_directories(folder);
  // PC2's connectivity: the 36 vertices of the seeds' 6 x 6 grid, one triangle.
  std::string obj;
  for (int i = 0; i < 36; ++i) obj += "v 0 0 0\n";
  obj += "f 1 2 3\n";
  write_file(folder + "/connectivity.obj", reinterpret_cast<const uint8_t*>(obj.data()), obj.size());
  std::atexit([] {
    std::error_code ec;
    std::filesystem::remove_all(folder, ec);
  });
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
#if MOCAST_FUZZ_FORMAT == 1
  mocast::formats::ObjMesh mesh;
  if (mocast::formats::parse_obj_text(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz", mesh).ok()) {
    for (uint32_t index : mesh.triangles)
      if (index >= mesh.num_vertices()) fail("OBJ triangle index out of range");
  }
  return 0;
#else
#if MOCAST_FUZZ_FORMAT == 2
  const char* ext = ".md2";
#elif MOCAST_FUZZ_FORMAT == 3
  const char* ext = ".md3";
#elif MOCAST_FUZZ_FORMAT == 4
  const char* ext = size >= 4 && std::memcmp(data, "glTF", 4) == 0 ? ".glb" : ".gltf";
#elif MOCAST_FUZZ_FORMAT == 5
  const char* ext = ".pc2";
#else
#error "MOCAST_FUZZ_FORMAT must be 1..5"
#endif
  const std::string path = folder + "/input" + ext;
  write_file(path, data, size);
  mocast::StatusOr<mocast::Animation> anim = mocast::read_animation(path, options());
  if (anim.ok() && !mocast::validate(*anim).ok()) fail("a reader returned an animation validate() refuses");
  return 0;
#endif
}
