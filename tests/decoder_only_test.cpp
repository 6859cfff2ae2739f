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
