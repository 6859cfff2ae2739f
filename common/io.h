// Reading and writing animations in the formats users have.
//
// Readers take untrusted files: every count is checked against the bytes present before
// anything is allocated, and an error names the file (and line, for text formats).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/animation.h"
#include "common/limits.h"
#include "common/status.h"

namespace mocast {

enum class AnimationFormat {
  kUnknown,
  kObjSequence,  // a folder of .obj frames, or a pattern such as "dir/frame_*.obj"
  kMd2,          // Quake II
  kMd3,          // Quake III
  kGltf,         // glTF 2.0 .gltf or .glb with morph-target weights animation
  kPc2,          // point cache; connectivity from an OBJ (ReadOptions::connectivity_obj)
  kMocast,       // an encoded mocast file (decoded by codec/, not by common/)
};

const char* format_name(AnimationFormat format);

// By extension, folder-ness and magic bytes. A folder is an OBJ sequence.
AnimationFormat detect_format(const std::string& path);

struct ReadOptions {
  // glTF: frames per second at which the weights animation is baked to positions.
  float gltf_frame_rate = 30.0f;
  // glTF: index of the animation to bake (0 = first).
  int gltf_animation = 0;
  // MD3: -1 merges all surfaces into one animation (indices offset per surface);
  // k >= 0 takes surface k only.
  int md3_surface = -1;
  // PC2: the OBJ whose faces give connectivity. Empty: "<stem>.obj" beside the .pc2.
  std::string connectivity_obj;
  // PC2 and OBJ carry no frame rate: this one is used.
  float default_frame_rate = 30.0f;
  // Frames, bytes of positions and JSON depth a file may ask for (common/limits.h), checked
  // before anything of that size is allocated.
  InputLimits limits;
};

// Reads any supported format (kMocast excluded). The result passes validate().
StatusOr<Animation> read_animation(const std::string& path, const ReadOptions& options = {});

struct WriteOptions {
  bool overwrite = false;  // without it, an existing file or non-empty folder is an error (kExists)
};

// Output format follows the path: "*.pc2" writes a point cache plus "<stem>.obj" for
// connectivity beside it; "*.glb" / "*.gltf" a glTF with one morph target per frame and a
// weights animation; "*.mdd" an MDD point cache; "*.usda" a USD layer with points
// timeSamples; anything else is a folder of OBJ frames "frame_0001.obj"...
// A path ending in the extension of a format without a writer (.md2, .md3, .mocast) is
// kUnsupported rather than a folder of that name.
Status write_animation(const Animation& anim, const std::string& path,
                       const WriteOptions& options = {});

Status write_obj_sequence(const Animation& anim, const std::string& folder,
                          const WriteOptions& options = {});
Status write_pc2(const Animation& anim, const std::string& path, const WriteOptions& options = {});
// glTF 2.0 as three.js's MDDLoader lays a cache out: POSITION = frame 0, target k = frame k
// minus frame 0 (float32, so frame k reads back as base + delta within float rounding), a
// LINEAR weights animation keyed at k / frame_rate one-hot on target k, uint32 indices. ".glb"
// writes binary, ".gltf" JSON with the buffer embedded. kLimit beyond a GLB's 4 GiB.
Status write_gltf(const Animation& anim, const std::string& path, const WriteOptions& options = {});
// MDD (common/formats/mdd.h): big-endian frame times and positions, no connectivity.
Status write_mdd(const Animation& anim, const std::string& path, const WriteOptions& options = {});
// USDA (common/formats/usda.h): one Mesh prim, points.timeSamples one per frame.
Status write_usda(const Animation& anim, const std::string& path, const WriteOptions& options = {});

// The whole content of a file. kIo naming the path when it is missing, is not a regular file
// (a folder, a FIFO, a device: reading those could block or never end), or cannot be read.
StatusOr<std::vector<uint8_t>> read_file_bytes(const std::string& path);

}  // namespace mocast
