// The renderer interface of the viewer: what the refinement logic (ViewerApp) needs from a
// GPU, and no more, so that the logic runs against MockRenderer in tests without a window.
//
// Model: the whole animation lives on the renderer side, one position and one normal buffer
// slot per frame, so playback only changes which slot is drawn, and a refinement chunk costs
// the upload of the frames it changed. Colours come in sets of one RGB per vertex (one set
// per cluster, because segments differ between clusters).
#pragma once

#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

namespace mocast::viewer {

struct DrawParams {
  glm::mat4 view{1.0f};
  glm::mat4 projection{1.0f};
  uint32_t frame = 0;
  int color_set = -1;  // -1: one uniform surface colour
  int viewport_width = 1, viewport_height = 1;
};

class Renderer {
 public:
  virtual ~Renderer() = default;
  // Replaces the mesh: `num_frames` empty frame slots of `num_vertices` vertices and the
  // triangle list (indices < num_vertices). Drops frames and colour sets.
  virtual void set_mesh(uint32_t num_vertices, uint32_t num_frames, const std::vector<uint32_t>& triangles) = 0;
  // Fills slot `frame` (< num_frames) with N * 3 positions and N * 3 unit normals.
  virtual void upload_frame(uint32_t frame, const float* positions, const float* normals) = 0;
  // Replaces the colour sets: `count` sets of N * 3 floats in [0, 1], set-major.
  virtual void set_color_sets(uint32_t count, const std::vector<float>& rgb) = 0;
  // Clears the target and draws slot params.frame (which must have been uploaded).
  virtual void draw(const DrawParams& params) = 0;
};

}  // namespace mocast::viewer
