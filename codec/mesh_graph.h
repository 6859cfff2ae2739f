// Vertex graph of a triangle mesh: adjacency in compressed sparse row form, connected
// components, induced subgraphs. Shared by the analysis (segment connectivity) and the GFT
// (segment Laplacians), so its order rules are part of the format: the decoder rebuilds the
// same graph from the same triangles and must get the same neighbour order.
//
// Why not OpenMesh: its half-edge structure refuses non-manifold faces (the MD2/MD3 and many
// real meshes have them; OpenMesh drops such faces on add_face), and the GFT needs only vertex
// adjacency with a neighbour order that is part of the format. A flat CSR array built from the
// triangle list is exact for any triangle soup, deterministic and cache-friendly. For the same
// reasons the OBJ reader is hand-written (OpenMesh's reader also merges or drops vertices).
//
// Thread safety: all functions are pure; a VertexAdjacency may be read from many threads.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace mocast {

// Undirected simple graph over vertices 0..n-1 in CSR form. The neighbours of v are
// neighbors[offsets[v] .. offsets[v+1]), strictly ascending: no duplicates, no self loops.
struct VertexAdjacency {
  std::vector<uint32_t> offsets;    // num_vertices() + 1 entries, offsets[0] == 0
  std::vector<uint32_t> neighbors;  // 2 * number of undirected edges entries

  uint32_t num_vertices() const { return offsets.empty() ? 0 : uint32_t(offsets.size() - 1); }
  size_t num_edges() const { return neighbors.size() / 2; }  // undirected edges
  uint32_t degree(uint32_t v) const { return offsets[v + 1] - offsets[v]; }
  const uint32_t* begin(uint32_t v) const { return neighbors.data() + offsets[v]; }
  const uint32_t* end(uint32_t v) const { return neighbors.data() + offsets[v + 1]; }
};

// Graph of the triangle edges over `num_vertices` vertices. Every triangle contributes its
// three edges; repeated edges collapse to one, and an edge between equal indices (a degenerate
// triangle) is dropped. Vertices used by no triangle are isolated (degree 0).
// Precondition (asserted): triangles.size() % 3 == 0 and every index < num_vertices; callers
// pass an animation that passed validate().
VertexAdjacency build_vertex_adjacency(uint32_t num_vertices,
                                       const std::vector<uint32_t>& triangles);

// Connected components of the subgraph that keeps only edges whose two ends carry the same
// label (labels.size() == num_vertices()). Writes the component of each vertex into
// `component` and returns the number of components. Components are numbered in order of their
// smallest vertex, so the numbering is deterministic. With all labels equal this gives the
// components of the whole mesh.
uint32_t label_components(const VertexAdjacency& adj, const std::vector<uint32_t>& labels,
                          std::vector<uint32_t>& component);

// True when `vertices` (ascending, non-empty, each < num_vertices()) induce a connected
// subgraph. A single vertex is connected.
bool is_connected_subset(const VertexAdjacency& adj, const std::vector<uint32_t>& vertices);

// The subgraph induced by `vertices` (ascending, unique, each < num_vertices()), renumbered
// locally: local vertex k is vertices[k]. Neighbour order stays ascending (the renumbering is
// monotone). This is the graph whose Laplacian the GFT of a segment uses.
VertexAdjacency induced_subgraph(const VertexAdjacency& adj, const std::vector<uint32_t>& vertices);

}  // namespace mocast
