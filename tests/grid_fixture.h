// A small moving mesh for tests and fuzz seeds that must encode and decode in milliseconds, even
// under the sanitizers. Header-only, needs only mocast_common; no Catch2 and none of
// tests/fixtures.h's build-tree paths, so tests/fuzz/gen_fuzz_corpus (not a test) shares it.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>

#include "common/animation.h"

namespace mocast::test {

// A side x side grid, two triangles per square, whose height field moves over `frames` frames:
// a travelling wave, then from half way a slower one across the other axis (two kinds of frames
// for the temporal clustering).
inline Animation wave_grid(uint32_t side, uint32_t frames) {
  Animation a;
  a.name = "grid";
  a.source_format = "sample";
  a.num_vertices = side * side;
  a.num_frames = frames;
  a.allocate_positions();
  for (uint32_t f = 0; f < frames; ++f)
    for (uint32_t y = 0; y < side; ++y)
      for (uint32_t x = 0; x < side; ++x) {
        float* p = a.frame(f) + size_t(y * side + x) * 3;
        p[0] = float(x);
        p[1] = float(y);
        p[2] = f < frames / 2 ? 0.5f * std::sin(0.9f * float(x) + 0.6f * float(f)) * std::cos(0.4f * float(y))
                              : 0.3f * std::sin(0.5f * float(y) - 0.3f * float(f));
      }
  for (uint32_t y = 0; y + 1 < side; ++y)
    for (uint32_t x = 0; x + 1 < side; ++x) {
      const uint32_t v = y * side + x;
      a.triangles.insert(a.triangles.end(), {v, v + 1, v + side, v + 1, v + side + 1, v + side});
    }
  return a;
}

}  // namespace mocast::test
