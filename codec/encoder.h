// Encoder of a mesh animation into a .mocast stream (codec/FORMAT.md): analysis, connectivity
// coding, per-segment GFT, quantisation, SPIHT embedded stream cut into a base packet and
// refinement chunks, with the rate-distortion table measured by decoding what it wrote.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "codec/analysis.h"
#include "common/animation.h"
#include "common/status.h"

namespace mocast {

struct EncodeOptions {
  // analysis.clusters 0 (the default): one cluster (the frame clustering only when asked for:
  // per-group temporal bases code a whole sequence best). analysis.segments 0 (the default):
  // chosen by rate-distortion: the encoder codes every S of segment_candidates at equal quality
  // (same target KG, same budget, or same step) and keeps the smallest file (the lowest KG for
  // a target rate). EncodeReport lists the tries.
  AnalysisOptions analysis;
  // Quantisation step of the trajectory model's factors. 0: step_fraction * bounding-box diagonal,
  // unless a target below asks for another.
  double step = 0;
  double step_fraction = 0.0005;
  // Choose the step so that the complete stream has at most this KG error (percent) ...
  double target_kg = 0;
  // ... or at most this many bits per vertex per frame (whole file). At most one target.
  double target_bpvf = 0;
  // The base chunk ends once this fraction of the non-zero quantised coefficients is
  // significant; refinement chunks each add chunk_fraction more (the last takes the rest).
  double base_fraction = 0.02;
  double chunk_fraction = 0.20;
  // When non-zero, refinement chunks are cut by size instead (bytes of SPIHT bits).
  uint64_t chunk_bytes = 0;
  // Store the permutation back to the input's vertex order (VORD); without it the decoded
  // vertices come in the connectivity coder's order.
  bool store_vertex_order = true;
  int threads = 0;
  // Called with a stage name and its progress in [0, 1].
  std::function<void(const std::string& stage, double fraction)> progress;
};

struct EncodeReport {
  uint64_t bytes = 0;
  double bpvf = 0;
  double kg_error = 0;  // of the complete stream, percent
  double step = 0;
  uint32_t clusters = 0;
  uint32_t segments = 0;  // coded segments over all clusters
  uint32_t chunks = 0;
  uint64_t base_bytes = 0;
  uint64_t connectivity_bytes = 0;
  uint64_t maps_bytes = 0;
  uint64_t vertex_order_bytes = 0;
  double connectivity_bits_per_triangle = 0;
  // S given to k-means per cluster (before the connectivity and size rules), as chosen.
  uint32_t kmeans_segments = 0;
  // Every (K, S) the automatic choice coded, in the order tried, and the one kept. With K and
  // S both given there is one.
  struct Candidate {
    uint32_t clusters = 0;         // K after dropping empty clusters
    uint32_t kmeans_segments = 0;  // S
    uint32_t segments = 0;         // coded segments over all clusters
    double step = 0;
    uint64_t draft_bytes = 0;  // file size before the rate-distortion table is filled in
    double kg_error = 0;       // of the complete stream as quantise() estimates it, percent
    double seconds = 0;
  };
  std::vector<Candidate> candidates;
  uint32_t chosen_candidate = 0;
  // analysis_s, basis_s and coding_s are the chosen candidate's (analysis_s includes the shared
  // features and frame clustering); search_s is the whole choice of K and S, analysis included.
  double analysis_s = 0, basis_s = 0, coding_s = 0, search_s = 0, rd_s = 0, total_s = 0;
};

StatusOr<std::vector<uint8_t>> encode_animation(const Animation& anim, const EncodeOptions& options,
                                                EncodeReport* report = nullptr);

}  // namespace mocast
