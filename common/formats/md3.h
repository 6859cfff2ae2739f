// Quake III MD3 models ("IDP3", version 15).
//
// An MD3 holds surfaces, each a fixed-connectivity mesh with int16 x/y/z per vertex per frame
// in 1/64 units (positions are xyz / 64, in the model's own z-up axes); every surface shares
// the header's frame timeline. Normals, tags, shaders and texture coordinates are ignored.
// Quake III has no fixed model frame rate (animation.cfg gives one per action, mostly 15 to
// 20 fps): 15 fps is used.
//
// Internal to common/: callers use common/io.h.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/animation.h"
#include "common/io.h"
#include "common/status.h"

namespace mocast::formats {

// Frame rate given to MD3 animations (the usual rate of Quake III player actions).
constexpr float kMd3FrameRate = 15.0f;

// One surface as listed in the file.
struct Md3SurfaceInfo {
  std::string name;
  uint32_t num_vertices = 0;
  uint32_t num_triangles = 0;
};

// Names and counts of the surfaces, in file order, with the same checks as read_md3().
StatusOr<std::vector<Md3SurfaceInfo>> list_md3_surfaces(const std::string& path);

// Reads all frames. options.md3_surface = -1 merges every surface into one animation (the
// vertices of surface s follow those of surface s-1 and its indices are offset to match);
// k >= 0 takes surface k only (kUsage when there is no surface k). Every count and offset is
// checked against the file size first: kTruncated for a section past the end of the file,
// kParse for a bad magic or negative field, kVersion for a version other than 15, kInvalid for
// an index out of range or a surface whose frame count differs from the header's. Messages
// name the surface, the field and its offset.
StatusOr<Animation> read_md3(const std::string& path, const ReadOptions& options);

}  // namespace mocast::formats
