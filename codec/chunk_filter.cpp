#include "codec/chunk_filter.h"

#include <algorithm>
#include <cassert>

#include "codec/decoder.h"

namespace mocast {
namespace {

// Appends bits [start, end) of `src` (MSB first) to `dst` at bit position `*dst_bit`. `dst` must
// already be large enough. Works a byte's worth at a time: filtering is on the serving path.
void copy_bits(const uint8_t* src, uint64_t start, uint64_t end, uint8_t* dst, uint64_t* dst_bit) {
  uint64_t d = *dst_bit;
  while (start < end) {
    const int n = int(std::min<uint64_t>(8, end - start));
    // Up to 8 bits starting anywhere inside a byte span at most two bytes.
    const uint64_t byte = start >> 3;
    const int shift = int(start & 7);
    uint32_t window = uint32_t(src[byte]) << 8;
    if (shift + n > 8) window |= src[byte + 1];
    const uint32_t value = (window >> (16 - shift - n)) & ((1u << n) - 1u);
    // Write the n bits at d, again spanning at most two bytes.
    const uint64_t out = d >> 3;
    const int out_shift = int(d & 7);
    const uint32_t placed = value << (16 - out_shift - n);
    dst[out] = uint8_t(dst[out] | (placed >> 8));
    if (out_shift + n > 8) dst[out + 1] = uint8_t(dst[out + 1] | (placed & 0xFF));
    start += uint64_t(n);
    d += uint64_t(n);
  }
  *dst_bit = d;
}

ChunkHeader filtered_header(const ChunkHeader& original, const FrameSkip& skip) {
  ChunkHeader h;
  h.first_unit = original.first_unit;
  h.unit_count = original.unit_count;
  h.flags = kChunkFiltered;
  h.k1 = std::max(1u, skip.k1);
  h.k2 = std::max(1u, skip.k2);
  return h;
}

}  // namespace

StatusOr<ChunkFilter> ChunkFilter::build(const std::vector<uint8_t>& file, int threads) {
  ChunkFilter filter;
  filter.file_bytes_ = file.size();
  ProgressiveDecoder decoder;
  DecoderOptions options;
  options.threads = threads;
  options.restore_vertex_order = false;  // positions are never looked at here
  MOCAST_RETURN_IF_ERROR(decoder.open(file.data(), file.size(), options));
  filter.layout_ = decoder.layout();
  const std::vector<Unit> units = filter.layout_.units();
  const ContainerIndex& index = decoder.index();
  filter.chunks_.resize(index.chunk_sections.size());
  std::vector<std::pair<uint64_t, uint64_t>> ranges;
  decoder.record_unit_bits(&ranges);
  for (uint32_t i = 0; i < filter.chunks_.size(); ++i) {
    const SectionEntry& e = index.sections[index.chunk_sections[i]];
    ChunkUnits& c = filter.chunks_[i];
    c.offset = e.offset;
    c.length = e.length;
    if (i == 0) continue;  // the base chunk is part of the base packet and never filtered
    MOCAST_ASSIGN_OR_RETURN(c.header, read_chunk_header(file.data() + e.offset, size_t(e.length), units.size()));
    ranges.clear();
    MOCAST_RETURN_IF_ERROR(decoder.add_chunk(file.data() + e.offset, size_t(e.length)).with_context(
        "chunk " + std::to_string(i)));
    if (ranges.size() != c.header.unit_count) {
      return make_error(ErrorCode::kCorrupt, "chunk " + std::to_string(i) + " decoded " +
                                                 std::to_string(ranges.size()) + " units, its header says " +
                                                 std::to_string(c.header.unit_count));
    }
    c.unit_bits = ranges;
    c.unit_block.resize(ranges.size());
    for (size_t u = 0; u < ranges.size(); ++u) c.unit_block[u] = units[size_t(c.header.first_unit + u)].block;
  }
  decoder.record_unit_bits(nullptr);
  return filter;
}

uint64_t ChunkFilter::sent_bits(const ChunkUnits& c, const FrameSkip& skip) const {
  uint64_t bits = 0;
  for (size_t u = 0; u < c.unit_bits.size(); ++u) {
    if (is_block_sent(layout_, layout_.blocks[c.unit_block[u]], skip)) bits += c.unit_bits[u].second - c.unit_bits[u].first;
  }
  return bits;
}

uint64_t ChunkFilter::payload_size(uint32_t chunk, const FrameSkip& skip) const {
  assert(chunk >= 1 && chunk < chunks_.size());
  const ChunkUnits& c = chunks_[chunk];
  if (!skip.active()) return c.length;
  std::vector<uint8_t> header;
  write_chunk_header(header, filtered_header(c.header, skip));
  const uint64_t filtered = header.size() + (sent_bits(c, skip) + 7) / 8;
  return filtered < c.length ? filtered : c.length;
}

std::vector<uint8_t> ChunkFilter::payload(const std::vector<uint8_t>& file, uint32_t chunk, const FrameSkip& skip) const {
  assert(file.size() == file_bytes_);
  assert(chunk >= 1 && chunk < chunks_.size());
  const ChunkUnits& c = chunks_[chunk];
  const uint8_t* original = file.data() + c.offset;
  if (payload_size(chunk, skip) == c.length) return {original, original + c.length};

  std::vector<uint8_t> out;
  write_chunk_header(out, filtered_header(c.header, skip));
  const size_t header_bytes = out.size();
  out.resize(header_bytes + size_t((sent_bits(c, skip) + 7) / 8), 0);
  const uint8_t* bits = original + c.header.bits_offset;
  uint64_t dst_bit = 0;
  // Runs of consecutive sent units are one contiguous bit range in the original.
  size_t u = 0;
  while (u < c.unit_bits.size()) {
    if (!is_block_sent(layout_, layout_.blocks[c.unit_block[u]], skip)) {
      ++u;
      continue;
    }
    const uint64_t start = c.unit_bits[u].first;
    uint64_t end = c.unit_bits[u].second;
    while (++u < c.unit_bits.size() && c.unit_bits[u].first == end &&
           is_block_sent(layout_, layout_.blocks[c.unit_block[u]], skip)) {
      end = c.unit_bits[u].second;
    }
    copy_bits(bits, start, end, out.data() + header_bytes, &dst_bit);
  }
  return out;
}

}  // namespace mocast
