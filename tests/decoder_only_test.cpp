// The decoder-only library (mocast_decoder, codec/CMakeLists.txt) is what a receiver builds,
// the WebAssembly decoder among them: this test links it and mocast_common and nothing else, so
// a decoding path that reaches into the encoder or the analysis fails to link here. It decodes
// the golden file of the current format version through the receiver's whole path: describe,
// cut chunks for a frame-skipping session, decode every prefix to its recorded KG error.
#include <catch2/catch.hpp>

#include "codec/chunk_filter.h"
#include "codec/decoder.h"
#include "codec/format_version.h"
#include "common/metrics.h"
#include "tests/fixtures.h"

using namespace mocast;

TEST_CASE("the decoder-only library decodes the golden file on its own", "[codec][decoder-only]") {
  const Animation& original = test::walker48();  // the golden file's sample
  const std::vector<uint8_t> file = test::read_bytes(test::golden_path(format_version_string()));

  auto description = describe_stream(file.data(), file.size());
  REQUIRE(description.ok());
  ProgressiveDecoder decoder;
  REQUIRE(decoder.open(file.data(), file.size()).ok());
  REQUIRE(decoder.chunk_count() == description->rd_table.size());
  test::decode_chunk_by_chunk(decoder, file, [&](uint32_t c, const Animation& decoded) {
    REQUIRE(kg_error(original, decoded) == Approx(description->rd_table[c].kg_error).epsilon(1e-4));
  });

  const FrameSkip skip{2, 4};
  auto filter = ChunkFilter::build(file, *description);
  REQUIRE(filter.ok());
  auto table = frame_skip_kg_table(file, skip);
  REQUIRE(table.ok());
  DecoderOptions options;
  options.skip = skip;
  ProgressiveDecoder skipping;
  REQUIRE(skipping.open(file.data(), file.size(), options).ok());
  for (uint32_t c = 1; c < filter->chunk_count(); ++c) {
    const std::vector<uint8_t> payload = filter->payload(file, c, skip);
    REQUIRE(skipping.add_chunk(payload.data(), payload.size()).ok());
  }
  REQUIRE(skipping.stream_ended());
  const double kg = kg_error(original, skipping.release_reconstruction());
  REQUIRE(kg > description->rd_table.back().kg_error);
  REQUIRE(kg == Approx(table->back()).epsilon(0.05));
}

// The web viewer draws its first picture from reconstruct_frame() before reconstruct() has
// synthesised the whole animation: the frame must be the one reconstruct() then gives, bit for
// bit, after every chunk and with frame skipping, for frames at every offset of the product's
// column groups (3 columns per frame, groups of 4), in the original and the coded vertex order.
TEST_CASE("reconstruct_frame gives reconstruct()'s frame bit for bit", "[codec][decoder-only]") {
  const std::vector<uint8_t> file = test::read_bytes(test::golden_path(format_version_string()));
  for (const bool restore : {true, false}) {
    for (const FrameSkip skip : {FrameSkip{1, 1}, FrameSkip{2, 4}}) {
      DecoderOptions options;
      options.skip = skip;
      options.restore_vertex_order = restore;
      ProgressiveDecoder decoder;
      REQUIRE(decoder.open(file.data(), file.size(), options).ok());
      const uint32_t frames = decoder.header().num_frames, n = decoder.header().num_vertices;
      REQUIRE(frames > 8);
      const std::vector<uint32_t> picks = {0, 1, 2, 3, frames / 2, frames - 2, frames - 1};
      std::vector<std::vector<float>> early;  // before the first reconstruct(): bases not yet built
      for (uint32_t f : picks) decoder.reconstruct_frame(f, early.emplace_back());
      std::vector<float> one, after_chunk;
      bool any_moved = false;
      auto filter = ChunkFilter::build(file, *describe_stream(file.data(), file.size()));
      REQUIRE(filter.ok());
      for (uint32_t c = 0; c < decoder.chunk_count(); ++c) {
        INFO("restore " << restore << " k1 " << skip.k1 << " chunk " << c);
        if (c > 0) {
          const std::vector<uint8_t> payload = filter->payload(file, c, skip);
          REQUIRE(decoder.add_chunk(payload.data(), payload.size()).ok());
          decoder.reconstruct_frame(picks[4], after_chunk);  // before reconstruct(), after a chunk
        }
        Animation decoded;
        decoder.reconstruct(decoded);
        REQUIRE(decoded.positions.size() == size_t(frames) * n * 3);
        for (size_t k = 0; k < picks.size(); ++k) {
          const float* expected = decoded.positions.data() + size_t(picks[k]) * n * 3;
          if (c > 0 && k == 4) REQUIRE(std::equal(after_chunk.begin(), after_chunk.end(), expected));
          if (c == 0) REQUIRE(std::equal(early[k].begin(), early[k].end(), expected));
          decoder.reconstruct_frame(picks[k], one);
          REQUIRE(one.size() == size_t(n) * 3);
          INFO("frame " << picks[k]);
          REQUIRE(std::equal(one.begin(), one.end(), expected));
          any_moved |= c > 0 && !std::equal(one.begin(), one.end(), early[k].begin());
        }
      }
      REQUIRE(any_moved);  // the chunks changed the frames, so the comparison could fail
    }
  }
}
