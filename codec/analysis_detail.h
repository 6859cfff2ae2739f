// Internal to the motion analysis (not part of the codec's interface): the stages that
// codec/analysis.cpp chains into the public entry points of codec/analysis.h, each in the file
// of its concept, and what more than one of them needs. Every stage runs on the caller's pool;
// the contracts of what they compute are those of analysis.h.
#pragma once

#include <cstdint>

#include "codec/analysis.h"
#include "codec/kmeans.h"
#include "common/thread_pool.h"

namespace mocast::analysis_detail {

// Independent RNG streams per k-means problem: the temporal one, and base + cluster index for
// the spatial ones, so changing K or one cluster leaves the other seeds alone.
constexpr uint64_t kTemporalStream = 0x7E3D;
constexpr uint64_t kSpatialStreamBase = 0x5A71;

// The k-means options of one problem of the analysis: k, the restarts and iterations of `o`,
// and the seed of `o` mixed with the problem's stream (frame_clustering.cpp).
KMeansOptions kmeans_options(const AnalysisOptions& o, int k, uint64_t stream);

// compute_motion_features on `pool` (motion_features.cpp).
MotionFeatures features_impl(const Animation& anim, double lambda, ThreadPool& pool);

// Temporal clustering of r.features (options.clusters; 0 = automatic): sets cluster_of_frame,
// chosen_clusters and the clusters' frames; the clusters have no segments yet
// (frame_clustering.cpp).
void cluster_frames_impl(const AnalysisOptions& options, AnalysisResult& r, ThreadPool& pool);

// Segments every cluster of r (options.segments; 0 = choose_segments) and assigns the motion
// classes (segmentation.cpp).
void segment_clusters_impl(const Animation& anim, const AnalysisOptions& options, AnalysisResult& r,
                           ThreadPool& pool);

// Motion classes of every segment group of r and the thresholds used (motion_classes.cpp).
void assign_motion_classes(AnalysisResult& r, const AnalysisOptions& o);

}  // namespace mocast::analysis_detail
