// Server-side frame skipping (codec/FORMAT.md, "Frame skipping"): a refinement chunk stripped
// of the SPIHT units of the blocks a session with k1/k2 does not receive.
//
// The SPIHT bits of format 1.0 are raw, so every unit is self-delimiting but its length is only
// known by decoding it. ChunkFilter therefore decodes the whole file once (unfiltered) and
// records the bit range of every unit; filtering is then pure bit copying, cheap enough to do
// per session or to cache per (k1, k2).
//
// Pure: no network, no threads of its own. A built ChunkFilter is immutable, so one instance
// may be shared by any number of threads.
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include "codec/stream_header.h"
#include "codec/stream_layout.h"
#include "common/status.h"

namespace mocast {

class ChunkFilter {
 public:
  // Decodes `file` (a whole .mocast file; untrusted bytes are fine, errors come back as Status)
  // and records the unit bit ranges of every refinement chunk. Costs one full decode, GFT basis
  // rebuild included. `threads` as DecoderOptions::threads.
  static StatusOr<ChunkFilter> build(const std::vector<uint8_t>& file, int threads = 0);

  // CHNK sections of the file, the base chunk (index 0) included.
  uint32_t chunk_count() const { return uint32_t(chunks_.size()); }

  // The payload to send for refinement chunk `chunk` (1 <= chunk < chunk_count()) to a session
  // with frame skipping `skip`. `file` must be the file build() saw (asserted by size).
  // - Without active skipping, or when filtering would not make the payload shorter (every
  //   unit of the chunk belongs to a sent block: the filtered header is two varints longer),
  //   it is the file's own CHNK bytes, which the decoder checks against the index CRC.
  // - Otherwise a ChunkHeader with kChunkFiltered, k1, k2 (each at least 1) and the same
  //   first_unit / unit_count, followed by the bits of the units whose block is_block_sent,
  //   concatenated in stream order and zero-padded to a byte.
  // A ProgressiveDecoder opened with DecoderOptions::skip == `skip` decodes either form.
  std::vector<uint8_t> payload(const std::vector<uint8_t>& file, uint32_t chunk, const FrameSkip& skip) const;

  // Size of payload(file, chunk, skip) without building it.
  uint64_t payload_size(uint32_t chunk, const FrameSkip& skip) const;

 private:
  struct ChunkUnits {
    uint64_t offset = 0, length = 0;  // the CHNK section in the file
    ChunkHeader header;
    std::vector<uint32_t> unit_block;                        // block of each unit
    std::vector<std::pair<uint64_t, uint64_t>> unit_bits;   // [start, end) after bits_offset
  };
  uint64_t sent_bits(const ChunkUnits& c, const FrameSkip& skip) const;

  uint64_t file_bytes_ = 0;
  StreamLayout layout_;
  std::vector<ChunkUnits> chunks_;  // index 0 (the base) has no units recorded
};

}  // namespace mocast
