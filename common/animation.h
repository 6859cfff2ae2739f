// Animation: a mesh animation sequence with fixed connectivity.
//
// N vertices, F frames of positions stored contiguously and frame-major
// (positions[(f * N + v) * 3 + axis]), one triangle list shared by every frame.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "common/status.h"

namespace mocast {

struct Animation {
  std::string name;           // human-readable, e.g. "pcow"; also the default catalog name
  std::string source_format;  // "obj-sequence", "md2", "md3", "gltf", "pc2", "sample", "mocast"
  float frame_rate = 30.0f;   // frames per second
  uint32_t num_vertices = 0;
  uint32_t num_frames = 0;
  std::vector<float> positions;     // num_frames * num_vertices * 3
  std::vector<uint32_t> triangles;  // 3 indices per triangle, 0-based

  size_t num_triangles() const { return triangles.size() / 3; }
  float* frame(uint32_t f) { return positions.data() + size_t(f) * num_vertices * 3; }
  const float* frame(uint32_t f) const { return positions.data() + size_t(f) * num_vertices * 3; }
  const float* vertex(uint32_t f, uint32_t v) const { return frame(f) + size_t(v) * 3; }
  // Allocates positions for the current num_vertices and num_frames (zero-filled).
  void allocate_positions() { positions.assign(size_t(num_frames) * num_vertices * 3, 0.0f); }
};

struct BoundingBox {
  std::array<double, 3> min{0, 0, 0};
  std::array<double, 3> max{0, 0, 0};
  double diagonal() const;
};

// Bounding box over all frames. Empty animation gives a zero box.
BoundingBox bounding_box(const Animation& anim);

// What the validator found. Errors make the animation unusable; warnings are reported only.
struct ValidationReport {
  std::vector<std::string> errors;
  std::vector<std::string> warnings;
  size_t degenerate_triangles = 0;  // two or three equal indices
  size_t duplicate_triangles = 0;   // same vertex set as an earlier triangle
  size_t unreferenced_vertices = 0;
  bool ok() const { return errors.empty(); }
};

// Checks: counts consistent with the arrays, indices in range, finite positions, at least one
// frame and one vertex; reports degenerate and duplicate triangles and unused vertices.
ValidationReport validate(const Animation& anim);

// validate() folded into a Status: kInvalid with the first errors, ok otherwise.
Status validate_status(const Animation& anim);

}  // namespace mocast
