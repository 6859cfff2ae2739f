#include "common/metrics.h"

#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <vector>

namespace mocast {

double kg_error(const float* original, const float* decoded, uint32_t num_vertices,
                uint32_t num_frames) {
  double error_sq = 0, spread_sq = 0;
  for (uint32_t f = 0; f < num_frames; ++f) {
    const float* a = original + size_t(f) * num_vertices * 3;
    const float* b = decoded + size_t(f) * num_vertices * 3;
    std::array<double, 3> centroid{0, 0, 0};
    for (uint32_t v = 0; v < num_vertices; ++v) {
      for (int k = 0; k < 3; ++k) centroid[k] += a[3 * v + k];
    }
    for (double& c : centroid) c /= std::max<uint32_t>(num_vertices, 1);
    for (uint32_t v = 0; v < num_vertices; ++v) {
      for (int k = 0; k < 3; ++k) {
        const double d = double(a[3 * v + k]) - double(b[3 * v + k]);
        const double s = double(a[3 * v + k]) - centroid[k];
        error_sq += d * d;
        spread_sq += s * s;
      }
    }
  }
  if (spread_sq <= 0) return error_sq > 0 ? 100.0 : 0.0;
  return 100.0 * std::sqrt(error_sq / spread_sq);
}

double kg_error(const Animation& original, const Animation& decoded) {
  assert(original.positions.size() == decoded.positions.size());
  return kg_error(original.positions.data(), decoded.positions.data(), original.num_vertices,
                  original.num_frames);
}

namespace {

double distance(const float* a, const float* b) {
  const double dx = double(a[0]) - b[0], dy = double(a[1]) - b[1], dz = double(a[2]) - b[2];
  return std::sqrt(dx * dx + dy * dy + dz * dz);
}

// Unique undirected edges of the triangle list, as (low, high) pairs.
std::vector<std::array<uint32_t, 2>> unique_edges(const Animation& anim) {
  std::vector<std::array<uint32_t, 2>> edges;
  edges.reserve(anim.triangles.size());
  for (size_t t = 0; t + 2 < anim.triangles.size(); t += 3) {
    for (int k = 0; k < 3; ++k) {
      uint32_t a = anim.triangles[t + k], b = anim.triangles[t + (k + 1) % 3];
      if (a == b) continue;
      if (a > b) std::swap(a, b);
      edges.push_back({a, b});
    }
  }
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  return edges;
}

double sted_spatial(const Animation& original, const Animation& decoded) {
  const auto edges = unique_edges(original);
  if (edges.empty()) return 0;
  const uint32_t n = original.num_vertices;
  // Per vertex, weighted sums of d and d^2 over incident edges (weight = original length).
  std::vector<double> weight(n), sum_d(n), sum_d2(n);
  double total = 0;
  size_t counted = 0;
  for (uint32_t f = 0; f < original.num_frames; ++f) {
    std::fill(weight.begin(), weight.end(), 0.0);
    std::fill(sum_d.begin(), sum_d.end(), 0.0);
    std::fill(sum_d2.begin(), sum_d2.end(), 0.0);
    for (const auto& e : edges) {
      const double length = distance(original.vertex(f, e[0]), original.vertex(f, e[1]));
      if (length <= 0) continue;  // a collapsed edge has no relative deviation
      const double d = (distance(decoded.vertex(f, e[0]), decoded.vertex(f, e[1])) - length) / length;
      for (uint32_t v : e) {
        weight[v] += length;
        sum_d[v] += length * d;
        sum_d2[v] += length * d * d;
      }
    }
    for (uint32_t v = 0; v < n; ++v) {
      if (weight[v] <= 0) continue;
      const double mean = sum_d[v] / weight[v];
      total += std::sqrt(std::max(0.0, sum_d2[v] / weight[v] - mean * mean));
      ++counted;
    }
  }
  return counted ? total / double(counted) : 0;
}

double sted_temporal(const Animation& original, const Animation& decoded, double dt) {
  if (original.num_frames < 2 || dt <= 0) return 0;
  double total = 0;
  size_t counted = 0;
  for (uint32_t f = 0; f + 1 < original.num_frames; ++f) {
    for (uint32_t v = 0; v < original.num_vertices; ++v) {
      const double a = distance(original.vertex(f, v), original.vertex(f + 1, v));
      const double b = distance(decoded.vertex(f, v), decoded.vertex(f + 1, v));
      const double length = std::sqrt(a * a + dt * dt);
      const double length_decoded = std::sqrt(b * b + dt * dt);
      total += std::abs(length_decoded - length) / length;
      ++counted;
    }
  }
  return counted ? total / double(counted) : 0;
}

}  // namespace

StatusOr<ErrorMeasures> compare_animations(const Animation& original, const Animation& decoded,
                                           const StedParams& sted) {
  if (original.num_vertices != decoded.num_vertices || original.num_frames != decoded.num_frames ||
      original.positions.size() != decoded.positions.size()) {
    return make_error(ErrorCode::kInvalid,
                      "animations differ in shape: original has " +
                          std::to_string(original.num_vertices) + " vertices x " +
                          std::to_string(original.num_frames) + " frames, decoded has " +
                          std::to_string(decoded.num_vertices) + " x " +
                          std::to_string(decoded.num_frames));
  }
  ErrorMeasures m;
  m.kg_error = kg_error(original, decoded);
  const double diagonal = bounding_box(original).diagonal();
  double sum_sq = 0, max_error = 0;
  const size_t count = size_t(original.num_vertices) * original.num_frames;
  for (size_t i = 0; i < count; ++i) {
    const double e = distance(&original.positions[3 * i], &decoded.positions[3 * i]);
    sum_sq += e * e;
    max_error = std::max(max_error, e);
  }
  if (diagonal > 0 && count > 0) {
    m.rms_error = std::sqrt(sum_sq / double(count)) / diagonal;
    m.max_error = max_error / diagonal;
  }
  m.sted_spatial = sted_spatial(original, decoded);
  m.sted_temporal = sted_temporal(original, decoded, sted.time_step_fraction * diagonal);
  m.sted = std::sqrt(m.sted_spatial * m.sted_spatial +
                     sted.temporal_weight * sted.temporal_weight * m.sted_temporal * m.sted_temporal);
  return m;
}

}  // namespace mocast
