// Connectivity coder: lossless round trips on awkward synthetic meshes (several components,
// bowtie vertex, non-manifold edge, holes, duplicates, degenerate triangles, unreferenced
// vertices) and on the shared real meshes, with their rates; truncated and garbage streams must
// fail cleanly. The VORD coder (the input vertex order, coded against the decoded mesh) is
// tested here too: on the same meshes, with every kind of permutation and on garbage bytes.
#include <catch2/catch.hpp>

#include <algorithm>
#include <array>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "codec/connectivity.h"
#include "codec/vertex_order.h"
#include "common/io.h"

using namespace mocast;

namespace {

using Tri = std::array<uint32_t, 3>;

// Rotates each triangle so its smallest index comes first (keeps the cyclic orientation), then
// sorts: equal results mean equal multisets of oriented triangles.
std::vector<Tri> canonical(const std::vector<uint32_t>& t) {
  std::vector<Tri> out;
  for (size_t k = 0; k + 2 < t.size(); k += 3) {
    Tri x = {t[k], t[k + 1], t[k + 2]};
    while (x[0] > x[1] || x[0] > x[2]) x = {x[1], x[2], x[0]};
    out.push_back(x);
  }
  std::sort(out.begin(), out.end());
  return out;
}

// Encodes, checks the permutation, decodes, checks the triangles; returns the encoded size.
size_t round_trip(const std::vector<uint32_t>& triangles, uint32_t num_vertices) {
  const ConnectivityEncoding enc = encode_connectivity(triangles, num_vertices);
  REQUIRE(enc.new_to_old.size() == num_vertices);
  std::vector<uint32_t> sorted = enc.new_to_old;
  std::sort(sorted.begin(), sorted.end());
  for (uint32_t v = 0; v < num_vertices; ++v) REQUIRE(sorted[v] == v);
  auto dec = decode_connectivity(enc.bytes.data(), enc.bytes.size(), num_vertices, uint32_t(triangles.size() / 3));
  INFO(dec.status().to_string());
  REQUIRE(dec.ok());
  REQUIRE(dec->num_vertices == num_vertices);
  std::vector<uint32_t> mapped;
  for (uint32_t v : dec->triangles) {
    REQUIRE(v < num_vertices);
    mapped.push_back(enc.new_to_old[v]);
  }
  REQUIRE(canonical(mapped) == canonical(triangles));
  // Deterministic.
  REQUIRE(encode_connectivity(triangles, num_vertices).bytes == enc.bytes);
  return enc.bytes.size();
}

struct Mesh {
  uint32_t vertices = 0;
  std::vector<uint32_t> triangles;
};

// A w x h grid of quads split into triangles (a disc with one boundary loop).
Mesh grid(uint32_t w, uint32_t h) {
  Mesh m;
  m.vertices = (w + 1) * (h + 1);
  for (uint32_t y = 0; y < h; ++y)
    for (uint32_t x = 0; x < w; ++x) {
      const uint32_t a = y * (w + 1) + x, b = a + 1, c = a + w + 1, d = c + 1;
      m.triangles.insert(m.triangles.end(), {a, b, d, a, d, c});
    }
  return m;
}

// A torus of u x v quads (closed, genus 1: exercises the M symbol).
Mesh torus(uint32_t u, uint32_t v) {
  Mesh m;
  m.vertices = u * v;
  for (uint32_t i = 0; i < u; ++i)
    for (uint32_t j = 0; j < v; ++j) {
      const uint32_t a = i * v + j, b = ((i + 1) % u) * v + j, c = i * v + (j + 1) % v, d = ((i + 1) % u) * v + (j + 1) % v;
      m.triangles.insert(m.triangles.end(), {a, b, d, a, d, c});
    }
  return m;
}

void expect_clean_failure_or_success(const std::vector<uint8_t>& bytes, uint32_t max_v, uint32_t max_t) {
  auto dec = decode_connectivity(bytes.data(), bytes.size(), max_v, max_t);
  if (dec.ok()) {
    CHECK(dec->num_vertices <= max_v);
    CHECK(dec->triangles.size() / 3 <= max_t);
    for (uint32_t v : dec->triangles) REQUIRE(v < dec->num_vertices);
  } else {
    const ErrorCode c = dec.status().code();
    CHECK((c == ErrorCode::kCorrupt || c == ErrorCode::kTruncated || c == ErrorCode::kLimit || c == ErrorCode::kVersion));
    CHECK_FALSE(dec.status().message().empty());
  }
}

}  // namespace

TEST_CASE("connectivity: small and awkward meshes round trip", "[connectivity]") {
  SECTION("empty") { round_trip({}, 0); round_trip({}, 5); }
  SECTION("single triangle") { round_trip({0, 1, 2}, 3); }
  SECTION("two separate triangles") { round_trip({0, 1, 2, 3, 4, 5}, 6); }
  SECTION("closed tetrahedron") { round_trip({0, 2, 1, 0, 1, 3, 1, 2, 3, 0, 3, 2}, 4); }
  SECTION("bowtie vertex") { round_trip({0, 1, 2, 0, 3, 4}, 5); }
  SECTION("non-manifold edge shared by three triangles") { round_trip({0, 1, 2, 1, 0, 3, 0, 1, 4}, 5); }
  SECTION("inconsistent orientation") { round_trip({0, 1, 2, 0, 1, 3}, 4); }
  SECTION("duplicate and degenerate triangles") { round_trip({0, 1, 2, 0, 1, 2, 1, 2, 0, 2, 1, 0, 3, 3, 1, 4, 4, 4}, 5); }
  SECTION("unreferenced vertices") {
    const std::vector<uint32_t> t = {2, 5, 7, 7, 5, 9};
    round_trip(t, 12);
    const ConnectivityEncoding enc = encode_connectivity(t, 12);
    // Unreferenced vertices come last, ascending.
    CHECK(std::vector<uint32_t>(enc.new_to_old.begin() + 4, enc.new_to_old.end()) ==
          std::vector<uint32_t>({0, 1, 3, 4, 6, 8, 10, 11}));
  }
  SECTION("grid with a hole") {
    Mesh m = grid(6, 6);
    std::vector<uint32_t> holed;
    for (size_t k = 0; k < m.triangles.size(); k += 3)
      if (k / 6 != 14 && k / 6 != 15 && k / 6 != 21) holed.insert(holed.end(), m.triangles.begin() + long(k), m.triangles.begin() + long(k) + 3);
    round_trip(holed, m.vertices);
  }
  SECTION("open grid") { round_trip(grid(10, 7).triangles, grid(10, 7).vertices); }
  SECTION("torus (handle)") { const Mesh m = torus(12, 9); round_trip(m.triangles, m.vertices); }
  SECTION("two tori sharing a vertex, plus a stray triangle") {
    Mesh a = torus(6, 5);
    Mesh b = torus(7, 4);
    std::vector<uint32_t> t = a.triangles;
    for (uint32_t v : b.triangles) t.push_back(v == 0 ? 0 : v + a.vertices);  // vertex 0 shared
    t.insert(t.end(), {1, 2, a.vertices + b.vertices});
    round_trip(t, a.vertices + b.vertices + 2);
  }
  SECTION("random triangle soup") {
    std::mt19937 rng(7);
    for (int trial = 0; trial < 30; ++trial) {
      const uint32_t n = 3 + rng() % 20;
      std::vector<uint32_t> t(3 * (1 + rng() % 40));
      for (auto& v : t) v = rng() % n;
      round_trip(t, n);
    }
  }
  SECTION("randomly damaged grid (holes, flips, duplicates)") {
    std::mt19937 rng(11);
    for (int trial = 0; trial < 30; ++trial) {
      const Mesh m = grid(8, 8);
      std::vector<uint32_t> t;
      for (size_t k = 0; k < m.triangles.size(); k += 3) {
        const uint32_t r = rng() % 10;
        if (r == 0) continue;  // hole
        Tri x = {m.triangles[k], m.triangles[k + 1], m.triangles[k + 2]};
        if (r == 1) std::swap(x[0], x[1]);  // flipped
        t.insert(t.end(), x.begin(), x.end());
        if (r == 2) t.insert(t.end(), x.begin(), x.end());  // duplicate
      }
      round_trip(t, m.vertices + 3);
    }
  }
}

namespace {
// Exercises every stream feature: a handle (M), splits (S), holes (dummy vertices), a bowtie
// (repeated vertex), fallback triangles and unreferenced vertices.
Mesh feature_mesh() {
  Mesh m = torus(8, 6);
  const Mesh g = grid(5, 4);
  for (size_t k = 0; k < g.triangles.size(); ++k)
    if (k / 3 != 7) m.triangles.push_back(g.triangles[k] == 0 ? 0 : g.triangles[k] + m.vertices);  // bowtie at 0
  m.vertices += g.vertices;
  m.triangles.insert(m.triangles.end(), {1, 2, 3, 1, 2, 3, 5, 5, 6});  // duplicate, degenerate
  m.vertices += 2;
  return m;
}
}  // namespace

TEST_CASE("connectivity: truncated and garbage streams fail cleanly", "[connectivity]") {
  const Mesh fm = feature_mesh();
  round_trip(fm.triangles, fm.vertices);
  const std::vector<uint32_t>& t = fm.triangles;
  const uint32_t num_vertices = fm.vertices;
  const ConnectivityEncoding enc = encode_connectivity(t, num_vertices);
  const uint32_t max_t = uint32_t(t.size() / 3);
  for (size_t len = 0; len < enc.bytes.size(); ++len) {
    const std::vector<uint8_t> prefix(enc.bytes.begin(), enc.bytes.begin() + long(len));
    auto dec = decode_connectivity(prefix.data(), prefix.size(), num_vertices, max_t);
    CHECK_FALSE(dec.ok());
    expect_clean_failure_or_success(prefix, num_vertices, max_t);
  }
  std::mt19937 rng(3);
  for (int trial = 0; trial < 6000; ++trial) {
    std::vector<uint8_t> bytes = enc.bytes;
    if (trial % 3 == 0) {
      for (auto& b : bytes) b = uint8_t(rng());
    } else if (trial % 3 == 1) {
      for (size_t k = 16; k < bytes.size(); ++k) bytes[k] = uint8_t(rng());  // valid header, garbage body
    } else {
      bytes[rng() % bytes.size()] ^= uint8_t(1u << (rng() % 8));  // one flipped bit
    }
    expect_clean_failure_or_success(bytes, num_vertices, max_t);
  }
  // Limits are enforced.
  auto limited = decode_connectivity(enc.bytes.data(), enc.bytes.size(), num_vertices - 1, max_t);
  CHECK(limited.status().code() == ErrorCode::kLimit);
  limited = decode_connectivity(enc.bytes.data(), enc.bytes.size(), num_vertices, 3);
  CHECK(limited.status().code() == ErrorCode::kLimit);
}

namespace {

// The first frame's mesh of a shared sequence, read by the project's own readers.
Mesh shared_mesh(const std::string& path) {
  const auto anim = read_animation(path);
  INFO(path << ": " << (anim.ok() ? std::string("ok") : anim.status().to_string()));
  REQUIRE(anim.ok());
  REQUIRE(!anim->triangles.empty());
  return Mesh{anim->num_vertices, anim->triangles};
}

// Round trip of a shared mesh; prints its rate (the README's connectivity figures) and checks
// it against a bound.
void check_shared(const char* name, const std::string& path, double max_bits_per_triangle) {
  const Mesh m = shared_mesh(path);
  const size_t bytes = round_trip(m.triangles, m.vertices);
  const double tris = double(m.triangles.size() / 3);
  const double bpt = 8.0 * double(bytes) / tris;
  std::printf("connectivity %-13s %6.0f triangles %6u vertices: %6zu bytes, %.3f bits/triangle\n", name, tris,
              m.vertices, bytes, bpt);
  CHECK(bpt <= max_bits_per_triangle);
}

}  // namespace

TEST_CASE("connectivity: shared meshes round trip under 3 bits per triangle", "[connectivity][data]") {
  const std::string dir = MOCAST_TEST_DATA_DIR;
  check_shared("cow", dir + "/pcow/1.obj", 3.0);
  check_shared("chicken", dir + "/chickenCrossing/1.obj", 3.0);
  check_shared("dance", dir + "/pdance/1.obj", 3.0);
  check_shared("horse-gallop", dir + "/horse-gallop/0001.obj", 3.0);
  check_shared("samba", dir + "/samba/mesh_0000.obj", 3.0);
}

TEST_CASE("connectivity: MD2 meshes (non-manifold, several parts) round trip under 3 bits per triangle",
          "[connectivity][data]") {
  // A missing or unreadable file fails the test: these are part of the shared data.
  check_shared("faerie.md2", std::string(MOCAST_DATA_DIR) + "/md2/faerie.md2", 3.0);
  check_shared("sydney.md2", std::string(MOCAST_DATA_DIR) + "/md2/sydney.md2", 3.0);
}

namespace {

// The coded triangles and traversal order of a mesh, as the encoder's VORD sees them.
struct CodedMesh {
  std::vector<uint32_t> triangles;  // coded numbering (what CONN decodes to)
  std::vector<uint32_t> new_to_old;
};

CodedMesh coded_mesh(const Mesh& m) {
  const ConnectivityEncoding enc = encode_connectivity(m.triangles, m.vertices);
  auto decoded = decode_connectivity(enc.bytes.data(), enc.bytes.size(), m.vertices, uint32_t(m.triangles.size() / 3));
  REQUIRE(decoded.ok());
  return {decoded->triangles, enc.new_to_old};
}

size_t vertex_order_round_trip(const std::vector<uint32_t>& new_to_old, const std::vector<uint32_t>& triangles) {
  const VertexAdjacency adjacency = build_vertex_adjacency(uint32_t(new_to_old.size()), triangles);
  const std::vector<uint8_t> bytes = write_vertex_order(new_to_old, triangles, adjacency);
  auto back = read_vertex_order(bytes.data(), bytes.size(), triangles, adjacency);
  REQUIRE(back.ok());
  REQUIRE(*back == new_to_old);
  return bytes.size();
}

bool is_permutation_of_n(const std::vector<uint32_t>& order) {
  std::vector<uint32_t> sorted = order;
  std::sort(sorted.begin(), sorted.end());
  for (size_t i = 0; i < sorted.size(); ++i) {
    if (sorted[i] != i) return false;
  }
  return true;
}

}  // namespace

TEST_CASE("vertex order: the shared meshes' input orders round trip in 21 kB together", "[connectivity][data]") {
  // README's VORD figure: delta + zstd (format 3.0) took 30,589 bytes for these 13 meshes.
  const std::string obj = MOCAST_TEST_DATA_DIR, data = MOCAST_DATA_DIR;
  const std::vector<std::string> paths = {
      obj + "/chickenCrossing/1.obj", obj + "/pcow/1.obj", obj + "/pdance/1.obj", obj + "/samba/mesh_0000.obj",
      obj + "/horse-gallop/0001.obj", data + "/gltf-morph/Flamingo.glb", data + "/gltf-morph/Horse.glb",
      data + "/gltf-morph/Parrot.glb", data + "/md2/faerie.md2", data + "/md2/sydney.md2",
      data + "/md3/sergei_head.md3", data + "/md3/sergei_lower.md3", data + "/md3/sergei_upper.md3"};
  size_t total = 0;
  for (const std::string& path : paths) {
    const Mesh m = shared_mesh(path);
    const CodedMesh coded = coded_mesh(m);
    const size_t bytes = vertex_order_round_trip(coded.new_to_old, coded.triangles);
    std::printf("vertex order %-50s %6u vertices: %6zu bytes, %.2f bits/vertex\n", path.c_str(), m.vertices, bytes,
                8.0 * double(bytes) / m.vertices);
    CHECK(8.0 * double(bytes) / m.vertices <= 7.5);  // a random order would take log2(N!)/N, 8-12 bits
    total += bytes;
  }
  CHECK(total <= 21000);
}

TEST_CASE("vertex order: any permutation round trips", "[connectivity]") {
  const Mesh m = shared_mesh(std::string(MOCAST_TEST_DATA_DIR) + "/pcow/1.obj");
  const CodedMesh coded = coded_mesh(m);
  const uint32_t n = m.vertices;
  std::vector<uint32_t> order(n);
  SECTION("identity") {
    for (uint32_t i = 0; i < n; ++i) order[i] = i;
    CHECK(vertex_order_round_trip(order, coded.triangles) < 64);  // every vertex hits prev + 1
  }
  SECTION("reversed") {
    for (uint32_t i = 0; i < n; ++i) order[i] = n - 1 - i;
    vertex_order_round_trip(order, coded.triangles);
  }
  SECTION("random") {
    for (uint32_t i = 0; i < n; ++i) order[i] = i;
    std::shuffle(order.begin(), order.end(), std::mt19937(7));
    vertex_order_round_trip(order, coded.triangles);
  }
  SECTION("no triangles") {
    for (uint32_t i = 0; i < n; ++i) order[i] = (i * 7919u) % n;
    vertex_order_round_trip(order, {});
  }
  SECTION("one vertex and none") {
    vertex_order_round_trip({0}, {});
    vertex_order_round_trip({}, {});
  }
}

TEST_CASE("vertex order: truncated and garbage sections fail cleanly or give a permutation", "[connectivity]") {
  const Mesh m = shared_mesh(std::string(MOCAST_TEST_DATA_DIR) + "/pcow/1.obj");
  const CodedMesh coded = coded_mesh(m);
  const VertexAdjacency adjacency = build_vertex_adjacency(m.vertices, coded.triangles);
  const std::vector<uint8_t> bytes = write_vertex_order(coded.new_to_old, coded.triangles, adjacency);
  for (size_t cut : {size_t(0), size_t(1), bytes.size() / 2, bytes.size() - 1}) {
    // The coder's flush may leave the last byte or two undetermining: then the result is exact.
    auto r = read_vertex_order(bytes.data(), cut, coded.triangles, adjacency);
    INFO("cut at " << cut);
    if (cut + 2 < bytes.size()) REQUIRE(!r.ok());
    if (r.ok()) {
      CHECK(*r == coded.new_to_old);
    } else {
      CHECK(r.status().code() == ErrorCode::kCorrupt);
    }
  }
  std::mt19937 rng(11);
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<uint8_t> garbage = bytes;
    for (int k = 0; k < 1 + trial % 8; ++k) garbage[rng() % garbage.size()] = uint8_t(rng());
    if (trial % 3 == 0) garbage.resize(rng() % (garbage.size() + 1));
    auto r = read_vertex_order(garbage.data(), garbage.size(), coded.triangles, adjacency);
    if (r.ok()) {
      REQUIRE(r->size() == m.vertices);
      REQUIRE(is_permutation_of_n(*r));
    } else {
      CHECK(r.status().code() == ErrorCode::kCorrupt);
    }
  }
}
