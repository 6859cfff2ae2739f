// Motion-aware analysis (paper §4, §5, §7.4.1, §7.4.3; ../shared/design/ALGORITHM.md 1-3, 7, 9):
// motion features of vertex trajectories, temporal clustering of frames, spatial segmentation
// of each cluster into connected, size-bounded segments, motion classes, motion curves.
// One source file per stage; codec/analysis.cpp has the entry points and names the others.
//
// Deterministic: the same animation and options give the same result on every run and with any
// number of threads. The decoder never runs this: the encoder sends its result.
// Thread safety: every function here may run concurrently on different inputs; analyze() and
// compute_motion_features() start their own options.threads workers and join them on return.
// Cost: O(F^2 N) for the frame Gram matrix of the temporal clustering; O(N F) for the features
// and, times S, per Lloyd iteration of the segmentation's k-means. README's analysis table
// has the times, from tests/bench/bench_analysis.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "codec/motion_class.h"
#include "common/animation.h"
#include "common/status.h"

namespace mocast {

// Per-vertex, per-frame trajectory features, frame-major: index f * N + v.
//
// Rules (paper §4 with the open points settled; codec/motion_features.cpp has the reasoning):
// - Forward differences of the trajectory r(j) = p(v, j): r'(j) = r(j+1) - r(j),
//   r''(j) = r'(j+1) - r'(j), r'''(j) = r''(j+1) - r''(j); where a difference does not exist
//   at the end of the sequence the last available one is reused (r'(F-1) = r'(F-2), ...).
// - D = bounding-box diagonal over all frames. Raw kappa = |r' x r''| / |r'|^3 and
//   tau = ((r' x r'') . r''') / |r' x r''|^2 are made scale-free by multiplying by D.
// - Degenerate cases give exactly 0 for both kappa and tau: D == 0; F < 2; a still vertex
//   (|r'| <= 1e-5 D, also repeated frames); straight or uniform motion (|r''| <= 1e-5 D or
//   |r' x r''| <= 1e-4 |r'| |r''|, i.e. r' and r'' within 1e-4 rad of collinear). F < 3 gives
//   kappa = tau = 0 and F < 4 gives tau = 0 (the needed differences do not exist).
// - Range compression, sign-preserving: kappa = log1p(D kappa_raw),
//   tau = sign(tau_raw) log1p(D |tau_raw|). Real trajectories have curvature spanning many
//   decades (near-still vertices turn sharply); the log keeps k-means from being run by
//   outliers. All three arrays hold the compressed values.
struct MotionFeatures {
  uint32_t num_vertices = 0;
  uint32_t num_frames = 0;
  std::vector<float> curvature;  // kappa, finite, >= 0, after range compression (see above)
  std::vector<float> torsion;    // tau, finite, signed, after range compression
  std::vector<float> strength;   // R = lambda * kappa + (1 - lambda) * tau (signed)
  // Per-frame mean of |R| over vertices: the motion strength curve used for retrieval. The
  // magnitude is averaged so that opposite torsion signs (mirrored limbs) do not cancel.
  std::vector<double> curve;
};

struct AnalysisOptions {
  int clusters = 0;     // K; 0 = automatic
  int segments = 0;     // S per cluster; 0 = automatic
  double alpha = 0.7;   // geometry weight in segmentation
  double lambda = 0.5;  // curvature weight in motion strength
  // Hard bound on the vertex count of a coded segment (keeps GFT eigensolves cheap); a larger
  // k-means segment is split. 0 = no bound (the encoder refuses 0 and anything above the
  // format's kMaxSegmentVertices). Larger bounds code a little smaller but the client's basis
  // rebuild grows with the cube of the segment size (README, "What the codec does").
  uint32_t max_segment_size = 256;
  // Connected pieces smaller than this are merged into a neighbouring segment.
  uint32_t min_segment_size = 16;
  int kmeans_restarts = 4;      // >= 1
  int kmeans_iterations = 100;  // Lloyd iterations per restart, >= 1
  uint64_t seed = 1;
  int threads = 0;  // 0 = hardware concurrency; results do not depend on it
  // Motion class thresholds on a segment group's mean strength (mean |R| over its vertices and
  // the cluster's frames); negative = tertiles of the distribution over all (cluster, group)
  // pairs, each pair counted once (unweighted by size). With the n strengths sorted
  // ascending as v, the steady bound is v[n / 3] and the drastic bound v[2n / 3]; when all
  // strengths are equal every group is drastic (the safe choice: nothing is skipped). If an
  // explicit threshold leaves drastic < steady, the steady bound is lowered to the drastic one.
  double drastic_threshold = -1;  // mean strength >= this: drastic
  double steady_threshold = -1;   // mean strength < this: steady; between: gentle
};

// Segments of a cluster (GFT suitability rules, applied after k-means on the rows of §3):
// 1. every k-means segment is split into its mesh-connected components;
// 2. components smaller than min_segment_size are merged into the adjacent piece sharing the
//    most mesh edges with them (ties: the lower piece id, i.e. the smaller first vertex),
//    smallest first, repeated until nothing changes;
// 3. pieces larger than max_segment_size are bisected recursively: a breadth-first prefix
//    from a pseudo-peripheral vertex takes the wanted share, the largest connected part of
//    the rest becomes the other half and the remaining parts join the prefix; both halves
//    stay connected;
// 4. step 2 again, now refusing merges that would exceed max_segment_size.
// A component with no neighbour (an isolated vertex or a small separate mesh part) stays its
// own segment even below min_segment_size. Vertex lists are ascending; segments are ordered by
// their smallest vertex.
struct Segment {
  std::vector<uint32_t> vertices;  // ascending vertex indices; connected in the mesh graph
  double mean_strength = 0;        // mean |R| over the segment's vertices and cluster frames
  MotionClass motion_class = MotionClass::kDrastic;
};

// The coded segments that came from one k-means segment of a cluster (its connected pieces and
// the size bound's halves): parts that move alike, which the codec gives one temporal basis
// (codec/stream_layout.h). Motion classes are assigned per group and inherited by its segments.
struct SegmentGroup {
  std::vector<uint32_t> segments;  // ascending indices into Cluster::segments
  double mean_strength = 0;        // mean |R| over the group's vertices and cluster frames
  MotionClass motion_class = MotionClass::kDrastic;
};

// Clusters are numbered by their smallest frame (cluster 0 holds frame 0); k-means clusters
// that end up empty (fewer distinct frames than K) are dropped.
struct Cluster {
  std::vector<uint32_t> frames;             // ascending frame indices
  std::vector<uint32_t> segment_of_vertex;  // N entries, index into segments
  std::vector<Segment> segments;
  // Group of each segment: the k-means segment holding most of its vertices (ties: the lower
  // k-means label), groups numbered by their first segment.
  std::vector<uint32_t> group_of_segment;
  std::vector<SegmentGroup> groups;
};

struct StageTimes {
  double features_s = 0, temporal_s = 0, spatial_s = 0, total_s = 0;
};

struct AnalysisResult {
  std::vector<uint32_t> cluster_of_frame;  // F entries, index into clusters
  std::vector<Cluster> clusters;
  MotionFeatures features;
  StageTimes times;
  // K actually used (after the automatic choice; below the K asked for when fewer frames have
  // distinct features, since empty clusters are dropped).
  int chosen_clusters = 0;
  int chosen_segments = 0;       // S requested of k-means per cluster (before split/merge)
  double drastic_threshold = 0;  // motion class thresholds actually used
  double steady_threshold = 0;
};

// Motion features of every vertex trajectory (rules above); never NaN or infinity.
// Precondition: anim passes validate(). `threads` as in AnalysisOptions.
MotionFeatures compute_motion_features(const Animation& anim, double lambda = 0.5, int threads = 0);

// Automatic K (used when options.clusters == 0): the frame k-means (same seeding and
// restarts as analyze) is run for K in [2, min(8, F / 8)] and the K with the highest mean
// silhouette wins (ties: the smaller K). Returns 1 when that range is empty (F < 16) or all
// frames have identical features. (The encoder uses K = 1 unless asked for another K.)
int choose_clusters(const MotionFeatures& features, const AnalysisOptions& options);

// Automatic S of analyze() (used when options.segments == 0): round(N / 600) clamped to
// [2, 12], never more than N. The paper's hand-picked values (cow 6, dance 10) are of that
// order; the size bound and the connectivity rules refine the segments afterwards anyway.
int choose_segments(uint32_t num_vertices);

// The S values the encoder codes when S is automatic: choose_segments' value, then 8 and 16
// (those at most N; unique). It keeps the one that codes best at equal quality
// (codec/encoder.cpp): the rate is a noisy function of S with no trend in N, so a few spread
// candidates find most of the gain; each further one costs a whole transform and step search.
std::vector<int> segment_candidates(uint32_t num_vertices);

// The full analysis. Errors: kInvalid for an animation that fails validate(); kUsage for
// options out of range (negative K or S, K > F, S > N, alpha or lambda outside [0, 1],
// restarts or iterations < 1, negative threads, NaN thresholds,
// min_segment_size > max_segment_size > 0).
StatusOr<AnalysisResult> analyze(const Animation& anim, const AnalysisOptions& options = {});

// The same analysis in stages, so that the encoder can try several K and S without
// recomputing what they do not change (features for K; features and frame clusters for S).
// analyze() is analyze_temporal() then segment_clusters(), with identical results.
// analyze_temporal: features and temporal clustering; the clusters have frames but no segments.
StatusOr<AnalysisResult> analyze_temporal(const Animation& anim, const AnalysisOptions& options = {});
// Reclusters the frames of `result` (its features reused) with options.clusters and drops any
// segmentation.
Status cluster_frames(const Animation& anim, const AnalysisOptions& options, AnalysisResult& result);
// Segments every cluster of `result` with options.segments and the size bounds and assigns
// the motion classes, replacing an earlier segmentation. kUsage if `result` has no clusters
// or was computed for another animation.
Status segment_clusters(const Animation& anim, const AnalysisOptions& options, AnalysisResult& result);

// Comparison of two motion strength curves (paper §7.4.3, retrieval).
// Both curves are resampled by linear interpolation to L = max(|a|, |b|) points on a common
// normalised time axis, and each is divided by its mean (shape, not amplitude, is compared;
// a zero curve stays zero). score = 1 - sum|a_n - b_n| / (sum a_n + sum b_n), in [0, 1] for
// the non-negative curves of MotionFeatures (1: identical up to scale; two zero curves: 1).
// correlation is Pearson's r of the resampled curves (0 if either is constant). The three
// reported samples are those with the largest difference, the difference closest to the mean
// difference, and the smallest difference (ties: earliest), each mapped back to the nearest
// frame of a and of b.
struct CurveComparison {
  double score = 0;
  double correlation = 0;
  uint32_t samples = 0;  // L
  struct Sample {
    uint32_t index = 0;  // position in the resampled curves
    uint32_t frame_a = 0, frame_b = 0;
    double difference = 0;  // |a_n - b_n| there
  };
  Sample largest, average, smallest;
  std::vector<double> a, b;  // the resampled, normalised curves
};
// Precondition: both curves non-empty (asserted); values finite.
CurveComparison compare_motion_curves(const std::vector<double>& a, const std::vector<double>& b);

// Structural checks of a result against its animation (called by tests after each stage):
// every frame in exactly one cluster, every vertex in exactly one segment per cluster, every
// segment connected and within the size bound. Returns kInvalid naming the first violation.
Status validate_analysis(const Animation& anim, const AnalysisResult& result,
                         const AnalysisOptions& options);

}  // namespace mocast
