// Writing the stream at a given step: the embedded order of the SPIHT units, the chunks coded
// lane by lane, the container laid out, and the rate-distortion table measured by decoding it.
// Internal to the encoder (encoder.cpp's rate control calls code_at at the steps it tries).
#pragma once

#include <cstdint>
#include <vector>

#include "codec/encoder.h"
#include "codec/encoder_model.h"
#include "codec/stream_header.h"
#include "codec/stream_layout.h"
#include "common/animation.h"
#include "common/status.h"

namespace mocast {

// The units of the embedded stream in order, and how many coefficients are significant after
// each (the chunk cuts follow those counts).
struct EmbeddedStream {
  std::vector<Unit> units;
  std::vector<uint64_t> significant_after;
};

struct Assembled {
  std::vector<uint8_t> file;
  uint64_t base_bytes = 0;
};

// The container with the given chunks and table (its size does not depend on the table's values).
Assembled assemble(const Animation& anim, const EncodeOptions& options, const Transformed& t, const Quantised& q,
                   const std::vector<std::vector<uint8_t>>& chunks, double step, const std::vector<RdEntry>& rd,
                   EncodeReport& report);

// Decodes the file chunk by chunk and measures what a receiver has after each chunk.
StatusOr<std::vector<RdEntry>> measure_rd(const Animation& reference, const std::vector<uint8_t>& file,
                                          const EmbeddedStream& e, const std::vector<size_t>& cuts,
                                          uint64_t nonzero, const EncodeOptions& options);

// One encoding at a step: the quantised blocks, the embedded stream, its chunk cuts and the file
// laid out with an empty rate-distortion table (the table's values do not change the size).
struct Coded {
  Quantised q;
  EmbeddedStream e;
  std::vector<size_t> cuts;
  std::vector<std::vector<uint8_t>> chunks;
  Assembled draft;
  uint64_t bits() const { return 8 * uint64_t(draft.file.size()); }
};

Coded code_at(const Animation& anim, const Transformed& t, const EncodeOptions& options, double step);

}  // namespace mocast
