// Quake II MD2 models ("IDP2", version 8).
//
// Every frame stores its own uint8 x/y/z per vertex with a per-frame scale and translate;
// positions are dequantised as scale * byte + translate, in the model's own (z-up) axes.
// Triangles index the per-frame vertex array directly, so the vertex count is the header's
// num_vertices; the separate texture-coordinate indices are ignored.
// Quake II animated models at 10 frames per second, so that is the frame rate given.
//
// Internal to common/: callers use common/io.h.
#pragma once

#include <string>

#include "common/animation.h"
#include "common/io.h"
#include "common/status.h"

namespace mocast::formats {

// Frame rate of Quake II model animation (its server ran at 10 Hz).
constexpr float kMd2FrameRate = 10.0f;

// Reads every frame of an MD2 file. Every count and offset of the header is checked against
// the file size before anything is read or allocated: kTruncated when a section ends past the
// end of the file, kParse for a bad magic or negative field, kVersion for a version other than
// 8, kInvalid for a triangle index out of range. Messages name the field and its offset.
StatusOr<Animation> read_md2(const std::string& path, const ReadOptions& options);

}  // namespace mocast::formats
