// PC2 point caches (3ds Max / Blender "POINTCACHE2").
//
// Layout, little-endian: char[12] "POINTCACHE2\0", int32 version (1), int32 numPoints,
// float startFrame, float sampleRate, int32 numSamples, then numSamples * numPoints float xyz.
// A point cache has positions only: the triangles come from an OBJ with the same vertex count
// (ReadOptions::connectivity_obj, else "<stem>.obj" beside the .pc2), and its positions are
// not used. startFrame and sampleRate are in the exporter's frame units, not seconds, so they
// do not give a frame rate: ReadOptions::default_frame_rate is used. The writer stores
// startFrame 0 and sampleRate 1 (one sample per frame), as Blender does.
//
// Internal to common/: callers use common/io.h (write_pc2 is declared there).
#pragma once

#include <string>

#include "common/animation.h"
#include "common/io.h"
#include "common/status.h"

namespace mocast::formats {

// "a/b/walk.obj" for "a/b/walk.pc2": the default connectivity file of a point cache.
std::string pc2_connectivity_path(const std::string& pc2_path);

// Reads a point cache and its connectivity OBJ. kTruncated when the file is shorter than the
// header says, kParse for a bad magic or a size that does not match the header, kVersion for
// a version other than 1, kIo when the OBJ is missing, kInvalid when its vertex count differs.
StatusOr<Animation> read_pc2(const std::string& path, const ReadOptions& options);

}  // namespace mocast::formats
