#include "codec/chunk_filter.h"

#include <algorithm>
#include <cassert>


namespace mocast {

StatusOr<ChunkFilter> ChunkFilter::build(const std::vector<uint8_t>& file) {
  MOCAST_ASSIGN_OR_RETURN(const StreamDescription description, describe_stream(file.data(), file.size()));
  return build(file, description);
}

StatusOr<ChunkFilter> ChunkFilter::build(const std::vector<uint8_t>& file, const StreamDescription& description) {
  ChunkFilter filter;
  filter.file_bytes_ = file.size();
  const ContainerIndex& index = description.index;
  const uint64_t total_units = description.layout.units().size();
  filter.chunks_.resize(index.chunk_sections.size());
  for (uint32_t i = 0; i < filter.chunks_.size(); ++i) {
    const SectionEntry& e = index.sections[index.chunk_sections[i]];
    ChunkLanes& c = filter.chunks_[i];
    c.offset = e.offset;
    c.length = e.length;
    if (i == 0) continue;  // the base chunk is part of the base packet and never filtered
    if (e.offset + e.length > file.size()) {
      return make_error(ErrorCode::kTruncated, "chunk " + std::to_string(i) + " runs past the end of the file");
    }
    MOCAST_RETURN_IF_ERROR(check_section(file.data(), file.size(), e).with_context("chunk " + std::to_string(i)));
    MOCAST_ASSIGN_OR_RETURN(c.header, read_chunk_header(file.data() + e.offset, size_t(e.length), total_units));
    uint64_t lane_total = 0;
    for (uint64_t length : c.header.lane_bytes) lane_total += length;
    if (c.header.flags != 0 || c.header.data_offset + lane_total != e.length) {
      return make_error(ErrorCode::kCorrupt, "chunk " + std::to_string(i) + ": lane table does not match its length");
    }
  }
  return filter;
}

uint64_t ChunkFilter::payload_size(uint32_t chunk, const FrameSkip& skip) const {
  assert(chunk >= 1 && chunk < chunks_.size());
  const ChunkLanes& c = chunks_[chunk];
  if (!skip.active()) return c.length;
  ChunkHeader header = filtered_header(c.header, skip);
  uint64_t lane_total = 0;
  bool drops = false;
  for (uint32_t lane = 0; lane < kLaneCount; ++lane) {
    if (is_lane_sent(lane, skip)) {
      header.lane_bytes[lane] = c.header.lane_bytes[lane];
      lane_total += header.lane_bytes[lane];
    } else {
      drops |= c.header.lane_bytes[lane] > 0;
    }
  }
  // With nothing to drop the file's own bytes go out: the decoder can check those by CRC.
  return drops ? chunk_header_bytes(header) + lane_total : c.length;
}

ChunkHeader ChunkFilter::filtered_header(const ChunkHeader& original, const FrameSkip& skip) {
  ChunkHeader h;
  h.first_unit = original.first_unit;
  h.unit_count = original.unit_count;
  h.flags = kChunkFiltered;
  h.k1 = temporal_spacing(skip.k1);  // what is served: sessions with the same spacings share it
  h.k2 = temporal_spacing(skip.k2);
  return h;
}

std::vector<uint8_t> ChunkFilter::payload(const std::vector<uint8_t>& file, uint32_t chunk, const FrameSkip& skip) const {
  assert(file.size() == file_bytes_);
  assert(chunk >= 1 && chunk < chunks_.size());
  const ChunkLanes& c = chunks_[chunk];
  const uint8_t* original = file.data() + c.offset;
  if (payload_size(chunk, skip) == c.length) return {original, original + c.length};
  std::vector<std::vector<uint8_t>> lanes(kLaneCount);
  const uint8_t* lane_data = original + c.header.data_offset;
  for (uint32_t lane = 0; lane < kLaneCount; ++lane) {
    const size_t length = size_t(c.header.lane_bytes[lane]);
    if (is_lane_sent(lane, skip)) lanes[lane].assign(lane_data, lane_data + length);
    lane_data += length;
  }
  return write_chunk(filtered_header(c.header, skip), lanes);
}

}  // namespace mocast
