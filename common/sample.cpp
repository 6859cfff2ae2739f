#include "common/sample.h"

#include <cmath>
#include <numbers>

namespace mocast {
namespace {

constexpr double kPi = std::numbers::pi;

struct Vec3 {
  double x = 0, y = 0, z = 0;
};
Vec3 operator+(Vec3 a, Vec3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }

// Rotation about the x axis (sideways axis: legs swing forward/back in the y-z plane... here
// the creature walks along +z with y up, so leg swing is a rotation about x).
Vec3 rotate_x(Vec3 p, double angle) {
  const double c = std::cos(angle), s = std::sin(angle);
  return {p.x, c * p.y - s * p.z, s * p.y + c * p.z};
}
Vec3 rotate_y(Vec3 p, double angle) {
  const double c = std::cos(angle), s = std::sin(angle);
  return {c * p.x + s * p.z, p.y, -s * p.x + c * p.z};
}

// A part under construction: rest-pose vertices plus a per-vertex parameter (0..1 along the
// part) that its pose function uses to bend it smoothly.
struct Part {
  std::vector<Vec3> rest;
  std::vector<double> along;
  uint32_t first_vertex = 0;
};

// UV ellipsoid centred at the origin with radii (rx, ry, rz); poles on the z axis so that the
// "along" parameter runs from back (0) to front (1).
Part make_ellipsoid(Animation& anim, int segments, int rings, Vec3 radii) {
  Part part;
  part.first_vertex = anim.num_vertices;
  auto add = [&](Vec3 p, double t) { part.rest.push_back(p); part.along.push_back(t); };
  add({0, 0, -radii.z}, 0.0);
  for (int r = 1; r < rings; ++r) {
    const double theta = kPi * r / rings;  // from the back pole
    for (int s = 0; s < segments; ++s) {
      const double phi = 2 * kPi * s / segments;
      add({radii.x * std::sin(theta) * std::cos(phi), radii.y * std::sin(theta) * std::sin(phi),
           -radii.z * std::cos(theta)},
          double(r) / rings);
    }
  }
  add({0, 0, radii.z}, 1.0);
  const uint32_t base = part.first_vertex;
  const uint32_t back = base, front = base + 1 + uint32_t((rings - 1) * segments);
  auto ring_vertex = [&](int r, int s) { return base + 1 + uint32_t((r - 1) * segments + (s % segments)); };
  for (int s = 0; s < segments; ++s) {
    anim.triangles.insert(anim.triangles.end(), {back, ring_vertex(1, s + 1), ring_vertex(1, s)});
  }
  for (int r = 1; r + 1 < rings; ++r) {
    for (int s = 0; s < segments; ++s) {
      const uint32_t a = ring_vertex(r, s), b = ring_vertex(r, s + 1);
      const uint32_t c = ring_vertex(r + 1, s), d = ring_vertex(r + 1, s + 1);
      anim.triangles.insert(anim.triangles.end(), {a, b, d, a, d, c});
    }
  }
  for (int s = 0; s < segments; ++s) {
    anim.triangles.insert(anim.triangles.end(),
                          {front, ring_vertex(rings - 1, s), ring_vertex(rings - 1, s + 1)});
  }
  anim.num_vertices += uint32_t(part.rest.size());
  return part;
}

// Capped tube hanging down the -y axis from the origin, of the given length, radius tapering
// from `radius` to `radius * tip`.
Part make_tube(Animation& anim, int segments, int rings, double length, double radius, double tip) {
  Part part;
  part.first_vertex = anim.num_vertices;
  const uint32_t base = part.first_vertex;
  for (int r = 0; r <= rings; ++r) {
    const double t = double(r) / rings;
    const double rad = radius * (1.0 - (1.0 - tip) * t);
    for (int s = 0; s < segments; ++s) {
      const double phi = 2 * kPi * s / segments;
      part.rest.push_back({rad * std::cos(phi), -length * t, rad * std::sin(phi)});
      part.along.push_back(t);
    }
  }
  part.rest.push_back({0, 0, 0});
  part.along.push_back(0.0);
  part.rest.push_back({0, -length, 0});
  part.along.push_back(1.0);
  const uint32_t top = base + uint32_t((rings + 1) * segments), bottom = top + 1;
  auto v = [&](int r, int s) { return base + uint32_t(r * segments + (s % segments)); };
  for (int r = 0; r < rings; ++r) {
    for (int s = 0; s < segments; ++s) {
      anim.triangles.insert(anim.triangles.end(),
                            {v(r, s), v(r, s + 1), v(r + 1, s + 1), v(r, s), v(r + 1, s + 1), v(r + 1, s)});
    }
  }
  for (int s = 0; s < segments; ++s) {
    anim.triangles.insert(anim.triangles.end(), {top, v(0, s + 1), v(0, s)});
    anim.triangles.insert(anim.triangles.end(), {bottom, v(rings, s), v(rings, s + 1)});
  }
  anim.num_vertices += uint32_t(part.rest.size());
  return part;
}

void store(Animation& anim, uint32_t frame, uint32_t vertex, Vec3 p) {
  float* out = anim.frame(frame) + size_t(vertex) * 3;
  out[0] = float(p.x);
  out[1] = float(p.y);
  out[2] = float(p.z);
}

}  // namespace

Animation make_sample_animation(const SampleOptions& options) {
  Animation anim;
  anim.name = "creature";
  anim.source_format = "sample";
  anim.frame_rate = options.frame_rate;
  const int d = std::max(1, options.detail);

  Part body = make_ellipsoid(anim, 40 * d, 24 * d, {0.45, 0.4, 1.0});
  Part head = make_ellipsoid(anim, 24 * d, 16 * d, {0.28, 0.26, 0.34});
  Part legs[4];
  for (Part& leg : legs) leg = make_tube(anim, 16 * d, 20 * d, 0.9, 0.12, 0.7);
  Part tail = make_tube(anim, 12 * d, 24 * d, 0.8, 0.07, 0.2);

  anim.num_frames = options.walk_frames + options.idle_frames + options.walk_again_frames;
  anim.allocate_positions();

  // Hip positions relative to the body centre, and each leg's phase in the gait (diagonal
  // pairs move together, as in a trot).
  const Vec3 hips[4] = {{-0.3, -0.15, 0.6}, {0.3, -0.15, 0.6}, {-0.3, -0.15, -0.6}, {0.3, -0.15, -0.6}};
  const double leg_phase[4] = {0.0, 0.5, 0.5, 0.0};

  double forward = 0;  // distance walked so far along +z
  for (uint32_t f = 0; f < anim.num_frames; ++f) {
    const bool idle = f >= options.walk_frames && f < options.walk_frames + options.idle_frames;
    const double t = double(f);
    const double gait = 2 * kPi * t / options.gait_period;
    // Walking amplitude eases in and out around the idle section so the motion is continuous.
    const double walk = idle ? 0.0 : 1.0;
    if (!idle) forward += 0.025;
    const double idle_t = idle ? double(f - options.walk_frames) : 0.0;

    const Vec3 centre{0.0, 1.3 + walk * 0.04 * std::cos(2 * gait), forward};
    const double body_roll = walk * 0.05 * std::sin(gait);
    for (size_t i = 0; i < body.rest.size(); ++i) {
      Vec3 p = body.rest[i];
      // Breathing while idle: the belly swells a little.
      const double breathe = 1.0 + (idle ? 0.03 * std::sin(2 * kPi * idle_t / 24.0) : 0.0);
      p = {p.x * breathe, p.y * breathe, p.z};
      p = {std::cos(body_roll) * p.x - std::sin(body_roll) * p.y,
           std::sin(body_roll) * p.x + std::cos(body_roll) * p.y, p.z};
      store(anim, f, body.first_vertex + uint32_t(i), p + centre);
    }

    // Head: nods with the gait while walking, looks left and right while idle.
    const double nod = walk * 0.12 * std::sin(2 * gait) + (idle ? 0.15 * std::sin(2 * kPi * idle_t / 48.0 * 2) : 0);
    const double turn = idle ? 0.7 * std::sin(2 * kPi * idle_t / 48.0) : 0.0;
    const Vec3 neck{0.0, 0.35, 1.05};
    for (size_t i = 0; i < head.rest.size(); ++i) {
      Vec3 p = head.rest[i] + Vec3{0, 0, 0.25};
      p = rotate_y(rotate_x(p, -nod), turn);
      store(anim, f, head.first_vertex + uint32_t(i), p + neck + centre);
    }

    // Legs: swing about the hip, the lower part bends more (a soft knee).
    for (int l = 0; l < 4; ++l) {
      const double swing = walk * 0.45 * std::sin(gait + 2 * kPi * leg_phase[l]);
      const double knee = walk * 0.35 * std::max(0.0, std::sin(gait + 2 * kPi * leg_phase[l] + kPi / 2));
      for (size_t i = 0; i < legs[l].rest.size(); ++i) {
        const double a = legs[l].along[i];
        Vec3 p = legs[l].rest[i];
        // Bend: rotate the lower half progressively about the knee height.
        const double knee_height = -0.45;
        if (p.y < knee_height) {
          Vec3 local{p.x, p.y - knee_height, p.z};
          local = rotate_x(local, -knee * (a - 0.5) * 2.0);
          p = local + Vec3{0, knee_height, 0};
        }
        p = rotate_x(p, swing);
        store(anim, f, legs[l].first_vertex + uint32_t(i), p + hips[l] + centre);
      }
    }

    // Tail: a travelling wave from the root to the tip; it wags fast while idle.
    const double wag_rate = idle ? 2 * kPi * idle_t / 12.0 : gait;
    const double wag = idle ? 0.6 : 0.25;
    for (size_t i = 0; i < tail.rest.size(); ++i) {
      const double a = tail.along[i];
      Vec3 p = tail.rest[i];
      // Point the tail backwards and up, then wave it sideways along its length.
      p = rotate_x(p, -2.2);
      p = rotate_y(p, wag * a * std::sin(wag_rate - 2.0 * a));
      store(anim, f, tail.first_vertex + uint32_t(i), p + Vec3{0, 0.15, -0.95} + centre);
    }
  }
  return anim;
}

}  // namespace mocast
