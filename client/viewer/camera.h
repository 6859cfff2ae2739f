// An orbit camera: yaw and pitch about a target point, a distance, a vertical field of view,
// and which world axis is drawn upwards. Pure math on GLM, so the mouse mapping is testable
// without a window.
#pragma once

#include <glm/glm.hpp>

#include "common/animation.h"

namespace mocast::viewer {

// The world axis (0 = x, 1 = y, 2 = z) a mesh stands along, from the positions of one frame
// (num_vertices x 3 floats). Y, the convention of OBJ, glTF and most tools, unless the mesh is
// mirror-symmetric across Y, i.e. Y is its left-right axis, as in the Z-up models of Quake's
// MD2 and MD3: then Z. The symmetry test: of the two axes other than the longest extent (a
// creature is never widest from left to right), the one across whose centroid plane the
// vertices' occupancy of a 24-cell grid best overlaps its mirror image, if that overlap
// (intersection over union) is at least 0.3. Real data: every OBJ and glTF file of the shared
// data gives Y, the MD2 files and MD3 head and legs Z; the MD3 torso alone has no mirror plane
// in its first frame and stays Y (mocast-view --up z).
int up_axis_of_mesh(const float* positions, uint32_t num_vertices);

class OrbitCamera {
 public:
  // Looks at the centre of `box` from a distance that fits its diagonal in the view, from a
  // fixed three-quarter angle (so screenshots of the same file are reproducible). Resets pan.
  void frame_box(const BoundingBox& box);
  // Mouse drag in pixels of a viewport `height` pixels high.
  void orbit(double dx, double dy);
  void pan(double dx, double dy, int height);
  // Scroll steps; positive zooms in.
  void zoom(double steps);

  glm::mat4 view() const;
  glm::mat4 projection(double aspect) const;
  glm::vec3 eye() const;
  // The point looked at: the anchor (the framed centre, or a followed point) plus the pan.
  glm::vec3 target() const { return anchor + offset; }

  glm::vec3 anchor{0.0f};
  glm::vec3 offset{0.0f};
  float distance = 3.0f;
  float yaw = 0.6f;     // radians about the up axis
  float pitch = 0.35f;  // radians above the horizon, kept inside (-pi/2, pi/2)
  float fov_y = 0.8f;   // radians
  float scale = 1.0f;   // the framed diagonal: bounds zoom and the clip planes
  int up_axis = 1;      // the world axis drawn upwards (0 x, 1 y, 2 z); yaw turns about it

 private:
  // A direction of the camera's own frame (y up) in world coordinates.
  glm::vec3 to_world(const glm::vec3& local) const;
};

}  // namespace mocast::viewer
