// Golden files: streams written by an earlier build of this format version must keep decoding
// to the same animation (codec/FORMAT.md). tests/golden/<major.minor>/ holds one file per
// version, encoded from a small built-in sample that exercises every format feature: several
// clusters, drastic, gentle and steady segments (so lanes of all three classes), a vertex
// order (VORD), a base packet and several refinement chunks.
//
// The checks are on what a decoder promises, not on bytes: every chunk prefix decodes, its
// KG error against the regenerated sample matches the rate-distortion table the old encoder
// wrote (which it measured with its own decoder), and its positions are near the sample's
// everywhere; a frame-skipping session decodes too. A decoder change that alters what an old
// file means fails here.
//
// To add the file of a new format version: `test_golden "[.write-golden]"` writes
// tests/golden/<current version>/walker48.mocast; commit it with the version bump.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "codec/chunk_filter.h"
#include "codec/decoder.h"
#include "codec/encoder.h"
#include "codec/format_version.h"
#include "common/metrics.h"
#include "tests/fixtures.h"

using namespace mocast;

namespace {

const Animation& golden_sample() { return test::walker48(); }
using test::golden_path;
using test::read_bytes;

// No vertex of any prefix's decode is further from its place than this many times the
// prefix's RMS vertex error (which its KG fixes, and the KG is the table's): the error is spread
// over the mesh, never a few vertices far off. A misplaced vertex, segment or frame that the
// aggregate KG could absorb fails here. 5.0's file: 6.8 (base packet) to 12.3 (chunk 1).
constexpr double kMaxToRmsError = 20;

// Decodes `file` chunk by chunk and checks each prefix against the RD table and the sample.
void check_against_rd_table(const std::vector<uint8_t>& file, const Animation& original) {
  ProgressiveDecoder decoder;
  REQUIRE(decoder.open(file.data(), file.size()).ok());
  const auto& table = decoder.rd_table();
  REQUIRE(decoder.chunk_count() >= 3);
  const Animation decoded = test::decode_chunk_by_chunk(decoder, file, [&](uint32_t c, const Animation& prefix) {
    REQUIRE(kg_error(original, prefix) == Approx(table[c].kg_error).epsilon(1e-4));
    auto error = compare_animations(original, prefix);
    REQUIRE(error.ok());
    INFO("largest vertex error " << error->max_error << ", RMS " << error->rms_error << " of the diagonal");
    REQUIRE(error->max_error <= kMaxToRmsError * error->rms_error);
  });
  // The positions themselves, not only their error: every vertex of every frame of the full
  // decode within a bound of the original (the RMS is the KG's; a vertex permutation or a
  // frame mix-up keeps no vertex near its place).
  const double diagonal = bounding_box(original).diagonal();
  double worst = 0;
  for (size_t i = 0; i < original.positions.size(); ++i) {
    worst = std::max(worst, double(std::fabs(original.positions[i] - decoded.positions[i])));
  }
  INFO("largest coordinate error " << worst / diagonal << " of the diagonal");
  REQUIRE(worst <= 0.002 * diagonal);  // 0.0006 of the diagonal for 3.0 to 5.0
}

}  // namespace

TEST_CASE("golden files of every readable format version decode as their encoder measured", "[codec][golden]") {
  const Animation original = golden_sample();
  const std::string current = format_version_string();
  REQUIRE(std::filesystem::exists(golden_path(current)));  // a version bump commits its file
  for (const auto& entry : std::filesystem::directory_iterator(MOCAST_GOLDEN_DIR)) {
    const std::string version = entry.path().filename().string();
    if (version.rfind(std::to_string(kFormatMajor) + ".", 0) != 0) continue;  // other majors are refused
    INFO("format " << version);
    const std::vector<uint8_t> file = read_bytes(golden_path(version));
    check_against_rd_table(file, original);

    // A frame-skipping session gets filtered chunks and still decodes (coarser).
    auto filter = ChunkFilter::build(file);
    REQUIRE(filter.ok());
    DecoderOptions options;
    options.skip = {2, 4};
    ProgressiveDecoder decoder;
    REQUIRE(decoder.open(file.data(), file.size(), options).ok());
    uint64_t sent = 0, whole = 0;
    for (uint32_t c = 1; c < filter->chunk_count(); ++c) {
      const auto payload = filter->payload(file, c, options.skip);
      sent += payload.size();
      const SectionEntry& e = decoder.index().sections[decoder.index().chunk_sections[c]];
      whole += e.length;
      REQUIRE(decoder.add_chunk(payload.data(), payload.size()).ok());
    }
    REQUIRE(sent < whole);
    const Animation skipped = decoder.release_reconstruction();
    // The filtered session gets exactly what a local decoder skipping the same blocks gets.
    DecodeLimits local;
    local.options.skip = options.skip;
    auto local_skipped = decode_file(file, local);
    REQUIRE(local_skipped.ok());
    REQUIRE(skipped.positions == local_skipped->positions);
    const double kg_skip = kg_error(original, skipped);
    REQUIRE(kg_skip >= decoder.rd_table().back().kg_error);
    REQUIRE(kg_skip < 10.0);  // skipped frames are interpolated from their neighbours, not garbage
  }
}

TEST_CASE("golden files of older majors are refused with a version error", "[codec][golden]") {
  int older = 0;
  for (const auto& entry : std::filesystem::directory_iterator(MOCAST_GOLDEN_DIR)) {
    const std::string version = entry.path().filename().string();
    if (version.rfind(std::to_string(kFormatMajor) + ".", 0) == 0) continue;
    INFO("format " << version);
    ++older;
    const std::vector<uint8_t> file = read_bytes(golden_path(version));
    auto decoded = decode_file(file);
    REQUIRE(!decoded.ok());
    REQUIRE(decoded.status().code() == ErrorCode::kVersion);
    REQUIRE(decoded.status().message().find("format version") != std::string::npos);
  }
  REQUIRE(older >= 1);  // 2.0 and 3.0 files stay to keep this tested
}

TEST_CASE("the golden file of this version carries every format feature", "[codec][golden]") {
  // What the file is meant to exercise, so a regenerated file cannot silently lose coverage.
  const std::vector<uint8_t> file = read_bytes(golden_path(format_version_string()));
  auto description = describe_stream(file.data(), file.size());
  REQUIRE(description.ok());
  REQUIRE(description->header.has_vertex_order);
  REQUIRE(description->layout.cluster_frames.size() >= 2);
  bool classes[3] = {false, false, false};
  for (const CodedGroup& group : description->layout.groups) classes[int(group.motion_class)] = true;
  REQUIRE((classes[0] && classes[1] && classes[2]));
  // Groups of several segments, modes with and without a reference, every temporal level of a
  // 16-frame cluster, both block kinds.
  bool multi_segment_group = false, several_modes = false, temporal = false, spatial = false;
  for (const CodedGroup& group : description->layout.groups) {
    multi_segment_group |= group.segments.size() >= 2;
    several_modes |= group.sigma.size() >= 2;
  }
  for (const Block& block : description->layout.blocks) {
    temporal |= block.kind == BlockKind::kTemporal;
    spatial |= block.kind == BlockKind::kSpatial;
  }
  REQUIRE((multi_segment_group && several_modes && temporal && spatial));
}

TEST_CASE("write the golden file of the current format version", "[.write-golden]") {
  EncodeOptions options;
  options.analysis.clusters = 3;
  options.analysis.segments = 4;
  auto encoded = encode_animation(golden_sample(), options);
  REQUIRE(encoded.ok());
  const auto path = golden_path(format_version_string());
  std::filesystem::create_directories(path.parent_path());
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(encoded->data()), std::streamsize(encoded->size()));
  REQUIRE(out.good());
}
