// glTF 2.0 (.gltf and .glb) morph-target animations, baked to per-frame positions.
//
// The mesh is the first primitive (in mesh, then primitive order) that has POSITION morph
// targets; its triangles come from the primitive's indices, or are implicit (0 1 2, 3 4 5...)
// without them; only mode TRIANGLES is read. Positions stay in mesh space: node transforms,
// skins and other primitives are ignored, since the sequence is meant for compression of the
// deformation itself.
//
// The animation ReadOptions::gltf_animation must have a "weights" channel on a node using that
// mesh (else kUnsupported "no morph-target weights animation"); LINEAR and STEP samplers are
// baked, CUBICSPLINE is kUnsupported. Baking rule, with d the time of the last key and r the
// frame rate:
//   frames = floor(d * r + 1e-4) + 1, frame i at time i / r (so the time range [0, d] is
//   covered and d itself is a frame when d * r is an integer, up to rounding);
//   weights are clamped to the first/last key outside the keys, and a frame time within
//   1e-5 s of a key takes that key's weights exactly, so that at key times position =
//   base + sum_k w_k * target_k holds bit for bit (accumulated in float, in target order,
//   skipping zero weights).
//
// Internal to common/: callers use common/io.h.
#pragma once

#include <cstdint>
#include <string>

#include "common/animation.h"
#include "common/io.h"
#include "common/status.h"

namespace mocast::formats {

// Frames baked for a weights animation whose last key is at `duration` seconds (rule above).
uint32_t gltf_baked_frame_count(double duration, double frame_rate);

// Reads and bakes a glTF morph animation at options.gltf_frame_rate (kUsage unless positive).
// A GLB's header and chunk table are checked against the file size (kTruncated) before the
// JSON is parsed (kParse on errors), and every accessor read is checked against its buffer
// view and buffer (kTruncated / kInvalid naming the accessor).
StatusOr<Animation> read_gltf(const std::string& path, const ReadOptions& options);

}  // namespace mocast::formats
