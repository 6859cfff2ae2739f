#include "codec/stream_description.h"

#include <string>
#include <utility>

namespace mocast {
namespace {

const uint8_t* section_data(const uint8_t* file, const SectionEntry& e) { return file + e.offset; }

}  // namespace

StatusOr<StreamDescription> describe_stream(const uint8_t* data, size_t size) {
  StreamDescription d;
  MOCAST_ASSIGN_OR_RETURN(d.index, read_container_index(data, size));
  if (size < d.index.base_end) {
    return make_error(ErrorCode::kTruncated, "base packet incomplete: " + std::to_string(size) + " of " +
                                                 std::to_string(d.index.base_end) + " bytes");
  }
  for (const SectionEntry& e : d.index.sections) {
    if (e.offset + e.length <= d.index.base_end) MOCAST_RETURN_IF_ERROR(check_section(data, size, e));
  }
  const SectionEntry& meta = *d.index.find(kSectionMeta);
  MOCAST_ASSIGN_OR_RETURN(d.header, read_meta(section_data(data, meta), size_t(meta.length)));
  const StreamHeader& h = d.header;
  if (h.chunk_count != d.index.chunk_sections.size()) {
    return make_error(ErrorCode::kCorrupt, "META declares " + std::to_string(h.chunk_count) + " chunks, index has " +
                                               std::to_string(d.index.chunk_sections.size()));
  }
  const SectionEntry& conn = *d.index.find(kSectionConnectivity);
  MOCAST_ASSIGN_OR_RETURN(DecodedConnectivity decoded,
                          decode_connectivity(section_data(data, conn), size_t(conn.length), h.num_vertices,
                                              h.num_triangles));
  if (decoded.num_vertices != h.num_vertices || decoded.triangles.size() != size_t(h.num_triangles) * 3) {
    return make_error(ErrorCode::kCorrupt, "CONN does not match the vertex and triangle counts of META");
  }
  d.coded_triangles = std::move(decoded.triangles);
  d.adjacency = build_vertex_adjacency(h.num_vertices, d.coded_triangles);
  const SectionEntry& maps_entry = *d.index.find(kSectionMaps);
  MOCAST_ASSIGN_OR_RETURN(StreamMaps maps, read_maps(section_data(data, maps_entry), size_t(maps_entry.length), h,
                                                     d.adjacency));
  d.layout = make_stream_layout(h.num_vertices, maps);
  if (maps.block_top_plane.size() != d.layout.blocks.size()) {
    return make_error(ErrorCode::kCorrupt, "MAPS has " + std::to_string(maps.block_top_plane.size()) +
                                               " block planes for " + std::to_string(d.layout.blocks.size()) +
                                               " blocks");
  }
  d.layout.block_top_plane = std::move(maps.block_top_plane);
  const SectionEntry& rd = *d.index.find(kSectionRdTable);
  MOCAST_ASSIGN_OR_RETURN(d.rd_table, read_rd_table(section_data(data, rd), size_t(rd.length), h.chunk_count));
  return d;
}

}  // namespace mocast
