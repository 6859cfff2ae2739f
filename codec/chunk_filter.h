// Server-side frame skipping (codec/FORMAT.md, "Frame skipping"): a refinement chunk stripped
// of the lanes a session with k1/k2 does not receive.
//
// Every chunk codes its units in separately range-coded lanes (codec/stream_layout.h), one per
// motion class and temporal level, so filtering is cutting byte ranges: build() only reads the
// index and the chunk headers, and payload() copies the lanes that are sent.
//
// Pure: no network, no threads of its own. A built ChunkFilter is immutable, so one instance
// may be shared by any number of threads.
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include "codec/container.h"
#include "codec/stream_description.h"
#include "codec/stream_header.h"
#include "codec/stream_layout.h"
#include "common/status.h"

namespace mocast {

// A byte range [begin, end) within one CHNK section.
struct ByteRange {
  uint64_t begin = 0, end = 0;
};

// One refinement chunk as a session with frame skipping `skip` receives it, from the chunk's
// header (read_chunk_header, with the lane table) and its section length: what ChunkFilter
// sends, and what a range client (HTTP) fetches to rebuild the same bytes.
// - The ranges of the section the payload is built from: the header and the lanes the
//   session receives, adjacent ones merged (at most the header plus two: a class's sent lanes
//   are its coarsest levels, which are adjacent); the whole section when nothing is dropped.
std::vector<ByteRange> sent_chunk_ranges(const ChunkHeader& header, uint64_t length, const FrameSkip& skip);
// - The size of the payload.
uint64_t sent_chunk_size(const ChunkHeader& header, uint64_t length, const FrameSkip& skip);
// - The payload, from the section's bytes (`section`, `length` bytes; only sent_chunk_ranges()
//   are read, the rest may hold anything).
std::vector<uint8_t> sent_chunk(const uint8_t* section, uint64_t length, const ChunkHeader& header,
                                const FrameSkip& skip);

class ChunkFilter {
 public:
  // Reads the index, base sections and chunk headers of `file` (a whole .mocast file; untrusted
  // bytes are fine, errors come back as Status) and checks every refinement chunk's CRC and
  // lane table.
  static StatusOr<ChunkFilter> build(const std::vector<uint8_t>& file);
  // The same, for a caller that has already described the file (describe_stream(file)).
  static StatusOr<ChunkFilter> build(const std::vector<uint8_t>& file, const StreamDescription& description);

  // CHNK sections of the file, the base chunk (index 0) included.
  uint32_t chunk_count() const { return uint32_t(chunks_.size()); }

  // The payload to send for refinement chunk `chunk` (1 <= chunk < chunk_count()) to a session
  // with frame skipping `skip`. `file` must be the file build() saw (asserted by size).
  // - Without active skipping, or when no lane the session skips has bytes in this chunk, it
  //   is the file's own CHNK bytes, which the decoder checks against the index CRC.
  // - Otherwise a ChunkHeader with kChunkFiltered, the spacings temporal_spacing(k1),
  //   temporal_spacing(k2) (so sessions whose k round to the same spacings get the same bytes)
  //   and the same
  //   first_unit / unit_count, with the lanes that are not is_lane_sent emptied.
  // A ProgressiveDecoder opened with DecoderOptions::skip == `skip` decodes either form.
  std::vector<uint8_t> payload(const std::vector<uint8_t>& file, uint32_t chunk, const FrameSkip& skip) const;

  // Size of payload(file, chunk, skip) without building it.
  uint64_t payload_size(uint32_t chunk, const FrameSkip& skip) const;

 private:
  struct ChunkLanes {
    uint64_t offset = 0, length = 0;  // the CHNK section in the file
    ChunkHeader header;               // with the lane table; not read for the base chunk
  };
  uint64_t file_bytes_ = 0;
  std::vector<ChunkLanes> chunks_;
};

}  // namespace mocast
