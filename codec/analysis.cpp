// Motion-aware analysis: features (§1), temporal clustering (§2), spatial segmentation with GFT
// suitability (§3), motion classes (§7), curve comparison (§9). Contracts are in analysis.h.
#include "codec/analysis.h"

#include <Eigen/Core>
#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>
#include <numeric>

#include "codec/kmeans.h"
#include "codec/mesh_graph.h"
#include "common/timer.h"

namespace mocast {

namespace {


// =============================================================================================
// 1. Motion features
//
// Why these rules (header has the exact statement):
// - Discrete curvature with unit step approximates 1/radius of the turning trajectory, so it
//   has units 1/length; multiplying by the bounding-box diagonal D makes kappa and tau
//   independent of the model's scale, which lets `similar` compare a dog with a deer and lets
//   fixed thresholds work on every sequence.
// - |r'| <= 1e-5 D is "still": float coordinates carry ~1e-7 relative noise, so a true still
//   vertex shows differences ~100x below that bound, and a vertex moving 1e-5 of the model
//   size per frame is invisible anyway. Below the bound kappa = |r''| sin / |r'|^2 would be
//   noise amplified without limit.
// - Torsion divides by |r' x r''|^2; for straight or uniform motion that is 0/0. The bounds
//   |r''| <= 1e-5 D and sin(angle(r', r'')) <= 1e-4 declare the motion straight, where kappa
//   is ~0 anyway and tau is undefined: both are set to exactly 0.
// - Above the bounds, values are finite but can still be huge (|tau| up to ~1e9 / D): the
//   sign-preserving log1p keeps the ordering and compresses decades into units, which makes
//   the Euclidean k-means of §2 and §3 meaningful.
// All arithmetic is in double from the float positions; results are stored as float.

constexpr double kStillFraction = 1e-5;  // |r'|, |r''| bound relative to D
constexpr double kCollinearSine = 1e-4;  // sin of the r'-r'' angle below which: straight

struct Vec3 {
  double x, y, z;
};
inline Vec3 load(const float* p) { return {double(p[0]), double(p[1]), double(p[2])}; }
inline Vec3 operator-(Vec3 a, Vec3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline Vec3 operator+(Vec3 a, Vec3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline Vec3 operator*(double s, Vec3 a) { return {s * a.x, s * a.y, s * a.z}; }
inline double dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline Vec3 cross(Vec3 a, Vec3 b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline double norm(Vec3 a) { return std::sqrt(dot(a, a)); }

// sign(x) log1p(|x|). glibc's log1p costs as much as the whole feature computation; log(1 + a)
// is several times faster and exact to float precision for a >= 1e-3, and below that the
// series a - a^2/2 + a^3/3 is (error < a^4/4 < 3e-13).
inline float compress(double x) {
  const double a = std::fabs(x);
  const double c = a < 1e-3 ? a * (1.0 - a * (0.5 - a / 3.0)) : std::log(1.0 + a);
  const double v = x < 0 ? -c : c;
  return std::isfinite(v) ? float(v) : 0.0f;
}

MotionFeatures features_impl(const Animation& anim, double lambda, ThreadPool& pool) {
  MotionFeatures mf;
  const uint32_t n = anim.num_vertices, f = anim.num_frames;
  mf.num_vertices = n;
  mf.num_frames = f;
  const size_t total = size_t(n) * f;
  mf.curvature.assign(total, 0.0f);
  mf.torsion.assign(total, 0.0f);
  mf.strength.assign(total, 0.0f);
  mf.curve.assign(f, 0.0);
  const double diag = bounding_box(anim).diagonal();
  if (f < 2 || n == 0 || !(diag > 0) || !std::isfinite(diag)) return mf;
  const double eps_move = kStillFraction * diag;

  // Frame-major work: frame j reads frames j..j+3 contiguously. Difference indices are clamped
  // to the last available one ("reuse the last available difference").
  pool.parallel_for(f, 1, [&](size_t jb, size_t je) {
    for (size_t j = jb; j < je; ++j) {
      const uint32_t j1 = std::min<uint32_t>(uint32_t(j), f - 2);
      const bool has2 = f >= 3, has3 = f >= 4;
      const uint32_t j2 = has2 ? std::min<uint32_t>(uint32_t(j), f - 3) : 0;
      const uint32_t j3 = has3 ? std::min<uint32_t>(uint32_t(j), f - 4) : 0;
      for (uint32_t v = 0; v < n; ++v) {
        const size_t idx = j * n + v;
        const Vec3 d1 = load(anim.vertex(j1 + 1, v)) - load(anim.vertex(j1, v));
        const double n1 = norm(d1);
        if (!has2 || n1 <= eps_move) continue;  // still (or no r''): exactly 0
        const Vec3 p0 = load(anim.vertex(j2, v)), p1 = load(anim.vertex(j2 + 1, v)),
                   p2 = load(anim.vertex(j2 + 2, v));
        const Vec3 d2 = (p2 - p1) - (p1 - p0);
        const double n2 = norm(d2);
        const Vec3 c = cross(d1, d2);
        const double nc = norm(c);
        if (n2 <= eps_move || nc <= kCollinearSine * n1 * n2) continue;  // straight: exactly 0
        const double kappa = nc / (n1 * n1 * n1) * diag;
        double tau = 0;
        if (has3) {
          const Vec3 q0 = load(anim.vertex(j3, v)), q1 = load(anim.vertex(j3 + 1, v)),
                     q2 = load(anim.vertex(j3 + 2, v)), q3 = load(anim.vertex(j3 + 3, v));
          // r''' = p3 - 3 p2 + 3 p1 - p0, grouped as differences of differences.
          const Vec3 d3 = ((q3 - q2) - (q2 - q1)) - ((q2 - q1) - (q1 - q0));
          tau = dot(c, d3) / (nc * nc) * diag;
        }
        const float kc = compress(kappa), tc = compress(tau);
        mf.curvature[idx] = kc;
        mf.torsion[idx] = tc;
        mf.strength[idx] = float(lambda * double(kc) + (1.0 - lambda) * double(tc));
      }
      double sum = 0;
      for (uint32_t v = 0; v < n; ++v) sum += std::fabs(double(mf.strength[j * n + v]));
      mf.curve[j] = sum / double(n);
    }
  });
  return mf;
}

// =============================================================================================
// 2. Temporal clustering
//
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

KMeansOptions kmeans_options(const AnalysisOptions& o, int k, uint64_t stream) {
  KMeansOptions ko;
  ko.k = k;
  ko.restarts = o.kmeans_restarts;
  ko.max_iterations = o.kmeans_iterations;
  ko.seed = mix_seed(o.seed, stream);
  return ko;
}

// Independent RNG streams per k-means problem: the temporal one, and base + cluster index for
// the spatial ones, so changing K or one cluster leaves the other seeds alone.
constexpr uint64_t kTemporalStream = 0x7E3D;
constexpr uint64_t kSpatialStreamBase = 0x5A71;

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

// =============================================================================================
// 3. Spatial segmentation and GFT suitability

// Rows (a xbar, a ybar, a zbar, b k(i,c1), b tau(i,c1), ...) with min-max normalised columns.
std::vector<float> spatial_rows(const Animation& anim, const MotionFeatures& mf,
                                const std::vector<uint32_t>& frames, double alpha, size_t& dim) {
  const uint32_t n = anim.num_vertices;
  const size_t m = frames.size();
  dim = 3 + 2 * m;
  std::vector<float> rows(size_t(n) * dim);
  const double a = alpha, b = (1.0 - alpha) / 2.0;
  std::vector<double> col(n);
  auto put_column = [&](size_t c, double weight) {
    double lo = col[0], hi = col[0];
    for (uint32_t v = 1; v < n; ++v) {
      lo = std::min(lo, col[v]);
      hi = std::max(hi, col[v]);
    }
    // A constant column carries no information: 0 everywhere rather than 0/0.
    const double scale = hi > lo ? weight / (hi - lo) : 0.0;
    for (uint32_t v = 0; v < n; ++v) rows[size_t(v) * dim + c] = float((col[v] - lo) * scale);
  };
  for (int axis = 0; axis < 3; ++axis) {
    std::fill(col.begin(), col.end(), 0.0);
    for (uint32_t fr : frames) {
      const float* p = anim.frame(fr);
      for (uint32_t v = 0; v < n; ++v) col[v] += p[size_t(v) * 3 + size_t(axis)];
    }
    for (uint32_t v = 0; v < n; ++v) col[v] /= double(m);
    put_column(size_t(axis), a);
  }
  for (size_t k = 0; k < m; ++k) {
    const size_t base = size_t(frames[k]) * n;
    for (uint32_t v = 0; v < n; ++v) col[v] = mf.curvature[base + v];
    put_column(3 + 2 * k, b);
    for (uint32_t v = 0; v < n; ++v) col[v] = mf.torsion[base + v];
    put_column(4 + 2 * k, b);
  }
  return rows;
}

// Pieces are kept as per-vertex labels plus member lists; ids never move during a merge pass,
// so the tie rule "lower piece id" is the rule "smaller first vertex" of the header.
struct Pieces {
  std::vector<uint32_t> of_vertex;
  std::vector<std::vector<uint32_t>> members;
};

Pieces pieces_from_labels(const std::vector<uint32_t>& labels, uint32_t count) {
  Pieces p;
  p.of_vertex = labels;
  p.members.resize(count);
  for (uint32_t v = 0; v < labels.size(); ++v) p.members[labels[v]].push_back(v);
  return p;
}

// Step 2 / 4 of the header: merge pieces below min_size into the neighbour sharing most edges.
void merge_small(const VertexAdjacency& adj, Pieces& p, uint32_t min_size, uint32_t bound) {
  std::vector<uint32_t> order, targets;
  for (;;) {
    order.clear();
    for (uint32_t s = 0; s < p.members.size(); ++s) {
      if (!p.members[s].empty() && p.members[s].size() < min_size) order.push_back(s);
    }
    std::sort(order.begin(), order.end(), [&](uint32_t x, uint32_t y) {
      if (p.members[x].size() != p.members[y].size())
        return p.members[x].size() < p.members[y].size();
      return x < y;
    });
    bool merged = false;
    for (uint32_t s : order) {
      auto& ms = p.members[s];
      if (ms.empty() || ms.size() >= min_size) continue;
      targets.clear();
      for (uint32_t v : ms) {
        for (const uint32_t* q = adj.begin(v); q != adj.end(v); ++q) {
          if (p.of_vertex[*q] != s) targets.push_back(p.of_vertex[*q]);
        }
      }
      std::sort(targets.begin(), targets.end());
      uint32_t best = UINT32_MAX;
      size_t best_count = 0;
      for (size_t i = 0; i < targets.size();) {
        size_t j = i;
        while (j < targets.size() && targets[j] == targets[i]) ++j;
        const uint32_t t = targets[i];
        const bool fits = bound == 0 || ms.size() + p.members[t].size() <= bound;
        if (fits && j - i > best_count) {  // ascending ids: ties keep the lower id
          best_count = j - i;
          best = t;
        }
        i = j;
      }
      if (best == UINT32_MAX) continue;  // no neighbour (or none with room): stays alone
      for (uint32_t v : ms) p.of_vertex[v] = best;
      auto& mt = p.members[best];
      mt.insert(mt.end(), ms.begin(), ms.end());
      ms.clear();
      merged = true;
    }
    if (!merged) break;
  }
  for (auto& m : p.members) std::sort(m.begin(), m.end());
}

// Breadth-first order of a connected local graph from `start` (neighbours ascending).
std::vector<uint32_t> bfs_order(const VertexAdjacency& g, uint32_t start) {
  std::vector<uint32_t> order;
  order.reserve(g.num_vertices());
  std::vector<char> seen(g.num_vertices(), 0);
  order.push_back(start);
  seen[start] = 1;
  for (size_t h = 0; h < order.size(); ++h) {
    const uint32_t u = order[h];
    for (const uint32_t* q = g.begin(u); q != g.end(u); ++q) {
      if (!seen[*q]) {
        seen[*q] = 1;
        order.push_back(*q);
      }
    }
  }
  return order;
}

// Step 3 of the header, on one connected piece (ascending global vertex list).
void bisect(const VertexAdjacency& adj, std::vector<uint32_t> piece, uint32_t bound,
            std::vector<std::vector<uint32_t>>& out) {
  std::vector<std::vector<uint32_t>> work;
  work.push_back(std::move(piece));
  while (!work.empty()) {
    std::vector<uint32_t> cur = std::move(work.back());
    work.pop_back();
    const size_t size = cur.size();
    if (size <= bound) {
      out.push_back(std::move(cur));
      continue;
    }
    const VertexAdjacency sub = induced_subgraph(adj, cur);
    // Pseudo-peripheral start (double sweep): BFS slabs from an extremity cut a limb or a
    // body across, which keeps the rest in one piece far more often than a central start.
    const std::vector<uint32_t> sweep = bfs_order(sub, 0);
    const std::vector<uint32_t> order = bfs_order(sub, sweep.back());
    assert(order.size() == size);  // pieces are connected
    const size_t parts = (size + bound - 1) / bound;
    const size_t take = std::max<size_t>(1, size * (parts / 2) / parts);
    std::vector<uint32_t> side(size, 1);
    for (size_t i = 0; i < take; ++i) side[order[i]] = 0;
    std::vector<uint32_t> comp;
    const uint32_t ncomp = label_components(sub, side, comp);
    std::vector<uint32_t> comp_size(ncomp, 0);
    for (size_t i = 0; i < size; ++i) ++comp_size[comp[i]];
    // The largest component of the rest (lowest id on ties) is the second half.
    uint32_t keep = UINT32_MAX;
    for (size_t i = 0; i < size; ++i) {
      if (side[i] == 1 && (keep == UINT32_MAX || comp_size[comp[i]] > comp_size[keep] ||
                           (comp_size[comp[i]] == comp_size[keep] && comp[i] < keep))) {
        keep = comp[i];
      }
    }
    std::vector<uint32_t> first, second;
    for (size_t i = 0; i < size; ++i) (comp[i] == keep ? second : first).push_back(cur[i]);
    work.push_back(std::move(second));
    work.push_back(std::move(first));
  }
}

// Builds the segments of one cluster from k-means labels.
std::vector<uint32_t> gft_segments(const VertexAdjacency& adj, const std::vector<uint32_t>& labels,
                                   const AnalysisOptions& o, uint32_t& count) {
  std::vector<uint32_t> comp;
  const uint32_t ncomp = label_components(adj, labels, comp);
  Pieces p = pieces_from_labels(comp, ncomp);
  merge_small(adj, p, o.min_segment_size, 0);
  if (o.max_segment_size > 0) {
    std::vector<std::vector<uint32_t>> split;
    for (auto& m : p.members) {
      if (!m.empty()) bisect(adj, std::move(m), o.max_segment_size, split);
    }
    p.members = std::move(split);
    for (uint32_t s = 0; s < p.members.size(); ++s)
      for (uint32_t v : p.members[s]) p.of_vertex[v] = s;
    merge_small(adj, p, o.min_segment_size, o.max_segment_size);
  }
  // Renumber by smallest vertex: scanning vertices in order meets each piece first at its
  // smallest vertex.
  constexpr uint32_t kNone = UINT32_MAX;
  std::vector<uint32_t> remap(p.members.size(), kNone);
  std::vector<uint32_t> seg(p.of_vertex.size());
  count = 0;
  for (size_t v = 0; v < seg.size(); ++v) {
    uint32_t& r = remap[p.of_vertex[v]];
    if (r == kNone) r = count++;
    seg[v] = r;
  }
  return seg;
}

// Segments one cluster (its frames are set) from k-means labels, replacing any earlier
// segmentation of it.
void segment_cluster(const Animation& anim, const MotionFeatures& mf, const VertexAdjacency& adj,
                     Cluster& cl, int segments, uint64_t stream, const AnalysisOptions& o,
                     ThreadPool& pool) {
  size_t dim = 0;
  const std::vector<float> rows = spatial_rows(anim, mf, cl.frames, o.alpha, dim);
  const KMeansResult km = kmeans_points(rows.data(), anim.num_vertices, dim,
                                        kmeans_options(o, segments, stream), &pool);
  uint32_t count = 0;
  cl.segment_of_vertex = gft_segments(adj, km.labels, o, count);
  cl.segments.assign(count, Segment{});
  for (uint32_t v = 0; v < anim.num_vertices; ++v)
    cl.segments[cl.segment_of_vertex[v]].vertices.push_back(v);
  // Mean |R| per segment over the cluster's frames, summed in frame then vertex order.
  std::vector<double> sum(count, 0.0);
  for (uint32_t fr : cl.frames) {
    const float* r = mf.strength.data() + size_t(fr) * anim.num_vertices;
    for (uint32_t v = 0; v < anim.num_vertices; ++v)
      sum[cl.segment_of_vertex[v]] += std::fabs(double(r[v]));
  }
  for (uint32_t s = 0; s < count; ++s) {
    cl.segments[s].mean_strength =
        sum[s] / (double(cl.segments[s].vertices.size()) * double(cl.frames.size()));
  }
  // Groups: the k-means segment each coded segment mostly came from.
  constexpr uint32_t kNone = UINT32_MAX;
  std::vector<uint32_t> group_of_label(size_t(segments), kNone);
  cl.group_of_segment.assign(count, 0);
  cl.groups.clear();
  for (uint32_t s = 0; s < count; ++s) {
    std::vector<uint32_t> votes(size_t(segments), 0);
    for (uint32_t v : cl.segments[s].vertices) ++votes[km.labels[v]];
    const uint32_t label = uint32_t(std::max_element(votes.begin(), votes.end()) - votes.begin());
    if (group_of_label[label] == kNone) {
      group_of_label[label] = uint32_t(cl.groups.size());
      cl.groups.emplace_back();
    }
    cl.group_of_segment[s] = group_of_label[label];
    cl.groups[group_of_label[label]].segments.push_back(s);
  }
  for (SegmentGroup& group : cl.groups) {
    double total = 0, vertices = 0;
    for (uint32_t s : group.segments) {
      total += sum[s];
      vertices += double(cl.segments[s].vertices.size());
    }
    group.mean_strength = total / (vertices * double(cl.frames.size()));
  }
}

// =============================================================================================
// 7. Motion classes

void assign_motion_classes(AnalysisResult& r, const AnalysisOptions& o) {
  std::vector<double> all;
  for (const Cluster& c : r.clusters)
    for (const SegmentGroup& g : c.groups) all.push_back(g.mean_strength);
  std::sort(all.begin(), all.end());
  double steady = 0, drastic = 0;
  if (!all.empty()) {
    steady = all[all.size() / 3];
    drastic = all[(2 * all.size()) / 3];
  }
  if (o.steady_threshold >= 0) steady = o.steady_threshold;
  if (o.drastic_threshold >= 0) drastic = o.drastic_threshold;
  if (drastic < steady) steady = drastic;
  r.steady_threshold = steady;
  r.drastic_threshold = drastic;
  for (Cluster& c : r.clusters) {
    for (SegmentGroup& g : c.groups) {
      g.motion_class = g.mean_strength >= drastic ? MotionClass::kDrastic
                       : g.mean_strength < steady ? MotionClass::kSteady
                                                  : MotionClass::kGentle;
      for (uint32_t s : g.segments) c.segments[s].motion_class = g.motion_class;
    }
  }
}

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

}  // namespace

// =============================================================================================
// Public entry points

MotionFeatures compute_motion_features(const Animation& anim, double lambda, int threads) {
  ThreadPool pool(threads);
  return features_impl(anim, lambda, pool);
}

int choose_clusters(const MotionFeatures& features, const AnalysisOptions& options) {
  ThreadPool pool(options.threads);
  return choose_clusters_gram(frame_gram(features, pool), options);
}

int choose_segments(uint32_t num_vertices) {
  const long s = std::clamp(std::lround(double(num_vertices) / 600.0), 2L, 12L);
  return int(std::max(1L, std::min(s, long(num_vertices))));
}

namespace {

// Temporal clustering of r.features (options.clusters; 0 = automatic): sets cluster_of_frame,
// chosen_clusters and the clusters' frames; the clusters have no segments yet.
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

void segment_clusters_impl(const Animation& anim, const AnalysisOptions& options, AnalysisResult& r,
                           ThreadPool& pool) {
  const Stopwatch t0;
  const int s = options.segments > 0 ? options.segments : choose_segments(anim.num_vertices);
  r.chosen_segments = s;
  const VertexAdjacency adj = build_vertex_adjacency(anim.num_vertices, anim.triangles);
  for (uint32_t c = 0; c < r.clusters.size(); ++c) {
    segment_cluster(anim, r.features, adj, r.clusters[c], s, kSpatialStreamBase + c, options, pool);
  }
  assign_motion_classes(r, options);
  r.times.spatial_s = t0.seconds();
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

std::vector<int> segment_candidates(uint32_t num_vertices) {
  const int rule = choose_segments(num_vertices);
  std::vector<int> out = {rule};
  for (int s : {8, 16}) {
    if (s != rule && uint32_t(s) <= num_vertices) out.push_back(s);
  }
  return out;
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

// =============================================================================================
// 9. Curve comparison

namespace {
std::vector<double> resample(const std::vector<double>& c, size_t len) {
  std::vector<double> out(len);
  for (size_t i = 0; i < len; ++i) {
    const double t = len == 1 ? 0.0 : double(i) * double(c.size() - 1) / double(len - 1);
    const size_t i0 = std::min(size_t(t), c.size() - 1), i1 = std::min(i0 + 1, c.size() - 1);
    const double w = t - double(i0);
    out[i] = c[i0] * (1.0 - w) + c[i1] * w;
  }
  double mean = 0;
  for (double v : out) mean += v;
  mean /= double(len);
  if (mean != 0 && std::isfinite(mean))
    for (double& v : out) v /= mean;
  return out;
}

uint32_t map_frame(size_t i, size_t len, size_t frames) {
  if (len <= 1) return 0;
  return uint32_t(std::lround(double(i) * double(frames - 1) / double(len - 1)));
}
}  // namespace

CurveComparison compare_motion_curves(const std::vector<double>& a, const std::vector<double>& b) {
  assert(!a.empty() && !b.empty());
  CurveComparison r;
  const size_t len = std::max(a.size(), b.size());
  r.samples = uint32_t(len);
  r.a = resample(a, len);
  r.b = resample(b, len);
  std::vector<double> diff(len);
  double sum_diff = 0, sum_mass = 0;
  for (size_t i = 0; i < len; ++i) {
    diff[i] = std::fabs(r.a[i] - r.b[i]);
    sum_diff += diff[i];
    sum_mass += std::fabs(r.a[i]) + std::fabs(r.b[i]);
  }
  r.score = sum_mass > 0 ? std::clamp(1.0 - sum_diff / sum_mass, 0.0, 1.0) : 1.0;
  double ma = 0, mb = 0;
  for (size_t i = 0; i < len; ++i) {
    ma += r.a[i];
    mb += r.b[i];
  }
  ma /= double(len);
  mb /= double(len);
  double sab = 0, saa = 0, sbb = 0;
  for (size_t i = 0; i < len; ++i) {
    sab += (r.a[i] - ma) * (r.b[i] - mb);
    saa += (r.a[i] - ma) * (r.a[i] - ma);
    sbb += (r.b[i] - mb) * (r.b[i] - mb);
  }
  r.correlation = saa > 0 && sbb > 0 ? sab / std::sqrt(saa * sbb) : 0.0;
  const double mean_diff = sum_diff / double(len);
  size_t imax = 0, imin = 0, iavg = 0;
  for (size_t i = 1; i < len; ++i) {
    if (diff[i] > diff[imax]) imax = i;
    if (diff[i] < diff[imin]) imin = i;
    if (std::fabs(diff[i] - mean_diff) < std::fabs(diff[iavg] - mean_diff)) iavg = i;
  }
  auto sample = [&](size_t i) {
    CurveComparison::Sample s;
    s.index = uint32_t(i);
    s.frame_a = map_frame(i, len, a.size());
    s.frame_b = map_frame(i, len, b.size());
    s.difference = diff[i];
    return s;
  };
  r.largest = sample(imax);
  r.average = sample(iavg);
  r.smallest = sample(imin);
  return r;
}

}  // namespace mocast
