// MockRenderer: a Renderer that records what it was asked to do, for tests of the refinement
// logic without a window or GPU (polyscope's mock backend, STYLE.md).
#pragma once

#include <cassert>
#include <cstdint>
#include <vector>

#include "client/viewer/renderer.h"

namespace mocast::viewer {

class MockRenderer : public Renderer {
 public:
  void set_mesh(uint32_t num_vertices, uint32_t num_frames, const std::vector<uint32_t>& tris) override {
    ++mesh_sets;
    vertices = num_vertices;
    triangles = tris;
    positions.assign(num_frames, {});
    normals.assign(num_frames, {});
    uploads_per_frame.assign(num_frames, 0);
    color_sets = 0;
  }
  void upload_frame(uint32_t frame, const float* p, const float* n) override {
    assert(frame < positions.size());
    positions[frame].assign(p, p + size_t(vertices) * 3);
    normals[frame].assign(n, n + size_t(vertices) * 3);
    ++uploads_per_frame[frame];
    ++uploads;
  }
  void set_color_sets(uint32_t count, const std::vector<float>& rgb) override {
    assert(rgb.size() == size_t(count) * vertices * 3);
    color_sets = count;
    colors = rgb;
    ++color_updates;
  }
  void draw(const DrawParams& params) override {
    // Drawing a slot that never got data would show garbage on a GPU: record it as an error.
    if (params.frame >= positions.size() || positions[params.frame].empty()) ++bad_draws;
    drawn_frames.push_back(params.frame);
    last_params = params;
  }

  uint32_t vertices = 0;
  std::vector<uint32_t> triangles;
  std::vector<std::vector<float>> positions, normals;  // per slot, as last uploaded
  std::vector<uint32_t> uploads_per_frame;
  std::vector<uint32_t> drawn_frames;
  std::vector<float> colors;
  uint32_t color_sets = 0;
  uint64_t uploads = 0, mesh_sets = 0, color_updates = 0, bad_draws = 0;
  DrawParams last_params;
};

}  // namespace mocast::viewer
