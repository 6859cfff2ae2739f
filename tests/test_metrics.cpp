// Measures against hand-computed values, and the built-in sample's invariants.
#include <catch2/catch.hpp>
#include <cmath>

#include "common/metrics.h"
#include "common/sample.h"

using namespace mocast;

namespace {

// Two frames of a unit right triangle plus a far vertex, so centroids and spreads are easy.
Animation two_frame_square() {
  Animation a;
  a.name = "square";
  a.num_vertices = 4;
  a.num_frames = 2;
  a.positions = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0,   // frame 0: unit square
                 0, 0, 1, 2, 0, 1, 2, 2, 1, 0, 2, 1};  // frame 1: square of side 2 at z = 1
  a.triangles = {0, 1, 2, 0, 2, 3};
  return a;
}

}  // namespace

TEST_CASE("KG error of a known perturbation", "[metrics]") {
  const Animation original = two_frame_square();
  Animation decoded = original;
  // Spread: frame 0 has 4 * (0.25 + 0.25) = 2, frame 1 has 4 * (1 + 1) = 8; total 10.
  // Moving one coordinate by 0.1 gives error 0.01, so KG = 100 * sqrt(0.01 / 10).
  decoded.positions[0] += 0.1f;
  REQUIRE(kg_error(original, decoded) == Approx(100.0 * std::sqrt(0.01 / 10.0)).epsilon(1e-5));
  REQUIRE(kg_error(original, original) == 0.0);

  // A translation of every vertex of frame 1 by (0, 0, 1): error 4, KG = 100 * sqrt(4 / 10).
  Animation shifted = original;
  for (int v = 0; v < 4; ++v) shifted.positions[12 + 3 * v + 2] += 1.0f;
  REQUIRE(kg_error(original, shifted) == Approx(100.0 * std::sqrt(0.4)).epsilon(1e-6));
}

TEST_CASE("RMS, max and STED of known perturbations", "[metrics]") {
  const Animation original = two_frame_square();
  Animation decoded = original;
  decoded.positions[0] += 0.1f;  // vertex 0 of frame 0 moves by 0.1
  auto m = compare_animations(original, decoded);
  REQUIRE(m.ok());
  const double diagonal = std::sqrt(4.0 + 4.0 + 1.0);  // box [0,2]x[0,2]x[0,1]
  REQUIRE(m->max_error == Approx(0.1 / diagonal).epsilon(1e-5));
  REQUIRE(m->rms_error == Approx(std::sqrt(0.01 / 8.0) / diagonal).epsilon(1e-5));
  REQUIRE(m->sted_spatial > 0);
  REQUIRE(m->sted_temporal > 0);

  // A rigid translation of the whole animation keeps every edge length: spatial STED is 0, and
  // the temporal edges keep their lengths too.
  Animation moved = original;
  for (size_t i = 0; i < moved.positions.size(); i += 3) moved.positions[i] += 5.0f;
  auto rigid = compare_animations(original, moved);
  REQUIRE(rigid.ok());
  REQUIRE(rigid->sted_spatial == Approx(0.0).margin(1e-6));
  REQUIRE(rigid->sted_temporal == Approx(0.0).margin(1e-6));
  REQUIRE(rigid->kg_error > 100.0);  // KG does punish the translation

  // Uniform scaling by 1.1 of every frame: every spatial edge deviates by exactly +10 %, so the
  // per-vertex standard deviation of the deviations is 0.
  Animation scaled = original;
  for (float& p : scaled.positions) p *= 1.1f;
  auto s = compare_animations(original, scaled);
  REQUIRE(s.ok());
  REQUIRE(s->sted_spatial == Approx(0.0).margin(1e-6));
}

TEST_CASE("compare_animations rejects different shapes", "[metrics]") {
  Animation a = two_frame_square();
  Animation b = a;
  b.num_frames = 1;
  b.positions.resize(12);
  auto m = compare_animations(a, b);
  REQUIRE_FALSE(m.ok());
  REQUIRE(m.status().code() == ErrorCode::kInvalid);
}

TEST_CASE("bpvf counts every bit", "[metrics]") {
  REQUIRE(bits_per_vertex_frame(1000, 100, 10) == Approx(8.0));
  REQUIRE(bits_per_vertex_frame(1000, 0, 10) == 0.0);
}

TEST_CASE("built-in sample is valid, deterministic and of the promised size", "[sample]") {
  const Animation a = make_sample_animation();
  const Animation b = make_sample_animation();
  REQUIRE(validate(a).ok());
  REQUIRE(validate(a).degenerate_triangles == 0);
  REQUIRE(validate(a).duplicate_triangles == 0);
  REQUIRE(a.num_vertices > 2000);
  REQUIRE(a.num_vertices < 5000);
  REQUIRE(a.num_frames >= 200);
  REQUIRE(a.positions == b.positions);
  REQUIRE(a.triangles == b.triangles);
  // The walk repeats: frames one gait period apart differ far less than frames half a period
  // apart (ignoring the forward translation, compare centred frames).
  auto centred_distance = [&](uint32_t f, uint32_t g) {
    double cf[3] = {0, 0, 0}, cg[3] = {0, 0, 0};
    for (uint32_t v = 0; v < a.num_vertices; ++v) {
      for (int k = 0; k < 3; ++k) { cf[k] += a.vertex(f, v)[k]; cg[k] += a.vertex(g, v)[k]; }
    }
    double d = 0;
    for (uint32_t v = 0; v < a.num_vertices; ++v) {
      for (int k = 0; k < 3; ++k) {
        const double x = (a.vertex(f, v)[k] - cf[k] / a.num_vertices) - (a.vertex(g, v)[k] - cg[k] / a.num_vertices);
        d += x * x;
      }
    }
    return d;
  };
  const SampleOptions opts;
  REQUIRE(centred_distance(10, 10 + opts.gait_period) < 0.01 * centred_distance(10, 10 + opts.gait_period / 2));
}
