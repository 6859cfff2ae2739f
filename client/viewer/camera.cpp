#include "client/viewer/camera.h"

#include <algorithm>
#include <cmath>

#include <glm/gtc/matrix_transform.hpp>

namespace mocast::viewer {

void OrbitCamera::frame_box(const BoundingBox& box) {
  offset = glm::vec3(0.0f);
  anchor = glm::vec3(float(box.min[0] + box.max[0]) * 0.5f, float(box.min[1] + box.max[1]) * 0.5f,
                     float(box.min[2] + box.max[2]) * 0.5f);
  scale = float(box.diagonal());
  if (!(scale > 0) || !std::isfinite(scale)) scale = 1.0f;
  // The bounding sphere (radius diagonal/2) fits the vertical field of view with some margin.
  distance = 0.5f * scale / std::sin(0.5f * fov_y) * 1.05f;
  yaw = 0.6f;
  pitch = 0.35f;
}

void OrbitCamera::orbit(double dx, double dy) {
  yaw -= float(dx) * 0.008f;
  pitch += float(dy) * 0.008f;
  pitch = std::clamp(pitch, -1.55f, 1.55f);  // never through the pole: the up vector would flip
}

void OrbitCamera::pan(double dx, double dy, int height) {
  // One pixel moves the target by the size of a pixel at the target's depth, so the point
  // under the cursor follows it.
  const float pixel = 2.0f * distance * std::tan(0.5f * fov_y) / float(std::max(1, height));
  const glm::mat4 v = view();
  const glm::vec3 right(v[0][0], v[1][0], v[2][0]);
  const glm::vec3 up(v[0][1], v[1][1], v[2][1]);
  offset += (-float(dx) * right + float(dy) * up) * pixel;
}

void OrbitCamera::zoom(double steps) {
  distance *= std::pow(0.88f, float(steps));
  distance = std::clamp(distance, 0.01f * scale, 50.0f * scale);
}

glm::vec3 OrbitCamera::eye() const {
  const glm::vec3 dir(std::cos(pitch) * std::sin(yaw), std::sin(pitch), std::cos(pitch) * std::cos(yaw));
  return target() + distance * dir;
}

glm::mat4 OrbitCamera::view() const { return glm::lookAt(eye(), target(), glm::vec3(0, 1, 0)); }

glm::mat4 OrbitCamera::projection(double aspect) const {
  const float near_plane = std::max(1e-4f * scale, distance - scale * 2.0f);
  const float far_plane = distance + scale * 2.0f;
  return glm::perspective(fov_y, float(std::max(aspect, 1e-3)), near_plane, far_plane);
}

}  // namespace mocast::viewer
