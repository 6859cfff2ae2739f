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

namespace {

ChunkHeader filtered_header(const ChunkHeader& original, const FrameSkip& skip) {
  ChunkHeader h;
  h.first_unit = original.first_unit;
  h.unit_count = original.unit_count;
  h.flags = kChunkFiltered;
  h.k1 = temporal_spacing(skip.k1);  // what is served: sessions with the same spacings share it
  h.k2 = temporal_spacing(skip.k2);
  for (uint32_t lane = 0; lane < kLaneCount; ++lane) {
    if (is_lane_sent(lane, skip)) h.lane_bytes[lane] = original.lane_bytes[lane];
  }
  return h;
}

// Does `skip` drop a lane with bytes? Otherwise the file's own bytes go out: the decoder can
// check those by CRC.
bool drops_bytes(const ChunkHeader& header, const FrameSkip& skip) {
  if (!skip.active()) return false;
  for (uint32_t lane = 0; lane < kLaneCount; ++lane) {
    if (!is_lane_sent(lane, skip) && header.lane_bytes[lane] > 0) return true;
  }
  return false;
}

}  // namespace

std::vector<ByteRange> sent_chunk_ranges(const ChunkHeader& header, uint64_t length, const FrameSkip& skip) {
  if (!drops_bytes(header, skip)) return {ByteRange{0, length}};
  std::vector<ByteRange> ranges{ByteRange{0, header.data_offset}};
  uint64_t at = header.data_offset;
  for (uint32_t lane = 0; lane < kLaneCount; ++lane) {
    const uint64_t end = at + header.lane_bytes[lane];
    if (is_lane_sent(lane, skip) && end > at) {
      if (ranges.back().end == at) {
        ranges.back().end = end;
      } else {
        ranges.push_back(ByteRange{at, end});
      }
    }
    at = end;
  }
  return ranges;
}

uint64_t sent_chunk_size(const ChunkHeader& header, uint64_t length, const FrameSkip& skip) {
  if (!drops_bytes(header, skip)) return length;
  const ChunkHeader filtered = filtered_header(header, skip);
  uint64_t lane_total = 0;
  for (uint64_t n : filtered.lane_bytes) lane_total += n;
  return chunk_header_bytes(filtered) + lane_total;
}

std::vector<uint8_t> sent_chunk(const uint8_t* section, uint64_t length, const ChunkHeader& header,
                                const FrameSkip& skip) {
  if (!drops_bytes(header, skip)) return {section, section + length};
  std::vector<std::vector<uint8_t>> lanes(kLaneCount);
  const uint8_t* lane_data = section + header.data_offset;
  for (uint32_t lane = 0; lane < kLaneCount; ++lane) {
    const size_t n = size_t(header.lane_bytes[lane]);
    if (is_lane_sent(lane, skip)) lanes[lane].assign(lane_data, lane_data + n);
    lane_data += n;
  }
  return write_chunk(filtered_header(header, skip), lanes);
}

uint64_t ChunkFilter::payload_size(uint32_t chunk, const FrameSkip& skip) const {
  assert(chunk >= 1 && chunk < chunks_.size());
  const ChunkLanes& c = chunks_[chunk];
  return sent_chunk_size(c.header, c.length, skip);
}

std::vector<uint8_t> ChunkFilter::payload(const std::vector<uint8_t>& file, uint32_t chunk, const FrameSkip& skip) const {
  assert(file.size() == file_bytes_);
  assert(chunk >= 1 && chunk < chunks_.size());
  const ChunkLanes& c = chunks_[chunk];
  return sent_chunk(file.data() + c.offset, c.length, c.header, skip);
}

}  // namespace mocast
