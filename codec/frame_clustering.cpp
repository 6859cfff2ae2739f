// Temporal clustering of frames by their motion features (§2 of the analysis), with the
// automatic choice of K. Contracts are in analysis.h.
#include <Eigen/Core>
#include <algorithm>
#include <limits>

#include "codec/analysis.h"
#include "codec/analysis_detail.h"
#include "codec/kmeans.h"
#include "common/timer.h"

namespace mocast {

using namespace analysis_detail;

namespace {

// Rows of T have 2N columns (up to ~2*10^4) and there are only F (<= a few hundred) of them,
// so k-means runs on the Gram matrix of the column-centred rows: exactly the Euclidean k-means
// of the paper, at O(F^2) per Lloyd iteration once the Gram matrix (O(F^2 N)) is built. The
// automatic choice of K reuses the same matrix for every candidate K.

Eigen::MatrixXd frame_gram(const MotionFeatures& mf, ThreadPool& pool) {
  const Eigen::Index f = mf.num_frames;
  const size_t n = mf.num_vertices;
  // Centring the columns does not change distances but removes the common offset, so
  // distances recovered as G_ii + G_jj - 2 G_ij lose less to cancellation.
  std::vector<double> mean_k(n, 0.0), mean_t(n, 0.0);
  for (Eigen::Index j = 0; j < f; ++j) {
    const float* k = mf.curvature.data() + size_t(j) * n;
    const float* t = mf.torsion.data() + size_t(j) * n;
    for (size_t v = 0; v < n; ++v) {
      mean_k[v] += k[v];
      mean_t[v] += t[v];
    }
  }
  for (size_t v = 0; v < n; ++v) {
    mean_k[v] /= double(f);
    mean_t[v] /= double(f);
  }
  // G = sum over vertex chunks of X_c X_c^T, X_c the centred F x 2*chunk slice of T. The
  // slice stays in cache and no F x 2N copy is made (the page faults of a 20-30 MB buffer
  // cost as much as the product). Chunks are added in order and row blocks have a fixed size,
  // so every entry is computed the same way whatever the thread count; only the lower
  // triangle is computed, then mirrored.
  constexpr size_t kChunk = 256;
  constexpr Eigen::Index kBlock = 16;
  using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  RowMatrix x(f, Eigen::Index(2 * kChunk));
  Eigen::MatrixXd g = Eigen::MatrixXd::Zero(f, f);
  const Eigen::Index blocks = (f + kBlock - 1) / kBlock;
  for (size_t v0 = 0; v0 < n; v0 += kChunk) {
    const size_t cn = std::min(kChunk, n - v0);
    const Eigen::Index cols = Eigen::Index(2 * cn);
    for (Eigen::Index j = 0; j < f; ++j) {
      const float* k = mf.curvature.data() + size_t(j) * n + v0;
      const float* t = mf.torsion.data() + size_t(j) * n + v0;
      double* row = x.data() + j * x.cols();
      for (size_t v = 0; v < cn; ++v) {
        row[2 * v] = k[v] - mean_k[v0 + v];
        row[2 * v + 1] = t[v] - mean_t[v0 + v];
      }
    }
    // One row block per range, even for a few hundred frames (13 blocks for cow): each is a
    // product of 16 x 512 by 512 x (up to F), well worth a wake-up.
    pool.parallel_for(size_t(blocks), 1, [&](size_t bb, size_t be) {
      for (size_t i = bb; i < be; ++i) {
        // Triangle rows grow with the block index: the largest first, so the threads finish
        // together.
        const size_t b = size_t(blocks) - 1 - i;
        const Eigen::Index r0 = Eigen::Index(b) * kBlock, r1 = std::min(f, r0 + kBlock);
        g.block(r0, 0, r1 - r0, r1).noalias() +=
            x.block(r0, 0, r1 - r0, cols) * x.block(0, 0, r1, cols).transpose();
      }
    });
  }
  for (Eigen::Index i = 0; i < f; ++i)
    for (Eigen::Index j = i + 1; j < f; ++j) g(i, j) = g(j, i);
  return g;
}

int choose_clusters_gram(const Eigen::MatrixXd& g, const AnalysisOptions& options) {
  const int f = int(g.rows());
  const int kmax = std::min(8, f / 8);
  if (kmax < 2) return 1;
  if (!(g.trace() > 1e-12)) return 1;  // all frames alike: nothing to cluster
  int best_k = 2;
  double best_s = -std::numeric_limits<double>::infinity();
  for (int k = 2; k <= kmax; ++k) {
    const KMeansResult r = kmeans_gram(g, kmeans_options(options, k, kTemporalStream));
    const double s = silhouette_gram(g, r.labels, k);
    if (s > best_s + 1e-12) {
      best_s = s;
      best_k = k;
    }
  }
  return best_k;
}

}  // namespace

namespace analysis_detail {

KMeansOptions kmeans_options(const AnalysisOptions& o, int k, uint64_t stream) {
  KMeansOptions ko;
  ko.k = k;
  ko.restarts = o.kmeans_restarts;
  ko.max_iterations = o.kmeans_iterations;
  ko.seed = mix_seed(o.seed, stream);
  return ko;
}

void cluster_frames_impl(const AnalysisOptions& options, AnalysisResult& r, ThreadPool& pool) {
  const Stopwatch t0;
  const uint32_t f = r.features.num_frames;
  std::vector<uint32_t> labels(f, 0);
  int k = options.clusters;
  if (f >= 2 && k != 1) {
    const Eigen::MatrixXd g = frame_gram(r.features, pool);
    if (k == 0) k = choose_clusters_gram(g, options);
    if (k > 1) labels = kmeans_gram(g, kmeans_options(options, k, kTemporalStream)).labels;
  }
  if (k == 0) k = 1;
  // Renumber clusters by smallest frame and drop empty ones.
  std::vector<uint32_t> remap(size_t(std::max(k, 1)), UINT32_MAX);
  uint32_t nclusters = 0;
  r.cluster_of_frame.assign(f, 0);
  for (uint32_t j = 0; j < f; ++j) {
    uint32_t& m = remap[labels[j]];
    if (m == UINT32_MAX) m = nclusters++;
    r.cluster_of_frame[j] = m;
  }
  r.clusters.assign(nclusters, Cluster{});
  for (uint32_t j = 0; j < f; ++j) r.clusters[r.cluster_of_frame[j]].frames.push_back(j);
  r.chosen_clusters = int(nclusters);
  r.chosen_segments = 0;
  r.times.temporal_s = t0.seconds();
}

}  // namespace analysis_detail

int choose_clusters(const MotionFeatures& features, const AnalysisOptions& options) {
  ThreadPool pool(options.threads);
  return choose_clusters_gram(frame_gram(features, pool), options);
}

}  // namespace mocast
