// Progressive decoder of a .mocast stream (codec/FORMAT.md, "Decoding step by step").
//
// Feed it the base packet, then refinement chunks in order; at any point reconstruct() gives
// the best animation for what has arrived. Safe on untrusted bytes: every read is bounds
// checked, counts are checked against hard limits and the bytes present before allocation,
// and a malformed stream yields a specific error Status. A chunk cut short (a truncated
// transfer) is not an error: it decodes as far as it goes, and the stream ends there.
//
// Thread safety: one decoder is used by one thread at a time. open() sets the pool's threads on
// the GFT bases, which run on while chunks are decoded; the first reconstruct() joins in and
// waits for them (a decoder destroyed before that stops them).
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "codec/container.h"
#include "codec/gft.h"
#include "codec/spiht.h"
#include "codec/stream_description.h"
#include "codec/stream_header.h"
#include "codec/stream_layout.h"
#include "common/animation.h"
#include "common/status.h"
#include "common/thread_pool.h"

namespace mocast {

struct DecoderOptions {
  FrameSkip skip;                     // the session's k1/k2; chunks must be filtered alike
  // The threads of the basis rebuild and of reconstruct(). A caller that opens many decoders
  // (a viewer restarting, a server, a benchmark) passes its own pool, which must outlive the
  // decoder; without one, open() starts a pool of `threads` (0 = hardware concurrency) that
  // lives as long as the decoder. Results do not depend on either.
  ThreadPool* pool = nullptr;
  int threads = 0;
  bool restore_vertex_order = true;   // output in the original vertex order when the file has it
};

struct DecoderTimes {
  double parse_s = 0;        // index, META, MAPS, connectivity
  double basis_s = 0;        // GFT basis rebuild (wall clock, all threads); set by the first reconstruct()
  double spiht_s = 0;        // SPIHT decoding, all chunks so far
  double reconstruct_s = 0;  // inverse GFT, last reconstruct() call
};

class ProgressiveDecoder {
 public:
  ProgressiveDecoder();
  ~ProgressiveDecoder();
  ProgressiveDecoder(ProgressiveDecoder&&) noexcept;
  ProgressiveDecoder& operator=(ProgressiveDecoder&&) noexcept;

  // Bytes of the base packet, from the header and index at the start of `data` (the first
  // container_header_size() bytes suffice).
  static StatusOr<uint64_t> base_packet_size(const uint8_t* data, size_t size);

  // Parses the base packet (`data` holds at least its bytes, i.e. the file prefix
  // [0, base_end)), starts rebuilding the GFT bases and decodes the base chunk.
  Status open(const uint8_t* data, size_t size, const DecoderOptions& options = {});

  // Decodes the payload of the next CHNK section (chunk index chunks_received()). Unfiltered
  // payloads of full length are checked against the CRC of the index. A payload shorter than
  // the chunk's declared length decodes as far as it goes and ends the stream.
  Status add_chunk(const uint8_t* payload, size_t size);

  bool is_open() const;
  uint32_t chunks_received() const;
  uint32_t chunk_count() const;
  bool stream_ended() const;  // all chunks received, or a truncated one
  const StreamHeader& header() const;
  const StreamLayout& layout() const;
  const ContainerIndex& index() const;
  const std::vector<RdEntry>& rd_table() const;
  const DecoderTimes& times() const;

  // The squared position error that zeroing the blocks a session with `skip` does not receive
  // adds to the current reconstruction: the energy of their temporal synthesis. The GFT is
  // orthonormal, so this is computed on the spectra (temporal inverse only; no bases, no
  // spatial synthesis). Used for the KG a frame-skipping session really gets
  // (frame_skip_kg_table below).
  double skipped_energy(const FrameSkip& skip) const;

  // Triangles in the output vertex numbering (original order when restored).
  const std::vector<uint32_t>& triangles() const;
  // The VORD permutation, coded index -> output index; empty when the order is not restored.
  const std::vector<uint32_t>& vertex_order() const;
  // The current reconstruction: name, frame rate, triangles and positions of every frame.
  // Only segments that changed since the last call are recomputed.
  void reconstruct(Animation& out);
  // The same, handing over the decoder's buffer instead of copying it (a later reconstruct()
  // recomputes every segment).
  Animation release_reconstruction();
  // Frame f (< num_frames) of the current reconstruction alone: num_vertices * 3 floats in the
  // output numbering, bit for bit what reconstruct() gives for that frame. Synthesises only the
  // segments of f's cluster and only their columns of frame f, for a viewer's first picture
  // before the whole animation is synthesised; reconstruct() afterwards still does all of it.
  void reconstruct_frame(uint32_t f, std::vector<float>& out);

 private:
  struct State;
  std::unique_ptr<State> state_;
};

struct DecodeLimits {
  uint32_t max_chunks = 0;   // 0 = all
  uint64_t max_bytes = 0;    // 0 = all; file prefix of at most this many bytes (base included)
  DecoderOptions options;
};

// What decode_file used and how long it took.
struct DecodeSummary {
  uint64_t bytes_used = 0;  // base packet plus the chunk bytes fed to the decoder
  uint32_t chunks = 0;      // chunks decoded, the base's included
  DecoderTimes times;
};

// Decodes a whole file (or a prefix of it) to an animation.
StatusOr<Animation> decode_file(const std::vector<uint8_t>& file, const DecodeLimits& limits = {},
                                DecodeSummary* summary = nullptr);

// The KG error (percent) a session with frame skipping `skip` has after each chunk, the base's
// included: the file's RDTB value combined with the energy of the blocks it does not receive
// (ProgressiveDecoder::skipped_energy) and the signal energy of META,
// sqrt(KG^2 + 100^2 * skipped / signal). Assumes the skipped part and the quantisation error
// are uncorrelated; within 2 % of the decoded KG after every chunk on cow at k1/k2 = 2/4 and
// 4/8 (tests/test_codec.cpp, "... within 2 % of its decoded error on cow"; the built-in
// sample's test allows 5 %). Costs one SPIHT decode of the file (no bases). Without active
// skipping it is the RDTB column itself.
StatusOr<std::vector<float>> frame_skip_kg_table(const std::vector<uint8_t>& file, const FrameSkip& skip);

}  // namespace mocast
