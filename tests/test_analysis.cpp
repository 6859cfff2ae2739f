// Tests of the motion-aware analysis: mesh graph, k-means, features, clustering, segmentation,
// motion classes, curve comparison; real sequences under the "[data]" tag.
#include <catch2/catch.hpp>
#include <cmath>
#include <numeric>
#include <set>

#include "codec/analysis.h"
#include "codec/kmeans.h"
#include "codec/mesh_graph.h"
#include "common/io.h"

using namespace mocast;

namespace {

constexpr double kPi = 3.14159265358979323846;

// A W x H grid of vertices in the xy plane (spacing 1), two triangles per cell.
Animation grid_mesh(uint32_t w, uint32_t h, uint32_t frames) {
  Animation a;
  a.name = "grid";
  a.source_format = "sample";
  a.num_vertices = w * h;
  a.num_frames = frames;
  for (uint32_t y = 0; y + 1 < h; ++y) {
    for (uint32_t x = 0; x + 1 < w; ++x) {
      const uint32_t v = y * w + x;
      a.triangles.insert(a.triangles.end(), {v, v + 1, v + w, v + 1, v + w + 1, v + w});
    }
  }
  a.allocate_positions();
  return a;
}

// Left half (x < w/2) follows a Lissajous loop of period `period` (curvature and torsion vary
// along it), the right half a helix (constant curvature and torsion). Both are rigid motions
// of their half, so the halves move differently and each frame repeats one period later.
Animation cyclic_two_part(uint32_t w, uint32_t h, uint32_t frames, uint32_t period) {
  Animation a = grid_mesh(w, h, frames);
  for (uint32_t f = 0; f < frames; ++f) {
    const double t = 2 * kPi * f / period;
    for (uint32_t y = 0; y < h; ++y) {
      for (uint32_t x = 0; x < w; ++x) {
        double dx, dy, dz;
        if (x < w / 2) {
          dx = 2.0 * std::cos(t);
          dy = 1.5 * std::sin(2 * t);
          dz = 1.0 * std::sin(3 * t);
        } else {
          dx = 0.7 * std::cos(0.9 * t + 1.0);
          dy = 0.7 * std::sin(0.9 * t + 1.0);
          dz = 0.05 * f;
        }
        float* p = a.frame(f) + size_t(y * w + x) * 3;
        p[0] = float(x + dx);
        p[1] = float(y + dy);
        p[2] = float(dz);
      }
    }
  }
  return a;
}

bool all_finite(const std::vector<float>& v) {
  for (float x : v)
    if (!std::isfinite(x)) return false;
  return true;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Mesh graph

TEST_CASE("vertex adjacency is sorted, unique, without self loops") {
  // Two triangles sharing edge 1-2, a repeated triangle, a degenerate one, an isolated vertex 5.
  const std::vector<uint32_t> tris = {0, 1, 2, 2, 1, 3, 0, 1, 2, 3, 3, 4};
  const VertexAdjacency adj = build_vertex_adjacency(6, tris);
  REQUIRE(adj.num_vertices() == 6);
  auto nb = [&](uint32_t v) { return std::vector<uint32_t>(adj.begin(v), adj.end(v)); };
  CHECK(nb(0) == std::vector<uint32_t>{1, 2});
  CHECK(nb(1) == std::vector<uint32_t>{0, 2, 3});
  CHECK(nb(2) == std::vector<uint32_t>{0, 1, 3});
  CHECK(nb(3) == std::vector<uint32_t>{1, 2, 4});
  CHECK(nb(4) == std::vector<uint32_t>{3});
  CHECK(adj.degree(5) == 0);
  CHECK(adj.num_edges() == 6);

  std::vector<uint32_t> comp;
  CHECK(label_components(adj, std::vector<uint32_t>(6, 0), comp) == 2);
  CHECK(comp == std::vector<uint32_t>{0, 0, 0, 0, 0, 1});
  // Labels cut edges: {0,1} | {2} | {3,4} | {5}, numbered by smallest vertex.
  CHECK(label_components(adj, {7, 7, 3, 5, 5, 7}, comp) == 4);
  CHECK(comp == std::vector<uint32_t>{0, 0, 1, 2, 2, 3});

  CHECK(is_connected_subset(adj, {0, 1, 3}));
  CHECK_FALSE(is_connected_subset(adj, {0, 4}));
  CHECK(is_connected_subset(adj, {5}));
  const VertexAdjacency sub = induced_subgraph(adj, {1, 3, 4});
  CHECK(std::vector<uint32_t>(sub.begin(0), sub.end(0)) == std::vector<uint32_t>{1});
  CHECK(std::vector<uint32_t>(sub.begin(1), sub.end(1)) == std::vector<uint32_t>{0, 2});
}

// ---------------------------------------------------------------------------------------------
// k-means

TEST_CASE("k-means finds separated blobs, deterministically and thread-independently") {
  // Three blobs in 5-D, interleaved in index order.
  const size_t n = 300, dim = 5;
  std::vector<float> pts(n * dim);
  SplitMix64 rng(42);
  for (size_t i = 0; i < n; ++i)
    for (size_t d = 0; d < dim; ++d)
      pts[i * dim + d] = float(10.0 * double(i % 3) * (d == i % dim ? 1 : 0.5) + rng.next_double());
  KMeansOptions o;
  o.k = 3;
  const KMeansResult a = kmeans_points(pts.data(), n, dim, o);
  ThreadPool pool(2);
  const KMeansResult b = kmeans_points(pts.data(), n, dim, o, &pool);
  CHECK(a.labels == b.labels);
  CHECK(a.inertia == b.inertia);
  for (size_t i = 3; i < n; ++i) CHECK(a.labels[i] == a.labels[i % 3]);
  CHECK(std::set<uint32_t>(a.labels.begin(), a.labels.end()).size() == 3);

  // The Gram formulation is the same k-means.
  Eigen::MatrixXd x(n, dim);
  for (size_t i = 0; i < n; ++i)
    for (size_t d = 0; d < dim; ++d) x(Eigen::Index(i), Eigen::Index(d)) = pts[i * dim + d];
  const Eigen::MatrixXd g = x * x.transpose();
  const KMeansResult c = kmeans_gram(g, o);
  for (size_t i = 3; i < n; ++i) CHECK(c.labels[i] == c.labels[i % 3]);
  CHECK(c.inertia == Approx(a.inertia).epsilon(1e-4));
  CHECK(silhouette_gram(g, c.labels, 3) > 0.5);

  // Fewer distinct points than k: no crash, the extra clusters stay empty.
  std::vector<float> same(10 * 2, 1.0f);
  o.k = 4;
  const KMeansResult d = kmeans_points(same.data(), 10, 2, o);
  CHECK(d.inertia == 0);
  CHECK(std::count(d.sizes.begin(), d.sizes.end(), 0u) == 3);
}

// ---------------------------------------------------------------------------------------------
// Motion features

TEST_CASE("features: still and straight-moving vertices give exactly 0") {
  Animation a = grid_mesh(3, 3, 10);
  for (uint32_t f = 0; f < 10; ++f) {
    for (uint32_t v = 0; v < 9; ++v) {
      float* p = a.frame(f) + v * 3;
      p[0] = float(v % 3);
      p[1] = float(v / 3);
      p[2] = 0;
      if (v == 1) p[0] += 0.1f * float(f * f);  // accelerating along a straight line
      if (v == 2) p[1] += 0.2f * float(f);      // uniform straight motion
      if (v == 4) {                             // a helix: non-zero kappa and tau
        p[0] += float(std::cos(f * 0.5));
        p[1] += float(std::sin(f * 0.5));
        p[2] += 0.1f * float(f);
      }
    }
  }
  const MotionFeatures mf = compute_motion_features(a);
  REQUIRE(mf.curvature.size() == 90);
  CHECK(all_finite(mf.curvature));
  CHECK(all_finite(mf.torsion));
  CHECK(all_finite(mf.strength));
  for (uint32_t f = 0; f < 10; ++f) {
    for (uint32_t v : {0u, 1u, 2u, 3u, 5u}) {
      CHECK(mf.curvature[f * 9 + v] == 0.0f);
      CHECK(mf.torsion[f * 9 + v] == 0.0f);
      CHECK(mf.strength[f * 9 + v] == 0.0f);
    }
    CHECK(mf.curvature[f * 9 + 4] > 0.0f);
    CHECK(mf.torsion[f * 9 + 4] > 0.0f);  // right-handed helix: positive torsion
  }
  // Helix: constant curvature and torsion except where end differences are reused.
  CHECK(mf.curvature[0 * 9 + 4] == Approx(mf.curvature[5 * 9 + 4]).epsilon(1e-4));
  CHECK(mf.torsion[0 * 9 + 4] == Approx(mf.torsion[5 * 9 + 4]).epsilon(1e-3));
  for (double c : mf.curve) CHECK(std::isfinite(c));
}

TEST_CASE("features: repeated frames, short sequences and a zero-size model stay finite") {
  for (uint32_t frames : {1u, 2u, 3u, 4u, 5u}) {
    Animation a = cyclic_two_part(6, 4, frames, 4);
    if (frames >= 2) std::copy(a.frame(0), a.frame(1), a.frame(1));  // frame 1 repeats frame 0
    const MotionFeatures mf = compute_motion_features(a);
    CHECK(all_finite(mf.curvature));
    CHECK(all_finite(mf.torsion));
    CHECK(mf.curve.size() == frames);
    if (frames < 3) {
      for (float x : mf.curvature) CHECK(x == 0.0f);
    }
    if (frames < 4) {
      for (float x : mf.torsion) CHECK(x == 0.0f);
    }
    if (frames >= 2) {
      for (uint32_t v = 0; v < a.num_vertices; ++v) CHECK(mf.curvature[v] == 0.0f);  // r'(0) = 0
    }
    auto r = analyze(a);
    REQUIRE(r.ok());
    CHECK(validate_analysis(a, *r, {}).ok());
  }
  Animation point = grid_mesh(2, 2, 6);  // every vertex at the origin: diagonal 0
  const MotionFeatures mf = compute_motion_features(point);
  for (float x : mf.strength) CHECK(x == 0.0f);
  auto r = analyze(point);
  REQUIRE(r.ok());
  CHECK(r->chosen_clusters == 1);
}

// ---------------------------------------------------------------------------------------------
// Clustering and segmentation on synthetic cyclic motion

TEST_CASE("cyclic motion: frames a period apart share a cluster, parts are separate segments") {
  const uint32_t w = 16, h = 8, frames = 48, period = 12;
  const Animation a = cyclic_two_part(w, h, frames, period);
  for (double alpha : {0.7, 0.0}) {
    AnalysisOptions o;
    o.clusters = 4;
    o.segments = 2;
    o.alpha = alpha;
    auto r = analyze(a, o);
    REQUIRE(r.ok());
    REQUIRE(validate_analysis(a, *r, o).ok());
    CHECK(r->chosen_clusters == 4);
    // The last 3 frames reuse end differences, so only earlier frames repeat exactly.
    for (uint32_t f = 0; f + period + 3 < frames; ++f) {
      INFO("frame " << f << " alpha " << alpha);
      CHECK(r->cluster_of_frame[f] == r->cluster_of_frame[f + period]);
    }
    for (const Cluster& c : r->clusters) {
      REQUIRE(c.segments.size() == 2);
      for (uint32_t v = 0; v < a.num_vertices; ++v) {
        const bool left = v % w < w / 2;
        CHECK(c.segment_of_vertex[v] == (left ? 0u : 1u));
      }
    }
  }
}

TEST_CASE("analysis is deterministic across runs and thread counts") {
  const Animation a = cyclic_two_part(24, 12, 40, 10);
  AnalysisOptions o;
  o.segments = 5;
  o.max_segment_size = 60;
  o.min_segment_size = 8;
  o.threads = 1;
  auto r1 = analyze(a, o);
  auto r2 = analyze(a, o);
  o.threads = 2;
  auto r3 = analyze(a, o);
  REQUIRE((r1.ok() && r2.ok() && r3.ok()));
  for (const auto* r : {&*r2, &*r3}) {
    CHECK(r->features.curvature == r1->features.curvature);
    CHECK(r->features.torsion == r1->features.torsion);
    CHECK(r->cluster_of_frame == r1->cluster_of_frame);
    REQUIRE(r->clusters.size() == r1->clusters.size());
    for (size_t c = 0; c < r->clusters.size(); ++c) {
      CHECK(r->clusters[c].segment_of_vertex == r1->clusters[c].segment_of_vertex);
      for (size_t s = 0; s < r->clusters[c].segments.size(); ++s)
        CHECK(r->clusters[c].segments[s].motion_class == r1->clusters[c].segments[s].motion_class);
    }
  }
  CHECK(validate_analysis(a, *r3, o).ok());
}

TEST_CASE("staged analysis: rerunning the segmentation for another K or S equals a fresh analysis") {
  const Animation a = cyclic_two_part(24, 12, 40, 10);
  AnalysisOptions o;
  o.max_segment_size = 60;
  o.min_segment_size = 8;
  auto same = [](const AnalysisResult& x, const AnalysisResult& y) {
    CHECK(x.cluster_of_frame == y.cluster_of_frame);
    CHECK(x.chosen_clusters == y.chosen_clusters);
    CHECK(x.chosen_segments == y.chosen_segments);
    CHECK(x.drastic_threshold == y.drastic_threshold);
    REQUIRE(x.clusters.size() == y.clusters.size());
    for (size_t c = 0; c < x.clusters.size(); ++c) {
      CHECK(x.clusters[c].frames == y.clusters[c].frames);
      CHECK(x.clusters[c].segment_of_vertex == y.clusters[c].segment_of_vertex);
      REQUIRE(x.clusters[c].segments.size() == y.clusters[c].segments.size());
      for (size_t s = 0; s < x.clusters[c].segments.size(); ++s)
        CHECK(x.clusters[c].segments[s].motion_class == y.clusters[c].segments[s].motion_class);
    }
  };
  auto staged = analyze_temporal(a, o);
  REQUIRE(staged.ok());
  CHECK(staged->chosen_clusters >= 2);
  for (const Cluster& c : staged->clusters) CHECK(c.segments.empty());
  REQUIRE(segment_clusters(a, o, *staged).ok());
  auto full = analyze(a, o);
  REQUIRE(full.ok());
  same(*staged, *full);
  // Another S on the same frame clusters, then one cluster: each equals analyze() with it.
  for (int s : {3, 7}) {
    o.segments = s;
    REQUIRE(segment_clusters(a, o, *staged).ok());
    auto fresh = analyze(a, o);
    REQUIRE(fresh.ok());
    same(*staged, *fresh);
    CHECK(validate_analysis(a, *staged, o).ok());
  }
  o.clusters = 1;
  REQUIRE(cluster_frames(a, o, *staged).ok());
  CHECK(staged->clusters.size() == 1);
  REQUIRE(segment_clusters(a, o, *staged).ok());
  auto one = analyze(a, o);
  REQUIRE(one.ok());
  same(*staged, *one);
  // A result of another animation is refused.
  const Animation other = cyclic_two_part(6, 4, 10, 5);
  CHECK(segment_clusters(other, o, *staged).code() == ErrorCode::kUsage);
  AnalysisResult empty;
  CHECK(segment_clusters(a, o, empty).code() == ErrorCode::kUsage);
}

TEST_CASE("segments are connected and size-bounded, isolated parts stay alone") {
  // Grid plus a separate 3-vertex triangle and an unreferenced vertex.
  Animation a = cyclic_two_part(20, 10, 24, 8);
  const uint32_t base = a.num_vertices;
  Animation b = a;
  b.num_vertices = base + 4;
  b.allocate_positions();
  for (uint32_t f = 0; f < b.num_frames; ++f) {
    std::copy(a.frame(f), a.frame(f) + size_t(base) * 3, b.frame(f));
    for (uint32_t k = 0; k < 4; ++k) {
      float* p = b.frame(f) + size_t(base + k) * 3;
      p[0] = 30.0f + float(k) + 0.3f * float(f % 5);
      p[1] = float(k % 2);
      p[2] = 0.1f * float(f);
    }
  }
  b.triangles.insert(b.triangles.end(), {base, base + 1, base + 2});
  AnalysisOptions o;
  o.segments = 7;
  o.max_segment_size = 25;
  o.min_segment_size = 6;
  auto r = analyze(b, o);
  REQUIRE(r.ok());
  REQUIRE(validate_analysis(b, *r, o).ok());
  for (const Cluster& c : r->clusters) {
    const Segment& tri = c.segments[c.segment_of_vertex[base]];
    CHECK(tri.vertices == std::vector<uint32_t>{base, base + 1, base + 2});
    CHECK(c.segments[c.segment_of_vertex[base + 3]].vertices == std::vector<uint32_t>{base + 3});
    uint32_t first = 0;
    for (const Segment& s : c.segments) {  // ordered by smallest vertex
      CHECK(s.vertices.front() >= first);
      first = s.vertices.front();
    }
  }
}

TEST_CASE("motion classes: tertiles by default, explicit thresholds override") {
  const Animation a = cyclic_two_part(16, 8, 36, 12);
  AnalysisOptions o;
  o.clusters = 2;
  o.segments = 6;
  o.min_segment_size = 4;
  auto r = analyze(a, o);
  REQUIRE(r.ok());
  size_t counts[3] = {0, 0, 0};
  size_t total = 0;
  for (const Cluster& c : r->clusters)
    for (const Segment& s : c.segments) {
      ++counts[int(s.motion_class)];
      ++total;
      CHECK(s.mean_strength >= 0);
    }
  CHECK(counts[0] + counts[1] + counts[2] == total);
  CHECK(r->steady_threshold <= r->drastic_threshold);
  o.drastic_threshold = 0;  // everything is drastic
  auto all = analyze(a, o);
  REQUIRE(all.ok());
  for (const Cluster& c : all->clusters)
    for (const Segment& s : c.segments) CHECK(s.motion_class == MotionClass::kDrastic);
  o.drastic_threshold = 1e9;
  o.steady_threshold = 1e9;  // everything is steady
  auto none = analyze(a, o);
  REQUIRE(none.ok());
  for (const Cluster& c : none->clusters)
    for (const Segment& s : c.segments) CHECK(s.motion_class == MotionClass::kSteady);
}

TEST_CASE("automatic K and S") {
  const Animation a = cyclic_two_part(16, 8, 48, 12);
  auto r = analyze(a);
  REQUIRE(r.ok());
  CHECK(r->chosen_clusters >= 2);
  CHECK(r->chosen_clusters <= 6);
  CHECK(r->chosen_segments == 2);
  CHECK(validate_analysis(a, *r, {}).ok());
  CHECK(choose_segments(7061) == 12);
  CHECK(choose_segments(2904) == 5);
  CHECK(choose_segments(300) == 2);
  CHECK(choose_segments(1) == 1);
  CHECK(segment_candidates(2904) == std::vector<int>{5, 8, 16});
  CHECK(segment_candidates(7061) == std::vector<int>{12, 8, 16});
  CHECK(segment_candidates(10) == std::vector<int>{2, 8});
  CHECK(choose_clusters(compute_motion_features(cyclic_two_part(8, 4, 15, 5)), {}) == 1);
}

TEST_CASE("bad options are usage errors, bad animations invalid") {
  const Animation a = cyclic_two_part(6, 4, 10, 5);
  auto expect = [&](AnalysisOptions o, ErrorCode code) {
    auto r = analyze(a, o);
    REQUIRE_FALSE(r.ok());
    CHECK(r.status().code() == code);
  };
  AnalysisOptions o;
  o.clusters = -1;
  expect(o, ErrorCode::kUsage);
  o = {};
  o.clusters = 11;
  expect(o, ErrorCode::kUsage);
  o = {};
  o.segments = 25;
  expect(o, ErrorCode::kUsage);
  o = {};
  o.alpha = 1.5;
  expect(o, ErrorCode::kUsage);
  o = {};
  o.alpha = std::nan("");
  expect(o, ErrorCode::kUsage);
  o = {};
  o.kmeans_restarts = 0;
  expect(o, ErrorCode::kUsage);
  o = {};
  o.min_segment_size = 100;
  o.max_segment_size = 10;
  expect(o, ErrorCode::kUsage);
  Animation broken = a;
  broken.triangles.push_back(999);
  broken.triangles.push_back(0);
  broken.triangles.push_back(1);
  auto r = analyze(broken);
  REQUIRE_FALSE(r.ok());
  CHECK(r.status().code() == ErrorCode::kInvalid);
}

// ---------------------------------------------------------------------------------------------
// Curve comparison

TEST_CASE("motion curve comparison") {
  std::vector<double> a(50), b(50), c(80);
  for (size_t i = 0; i < a.size(); ++i) a[i] = 1.0 + std::sin(i * 0.3);
  for (size_t i = 0; i < b.size(); ++i) b[i] = 3.0 * a[i];
  for (size_t i = 0; i < c.size(); ++i) c[i] = 1.0 + std::cos(i * 0.9);
  const CurveComparison same = compare_motion_curves(a, b);
  CHECK(same.score == Approx(1.0));
  CHECK(same.correlation == Approx(1.0));
  const CurveComparison diff = compare_motion_curves(a, c);
  CHECK(diff.samples == 80);
  CHECK(diff.score < 0.9);
  CHECK(diff.score >= 0.0);
  CHECK(diff.largest.difference >= diff.average.difference);
  CHECK(diff.average.difference >= diff.smallest.difference);
  CHECK(diff.largest.frame_a < 50);
  CHECK(diff.largest.frame_b < 80);
  const CurveComparison zeros = compare_motion_curves({0, 0, 0}, {0, 0});
  CHECK(zeros.score == 1.0);
}

// ---------------------------------------------------------------------------------------------
// Real sequences

TEST_CASE("analysis of real sequences is valid", "[data]") {
  for (const char* name : {"chickenCrossing", "pcow", "pdance"}) {
    INFO(name);
    auto anim = read_animation(std::string(MOCAST_TEST_DATA_DIR) + "/" + name);
    REQUIRE(anim.ok());
    AnalysisOptions o;
    o.segments = 10;
    auto r = analyze(*anim, o);
    REQUIRE(r.ok());
    const Status st = validate_analysis(*anim, *r, o);
    INFO(st.to_string());
    CHECK(st.ok());
    CHECK(r->chosen_clusters >= 1);
    CHECK(all_finite(r->features.strength));
    size_t segments = 0;
    for (const Cluster& c : r->clusters) segments += c.segments.size();
    CHECK(segments >= r->clusters.size() * 2);
  }
}

TEST_CASE("real sequence: same result with 1 and 2 threads", "[data]") {
  auto anim = read_animation(std::string(MOCAST_TEST_DATA_DIR) + "/pcow");
  REQUIRE(anim.ok());
  AnalysisOptions o;
  o.clusters = 3;
  o.segments = 6;
  o.threads = 1;
  auto r1 = analyze(*anim, o);
  o.threads = 2;
  auto r2 = analyze(*anim, o);
  REQUIRE((r1.ok() && r2.ok()));
  CHECK(r1->features.strength == r2->features.strength);
  CHECK(r1->cluster_of_frame == r2->cluster_of_frame);
  REQUIRE(r1->clusters.size() == r2->clusters.size());
  for (size_t c = 0; c < r1->clusters.size(); ++c)
    CHECK(r1->clusters[c].segment_of_vertex == r2->clusters[c].segment_of_vertex);
  CHECK(r1->drastic_threshold == r2->drastic_threshold);
}
