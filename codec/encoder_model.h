// The encoder's trajectory model at a given step (codec/FORMAT.md, "Trajectory model"): what is
// computed once per input (prepare), once per segmentation candidate (transform) and at every
// quantisation step (quantise). Internal to the encoder; the stream writer codes what quantise
// returns, and the rate control in encoder.cpp chooses the step and the candidate.
#pragma once

#include <Eigen/Dense>
#include <cstdint>
#include <memory>
#include <vector>

#include "codec/analysis.h"
#include "codec/encoder.h"
#include "codec/mesh_graph.h"
#include "codec/stream_layout.h"
#include "codec/trajectory_basis.h"
#include "common/animation.h"
#include "common/status.h"
#include "common/thread_pool.h"

namespace mocast {

// One group's signal (codec/stream_layout.h, the trajectory model): the GFT spectra of its
// segments stacked (rows in segment order, then vertex order; column 3r + a) and their
// principal trajectories.
struct GroupSignal {
  Eigen::MatrixXd spectrum;
  double energy = 0;                    // ||spectrum||^2
  // Computed by quantise() down to the floor its step needs (kModeFloor), again with a lower
  // floor when a finer step needs more: each group by the one thread quantising it.
  mutable PrincipalTrajectories modes;
  mutable bool has_modes = false;
  mutable Eigen::MatrixXd gram;  // kept for those recomputations
  std::vector<uint32_t> segment_rows;   // first row of each of the group's segments
};

// Everything that does not depend on the quantisation step: computed once per (K, S)
// candidate, reused by the step search.
struct Transformed {
  // Positions and triangles in the coded numbering. Shared by all candidates while they are
  // compared (the step search does not read it), then moved into the winner.
  Animation coded;
  std::vector<uint8_t> connectivity;
  std::vector<uint8_t> vertex_order;  // the VORD section (empty when not stored)
  AnalysisResult analysis;                  // without the motion features (shared as well)
  LayoutMaps maps;                          // without mode scales
  StreamLayout layout;                      // clusters, segments and groups; no modes yet
  std::vector<GroupSignal> groups;
  std::vector<std::vector<double>> rank_weights;  // per cluster: temporal_weights
  double signal_energy = 0;                  // ||B - E(B)||^2 for the KG error
  ThreadPool* pool = nullptr;                // the encoder's
  const VertexAdjacency* adjacency = nullptr;  // the Prepared one (MAPS is coded against it)
};

// What neither the step nor the segmentation changes, computed once for every candidate:
// the connectivity coding, the animation in the coded numbering and its adjacency, the KG
// denominator, and (in `analysis`) the motion features and the current frame clustering.
struct Prepared {
  Animation coded;
  std::vector<uint8_t> connectivity;
  std::vector<uint32_t> new_to_old;
  std::vector<uint8_t> vertex_order;
  VertexAdjacency adjacency;
  double signal_energy = 0;
  AnalysisResult analysis;
  std::unique_ptr<ThreadPool> pool;  // the encoder's threads, for every stage
};

// Connectivity coded and decoded (the coded numbering), the animation renumbered, its
// adjacency, VORD (when stored), the KG denominator and the encoder's thread pool.
Status prepare(const Animation& anim, const EncodeOptions& options, Prepared& p);

// The candidate of p.analysis as segmented now: stream layout, GFT bases, coefficients.
void transform(const Prepared& p, const EncodeOptions& options, Transformed& t, EncodeReport& report);

struct Quantised {
  LayoutMaps maps;                            // with the mode scales of this step
  StreamLayout layout;                        // its blocks
  std::vector<std::vector<int32_t>> blocks;  // per block: size * channels
  std::vector<int8_t> top_plane;
  double kg_error = 0;   // of the complete stream, from the coefficient-domain error
  uint64_t nonzero = 0;  // non-zero coefficients (vectors of a block's channels)
};

// Quantises every group with `step` and lays out the blocks of the modes kept. The error of
// the complete stream is measured on the spectra: the GFT is orthonormal, so it is the
// position error.
// With error_only, only kg_error is filled in (what the KG step search reads).
Quantised quantise(const Transformed& t, double step, bool error_only = false);

// The principal trajectories quantise(t, step) would compute first, without quantising: the
// modes' floor is set by the first step a candidate is quantised at, so a search that starts
// elsewhere calls this to get the same modes (and streams) as one that starts at `step`.
void prepare_modes(const Transformed& t, double step);

}  // namespace mocast
