// libFuzzer target for the connectivity coder (codec/connectivity.h). The first byte picks:
// - even: the rest is an untrusted CONN stream for decode_connectivity(); when it decodes, every
//   index is below the decoded vertex count and a second decode is identical;
// - odd: the rest is a triangle soup (byte 1: vertex count 1..64, then three bytes per
//   triangle, each modulo the vertex count: degenerate, duplicate and non-manifold triangles
//   included) that must round-trip: encode twice gives the same bytes, and the decoded
//   triangles mapped back through new_to_old are the input's as a multiset, each up to a
//   rotation of its corners (the documented freedom: order and first corner may change).
#include <algorithm>
#include <array>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "codec/connectivity.h"

namespace {

[[noreturn]] void fail(const char* what) {
  std::fprintf(stderr, "fuzz_connectivity: %s\n", what);
  std::abort();
}

using Tri = std::array<uint32_t, 3>;

// The rotation of a triangle that starts at its smallest index (orientation kept).
Tri canonical(uint32_t a, uint32_t b, uint32_t c) {
  Tri t{a, b, c};
  const auto m = std::min_element(t.begin(), t.end()) - t.begin();
  std::rotate(t.begin(), t.begin() + m, t.end());
  return t;
}

void decode_untrusted(const uint8_t* data, size_t size) {
  constexpr uint32_t kMaxVertices = 1u << 16, kMaxTriangles = 1u << 17;  // fuzzing memory bound
  auto first = mocast::decode_connectivity(data, size, kMaxVertices, kMaxTriangles);
  if (!first.ok()) return;
  if (first->triangles.size() % 3 != 0) fail("triangle array not a multiple of 3");
  for (uint32_t index : first->triangles)
    if (index >= first->num_vertices) fail("decoded index out of range");
  auto second = mocast::decode_connectivity(data, size, kMaxVertices, kMaxTriangles);
  if (!second.ok() || second->triangles != first->triangles || second->num_vertices != first->num_vertices)
    fail("decoding is not deterministic");
}

void round_trip(const uint8_t* data, size_t size) {
  if (size < 1) return;
  const uint32_t n = 1 + data[0] % 64;
  std::vector<uint32_t> triangles;
  for (size_t i = 1; i + 2 < size; i += 3)
    for (int k = 0; k < 3; ++k) triangles.push_back(data[i + k] % n);
  const mocast::ConnectivityEncoding enc = mocast::encode_connectivity(triangles, n);
  if (mocast::encode_connectivity(triangles, n).bytes != enc.bytes) fail("encoding is not deterministic");
  if (enc.new_to_old.size() != n) fail("new_to_old is not a permutation of the vertices");
  std::vector<uint8_t> seen(n);
  for (uint32_t v : enc.new_to_old) {
    if (v >= n || seen[v]) fail("new_to_old is not a permutation of the vertices");
    seen[v] = 1;
  }
  auto dec = mocast::decode_connectivity(enc.bytes.data(), enc.bytes.size(), n, uint32_t(triangles.size() / 3));
  if (!dec.ok()) fail("a stream from the encoder does not decode");
  if (dec->num_vertices != n) fail("vertex count changed");
  std::vector<Tri> in, out;
  for (size_t t = 0; t < triangles.size(); t += 3) in.push_back(canonical(triangles[t], triangles[t + 1], triangles[t + 2]));
  for (size_t t = 0; t + 2 < dec->triangles.size(); t += 3) {
    const auto& d = dec->triangles;
    if (d[t] >= n || d[t + 1] >= n || d[t + 2] >= n) fail("decoded index out of range");
    out.push_back(canonical(enc.new_to_old[d[t]], enc.new_to_old[d[t + 1]], enc.new_to_old[d[t + 2]]));
  }
  std::sort(in.begin(), in.end());
  std::sort(out.begin(), out.end());
  if (in != out) fail("connectivity does not round-trip");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  if (data[0] & 1)
    round_trip(data + 1, size - 1);
  else
    decode_untrusted(data + 1, size - 1);
  return 0;
}
