// What the streaming tests share (test_streaming.cpp over TCP, test_http.cpp over HTTP): the
// sample sequence with ten refinement chunks, a silent server, and bitwise comparisons.
#pragma once

#include <catch2/catch.hpp>

#include <cstring>
#include <vector>

#include "client/fetch.h"
#include "codec/decoder.h"
#include "codec/encoder.h"
#include "common/sample.h"
#include "server/server.h"
#include "tests/fixtures.h"

namespace mocast::test {

// A short sample (96 frames) so a whole stream runs in a fraction of a second.
inline const Animation& stream_sample() {
  static const Animation anim = short_sample(48);
  return anim;
}

// Its encode with ten refinement chunks, so the stop rules have boundaries to choose from.
inline const std::vector<uint8_t>& stream_sample_file() {
  static const std::vector<uint8_t> file = [] {
    EncodeOptions o;
    o.chunk_fraction = 0.1;
    o.threads = 2;
    auto encoded = encode_animation(stream_sample(), o);
    REQUIRE(encoded.ok());
    return *encoded;
  }();
  return file;
}

inline server::ServerOptions quiet_options() {
  server::ServerOptions o;
  o.log = nullptr;
  return o;
}

inline Animation reconstruct(client::FetchResult& r) {
  Animation out;
  r.decoder.reconstruct(out);
  return out;
}

inline bool same_positions(const Animation& a, const Animation& b) {
  return a.num_vertices == b.num_vertices && a.num_frames == b.num_frames && a.positions.size() == b.positions.size() &&
         std::memcmp(a.positions.data(), b.positions.data(), a.positions.size() * sizeof(float)) == 0;
}

}  // namespace mocast::test
