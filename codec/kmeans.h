// Deterministic k-means (Lloyd iterations, k-means++ seeding, restarts keeping the lowest
// inertia) and the small helpers it needs: a portable RNG and a worker pool.
//
// Determinism: results depend only on the input, k, the seed and the restart count; never on
// the thread count, the machine's standard library or the run. The RNG is our own
// (splitmix64: std distributions are implementation-defined), every per-point computation has a
// fixed summation order, and reductions over points run serially in index order.
#pragma once

#include <Eigen/Core>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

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

// A fixed set of worker threads running parallel_for; the calling thread takes part.
// threads <= 0 means std::thread::hardware_concurrency(). Not reentrant: one parallel_for at a
// time per pool (the analysis uses one pool from one thread).
class WorkerPool {
 public:
  explicit WorkerPool(int threads = 0);
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  int size() const { return int(workers_.size()) + 1; }
  // Calls fn(begin, end) on disjoint ranges covering [0, n), in parallel, and waits. The split
  // depends on the pool size, so fn must produce per-index results that do not depend on the
  // range (the analysis writes per-point outputs and reduces afterwards in index order).
  void parallel_for(size_t n, const std::function<void(size_t, size_t)>& fn);

 private:
  void worker_loop(int index);

  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable start_cv_, done_cv_;
  const std::function<void(size_t, size_t)>* job_ = nullptr;
  size_t job_n_ = 0;
  uint64_t generation_ = 0;
  int pending_ = 0;
  bool stop_ = false;
};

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
                           WorkerPool* pool = nullptr);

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
