// The VORD section: the permutation from the coded vertex numbering (connectivity traversal
// order) back to the input's order, so a decoded animation lines up with its original.
//
// Coded against the mesh: both sides visit the vertices in coded order and predict each one's
// original index from what the triangles already tell (the previous vertex's index + 1, the
// decoded neighbours' indices +- 1, parallelogram completions of index triples across an edge).
// A hit names its candidate; a miss codes the rank distance, among the indices not used yet,
// from the decoded neighbours' median index. Input orders from modelling tools keep neighbours
// at nearby indices, which is what the candidates exploit. Bits go through the adaptive binary
// range coder (common/bitio.h). codec/FORMAT.md "VORD" is the specification.
#pragma once

#include <cstdint>
#include <vector>

#include "codec/mesh_graph.h"
#include "common/status.h"

namespace mocast {

// new_to_old[coded index] = original index; `triangles` are the decoder's triangles in the
// coded numbering (what CONN decodes to), 3 indices each, all < new_to_old.size(), and
// `adjacency` their build_vertex_adjacency over new_to_old.size() vertices (both sides have it
// already for the GFT, so the section's coder does not build its own).
std::vector<uint8_t> write_vertex_order(const std::vector<uint32_t>& new_to_old, const std::vector<uint32_t>& triangles,
                                        const VertexAdjacency& adjacency);
// Safe on untrusted bytes: a stream that ends early, or names an index out of range or used
// twice, is a kCorrupt error. The result is a permutation of 0..num_vertices-1.
// The result has adjacency.num_vertices() entries.
StatusOr<std::vector<uint32_t>> read_vertex_order(const uint8_t* data, size_t size,
                                                  const std::vector<uint32_t>& triangles,
                                                  const VertexAdjacency& adjacency);

}  // namespace mocast
