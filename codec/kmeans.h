// Deterministic k-means (Lloyd iterations, k-means++ seeding, restarts keeping the lowest
// inertia) and the portable RNG it needs.
//
// Determinism: results depend only on the input, k, the seed and the restart count; never on
// the thread count, the machine's standard library or the run. The RNG is our own
// (splitmix64: std distributions are implementation-defined), every per-point computation has a
// fixed summation order, and reductions over points run serially in index order.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "common/thread_pool.h"

namespace mocast {

// splitmix64 (Steele, Lea, Flood 2014): tiny, fast, full-period, and the same on every platform.
class SplitMix64 {
 public:
  explicit SplitMix64(uint64_t seed) : state_(seed) {}
  uint64_t next() {
    uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  // Uniform in [0, 1) with 53 random bits.
  double next_double() { return double(next() >> 11) * 0x1.0p-53; }
  // Uniform in [0, n) for 0 < n <= 2^53 (scaled double: portable, bias below 2^-53 n).
  uint64_t next_below(uint64_t n) {
    const uint64_t r = uint64_t(next_double() * double(n));
    return r < n ? r : n - 1;
  }

 private:
  uint64_t state_;
};

// Mixes two values into a seed (for per-restart, per-cluster streams).
uint64_t mix_seed(uint64_t a, uint64_t b);

struct KMeansOptions {
  int k = 2;                 // clusters wanted, >= 1 (asserted)
  int restarts = 4;          // independent k-means++ seedings; the lowest inertia wins
  int max_iterations = 100;  // Lloyd iterations per restart
  uint64_t seed = 1;
};

struct KMeansResult {
  std::vector<uint32_t> labels;  // one per point, in [0, k)
  // Number of points per label. A label can be empty only when there are fewer distinct points
  // than k (empty clusters are otherwise refilled with the point farthest from its centre).
  std::vector<uint32_t> sizes;
  double inertia = 0;  // sum of squared distances of points to their cluster mean
  int iterations = 0;  // Lloyd iterations of the winning restart
};

// K-means of n points of dimension dim, row-major floats (points[i * dim + d]).
// Precondition: n >= 1, dim >= 1, k >= 1 (asserted). k > n behaves as k = n.
// `pool` (may be null) parallelises the assignment step; results do not depend on it.
KMeansResult kmeans_points(const float* points, size_t n, size_t dim, const KMeansOptions& options,
                           ThreadPool* pool = nullptr);

// Kernel k-means from the Gram matrix of the points (gram(i, j) = x_i . x_j, symmetric, for
// the points after any centring): exactly Euclidean k-means on the points, at O(n^2) per
// iteration instead of O(n k dim). The right tool for few points of huge dimension (frames of
// a sequence: n = F <= a few hundred, dim = 2N up to 10^5).
KMeansResult kmeans_gram(const Eigen::MatrixXd& gram, const KMeansOptions& options);

// Squared Euclidean distance between point i and j from a Gram matrix, clamped at 0.
inline double gram_distance2(const Eigen::MatrixXd& g, Eigen::Index i, Eigen::Index j) {
  const double d = g(i, i) + g(j, j) - 2.0 * g(i, j);
  return d > 0 ? d : 0.0;
}

// Mean silhouette of a labelling from a Gram matrix (Rousseeuw 1987) in [-1, 1]; points in
// singleton clusters count 0. Returns 0 with fewer than 2 non-empty clusters.
double silhouette_gram(const Eigen::MatrixXd& gram, const std::vector<uint32_t>& labels, int k);

}  // namespace mocast
