// The decoder-only library (mocast_decoder, codec/CMakeLists.txt) is what a receiver builds,
// the WebAssembly decoder among them: this test links it and mocast_common and nothing else, so
// a decoding path that reaches into the encoder or the analysis fails to link here. It decodes
// the golden file of the current format version through the receiver's whole path: describe,
// cut chunks for a frame-skipping session, decode every prefix to its recorded KG error.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>

#include "codec/chunk_filter.h"
#include "codec/decoder.h"
#include "codec/format_version.h"
#include "common/metrics.h"
#include "common/sample.h"

using namespace mocast;

namespace {

std::vector<uint8_t> golden_file() {
  const auto path = std::filesystem::path(MOCAST_GOLDEN_DIR) / format_version_string() / "walker48.mocast";
  std::ifstream in(path, std::ios::binary);
  REQUIRE(in.good());
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

}  // namespace

TEST_CASE("the decoder-only library decodes the golden file on its own", "[codec][decoder-only]") {
  SampleOptions o;  // the golden file's sample (tests/test_golden.cpp)
  o.walk_frames = 24;
  o.idle_frames = 12;
  o.walk_again_frames = 12;
  o.gait_period = 12;
  const Animation original = make_sample_animation(o);
  const std::vector<uint8_t> file = golden_file();

  auto description = describe_stream(file.data(), file.size());
  REQUIRE(description.ok());
  ProgressiveDecoder decoder;
  REQUIRE(decoder.open(file.data(), file.size()).ok());
  REQUIRE(decoder.chunk_count() == description->rd_table.size());
  Animation decoded;
  for (uint32_t c = 0; c < decoder.chunk_count(); ++c) {
    if (c > 0) {
      const SectionEntry& e = decoder.index().sections[decoder.index().chunk_sections[c]];
      REQUIRE(decoder.add_chunk(file.data() + e.offset, size_t(e.length)).ok());
    }
    decoder.reconstruct(decoded);
    INFO("chunk " << c);
    REQUIRE(kg_error(original, decoded) == Approx(description->rd_table[c].kg_error).epsilon(1e-4));
  }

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
