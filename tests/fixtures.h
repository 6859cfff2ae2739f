// What the codec and format tests share: the short built-in samples they encode, the golden
// files' paths, reading a whole file, a scratch folder under the build tree, and decoding a
// stream chunk by chunk as a receiver gets it. Header-only; needs only mocast_decoder and
// mocast_common (tests/decoder_only_test.cpp links nothing else).
#pragma once

#include <catch2/catch.hpp>

#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "codec/decoder.h"
#include "common/io.h"
#include "common/sample.h"

namespace mocast::test {

// The built-in creature walking for `walk_frames` frames, idle for half that, walking again for
// half that (gait period 12): several clusters' worth of motion in few frames.
inline Animation short_sample(uint32_t walk_frames) {
  SampleOptions o;
  o.walk_frames = walk_frames;
  o.idle_frames = walk_frames / 2;
  o.walk_again_frames = walk_frames / 2;
  o.gait_period = 12;
  return make_sample_animation(o);
}

// The 48-frame sample (built once): the golden files' sequence and what the codec tests encode,
// so every test runs in well under a second.
inline const Animation& walker48() {
  static const Animation anim = short_sample(24);
  return anim;
}

// tests/golden/<version>/walker48.mocast.
inline std::filesystem::path golden_path(const std::string& version) {
  return std::filesystem::path(MOCAST_GOLDEN_DIR) / version / "walker48.mocast";
}

// The whole file; fails the test (naming the path) when it cannot be read.
inline std::vector<uint8_t> read_bytes(const std::string& path) {
  auto bytes = read_file_bytes(path);
  INFO(path);
  REQUIRE(bytes.ok());
  return std::move(*bytes);
}

// A fresh, empty folder <build>/test-tmp/<area>/<name>.
inline std::string scratch_folder(const std::string& area, const std::string& name) {
  const std::filesystem::path dir = std::filesystem::path(MOCAST_BINARY_DIR) / "test-tmp" / area / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir.string();
}

// Feeds `file`'s refinement chunks one by one to `decoder` (opened on `file`) and calls
// check(chunk, decoded) after the base packet (chunk 0) and after each chunk; returns the
// reconstruction of the whole stream. A refused chunk fails the test.
template <class Check>
Animation decode_chunk_by_chunk(ProgressiveDecoder& decoder, const std::vector<uint8_t>& file, Check&& check) {
  Animation decoded;
  for (uint32_t c = 0; c < decoder.chunk_count(); ++c) {
    if (c > 0) {
      const SectionEntry& e = decoder.index().sections[decoder.index().chunk_sections[c]];
      REQUIRE(decoder.add_chunk(file.data() + e.offset, size_t(e.length)).ok());
    }
    decoder.reconstruct(decoded);
    INFO("chunk " << c);
    check(c, decoded);
  }
  return decoded;
}

}  // namespace mocast::test
