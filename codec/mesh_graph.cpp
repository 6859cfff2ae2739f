#include "codec/mesh_graph.h"

#include <algorithm>
#include <cassert>
#include <limits>

namespace mocast {

VertexAdjacency build_vertex_adjacency(uint32_t num_vertices,
                                       const std::vector<uint32_t>& triangles) {
  assert(triangles.size() % 3 == 0);
  VertexAdjacency adj;
  // Two passes (count, fill) into CSR, then sort and deduplicate each row in place: no
  // per-vertex allocations, which matters at 10^4-10^5 vertices.
  std::vector<uint32_t> count(size_t(num_vertices) + 1, 0);
  auto for_each_edge = [&](auto&& fn) {
    for (size_t t = 0; t + 2 < triangles.size(); t += 3) {
      const uint32_t a = triangles[t], b = triangles[t + 1], c = triangles[t + 2];
      assert(a < num_vertices && b < num_vertices && c < num_vertices);
      if (a != b) fn(a, b);
      if (b != c) fn(b, c);
      if (c != a) fn(c, a);
    }
  };
  for_each_edge([&](uint32_t u, uint32_t v) {
    ++count[u];
    ++count[v];
  });
  std::vector<uint32_t> start(size_t(num_vertices) + 1, 0);
  for (uint32_t v = 0; v < num_vertices; ++v) start[v + 1] = start[v] + count[v];
  std::vector<uint32_t> raw(start[num_vertices]);
  std::vector<uint32_t> fill(start.begin(), start.end() - 1);
  for_each_edge([&](uint32_t u, uint32_t v) {
    raw[fill[u]++] = v;
    raw[fill[v]++] = u;
  });
  adj.offsets.assign(size_t(num_vertices) + 1, 0);
  adj.neighbors.reserve(raw.size());
  for (uint32_t v = 0; v < num_vertices; ++v) {
    auto first = raw.begin() + start[v], last = raw.begin() + start[v + 1];
    std::sort(first, last);
    last = std::unique(first, last);
    adj.neighbors.insert(adj.neighbors.end(), first, last);
    adj.offsets[v + 1] = uint32_t(adj.neighbors.size());
  }
  return adj;
}

uint32_t label_components(const VertexAdjacency& adj, const std::vector<uint32_t>& labels,
                          std::vector<uint32_t>& component) {
  const uint32_t n = adj.num_vertices();
  assert(labels.size() == n);
  constexpr uint32_t kNone = std::numeric_limits<uint32_t>::max();
  component.assign(n, kNone);
  std::vector<uint32_t> stack;
  uint32_t count = 0;
  // Seeds are visited in ascending vertex order, so component ids follow smallest vertices.
  for (uint32_t seed = 0; seed < n; ++seed) {
    if (component[seed] != kNone) continue;
    component[seed] = count;
    stack.assign(1, seed);
    while (!stack.empty()) {
      const uint32_t u = stack.back();
      stack.pop_back();
      for (const uint32_t* p = adj.begin(u); p != adj.end(u); ++p) {
        if (component[*p] == kNone && labels[*p] == labels[u]) {
          component[*p] = count;
          stack.push_back(*p);
        }
      }
    }
    ++count;
  }
  return count;
}

bool is_connected_subset(const VertexAdjacency& adj, const std::vector<uint32_t>& vertices) {
  if (vertices.size() <= 1) return true;
  const VertexAdjacency sub = induced_subgraph(adj, vertices);
  std::vector<char> seen(vertices.size(), 0);
  std::vector<uint32_t> stack{0};
  seen[0] = 1;
  size_t reached = 1;
  while (!stack.empty()) {
    const uint32_t u = stack.back();
    stack.pop_back();
    for (const uint32_t* p = sub.begin(u); p != sub.end(u); ++p) {
      if (!seen[*p]) {
        seen[*p] = 1;
        ++reached;
        stack.push_back(*p);
      }
    }
  }
  return reached == vertices.size();
}

VertexAdjacency induced_subgraph(const VertexAdjacency& adj,
                                 const std::vector<uint32_t>& vertices) {
  VertexAdjacency sub;
  sub.offsets.assign(vertices.size() + 1, 0);
  for (size_t k = 0; k < vertices.size(); ++k) {
    const uint32_t v = vertices[k];
    assert(v < adj.num_vertices());
    assert(k == 0 || vertices[k - 1] < v);
    // Neighbours are ascending, so their local indices (positions in `vertices`) are too.
    for (const uint32_t* p = adj.begin(v); p != adj.end(v); ++p) {
      auto it = std::lower_bound(vertices.begin(), vertices.end(), *p);
      if (it != vertices.end() && *it == *p)
        sub.neighbors.push_back(uint32_t(it - vertices.begin()));
    }
    sub.offsets[k + 1] = uint32_t(sub.neighbors.size());
  }
  return sub;
}

}  // namespace mocast
