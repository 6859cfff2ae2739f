// Motion-aware analysis: the public entry points, which check their input and chain the stages
// on one thread pool, and the validator. The stages are one file each: features (§1,
// motion_features.cpp), temporal clustering (§2, frame_clustering.cpp), spatial segmentation
// with GFT suitability (§3, segmentation.cpp), motion classes (§7, motion_classes.cpp); curve
// comparison (§9) is motion_curves.cpp. Contracts are in analysis.h.
#include "codec/analysis.h"

#include <cmath>
#include <string>
#include <vector>

#include "codec/analysis_detail.h"
#include "codec/mesh_graph.h"
#include "common/thread_pool.h"
#include "common/timer.h"

namespace mocast {

using namespace analysis_detail;

namespace {

Status check_options(const Animation& anim, const AnalysisOptions& o) {
  auto usage = [](const std::string& m) { return make_error(ErrorCode::kUsage, m); };
  if (o.clusters < 0) return usage("clusters must be >= 0 (0 = automatic)");
  if (o.segments < 0) return usage("segments must be >= 0 (0 = automatic)");
  if (uint32_t(o.clusters) > anim.num_frames)
    return usage("clusters (" + std::to_string(o.clusters) + ") exceeds the frame count (" +
                 std::to_string(anim.num_frames) + ")");
  if (uint32_t(o.segments) > anim.num_vertices)
    return usage("segments (" + std::to_string(o.segments) + ") exceeds the vertex count (" +
                 std::to_string(anim.num_vertices) + ")");
  if (!(o.alpha >= 0 && o.alpha <= 1)) return usage("alpha must be in [0, 1]");
  if (!(o.lambda >= 0 && o.lambda <= 1)) return usage("lambda must be in [0, 1]");
  if (o.kmeans_restarts < 1) return usage("kmeans_restarts must be >= 1");
  if (o.kmeans_iterations < 1) return usage("kmeans_iterations must be >= 1");
  if (o.threads < 0) return usage("threads must be >= 0 (0 = all cores)");
  if (std::isnan(o.drastic_threshold) || std::isnan(o.steady_threshold))
    return usage("motion class thresholds must be numbers");
  if (o.max_segment_size > 0 && o.min_segment_size > o.max_segment_size)
    return usage("min_segment_size exceeds max_segment_size");
  return {};
}

Status check_features(const Animation& anim, const AnalysisResult& r) {
  if (r.features.num_vertices != anim.num_vertices || r.features.num_frames != anim.num_frames)
    return make_error(ErrorCode::kUsage, "analysis result does not belong to this animation");
  return {};
}

}  // namespace

StatusOr<AnalysisResult> analyze_temporal(const Animation& anim, const AnalysisOptions& options) {
  MOCAST_RETURN_IF_ERROR(validate_status(anim));
  MOCAST_RETURN_IF_ERROR(check_options(anim, options));
  const Stopwatch t_start;
  ThreadPool pool(options.threads);
  AnalysisResult r;
  const Stopwatch t0;
  r.features = features_impl(anim, options.lambda, pool);
  r.times.features_s = t0.seconds();
  cluster_frames_impl(options, r, pool);
  r.times.total_s = t_start.seconds();
  return r;
}

Status cluster_frames(const Animation& anim, const AnalysisOptions& options, AnalysisResult& result) {
  MOCAST_RETURN_IF_ERROR(check_options(anim, options));
  MOCAST_RETURN_IF_ERROR(check_features(anim, result));
  ThreadPool pool(options.threads);
  cluster_frames_impl(options, result, pool);
  result.times.spatial_s = 0;
  result.times.total_s = result.times.features_s + result.times.temporal_s;
  return {};
}

Status segment_clusters(const Animation& anim, const AnalysisOptions& options, AnalysisResult& result) {
  MOCAST_RETURN_IF_ERROR(check_options(anim, options));
  MOCAST_RETURN_IF_ERROR(check_features(anim, result));
  if (result.clusters.empty()) return make_error(ErrorCode::kUsage, "segment_clusters needs clustered frames");
  ThreadPool pool(options.threads);
  segment_clusters_impl(anim, options, result, pool);
  result.times.total_s = result.times.features_s + result.times.temporal_s + result.times.spatial_s;
  return {};
}

StatusOr<AnalysisResult> analyze(const Animation& anim, const AnalysisOptions& options) {
  const Stopwatch t_start;
  MOCAST_ASSIGN_OR_RETURN(AnalysisResult r, analyze_temporal(anim, options));
  MOCAST_RETURN_IF_ERROR(segment_clusters(anim, options, r));
  r.times.total_s = t_start.seconds();
  return r;
}

Status validate_analysis(const Animation& anim, const AnalysisResult& result,
                         const AnalysisOptions& options) {
  auto bad = [](const std::string& m) { return make_error(ErrorCode::kInvalid, "analysis: " + m); };
  const uint32_t n = anim.num_vertices, f = anim.num_frames;
  if (result.cluster_of_frame.size() != f) return bad("cluster_of_frame has wrong size");
  if (result.clusters.empty()) return bad("no clusters");
  std::vector<uint32_t> seen_frames(f, 0);
  const VertexAdjacency adj = build_vertex_adjacency(n, anim.triangles);
  for (size_t c = 0; c < result.clusters.size(); ++c) {
    const Cluster& cl = result.clusters[c];
    const std::string cn = "cluster " + std::to_string(c) + ": ";
    if (cl.frames.empty()) return bad(cn + "no frames");
    for (size_t i = 0; i < cl.frames.size(); ++i) {
      const uint32_t j = cl.frames[i];
      if (j >= f) return bad(cn + "frame out of range");
      if (i > 0 && cl.frames[i - 1] >= j) return bad(cn + "frames not ascending");
      if (result.cluster_of_frame[j] != c)
        return bad(cn + "frame " + std::to_string(j) + " mapped elsewhere");
      ++seen_frames[j];
    }
    if (cl.segment_of_vertex.size() != n) return bad(cn + "segment_of_vertex has wrong size");
    if (cl.segments.empty()) return bad(cn + "no segments");
    size_t covered = 0;
    for (size_t s = 0; s < cl.segments.size(); ++s) {
      const Segment& sg = cl.segments[s];
      const std::string sn = cn + "segment " + std::to_string(s) + ": ";
      if (sg.vertices.empty()) return bad(sn + "empty");
      for (size_t i = 0; i < sg.vertices.size(); ++i) {
        const uint32_t v = sg.vertices[i];
        if (v >= n) return bad(sn + "vertex out of range");
        if (i > 0 && sg.vertices[i - 1] >= v) return bad(sn + "vertices not ascending");
        if (cl.segment_of_vertex[v] != s)
          return bad(sn + "vertex " + std::to_string(v) + " mapped elsewhere");
      }
      covered += sg.vertices.size();
      if (options.max_segment_size > 0 && sg.vertices.size() > options.max_segment_size)
        return bad(sn + "size " + std::to_string(sg.vertices.size()) + " exceeds the bound");
      if (!is_connected_subset(adj, sg.vertices)) return bad(sn + "not connected");
      if (!std::isfinite(sg.mean_strength)) return bad(sn + "strength not finite");
    }
    if (covered != n) return bad(cn + "segments do not cover every vertex once");
  }
  for (uint32_t j = 0; j < f; ++j)
    if (seen_frames[j] != 1)
      return bad("frame " + std::to_string(j) + " not in exactly one cluster");
  return {};
}

}  // namespace mocast
