// Trajectory-PCA anchor of bench_codec (issue 11): the Karni-Gotsman (2004) / Coddyac (Vasa &
// Skala 2007) family of mesh animation coders, at its strongest, with every byte a decoder needs
// counted. Not part of the codec: a baseline mocast is judged against.
//
// The coder, per layout (see PcaLayout):
//   1. Connectivity: mocast's own connectivity coder (codec/connectivity.h), the same bytes
//      mocast pays; the vertices are renumbered in its traversal order, as Coddyac's are, and no
//      permutation back is sent (the decoded animation comes in that order).
//   2. The trajectory matrix X (vertex trajectories, N x 3F, or coordinate trajectories, 3N x F),
//      optionally minus the mean trajectory (per axis for coordinate rows); its eigen-
//      decomposition (the SVD's right vectors) once per layout and sequence.
//   3. k basis vectors v_j sent as integers round(sigma_j v_j / q_b) with sigma_j (f32) in the
//      header: quantising the sigma-scaled vectors with one step q_b is the reverse water-filling
//      allocation (basis vector j carries the energy sigma_j^2, so its error costs that much); the
//      basis step is a multiple r of the coefficient step (swept). The mean, sqrt(N)-scaled for
//      the same reason, with the coefficient step.
//   4. Each vertex's (row's) k coefficients c = X v_j, optionally transformed per segment by the
//      canonical GFT (codec/gft.h) over mocast's own segmentation (codec/analysis.h, one cluster,
//      automatic S; the decoder rebuilds the bases from connectivity and the segment map, so the
//      segment map is counted: mocast's MAPS section for one cluster), then uniform
//      quantisation with step q_c (rounding to nearest).
//   5. Integers as zigzag varints, component-major (basis and mean: time differences within each
//      coordinate block), two raw LZMA2 streams (liblzma preset 9 | extreme, the xz -9e settings,
//      the dictionary sized to the input, which for inputs below the dictionary gives the same
//      output; no .xz container: the decoder knows the filter), a header with N, F, k, flags, the
//      two steps, the k scales and the stream sizes.
// KG is measured on an actual decode of those bytes (lzma inflated, integers parsed, inverse GFT,
// reconstruction) with common/metrics.h kg_error, never estimated. The search for the step uses
// the exact error decomposition (truncation + basis + coefficient + mean quantisation error; the
// cross terms vanish or are second order) and the decode checks it: if the decoded KG misses the
// target the step shrinks by 0.5 % and the point is coded again.
//
// Search (per layout and target KG): for each k on a geometric grid, then refined around the best,
// bisection on the coefficient step so the estimated KG meets the target, the result coded
// (lzma run once per point); then the basis ratio r is hill-climbed in factors of sqrt(2) from 1
// (high-rate theory: equal steps in the scaled domain). The smallest decoded stream wins.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <lzma.h>

#include "common/animation.h"
#include "common/status.h"

namespace mocast::bench {

// Raw LZMA2 at xz's -9e settings (preset 9 | LZMA_PRESET_EXTREME), the dictionary the smallest
// power of two >= the input (at least 4 KiB): what `xz -9e --format=raw` writes, minus the
// container. Deterministic. `preset` another liblzma preset (the search's fast estimate uses 1).
std::vector<uint8_t> lzma_compress(const std::vector<uint8_t>& data, uint32_t preset = 9 | LZMA_PRESET_EXTREME);
// Inverse of lzma_compress; kCorrupt unless the stream inflates to exactly raw_size bytes.
StatusOr<std::vector<uint8_t>> lzma_decompress(const uint8_t* data, size_t size, size_t raw_size);

struct PcaLayout {
  bool per_coordinate = false;  // rows are coordinate trajectories (3N x F), else vertices (N x 3F)
  bool subtract_mean = true;    // subtract the mean trajectory (per axis for coordinate rows)
  bool gft = true;              // per-segment GFT of the coefficients
  std::string name() const;     // e.g. "vertex-mean-gft"
};

// One coded operating point, decoded and measured.
struct PcaPoint {
  PcaLayout layout;
  double target_kg = 0;
  bool ok = false;
  std::string error;
  uint32_t k = 0;
  double step = 0;         // coefficient step q_c
  double basis_ratio = 0;  // q_b / q_c
  int basis_bits = 0;      // bits of the largest basis integer, sign included
  int coefficient_bits = 0;
  double kg = 0;           // of an actual decode, percent
  double kg_estimate = 0;  // the search's estimate at this step
  uint64_t bytes = 0;      // everything below
  uint64_t header_bytes = 0, mean_basis_bytes = 0, coefficient_bytes = 0, map_bytes = 0, connectivity_bytes = 0;
  double bpvf = 0;
  uint32_t tries = 0;      // points coded in the search for this one
};

struct PcaOptions {
  std::vector<double> targets_kg = {2, 1, 0.5, 0.25};
  // Layouts to search; empty = all eight (vertex/coordinate rows x mean x GFT).
  std::vector<PcaLayout> layouts;
  int threads = 0;  // layouts searched in parallel; 0 = hardware concurrency
  std::function<void(const std::string&)> progress;
};

struct PcaResult {
  std::vector<PcaPoint> points;  // the best point of every layout at every target, layout-major
  std::vector<PcaPoint> best;    // per target: the smallest of `points` (the lower envelope)
  uint32_t segments = 0;         // coded GFT segments
  uint64_t connectivity_bytes = 0, map_bytes = 0;
  double seconds = 0;
};

// Runs the anchor on `anim` (must pass validate()). Errors: kInvalid for an animation the
// analysis refuses.
StatusOr<PcaResult> run_pca_anchor(const Animation& anim, const PcaOptions& options);

}  // namespace mocast::bench
