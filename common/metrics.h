// Distortion and rate measures of the field (ALGORITHM.md §8).
#pragma once

#include <cstdint>

#include "common/animation.h"
#include "common/status.h"

namespace mocast {

struct ErrorMeasures {
  // Karni-Gotsman error in its consensus form, a percentage:
  // 100 * ||B - B'||_F / ||B - E(B)||_F, E(B) each frame's per-coordinate centroid.
  double kg_error = 0;
  // Per-vertex Euclidean error over all frames, as fractions of the original's bounding-box
  // diagonal: root mean square and maximum.
  double rms_error = 0;
  double max_error = 0;
  // STED (Vasa & Skala 2011), spatial part, temporal part and the combination
  // sqrt(sted_spatial^2 + c^2 * sted_temporal^2); see StedParams.
  double sted = 0;
  double sted_spatial = 0;
  double sted_temporal = 0;
};

// STED parameters. Our documented form (metrics.cpp has the derivation):
// - spatial: relative edge-length deviation d(e) = (|e'| - |e|) / |e| of every mesh edge in
//   every frame; per vertex the edge-length-weighted standard deviation of d over the edges
//   incident on it (the 1-ring neighbourhood); averaged over vertices and frames.
// - temporal: for each vertex and consecutive frames a space-time edge of length
//   sqrt(|p(f+1) - p(f)|^2 + dt^2); its relative length deviation, absolute value, averaged.
//   dt = time_step_fraction * bounding-box diagonal (a unit-less time scale).
struct StedParams {
  double time_step_fraction = 0.01;
  double temporal_weight = 0.5;  // c
};

// Compares a decoded animation to its original. Both must have the same vertex count, frame
// count and (for STED) connectivity of the original is used. kInvalid when shapes differ.
StatusOr<ErrorMeasures> compare_animations(const Animation& original, const Animation& decoded,
                                           const StedParams& sted = {});

// Just the KG error (percent); the shapes must match (asserted).
double kg_error(const Animation& original, const Animation& decoded);
// KG error over raw frame-major position arrays of N vertices and F frames.
double kg_error(const float* original, const float* decoded, uint32_t num_vertices,
                uint32_t num_frames);

// Bits per vertex per frame of an encoding of `total_bytes` (all side information included).
inline double bits_per_vertex_frame(uint64_t total_bytes, uint32_t num_vertices,
                                    uint32_t num_frames) {
  if (num_vertices == 0 || num_frames == 0) return 0;
  return double(total_bytes) * 8.0 / (double(num_vertices) * double(num_frames));
}

}  // namespace mocast
