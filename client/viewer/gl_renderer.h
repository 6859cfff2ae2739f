// GlRenderer: the Renderer on OpenGL 3.3 core. One VAO; positions and normals of every frame
// in two buffers (frame-major, so slot f starts at f * N vertices), colour sets in a third,
// triangles in an index buffer. Drawing slot f only re-points the attribute offsets.
//
// Needs a current GL 3.3 core context with gl::load() done; every call on that context's
// thread.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "client/viewer/renderer.h"
#include "common/status.h"

namespace mocast::viewer {

class GlRenderer : public Renderer {
 public:
  // Compiles the shaders; kUnsupported with the driver's log when they do not build.
  static StatusOr<std::unique_ptr<GlRenderer>> create();
  ~GlRenderer() override;

  void set_mesh(uint32_t num_vertices, uint32_t num_frames, const std::vector<uint32_t>& triangles) override;
  void upload_frame(uint32_t frame, const float* positions, const float* normals) override;
  void set_color_sets(uint32_t count, const std::vector<float>& rgb) override;
  void draw(const DrawParams& params) override;

  // Clears the framebuffer to the background (also without a mesh).
  void clear(int width, int height);
  // The framebuffer's pixels, top row first, RGB8 (glReadPixels rows are bottom-up).
  std::vector<uint8_t> read_pixels(int width, int height) const;

 private:
  GlRenderer() = default;
  unsigned program_ = 0, vao_ = 0;
  unsigned positions_ = 0, normals_ = 0, colors_ = 0, indices_ = 0;
  int u_view_ = -1, u_projection_ = -1, u_light_ = -1;
  uint32_t vertices_ = 0, frames_ = 0, color_sets_ = 0;
  size_t index_count_ = 0;
};

}  // namespace mocast::viewer
