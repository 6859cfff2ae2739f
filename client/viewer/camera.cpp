#include "client/viewer/camera.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include <glm/gtc/matrix_transform.hpp>

namespace mocast::viewer {

int up_axis_of_mesh(const float* positions, uint32_t num_vertices) {
  constexpr int kY = 1, kZ = 2;
  if (num_vertices < 2) return kY;
  std::array<double, 3> lo{}, hi{}, mean{};
  lo.fill(INFINITY);
  hi.fill(-INFINITY);
  for (uint32_t v = 0; v < num_vertices; ++v)
    for (int a = 0; a < 3; ++a) {
      const double x = positions[size_t(v) * 3 + size_t(a)];
      lo[a] = std::min(lo[a], x);
      hi[a] = std::max(hi[a], x);
      mean[a] += x / num_vertices;
    }
  int longest = 0;
  for (int a = 1; a < 3; ++a)
    if (hi[a] - lo[a] > hi[longest] - lo[longest]) longest = a;
  constexpr int kCells = 24;  // along the longest extent: coarse enough to forgive a pose
  const double cell = (hi[longest] - lo[longest]) / kCells;
  if (!(cell > 0) || !std::isfinite(cell)) return kY;
  std::array<int, 3> dims{};
  for (int a = 0; a < 3; ++a) dims[a] = int((hi[a] - lo[a]) / cell) + 1;
  auto index = [&](const std::array<double, 3>& p) -> long {
    long i = 0;
    for (int a = 0; a < 3; ++a) {
      const double c = std::floor((p[a] - lo[a]) / cell);
      if (c < 0 || c >= dims[a]) return -1;  // a mirrored vertex beyond the box
      i = i * dims[a] + long(c);
    }
    return i;
  };
  const size_t cells = size_t(dims[0]) * size_t(dims[1]) * size_t(dims[2]);
  std::vector<uint8_t> occupied(cells, 0);
  for (uint32_t v = 0; v < num_vertices; ++v) {
    const float* p = positions + size_t(v) * 3;
    occupied[size_t(index({p[0], p[1], p[2]}))] = 1;
  }
  const size_t count = size_t(std::count(occupied.begin(), occupied.end(), uint8_t(1)));
  int symmetric = -1;
  double best = -1;
  for (int a = 0; a < 3; ++a) {
    if (a == longest) continue;
    std::vector<uint8_t> mirrored(cells, 0);
    size_t outside = 0;
    for (uint32_t v = 0; v < num_vertices; ++v) {
      const float* p = positions + size_t(v) * 3;
      std::array<double, 3> m{p[0], p[1], p[2]};
      m[a] = 2 * mean[a] - m[a];
      const long i = index(m);
      if (i < 0) {
        ++outside;
      } else {
        mirrored[size_t(i)] = 1;
      }
    }
    size_t both = 0, mirror_count = 0;
    for (size_t c = 0; c < cells; ++c) {
      both += occupied[c] & mirrored[c];
      mirror_count += mirrored[c];
    }
    // Intersection over union of the two occupancies (outside cells count once each).
    const double overlap = double(both) / double(count + mirror_count + outside - both);
    if (overlap > best) {
      best = overlap;
      symmetric = a;
    }
  }
  // A weak overlap is no mirror plane at all (a posed torso on its own): keep the convention.
  constexpr double kMinOverlap = 0.3;
  return symmetric == kY && best >= kMinOverlap ? kZ : kY;
}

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

glm::vec3 OrbitCamera::to_world(const glm::vec3& local) const {
  // Right-handed rotations taking the camera frame's y onto the up axis.
  if (up_axis == 2) return {local.x, -local.z, local.y};  // -90 degrees about x
  if (up_axis == 0) return {local.y, -local.x, local.z};  // -90 degrees about z
  return local;
}

glm::vec3 OrbitCamera::eye() const {
  const glm::vec3 dir(std::cos(pitch) * std::sin(yaw), std::sin(pitch), std::cos(pitch) * std::cos(yaw));
  return target() + distance * to_world(dir);
}

glm::mat4 OrbitCamera::view() const { return glm::lookAt(eye(), target(), to_world(glm::vec3(0, 1, 0))); }

glm::mat4 OrbitCamera::projection(double aspect) const {
  const float near_plane = std::max(1e-4f * scale, distance - scale * 2.0f);
  const float far_plane = distance + scale * 2.0f;
  return glm::perspective(fov_y, float(std::max(aspect, 1e-3)), near_plane, far_plane);
}

}  // namespace mocast::viewer
