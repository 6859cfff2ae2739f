// USD ASCII (.usda) animated meshes, for Pixar's USD tools, Blender, Houdini and Omniverse.
//
// One layer, one Mesh prim named after the animation (characters outside [A-Za-z0-9_] become
// '_', a leading digit gets a '_' before it): faceVertexCounts (all 3), faceVertexIndices,
// and points.timeSamples with one sample per frame at time codes 0..F-1, timeCodesPerSecond =
// the frame rate. Every float is printed with 9 significant digits, so reading the text back
// gives the same float32 values. No up axis is claimed (the source data has none).
//
// Internal to common/: callers use common/io.h (write_usda is declared there).
#pragma once

#include <string>

namespace mocast::formats {

// The prim name used for an animation named `name` (rule above; "mesh" when empty).
std::string usd_prim_name(const std::string& name);

}  // namespace mocast::formats
