// The payloads of the base-packet sections META, MAPS and RDTB and the framing of a CHNK
// payload, written and read by one pair of functions each so that encoder and decoder stay
// symmetric (codec/FORMAT.md gives the byte layout). Readers are safe on untrusted bytes.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "codec/mesh_graph.h"
#include "codec/motion_class.h"
#include "codec/stream_layout.h"
#include "common/status.h"

namespace mocast {

struct StreamHeader {
  std::string name;
  float frame_rate = 30;
  uint32_t num_vertices = 0;
  uint32_t num_frames = 0;
  uint32_t num_triangles = 0;
  double step = 0;           // quantisation step of the GFT coefficients
  uint32_t chunk_count = 0;  // CHNK sections, the base's included
  bool has_vertex_order = false;
  // Informational: the analysis settings the encoder used.
  float alpha = 0;
  uint32_t clusters = 0;
  // ||B - E(B)||^2 of the original (squared position units): the KG error's denominator, so
  // that the energy a frame-skipping session does not receive can be turned into a KG error.
  double signal_energy = 0;
  // Bounding box of the original over all frames. The step is at most its diagonal (the
  // encoder's coarsest), and decoded positions are clamped to the box widened by kBoxMargin of
  // its diagonal on every side: a decoder never outputs what no encoder could have meant.
  std::array<float, 3> box_min{0, 0, 0}, box_max{0, 0, 0};
  double box_diagonal() const;
};
inline constexpr double kBoxMargin = 0.25;
std::vector<uint8_t> write_meta(const StreamHeader& header);
StatusOr<StreamHeader> read_meta(const uint8_t* data, size_t size);

// Frame clusters, segment labels, groups with their classes and mode scales, and the top
// plane of every block (stream_layout.h order).
struct StreamMaps : LayoutMaps {
  std::vector<int8_t> block_top_plane;
};
// Bounds a decoder enforces (codec/FORMAT.md, "MAPS"): the largest segment (its GFT basis is a
// dense eigensolve on the client) and the modes of a group (also at most 3 x its cluster's
// frames and its vertex count: the rank of its trajectory matrix).
inline constexpr uint32_t kMaxSegmentVertices = 1024;
inline constexpr uint32_t kMaxModes = 4096;
// Coded against the mesh (`adjacency`: build_vertex_adjacency of CONN's triangles, coded
// numbering), so a reader needs CONN decoded first. The reader checks every value against the
// header and the bounds above, and stops at the first decision past the section's end.
std::vector<uint8_t> write_maps(const StreamMaps& maps, const VertexAdjacency& adjacency);
StatusOr<StreamMaps> read_maps(const uint8_t* data, size_t size, const StreamHeader& header,
                               const VertexAdjacency& adjacency);

// One row per CHNK: what a receiver has after it, measured by the encoder.
struct RdEntry {
  uint64_t end_byte = 0;             // end offset of the chunk in the file (bytes received so far)
  float significant_fraction = 0;    // of the non-zero quantised coefficients
  float kg_error = 0;                // percent, consensus form
};
std::vector<uint8_t> write_rd_table(const std::vector<RdEntry>& table);
StatusOr<std::vector<RdEntry>> read_rd_table(const uint8_t* data, size_t size, uint32_t chunk_count);

// CHNK payload: varint first unit, varint unit count, u8 flags (with kChunkFiltered: varint k1,
// varint k2), then kLaneCount varint lane lengths in bytes, then the lanes' range-coded bytes
// in lane order (codec/stream_layout.h, lane_of_block). A filtered chunk (server-side frame
// skipping) has the lanes its session does not receive emptied (length 0).
inline constexpr uint8_t kChunkFiltered = 1;
struct ChunkHeader {
  uint64_t first_unit = 0;
  uint64_t unit_count = 0;
  uint8_t flags = 0;
  uint32_t k1 = 1, k2 = 1;  // present when filtered
  std::array<uint64_t, kLaneCount> lane_bytes{};
  size_t data_offset = 0;   // byte offset of lane 0's data within the payload (set by read)
};
// Header, lane table and the lanes' bytes (lanes.size() == kLaneCount; lane_bytes is taken from
// the lanes).
std::vector<uint8_t> write_chunk(ChunkHeader header, const std::vector<std::vector<uint8_t>>& lanes);
// Bytes of the header and lane table write_chunk writes for `header.lane_bytes`.
uint64_t chunk_header_bytes(const ChunkHeader& header);
// Reads the header and lane table. The lane lengths are not checked against `size`: a chunk
// cut short by a truncated transfer is legal (the caller knows whether it expects it whole).
StatusOr<ChunkHeader> read_chunk_header(const uint8_t* data, size_t size, uint64_t total_units);

}  // namespace mocast
