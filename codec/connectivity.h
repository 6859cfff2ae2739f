// Lossless triangle-connectivity coder (sent once per sequence, ALGORITHM.md §6).
//
// Method: an Edgebreaker-style region growing (Rossignac's CLERS traversal) over a closed,
// oriented 2-manifold that the encoder derives from the input:
//   1. Triangles that would break an oriented edge-manifold (degenerate ones, duplicates, a
//      third triangle on an edge, a triangle whose orientation disagrees with its neighbour)
//      are set aside, greedily in input order, into a fallback list coded verbatim.
//   2. Non-manifold vertices (two or more triangle fans meeting at one vertex, "bowties") are
//      split into one traversal vertex per fan; the stream records which traversal vertices are
//      the same mesh vertex.
//   3. Every boundary loop (hole) is closed by a fan to a dummy vertex; the decoder drops the
//      triangles on dummy vertices.
// The traversal codes one symbol per triangle: C (new vertex), L / R (the tip is the boundary
// neighbour on one side), E (a boundary loop of three closes), S (the tip is elsewhere on the
// current loop: its offset along the loop is sent) and M (the tip is on another loop, which
// only happens on handles: the loop and offset are sent). Symbols and offsets go through the
// adaptive binary range coder (common/bitio.h) with the previous symbol as context. Explicit
// S offsets make any genus decodable without Edgebreaker's offset pre-pass.
//
// Triangle order is NOT preserved: the decoder returns the traversal triangles in traversal
// order, then the fallback triangles. Each triangle keeps its cyclic orientation (its first
// vertex may be rotated). Vertex numbering is the traversal order (see new_to_old).
//
// Thread safety: free functions without shared state.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "common/status.h"

namespace mocast {

struct ConnectivityEncoding {
  std::vector<uint8_t> bytes;
  // The coder numbers vertices in its traversal order: new_to_old[new_index] = original index.
  // A permutation of 0..N-1: vertices reached by the traversal first (in order of first
  // appearance), then vertices used only by fallback triangles (ascending), then unreferenced
  // vertices (ascending).
  std::vector<uint32_t> new_to_old;
};

// Encodes `triangles` (3 indices each, all < num_vertices: a caller bug otherwise, asserted).
// Always lossless; any triangle soup is accepted. Deterministic: same input, same bytes.
ConnectivityEncoding encode_connectivity(const std::vector<uint32_t>& triangles, uint32_t num_vertices);

struct DecodedConnectivity {
  uint32_t num_vertices = 0;
  std::vector<uint32_t> triangles;  // in the new numbering, 3 indices each
};

// Decodes a stream made by encode_connectivity. Safe on untrusted bytes: never reads outside
// [data, data + size); every count is checked against max_vertices / max_triangles and the bytes
// left before anything is allocated. Errors: kTruncated (the stream ends early), kLimit (a count
// beyond the limits), kCorrupt (inconsistent content), kVersion (unknown format version).
StatusOr<DecodedConnectivity> decode_connectivity(const uint8_t* data, size_t size, uint32_t max_vertices,
                                                  uint32_t max_triangles);

}  // namespace mocast
