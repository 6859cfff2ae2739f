// Spatial segmentation of each frame cluster into connected, size-bounded segments and their
// groups (§3 of the analysis, with the GFT suitability rules), and the choice of S. Contracts
// are in analysis.h.
#include <algorithm>
#include <cassert>
#include <cmath>

#include "codec/analysis.h"
#include "codec/analysis_detail.h"
#include "codec/kmeans.h"
#include "codec/mesh_graph.h"
#include "common/timer.h"

namespace mocast {

using namespace analysis_detail;

namespace {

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

}  // namespace

int choose_segments(uint32_t num_vertices) {
  const long s = std::clamp(std::lround(double(num_vertices) / 600.0), 2L, 12L);
  return int(std::max(1L, std::min(s, long(num_vertices))));
}

std::vector<int> segment_candidates(uint32_t num_vertices) {
  const int rule = choose_segments(num_vertices);
  std::vector<int> out = {rule};
  for (int s : {8, 16}) {
    if (s != rule && uint32_t(s) <= num_vertices) out.push_back(s);
  }
  return out;
}

namespace analysis_detail {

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

}  // namespace analysis_detail

}  // namespace mocast
