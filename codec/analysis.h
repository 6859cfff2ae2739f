// Motion-aware analysis (paper §4, §5, §7.4.1, §7.4.3; ../shared/design/ALGORITHM.md 1-3, 7, 9):
// motion features of vertex trajectories, temporal clustering of frames, spatial segmentation
// of each cluster into connected, size-bounded segments, motion classes, motion curves.
//
// Deterministic: the same animation and options give the same result on every run and with any
// number of threads. The decoder never runs this: the encoder sends its result.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/animation.h"
#include "common/status.h"

namespace mocast {

// Motion strength class of a (cluster, segment); decides frame skipping (k1, k2).
enum class MotionClass : uint8_t { kDrastic = 0, kGentle = 1, kSteady = 2 };
const char* motion_class_name(MotionClass c);

// Per-vertex, per-frame trajectory features, frame-major: index f * N + v.
struct MotionFeatures {
  uint32_t num_vertices = 0;
  uint32_t num_frames = 0;
  std::vector<float> curvature;  // kappa, finite, >= 0, after range compression (see .cpp)
  std::vector<float> torsion;    // tau, finite, after range compression
  std::vector<float> strength;   // R = lambda * kappa + (1 - lambda) * tau
  // Per-frame mean of R over vertices: the motion strength curve used for retrieval.
  std::vector<double> curve;
};

struct AnalysisOptions {
  int clusters = 0;        // K; 0 = automatic
  int segments = 0;        // S per cluster; 0 = automatic
  double alpha = 0.7;      // geometry weight in segmentation
  double lambda = 0.5;     // curvature weight in motion strength
  // Hard bound on the vertex count of a coded segment (keeps GFT eigensolves cheap); a larger
  // k-means segment is split. 0 = no bound.
  uint32_t max_segment_size = 1024;
  // Connected pieces smaller than this are merged into a neighbouring segment.
  uint32_t min_segment_size = 16;
  int kmeans_restarts = 4;
  uint64_t seed = 1;
  int threads = 0;  // 0 = hardware concurrency; results do not depend on it
  // Motion class thresholds on a segment's mean strength; negative = tertiles of the
  // distribution over all (cluster, segment) pairs.
  double drastic_threshold = -1;  // mean strength >= this: drastic
  double steady_threshold = -1;   // mean strength < this: steady; between: gentle
};

struct Segment {
  std::vector<uint32_t> vertices;  // ascending vertex indices; connected in the mesh graph
  double mean_strength = 0;
  MotionClass motion_class = MotionClass::kDrastic;
};

struct Cluster {
  std::vector<uint32_t> frames;              // ascending frame indices
  std::vector<uint32_t> segment_of_vertex;   // N entries, index into segments
  std::vector<Segment> segments;
};

struct StageTimes {
  double features_s = 0, temporal_s = 0, spatial_s = 0, total_s = 0;
};

struct AnalysisResult {
  std::vector<uint32_t> cluster_of_frame;  // F entries, index into clusters
  std::vector<Cluster> clusters;
  MotionFeatures features;
  StageTimes times;
  int chosen_clusters = 0;  // K actually used (after the automatic choice)
  int chosen_segments = 0;  // S requested of k-means per cluster (before split/merge)
};

// Motion features of every vertex trajectory; never NaN or infinity.
MotionFeatures compute_motion_features(const Animation& anim, double lambda = 0.5);

// The full analysis. Errors only on an invalid animation or options.
StatusOr<AnalysisResult> analyze(const Animation& anim, const AnalysisOptions& options = {});

// Structural checks of a result against its animation (called by tests after each stage):
// every frame in exactly one cluster, every vertex in exactly one segment per cluster, every
// segment connected and within the size bound. Returns kInvalid naming the first violation.
Status validate_analysis(const Animation& anim, const AnalysisResult& result,
                         const AnalysisOptions& options);

}  // namespace mocast
