#include "codec/vertex_order.h"

#include <algorithm>
#include <bit>

#include "codec/mesh_graph.h"
#include "common/bitio.h"

namespace mocast {
namespace {

// The original indices not used yet, counted by position (a Fenwick tree over 0..n-1), so a
// miss is coded as a rank among them: the ranks shrink as the permutation fills in.
class UnusedIndices {
 public:
  explicit UnusedIndices(uint32_t n) : tree_(size_t(n) + 1, 0), used_(n, false), remaining_(n) {
    for (uint32_t i = 1; i <= n; ++i) {
      tree_[i] += 1;
      const uint32_t parent = i + (i & (0u - i));
      if (parent <= n) tree_[parent] += tree_[i];
    }
  }
  uint32_t size() const { return uint32_t(used_.size()); }
  uint32_t remaining() const { return remaining_; }
  bool used(uint32_t v) const { return used_[v]; }
  // Unused indices below v (v <= size()).
  uint32_t count_below(uint32_t v) const {
    uint32_t sum = 0;
    for (uint32_t i = v; i > 0; i -= i & (0u - i)) sum += tree_[i];
    return sum;
  }
  // The unused index with `rank` unused indices below it (rank < remaining()).
  uint32_t at_rank(uint32_t rank) const {
    uint32_t position = 0;
    for (uint32_t step = std::bit_floor(size()); step > 0; step >>= 1) {
      if (position + step <= size() && tree_[position + step] <= rank) {
        position += step;
        rank -= tree_[position];
      }
    }
    return position;  // tree_ is 1-based: position + 1 is the slot, position the index
  }
  void use(uint32_t v) {
    used_[v] = true;
    --remaining_;
    for (uint32_t i = v + 1; i <= size(); i += i & (0u - i)) --tree_[i];
  }

 private:
  std::vector<uint32_t> tree_;
  std::vector<bool> used_;
  uint32_t remaining_;
};

enum CandidateKind { kAfterPrevious, kAfterNeighbour, kBeforeNeighbour, kParallelogram, kKindCount };
constexpr int kMaxCandidates = 8;
// Contexts: one per candidate kind and position, the miss's sign, then the Elias-gamma length
// (33) and first mantissa bit (34, by length) of the miss's rank distance.
constexpr int kSignContext = kKindCount * kMaxCandidates;
constexpr int kGammaLengthBase = kSignContext + 1;
constexpr int kGammaMantissaBase = kGammaLengthBase + 33;
constexpr int kContextCount = kGammaMantissaBase + 34;

struct Candidate {
  uint32_t value;
  CandidateKind kind;
};

// What both sides know before coded vertex i: the triangles, and the original indices of the
// vertices before i. Encoder and decoder call predict(i) then assign(i, ...), in coded order.
class OrderModel {
 public:
  OrderModel(const std::vector<uint32_t>& triangles, const VertexAdjacency& adjacency)
      : unused(adjacency.num_vertices()), adjacency_(adjacency), triangles_(triangles), original_(adjacency.num_vertices(), 0) {
    const uint32_t n = adjacency.num_vertices();
    incident_offsets_.assign(size_t(n) + 1, 0);
    for (uint32_t v : triangles) ++incident_offsets_[size_t(v) + 1];
    for (uint32_t v = 0; v < n; ++v) incident_offsets_[v + 1] += incident_offsets_[v];
    incident_.resize(triangles.size());
    std::vector<uint32_t> fill(incident_offsets_.begin(), incident_offsets_.end() - 1);
    for (size_t k = 0; k < triangles.size(); ++k) incident_[fill[triangles[k]]++] = uint32_t(k / 3);
  }

  void predict(uint32_t i) {
    candidates_.clear();
    decoded_neighbours_.clear();
    for (const uint32_t* j = adjacency_.begin(i); j != adjacency_.end(i); ++j) {
      if (*j < i) decoded_neighbours_.push_back(*j);
    }
    std::sort(decoded_neighbours_.rbegin(), decoded_neighbours_.rend());  // most recently coded first
    add(previous_ + 1, kAfterPrevious);
    for (uint32_t j : decoded_neighbours_) {
      add(int64_t(original_[j]) + 1, kAfterNeighbour);
      add(int64_t(original_[j]) - 1, kBeforeNeighbour);
    }
    // Across edge (a, b) of a triangle (a, b, i): the triangle (a, b, c) on its other side makes
    // a + b - c the index a grid-like numbering gives i.
    for (uint32_t k = incident_offsets_[i]; k < incident_offsets_[i + 1]; ++k) {
      uint32_t other[2] = {0, 0}, count = 0;
      for (int e = 0; e < 3; ++e) {
        const uint32_t v = triangles_[size_t(incident_[k]) * 3 + e];
        if (v != i && count++ < 2) other[count - 1] = v;
      }
      if (count != 2 || other[0] >= i || other[1] >= i || other[0] == other[1]) continue;
      for (uint32_t m = incident_offsets_[other[0]]; m < incident_offsets_[other[0] + 1]; ++m) {
        if (incident_[m] == incident_[k]) continue;
        const uint32_t* t = &triangles_[size_t(incident_[m]) * 3];
        if (t[0] != other[1] && t[1] != other[1] && t[2] != other[1]) continue;
        for (int e = 0; e < 3; ++e) {
          if (t[e] != other[0] && t[e] != other[1] && t[e] < i) {
            add(int64_t(original_[other[0]]) + original_[other[1]] - original_[t[e]], kParallelogram);
          }
        }
      }
    }
    if (candidates_.size() > size_t(kMaxCandidates)) candidates_.resize(kMaxCandidates);

    reference_ = uint32_t(std::clamp<int64_t>(previous_ + 1, 0, unused.size()));
    if (!decoded_neighbours_.empty()) {
      std::vector<uint32_t>& values = decoded_neighbours_;  // reused: the candidates are made
      for (uint32_t& j : values) j = original_[j];
      std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
      reference_ = values[values.size() / 2];
    }
  }

  const std::vector<Candidate>& candidates() const { return candidates_; }
  // Where a miss's rank distance is measured from (an index in 0..n).
  uint32_t reference() const { return reference_; }

  void assign(uint32_t i, uint32_t value) {
    original_[i] = value;
    unused.use(value);
    previous_ = value;
  }

  UnusedIndices unused;

 private:
  void add(int64_t value, CandidateKind kind) {
    if (value < 0 || value >= int64_t(unused.size()) || unused.used(uint32_t(value))) return;
    for (const Candidate& c : candidates_) {
      if (c.value == uint32_t(value)) return;
    }
    candidates_.push_back({uint32_t(value), kind});
  }

  const VertexAdjacency& adjacency_;
  const std::vector<uint32_t>& triangles_;
  std::vector<uint32_t> incident_offsets_, incident_;  // vertex -> its triangles
  std::vector<uint32_t> original_;
  int64_t previous_ = -1;
  std::vector<Candidate> candidates_;
  std::vector<uint32_t> decoded_neighbours_;
  uint32_t reference_ = 0;
};

int candidate_context(const Candidate& c, size_t position) { return int(c.kind) * kMaxCandidates + int(position); }

void put_gamma(RangeEncoder& rc, uint32_t value) { put_elias_gamma(rc, value, kGammaLengthBase, kGammaMantissaBase); }
uint64_t get_gamma(RangeDecoder& rc) { return get_elias_gamma(rc, kGammaLengthBase, kGammaMantissaBase); }

}  // namespace

std::vector<uint8_t> write_vertex_order(const std::vector<uint32_t>& new_to_old, const std::vector<uint32_t>& triangles,
                                        const VertexAdjacency& adjacency) {
  assert(adjacency.num_vertices() == new_to_old.size());
  const uint32_t n = uint32_t(new_to_old.size());
  OrderModel model(triangles, adjacency);
  RangeEncoder rc(kContextCount);
  for (uint32_t i = 0; i < n; ++i) {
    model.predict(i);
    const uint32_t value = new_to_old[i];
    bool hit = false;
    const std::vector<Candidate>& candidates = model.candidates();
    for (size_t k = 0; k < candidates.size() && !hit; ++k) {
      hit = candidates[k].value == value;
      rc.put_bit(hit, candidate_context(candidates[k], k));
    }
    if (!hit) {
      const int64_t distance =
          int64_t(model.unused.count_below(value)) - int64_t(model.unused.count_below(model.reference()));
      rc.put_bit(distance < 0, kSignContext);
      put_gamma(rc, uint32_t(distance < 0 ? -distance - 1 : distance));
    }
    model.assign(i, value);
  }
  return rc.finish();
}

StatusOr<std::vector<uint32_t>> read_vertex_order(const uint8_t* data, size_t size,
                                                  const std::vector<uint32_t>& triangles,
                                                  const VertexAdjacency& adjacency) {
  const uint32_t num_vertices = adjacency.num_vertices();
  OrderModel model(triangles, adjacency);
  RangeDecoder rc(data, size, kContextCount);
  std::vector<uint32_t> order(num_vertices);
  for (uint32_t i = 0; i < num_vertices; ++i) {
    model.predict(i);
    const std::vector<Candidate>& candidates = model.candidates();
    int64_t value = -1;
    for (size_t k = 0; k < candidates.size() && value < 0; ++k) {
      if (rc.get_bit(candidate_context(candidates[k], k))) value = candidates[k].value;
    }
    if (value < 0) {
      const bool negative = rc.get_bit(kSignContext);
      const uint64_t magnitude = get_gamma(rc);
      const int64_t rank = int64_t(model.unused.count_below(model.reference())) +
                           (negative ? -int64_t(magnitude) - 1 : int64_t(magnitude));
      if (rank < 0 || rank >= int64_t(model.unused.remaining())) {
        return make_error(ErrorCode::kCorrupt, "VORD: an index outside the permutation");
      }
      value = model.unused.at_rank(uint32_t(rank));
    }
    if (rc.exhausted()) return make_error(ErrorCode::kCorrupt, "VORD: the section ends early");
    order[i] = uint32_t(value);
    model.assign(i, uint32_t(value));
  }
  return order;
}

}  // namespace mocast
