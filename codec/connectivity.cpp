// Connectivity coder: see connectivity.h for the method and contracts.
//
// Stream (format version 1), all integers LEB128 varints unless noted:
//   "MCON" u8 version
//   num_vertices, traversal_triangles, traversal_vertices, fallback_triangles,
//   range_bytes, fallback_raw_bytes, fallback_zstd_bytes
//   range-coded part (range_bytes): traversal symbols and offsets, then one kind per traversal
//     vertex (new mesh vertex / repeat of an earlier one / dummy hole vertex)
//   fallback part (fallback_zstd_bytes, zstd): the fallback triangles in the new numbering as
//     zigzag varints of the difference to the previous index.
#include "codec/connectivity.h"

#include <algorithm>
#include <bit>
#include <cassert>
#include <cstring>
#include <numeric>
#include <string>
#include <unordered_map>

#include "common/bitio.h"
#include "common/bytes.h"
#include "common/zstd.h"

namespace mocast {

namespace {

constexpr uint8_t kMagic[4] = {'M', 'C', 'O', 'N'};
constexpr uint8_t kFormatVersion = 1;
constexpr uint32_t kNone = 0xFFFFFFFFu;

// ------------------------------------------------------------------------------------------
// Shared model: symbols, contexts, offsets.

enum Symbol : uint8_t { kC = 0, kL = 1, kR = 2, kE = 3, kS = 4, kM = 5, kStart = 6 };

// Symbols are binarised as C? R? L? E? S-vs-M, each node with the two previous symbols as
// context (Edgebreaker strings are strongly order-2 predictable: runs of C and CR pairs).
constexpr int kSymbolNodes = 5;
constexpr int kSymbolContexts = 7 * 7 * kSymbolNodes;
// Elias-gamma integers: up to 32 unary-prefix contexts per kind.
enum IntKind { kIntSOffset = 0, kIntMStack = 1, kIntMOffset = 2, kIntRepeat = 3, kIntKinds = 4 };
constexpr int kIntBase = kSymbolContexts;
constexpr int kVertexKindBase = kIntBase + kIntKinds * 33;
constexpr int kContextCount = kVertexKindBase + 2;

int symbol_context(int prev1, int prev2, int node) { return (prev1 * 7 + prev2) * kSymbolNodes + node; }

void put_symbol(RangeEncoder& rc, Symbol s, int prev1, int prev2) {
  static constexpr Symbol kOrder[kSymbolNodes] = {kC, kR, kL, kE, kS};
  for (int node = 0; node < kSymbolNodes; ++node) {
    const bool hit = s == kOrder[node];
    rc.put_bit(hit, symbol_context(prev1, prev2, node));
    if (hit) return;
  }
  // Falling off the last node means M.
}

uint32_t get_symbol(RangeDecoder& rc, int prev1, int prev2) {
  static constexpr Symbol kOrder[kSymbolNodes] = {kC, kR, kL, kE, kS};
  for (int node = 0; node < kSymbolNodes; ++node) {
    if (rc.get_bit(symbol_context(prev1, prev2, node))) return kOrder[node];
  }
  return kM;
}

// Elias gamma of value + 1: adaptive unary length, direct mantissa bits.
void put_uint(RangeEncoder& rc, IntKind kind, uint32_t value) { put_elias_gamma(rc, value, kIntBase + kind * 33); }

// Returns false on a value that does not fit 32 bits (only in corrupt streams).
bool get_uint(RangeDecoder& rc, IntKind kind, uint32_t* value) {
  const uint64_t v = get_elias_gamma(rc, kIntBase + kind * 33);
  if (v > 0xFFFFFFFFu) return false;
  *value = uint32_t(v);
  return true;
}

// ------------------------------------------------------------------------------------------
// Byte fields: LEB128 varints (common/bytes.h); counts and indices are 32-bit.

Status read_u32(ByteReader& in, uint32_t& v, const char* what) {
  uint64_t value = 0;
  MOCAST_RETURN_IF_ERROR(in.varint_max(value, 0xFFFFFFFFu, what).with_context("connectivity"));
  v = uint32_t(value);
  return Status::ok_status();
}

// ------------------------------------------------------------------------------------------
// Encoder side: the closed manifold the traversal walks.

inline uint32_t next_he(uint32_t h) { return h - h % 3 + (h % 3 + 1) % 3; }
inline uint32_t prev_he(uint32_t h) { return h - h % 3 + (h % 3 + 2) % 3; }

struct ClosedMesh {
  std::vector<uint32_t> vertex;        // per half-edge: traversal vertex at its start
  std::vector<uint32_t> twin;          // per half-edge
  std::vector<uint32_t> trav_to_mesh;  // per traversal vertex: mesh vertex, or kNone (dummy)
  std::vector<uint32_t> fallback;      // set-aside input triangles (3 indices each)
  uint32_t triangle_count() const { return uint32_t(vertex.size() / 3); }
};

uint64_t edge_key(uint32_t a, uint32_t b) { return (uint64_t(a) << 32) | b; }

// Step 1: greedily keeps the triangles that form an oriented edge-manifold (each directed edge
// used once, no repeated vertex); the others go to the fallback list. Returns the kept
// triangles' corners (mesh vertex ids) and fills twins.
void keep_manifold_triangles(const std::vector<uint32_t>& triangles, std::vector<uint32_t>& corners,
                             std::vector<uint32_t>& twin, std::vector<uint32_t>& fallback) {
  std::unordered_map<uint64_t, uint32_t> directed;
  directed.reserve(triangles.size() * 2);
  for (size_t t = 0; t + 2 < triangles.size(); t += 3) {
    const uint32_t v[3] = {triangles[t], triangles[t + 1], triangles[t + 2]};
    const bool degenerate = v[0] == v[1] || v[1] == v[2] || v[2] == v[0];
    bool used = degenerate;
    for (int k = 0; k < 3 && !used; ++k) used = directed.count(edge_key(v[k], v[(k + 1) % 3])) != 0;
    if (used) {
      fallback.insert(fallback.end(), v, v + 3);
      continue;
    }
    const uint32_t base = uint32_t(corners.size());
    for (int k = 0; k < 3; ++k) {
      corners.push_back(v[k]);
      directed.emplace(edge_key(v[k], v[(k + 1) % 3]), base + uint32_t(k));
    }
  }
  twin.assign(corners.size(), kNone);
  for (uint32_t h = 0; h < corners.size(); ++h) {
    const auto it = directed.find(edge_key(corners[next_he(h)], corners[h]));
    if (it != directed.end()) twin[h] = it->second;
  }
}

uint32_t find_root(std::vector<uint32_t>& parent, uint32_t x) {
  while (parent[x] != x) { parent[x] = parent[parent[x]]; x = parent[x]; }
  return x;
}

// Step 2: one traversal vertex per fan of corners around a mesh vertex (corners joined across
// shared edges). A manifold vertex has one fan; a bowtie vertex gets one per fan.
std::vector<uint32_t> split_into_fans(const std::vector<uint32_t>& corners, const std::vector<uint32_t>& twin,
                                      std::vector<uint32_t>& trav_to_mesh) {
  const uint32_t count = uint32_t(corners.size());
  std::vector<uint32_t> parent(count);
  std::iota(parent.begin(), parent.end(), 0u);
  for (uint32_t h = 0; h < count; ++h) {
    if (twin[h] == kNone) continue;
    // h runs a->b, twin b->a; the corner at a in the twin's triangle starts next(twin).
    const uint32_t a = find_root(parent, h), b = find_root(parent, next_he(twin[h]));
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
  std::vector<uint32_t> fan_of_root(count, kNone), fan(count);
  for (uint32_t h = 0; h < count; ++h) {
    const uint32_t r = find_root(parent, h);
    if (fan_of_root[r] == kNone) {
      fan_of_root[r] = uint32_t(trav_to_mesh.size());
      trav_to_mesh.push_back(corners[h]);
    }
    fan[h] = fan_of_root[r];
  }
  return fan;
}

// Step 3: closes every boundary loop with a fan of triangles to a new dummy vertex. All loops
// are found before any twin changes, because the walk relies on "no twin" meaning boundary.
void close_holes(ClosedMesh& mesh) {
  const uint32_t real_half_edges = uint32_t(mesh.vertex.size());
  std::vector<uint8_t> seen(real_half_edges, 0);
  std::vector<std::vector<uint32_t>> loops;
  for (uint32_t start = 0; start < real_half_edges; ++start) {
    if (mesh.twin[start] != kNone || seen[start]) continue;
    // The next boundary edge leaves the fan of this edge's end vertex.
    std::vector<uint32_t>& loop = loops.emplace_back();
    uint32_t h = start;
    do {
      loop.push_back(h);
      seen[h] = 1;
      uint32_t e = next_he(h);
      while (mesh.twin[e] != kNone) e = next_he(mesh.twin[e]);
      h = e;
    } while (h != start);
  }
  for (const std::vector<uint32_t>& loop : loops) {
    const uint32_t dummy = uint32_t(mesh.trav_to_mesh.size());
    mesh.trav_to_mesh.push_back(kNone);
    const uint32_t first = mesh.triangle_count(), n = uint32_t(loop.size());
    for (uint32_t k = 0; k < n; ++k) {
      const uint32_t e = loop[k];  // a->b; dummy triangle (b, a, d)
      const uint32_t base = 3 * (first + k);
      mesh.vertex.push_back(mesh.vertex[next_he(e)]);
      mesh.vertex.push_back(mesh.vertex[e]);
      mesh.vertex.push_back(dummy);
      mesh.twin[e] = base;
      mesh.twin.push_back(e);
      mesh.twin.push_back(3 * (first + (k + n - 1) % n) + 2);  // a->d pairs the previous d->a
      mesh.twin.push_back(3 * (first + (k + 1) % n) + 1);      // d->b pairs the next b->d
    }
  }
}

ClosedMesh build_closed_mesh(const std::vector<uint32_t>& triangles) {
  ClosedMesh mesh;
  std::vector<uint32_t> corners;
  keep_manifold_triangles(triangles, corners, mesh.twin, mesh.fallback);
  mesh.vertex = split_into_fans(corners, mesh.twin, mesh.trav_to_mesh);
  close_holes(mesh);
  return mesh;
}

// ------------------------------------------------------------------------------------------
// The boundary loops of the decoded region, shared by both sides. An element is one position
// on a loop (a vertex can sit on several loops); the loop runs along the outside of the region,
// so the gate element g with successor h is the edge (vertex(g) -> vertex(h)) of the next
// triangle, whose third vertex is the tip.

struct Loops {
  std::vector<uint32_t> vertex, next, prev;
  std::vector<uint8_t> alive;

  uint32_t add(uint32_t v) {
    vertex.push_back(v);
    next.push_back(kNone);
    prev.push_back(kNone);
    alive.push_back(1);
    return uint32_t(vertex.size() - 1);
  }
  void link(uint32_t a, uint32_t b) { next[a] = b; prev[b] = a; }
  void remove(uint32_t x) {
    link(prev[x], next[x]);
    alive[x] = 0;
  }
  // Triangle (g, next(g), z) with z elsewhere: g -> z continues, and a copy z' of z goes
  // between prev(z) and the old next(g). Splits one loop (S) or merges two (M). Returns z'.
  uint32_t splice(uint32_t g, uint32_t z) {
    const uint32_t h = next[g], pz = prev[z];
    const uint32_t copy = add(vertex[z]);
    link(g, z);
    link(pz, copy);
    link(copy, h);
    return copy;
  }
};

// Walks the closed mesh component by component, coding one symbol per triangle; returns the
// traversal vertices in the order the decoder numbers them.
class TraversalEncoder {
 public:
  TraversalEncoder(const ClosedMesh& mesh, RangeEncoder& rc)
      : mesh_(mesh), rc_(rc), decoded_(mesh.triangle_count(), 0), visited_(mesh.trav_to_mesh.size(), 0),
        elem_at_he_(mesh.vertex.size(), kNone) {}

  std::vector<uint32_t> run() {
    for (uint32_t t = 0; t < mesh_.triangle_count(); ++t) {
      if (decoded_[t]) continue;
      uint32_t gate = start_component(t);
      while (gate != kNone) gate = step(gate);
    }
    return std::move(order_);
  }

 private:
  void visit(uint32_t v) { visited_[v] = 1; order_.push_back(v); }
  void set_he(uint32_t element, uint32_t he) {
    if (he_.size() <= element) he_.resize(element + 1, kNone);
    he_[element] = he;
    elem_at_he_[he] = element;
  }

  uint32_t start_component(uint32_t t) {
    decoded_[t] = 1;
    const uint32_t h0 = 3 * t;
    for (int k = 0; k < 3; ++k) visit(mesh_.vertex[h0 + uint32_t(k)]);
    const uint32_t a = loops_.add(mesh_.vertex[h0]), b = loops_.add(mesh_.vertex[h0 + 1]),
                   c = loops_.add(mesh_.vertex[h0 + 2]);
    // Outside of triangle (a, b, c): a -> c -> b -> a.
    loops_.link(a, c);
    loops_.link(c, b);
    loops_.link(b, a);
    set_he(a, mesh_.twin[h0 + 2]);
    set_he(c, mesh_.twin[h0 + 1]);
    set_he(b, mesh_.twin[h0]);
    prev1_ = prev2_ = kStart;
    return a;
  }

  void emit(Symbol s) {
    put_symbol(rc_, s, prev1_, prev2_);
    prev2_ = prev1_;
    prev1_ = s;
  }

  uint32_t pop_gate() {
    while (!stack_.empty()) {
      const uint32_t g = stack_.back();
      stack_.pop_back();
      if (loops_.alive[g]) return g;
    }
    return kNone;
  }

  // Codes the triangle beyond gate g; returns the next gate (kNone when the component is done).
  uint32_t step(uint32_t g) {
    const uint32_t h = loops_.next[g];
    const uint32_t hab = he_[g], hbc = next_he(hab), hca = prev_he(hab);
    const uint32_t tip = mesh_.vertex[hca];
    if (!visited_[tip]) {
      decoded_[hab / 3] = 1;
      visit(tip);
      emit(kC);
      const uint32_t z = loops_.add(tip);
      loops_.link(g, z);
      loops_.link(z, h);
      set_he(z, mesh_.twin[hbc]);
      set_he(g, mesh_.twin[hca]);
      return z;
    }
    // The tip's loop element: swing around the tip through undecoded triangles, starting in
    // this one, to the out-edge whose other side is decoded.
    uint32_t e = hca;
    while (!decoded_[mesh_.twin[e] / 3]) e = next_he(mesh_.twin[e]);
    const uint32_t z = elem_at_he_[e];
    assert(z != kNone && loops_.alive[z] && loops_.vertex[z] == tip);
    decoded_[hab / 3] = 1;
    const bool left = z == loops_.prev[g], right = z == loops_.next[h];
    if (left && right) {
      emit(kE);
      loops_.alive[g] = loops_.alive[h] = loops_.alive[z] = 0;
      return pop_gate();
    }
    if (left) {
      emit(kL);
      loops_.remove(g);
      set_he(z, mesh_.twin[hbc]);
      return z;
    }
    if (right) {
      emit(kR);
      loops_.remove(h);
      set_he(g, mesh_.twin[hca]);
      return g;
    }
    code_tip_reference(g, h, z);
    const uint32_t copy = loops_.splice(g, z);
    set_he(copy, mesh_.twin[hbc]);
    set_he(g, mesh_.twin[hca]);
    if (prev1_ == kS) stack_.push_back(g);  // S: the a-side loop waits, the b-side goes on
    return copy;
  }

  // S: offset of z along the current loop from h; M: which stacked loop and offset in it.
  void code_tip_reference(uint32_t g, uint32_t h, uint32_t z) {
    uint32_t d = 0;
    for (uint32_t q = h; q != g; q = loops_.next[q], ++d) {
      if (q == z) {
        emit(kS);
        put_uint(rc_, kIntSOffset, d - 2);  // d = 0 is b itself, d = 1 would be R
        return;
      }
    }
    emit(kM);
    for (uint32_t j = 0; j < stack_.size(); ++j) {
      const uint32_t start = stack_[stack_.size() - 1 - j];
      if (!loops_.alive[start]) continue;
      uint32_t offset = 0, q = start;
      do {
        if (q == z) {
          put_uint(rc_, kIntMStack, j);
          put_uint(rc_, kIntMOffset, offset);
          return;
        }
        q = loops_.next[q];
        ++offset;
      } while (q != start);
    }
    assert(false && "tip on no known loop");
  }

  const ClosedMesh& mesh_;
  RangeEncoder& rc_;
  Loops loops_;
  std::vector<uint32_t> he_;  // per element: its out-edge half-edge (in an undecoded triangle)
  std::vector<uint8_t> decoded_, visited_;
  std::vector<uint32_t> elem_at_he_;
  std::vector<uint32_t> stack_;
  std::vector<uint32_t> order_;
  int prev1_ = kStart, prev2_ = kStart;
};

// Vertex kinds after the traversal: 0 = a new mesh vertex, then 1 + (dummy ? 0 : 1 + repeat).
void put_vertex_kinds(RangeEncoder& rc, const ClosedMesh& mesh, const std::vector<uint32_t>& order,
                      std::vector<uint32_t>& old_to_new, std::vector<uint32_t>& new_to_old) {
  for (uint32_t v : order) {
    const uint32_t mesh_vertex = mesh.trav_to_mesh[v];
    const bool fresh = mesh_vertex != kNone && old_to_new[mesh_vertex] == kNone;
    rc.put_bit(fresh ? 0 : 1, kVertexKindBase);
    if (fresh) {
      old_to_new[mesh_vertex] = uint32_t(new_to_old.size());
      new_to_old.push_back(mesh_vertex);
      continue;
    }
    rc.put_bit(mesh_vertex == kNone ? 0 : 1, kVertexKindBase + 1);
    if (mesh_vertex != kNone) put_uint(rc, kIntRepeat, uint32_t(new_to_old.size()) - 1 - old_to_new[mesh_vertex]);
  }
}

std::vector<uint8_t> compress_fallback(const std::vector<uint32_t>& fallback, const std::vector<uint32_t>& old_to_new,
                                       size_t* raw_size) {
  ByteWriter raw;
  int64_t previous = 0;
  for (uint32_t v : fallback) {
    const int64_t index = old_to_new[v];
    raw.svarint(index - previous);
    previous = index;
  }
  *raw_size = raw.size();
  if (raw.size() == 0) return {};
  return zstd_compress(raw.data().data(), raw.size(), 9);
}

// ------------------------------------------------------------------------------------------
// Decoder.

Status corrupt(const std::string& what) { return make_error(ErrorCode::kCorrupt, "connectivity: " + what); }

// Rebuilds the traversal triangles from the symbols. Every operation only relinks valid
// element indices, so hostile symbols can produce wrong triangles (caught by the checks) but
// never out-of-bounds accesses.
class TraversalDecoder {
 public:
  TraversalDecoder(RangeDecoder& rc, uint32_t triangles, uint32_t vertices)
      : rc_(rc), triangle_target_(triangles), vertex_target_(vertices) {
    loops_.vertex.reserve(size_t(triangles) + 3);
  }

  // Decodes the traversal triangles (traversal vertex ids, 3 per triangle).
  Status run(std::vector<uint32_t>& out) {
    out.reserve(size_t(triangle_target_) * 3);
    uint32_t gate = kNone;
    while (out.size() / 3 < triangle_target_) {
      if (gate == kNone) {
        MOCAST_RETURN_IF_ERROR(start_component(out, &gate));
      } else {
        MOCAST_RETURN_IF_ERROR(step(out, &gate));
      }
      if (rc_.exhausted()) return make_error(ErrorCode::kTruncated, "connectivity: symbol stream ends early");
    }
    if (next_vertex_ != vertex_target_) return corrupt("traversal vertex count mismatch");
    return Status::ok_status();
  }

 private:
  Status new_vertex(uint32_t* v) {
    if (next_vertex_ >= vertex_target_) return corrupt("more traversal vertices than declared");
    *v = next_vertex_++;
    return Status::ok_status();
  }
  static Status add_triangle(std::vector<uint32_t>& out, uint32_t a, uint32_t b, uint32_t c) {
    if (a == b || b == c || c == a) return corrupt("degenerate traversal triangle");
    out.insert(out.end(), {a, b, c});
    return Status::ok_status();
  }

  Status start_component(std::vector<uint32_t>& out, uint32_t* gate) {
    uint32_t v[3] = {0, 0, 0};
    for (auto& x : v) MOCAST_RETURN_IF_ERROR(new_vertex(&x));
    MOCAST_RETURN_IF_ERROR(add_triangle(out, v[0], v[1], v[2]));
    const uint32_t a = loops_.add(v[0]), b = loops_.add(v[1]), c = loops_.add(v[2]);
    loops_.link(a, c);
    loops_.link(c, b);
    loops_.link(b, a);
    prev1_ = prev2_ = kStart;
    *gate = a;
    return Status::ok_status();
  }

  uint32_t pop_gate() {
    while (!stack_.empty()) {
      const uint32_t g = stack_.back();
      stack_.pop_back();
      if (loops_.alive[g]) return g;
    }
    return kNone;
  }

  // Walks `steps` successors from `from`; fails if that passes `stop` or exceeds the number of
  // elements (which bounds the walk on hostile input).
  Status walk(uint32_t from, uint32_t steps, uint32_t stop, uint32_t* out) {
    if (steps > loops_.vertex.size()) return corrupt("loop offset too large");
    uint32_t q = from;
    for (uint32_t i = 0; i < steps; ++i) {
      q = loops_.next[q];
      if (q == stop) return corrupt("loop offset past the loop");
    }
    *out = q;
    return Status::ok_status();
  }

  Status step(std::vector<uint32_t>& out, uint32_t* gate) {
    const uint32_t g = *gate, h = loops_.next[g];
    const uint32_t a = loops_.vertex[g], b = loops_.vertex[h];
    const uint32_t symbol = get_symbol(rc_, prev1_, prev2_);
    if (rc_.exhausted()) return Status::ok_status();  // reported by run()
    prev2_ = prev1_;
    prev1_ = int(symbol);
    const bool three_loop = loops_.next[loops_.next[h]] == g;
    switch (symbol) {
      case kC: {
        uint32_t v = 0;
        MOCAST_RETURN_IF_ERROR(new_vertex(&v));
        MOCAST_RETURN_IF_ERROR(add_triangle(out, a, b, v));
        const uint32_t z = loops_.add(v);
        loops_.link(g, z);
        loops_.link(z, h);
        *gate = z;
        return Status::ok_status();
      }
      case kE: {
        if (!three_loop) return corrupt("E on a loop longer than 3");
        const uint32_t z = loops_.next[h];
        MOCAST_RETURN_IF_ERROR(add_triangle(out, a, b, loops_.vertex[z]));
        loops_.alive[g] = loops_.alive[h] = loops_.alive[z] = 0;
        *gate = pop_gate();
        return Status::ok_status();
      }
      case kL: {
        if (three_loop) return corrupt("L on a loop of 3");
        const uint32_t z = loops_.prev[g];
        MOCAST_RETURN_IF_ERROR(add_triangle(out, a, b, loops_.vertex[z]));
        loops_.remove(g);
        *gate = z;
        return Status::ok_status();
      }
      case kR: {
        if (three_loop) return corrupt("R on a loop of 3");
        const uint32_t z = loops_.next[h];
        MOCAST_RETURN_IF_ERROR(add_triangle(out, a, b, loops_.vertex[z]));
        loops_.remove(h);
        *gate = g;
        return Status::ok_status();
      }
      default: return splice_step(out, gate, symbol == kS);
    }
  }

  Status splice_step(std::vector<uint32_t>& out, uint32_t* gate, bool split) {
    const uint32_t g = *gate, h = loops_.next[g];
    uint32_t z = kNone;
    if (split) {
      uint32_t offset;
      if (!get_uint(rc_, kIntSOffset, &offset) || offset > 0xFFFFFFF0u) return corrupt("bad S offset");
      if (rc_.exhausted()) return Status::ok_status();
      MOCAST_RETURN_IF_ERROR(walk(h, offset + 2, g, &z));
      if (loops_.next[z] == g) return corrupt("S offset names the left neighbour");
    } else {
      uint32_t j, offset;
      if (!get_uint(rc_, kIntMStack, &j) || !get_uint(rc_, kIntMOffset, &offset)) return corrupt("bad M reference");
      if (rc_.exhausted()) return Status::ok_status();
      if (j >= stack_.size()) return corrupt("M names a loop beyond the stack");
      const uint32_t start = stack_[stack_.size() - 1 - j];
      if (!loops_.alive[start]) return corrupt("M names a closed loop");
      if (offset == 0) {
        z = start;
      } else {
        MOCAST_RETURN_IF_ERROR(walk(start, offset, start, &z));
      }
      if (z == g || z == h) return corrupt("M names the gate");
    }
    MOCAST_RETURN_IF_ERROR(add_triangle(out, loops_.vertex[g], loops_.vertex[h], loops_.vertex[z]));
    const uint32_t copy = loops_.splice(g, z);
    if (split) stack_.push_back(g);
    *gate = copy;
    return Status::ok_status();
  }

  RangeDecoder& rc_;
  uint32_t triangle_target_, vertex_target_;
  uint32_t next_vertex_ = 0;
  Loops loops_;
  std::vector<uint32_t> stack_;
  int prev1_ = kStart, prev2_ = kStart;
};

struct Header {
  uint32_t num_vertices = 0, traversal_triangles = 0, traversal_vertices = 0, fallback_triangles = 0;
  uint32_t range_bytes = 0, fallback_raw_bytes = 0, fallback_zstd_bytes = 0;
};

Status read_header(ByteReader& in, uint32_t max_vertices, uint32_t max_triangles, Header* h) {
  const uint8_t* magic = nullptr;
  if (!in.bytes(magic, 5, "header").ok()) return make_error(ErrorCode::kTruncated, "connectivity: stream shorter than its header");
  if (std::memcmp(magic, kMagic, 4) != 0) return corrupt("bad magic");
  if (magic[4] != kFormatVersion)
    return make_error(ErrorCode::kVersion, "connectivity: format version " + std::to_string(magic[4]) + " unknown");
  MOCAST_RETURN_IF_ERROR(read_u32(in, h->num_vertices, "vertex count"));
  MOCAST_RETURN_IF_ERROR(read_u32(in, h->traversal_triangles, "traversal triangle count"));
  MOCAST_RETURN_IF_ERROR(read_u32(in, h->traversal_vertices, "traversal vertex count"));
  MOCAST_RETURN_IF_ERROR(read_u32(in, h->fallback_triangles, "fallback triangle count"));
  MOCAST_RETURN_IF_ERROR(read_u32(in, h->range_bytes, "symbol stream size"));
  MOCAST_RETURN_IF_ERROR(read_u32(in, h->fallback_raw_bytes, "fallback size"));
  MOCAST_RETURN_IF_ERROR(read_u32(in, h->fallback_zstd_bytes, "fallback packed size"));
  auto limit = [](const std::string& what) { return make_error(ErrorCode::kLimit, "connectivity: " + what); };
  if (h->num_vertices > max_vertices) return limit(std::to_string(h->num_vertices) + " vertices exceed the limit");
  if (h->fallback_triangles > max_triangles) return limit("fallback triangles exceed the limit");
  // Hole-closing triangles are at most 3 per real one.
  if (uint64_t(h->traversal_triangles) > 4 * uint64_t(max_triangles))
    return limit("traversal triangles exceed the limit");
  if (uint64_t(h->traversal_vertices) > 3 * uint64_t(h->traversal_triangles)) return corrupt("too many traversal vertices");
  if (uint64_t(h->range_bytes) + h->fallback_zstd_bytes > in.left())
    return make_error(ErrorCode::kTruncated, "connectivity: stream shorter than its declared parts");
  // The range coder spends at least ~0.022 bits per decision and a triangle is >= 1 decision.
  if (uint64_t(h->traversal_triangles) > 400 * (uint64_t(h->range_bytes) + 8))
    return corrupt("traversal triangle count impossible for the symbol bytes");
  if (uint64_t(h->fallback_raw_bytes) < 3 * uint64_t(h->fallback_triangles) ||
      uint64_t(h->fallback_raw_bytes) > 15 * uint64_t(h->fallback_triangles))
    return corrupt("fallback size inconsistent with its triangle count");
  if ((h->fallback_zstd_bytes == 0) != (h->fallback_raw_bytes == 0)) return corrupt("fallback sizes inconsistent");
  return Status::ok_status();
}

Status decode_vertex_kinds(RangeDecoder& rc, const Header& h, std::vector<uint32_t>& trav_to_new, uint32_t* fresh) {
  trav_to_new.assign(h.traversal_vertices, kNone);
  uint32_t count = 0;
  const auto truncated = [] { return make_error(ErrorCode::kTruncated, "connectivity: vertex kinds end early"); };
  for (uint32_t v = 0; v < h.traversal_vertices; ++v) {
    const bool fresh_vertex = rc.get_bit(kVertexKindBase) == 0;
    if (rc.exhausted()) return truncated();
    if (fresh_vertex) {
      if (count >= h.num_vertices) return corrupt("more mesh vertices than declared");
      trav_to_new[v] = count++;
      continue;
    }
    const bool repeat = rc.get_bit(kVertexKindBase + 1) != 0;
    if (!repeat) continue;  // a dummy vertex closing a hole
    uint32_t back = 0;
    const bool fits = get_uint(rc, kIntRepeat, &back);
    if (rc.exhausted()) return truncated();
    if (!fits || back >= count) return corrupt("bad repeated vertex");
    trav_to_new[v] = count - 1 - back;
  }
  *fresh = count;
  return Status::ok_status();
}

Status decode_fallback(ByteReader& in, const Header& h, std::vector<uint32_t>& triangles) {
  if (h.fallback_triangles == 0) return Status::ok_status();
  const uint8_t* packed = nullptr;
  MOCAST_RETURN_IF_ERROR(in.bytes(packed, h.fallback_zstd_bytes, "fallback triangles").with_context("connectivity"));
  MOCAST_ASSIGN_OR_RETURN(const std::vector<uint8_t> raw,
                          zstd_decompress_exact(packed, h.fallback_zstd_bytes, h.fallback_raw_bytes,
                                                "connectivity fallback triangles"));
  ByteReader r(raw);
  int64_t previous = 0;
  for (uint64_t k = 0; k < 3 * uint64_t(h.fallback_triangles); ++k) {
    int64_t delta = 0;
    MOCAST_RETURN_IF_ERROR(r.svarint(delta, "fallback index").with_context("connectivity"));
    if (delta < -(int64_t(1) << 32) || delta > (int64_t(1) << 32)) return corrupt("fallback index out of range");
    const int64_t index = previous + delta;
    if (index < 0 || index >= int64_t(h.num_vertices)) return corrupt("fallback index out of range");
    triangles.push_back(uint32_t(index));
    previous = index;
  }
  if (r.left() != 0) return corrupt("trailing bytes in the fallback triangles");
  return Status::ok_status();
}

}  // namespace

// ------------------------------------------------------------------------------------------

ConnectivityEncoding encode_connectivity(const std::vector<uint32_t>& triangles, uint32_t num_vertices) {
  assert(triangles.size() % 3 == 0);
  assert(std::all_of(triangles.begin(), triangles.end(), [&](uint32_t v) { return v < num_vertices; }));
  const ClosedMesh mesh = build_closed_mesh(triangles);

  RangeEncoder rc(kContextCount);
  const std::vector<uint32_t> order = TraversalEncoder(mesh, rc).run();
  std::vector<uint32_t> old_to_new(num_vertices, kNone);
  ConnectivityEncoding result;
  result.new_to_old.reserve(num_vertices);
  put_vertex_kinds(rc, mesh, order, old_to_new, result.new_to_old);
  const std::vector<uint8_t> symbols = rc.finish();

  // Vertices outside the traversal: fallback-only ones, then unreferenced ones, ascending.
  std::vector<uint8_t> in_fallback(num_vertices, 0);
  for (uint32_t v : mesh.fallback) in_fallback[v] = 1;
  for (int pass = 0; pass < 2; ++pass) {
    for (uint32_t v = 0; v < num_vertices; ++v) {
      if (old_to_new[v] == kNone && in_fallback[v] == (pass == 0 ? 1 : 0)) {
        old_to_new[v] = uint32_t(result.new_to_old.size());
        result.new_to_old.push_back(v);
      }
    }
  }
  size_t fallback_raw = 0;
  const std::vector<uint8_t> fallback = compress_fallback(mesh.fallback, old_to_new, &fallback_raw);

  ByteWriter out;
  out.bytes(kMagic, 4);
  out.u8(kFormatVersion);
  for (uint64_t v : {uint64_t(num_vertices), uint64_t(mesh.triangle_count()), uint64_t(mesh.trav_to_mesh.size()),
                     uint64_t(mesh.fallback.size() / 3), uint64_t(symbols.size()), uint64_t(fallback_raw),
                     uint64_t(fallback.size())})
    out.varint(v);
  out.bytes(symbols);
  out.bytes(fallback);
  result.bytes = out.take();
  return result;
}

StatusOr<DecodedConnectivity> decode_connectivity(const uint8_t* data, size_t size, uint32_t max_vertices,
                                                  uint32_t max_triangles) {
  ByteReader in(data, size);
  Header h;
  MOCAST_RETURN_IF_ERROR(read_header(in, max_vertices, max_triangles, &h));

  const uint8_t* symbols = nullptr;
  MOCAST_RETURN_IF_ERROR(in.bytes(symbols, h.range_bytes, "symbol stream").with_context("connectivity"));
  RangeDecoder rc(symbols, h.range_bytes, kContextCount);
  std::vector<uint32_t> traversal;
  MOCAST_RETURN_IF_ERROR(TraversalDecoder(rc, h.traversal_triangles, h.traversal_vertices).run(traversal));
  std::vector<uint32_t> trav_to_new;
  uint32_t fresh = 0;
  MOCAST_RETURN_IF_ERROR(decode_vertex_kinds(rc, h, trav_to_new, &fresh));

  DecodedConnectivity result;
  result.num_vertices = h.num_vertices;
  for (size_t k = 0; k < traversal.size(); k += 3) {
    const uint32_t a = trav_to_new[traversal[k]], b = trav_to_new[traversal[k + 1]], c = trav_to_new[traversal[k + 2]];
    if (a == kNone || b == kNone || c == kNone) continue;  // closes a hole
    if (a == b || b == c || c == a) return corrupt("traversal triangle repeats a vertex");
    if (result.triangles.size() / 3 >= max_triangles) return make_error(ErrorCode::kLimit, "connectivity: triangles exceed the limit");
    result.triangles.insert(result.triangles.end(), {a, b, c});
  }
  if (result.triangles.size() / 3 + h.fallback_triangles > max_triangles)
    return make_error(ErrorCode::kLimit, "connectivity: triangles exceed the limit");
  MOCAST_RETURN_IF_ERROR(decode_fallback(in, h, result.triangles));
  if (in.left() != 0) return corrupt("trailing bytes after the connectivity stream");
  return result;
}

}  // namespace mocast
