// An orbit camera: yaw and pitch about a target point, a distance, a vertical field of view.
// Pure math on GLM, so the mouse mapping is testable without a window.
#pragma once

#include <glm/glm.hpp>

#include "common/animation.h"

namespace mocast::viewer {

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
};

}  // namespace mocast::viewer
