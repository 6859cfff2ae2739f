// MDD point caches (LightWave's format, read by Blender's Mesh Cache modifier and three.js's
// MDDLoader).
//
// Layout, big-endian: int32 numFrames, int32 numPoints, numFrames float frame times (seconds),
// then numFrames * numPoints float xyz, frame-major. Positions only: the mesh the cache
// deforms comes from elsewhere (e.g. the .obj that `mocast convert x y.obj/` writes, or the
// GLB). The writer stores frame k at time k / frame_rate and no rest frame, as MDDLoader reads.
//
// Internal to common/: callers use common/io.h (write_mdd is declared there).
#pragma once

#include <cstdint>

namespace mocast::formats {

constexpr uint32_t kMddHeaderSize = 8;

}  // namespace mocast::formats
