// What the base packet of a .mocast file says (index, META, CONN, MAPS, RDTB), read without
// rebuilding bases or touching the refinement chunks: enough to describe a file (catalog,
// `mocast info`), to cut its chunks (codec/chunk_filter.h) and to open a decoder. CONN is
// decoded because MAPS is coded against the mesh. Safe on untrusted bytes.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "codec/connectivity.h"
#include "codec/container.h"
#include "codec/mesh_graph.h"
#include "codec/stream_header.h"
#include "codec/stream_layout.h"
#include "common/status.h"

namespace mocast {

// The base packet's description. describe_stream needs the whole base packet in `data` (the
// file prefix [0, base_end); kTruncated otherwise) and makes the same checks as
// ProgressiveDecoder::open() (codec/decoder.h) on the sections it reads: index, base CRCs, META,
// CONN, MAPS, RDTB.
struct StreamDescription {
  ContainerIndex index;
  StreamHeader header;
  std::vector<uint32_t> coded_triangles;  // CONN, in the coded numbering
  VertexAdjacency adjacency;              // of coded_triangles
  StreamLayout layout;  // with the block top planes
  std::vector<RdEntry> rd_table;
};
StatusOr<StreamDescription> describe_stream(const uint8_t* data, size_t size);

}  // namespace mocast
