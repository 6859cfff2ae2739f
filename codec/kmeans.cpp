#include "codec/kmeans.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <functional>
#include <limits>

namespace mocast {

uint64_t mix_seed(uint64_t a, uint64_t b) {
  SplitMix64 r(a ^ (b * 0xD1B54A32D192ED03ull + 0x8CB92BA72F3D8DD7ull));
  r.next();
  return r.next();
}

// ---------------------------------------------------------------------------------------------
// Lloyd driver, shared by the explicit-point and the Gram-matrix spaces.

namespace {

// Per-point steps: one range per thread; below 64 points a wake-up costs more than the work.
void run_parallel(ThreadPool* pool, size_t n, const std::function<void(size_t, size_t)>& fn) {
  if (pool) {
    pool->parallel_for(n, pool->even_grain(n, 64), fn);
  } else if (n > 0) {
    fn(0, n);
  }
}

// Squared distance with a fixed summation order (8 lanes, then a fixed tree, then the tail), so
// the value is the same whether or not the compiler vectorises the lane loop.
float distance2(const float* a, const float* b, size_t dim) {
  float acc[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  size_t d = 0;
  for (; d + 8 <= dim; d += 8) {
    for (int l = 0; l < 8; ++l) {
      const float t = a[d + l] - b[d + l];
      acc[l] += t * t;
    }
  }
  float tail = 0;
  for (; d < dim; ++d) {
    const float t = a[d] - b[d];
    tail += t * t;
  }
  return ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7])) + tail;
}

// Explicit points in R^dim; centres are stored.
class PointSpace {
 public:
  PointSpace(const float* points, size_t n, size_t dim, int k)
      : points_(points), n_(n), dim_(dim), centers_(size_t(k) * dim, 0.0f) {}
  void set_center_to_point(int c, size_t i) {
    std::copy(points_ + i * dim_, points_ + (i + 1) * dim_, centers_.begin() + size_t(c) * dim_);
  }
  void begin_run() { assigned_.clear(); }
  // Centres become the means of their members. Per-cluster sums are kept in double and
  // updated only for points whose label changed (in point order, so deterministic): late
  // Lloyd iterations move few points, and a full O(n dim) pass each time would dominate.
  void recompute(const std::vector<uint32_t>& labels, const std::vector<uint32_t>& sizes, int k) {
    if (assigned_.empty()) {
      sums_.assign(size_t(k) * dim_, 0.0);
      for (size_t i = 0; i < n_; ++i) {
        const float* x = points_ + i * dim_;
        double* s = sums_.data() + size_t(labels[i]) * dim_;
        for (size_t d = 0; d < dim_; ++d) s[d] += x[d];
      }
    } else {
      for (size_t i = 0; i < n_; ++i) {
        if (labels[i] == assigned_[i]) continue;
        const float* x = points_ + i * dim_;
        double* from = sums_.data() + size_t(assigned_[i]) * dim_;
        double* to = sums_.data() + size_t(labels[i]) * dim_;
        for (size_t d = 0; d < dim_; ++d) {
          from[d] -= x[d];
          to[d] += x[d];
        }
      }
    }
    assigned_ = labels;
    shift_.assign(size_t(k), 0.0);
    std::vector<float> old(dim_);
    for (int c = 0; c < k; ++c) {
      if (sizes[size_t(c)] == 0) continue;
      float* center = centers_.data() + size_t(c) * dim_;
      std::copy(center, center + dim_, old.begin());
      const double* s = sums_.data() + size_t(c) * dim_;
      for (size_t d = 0; d < dim_; ++d) center[d] = float(s[d] / double(sizes[size_t(c)]));
      shift_[size_t(c)] = std::sqrt(double(distance2(old.data(), center, dim_)));
    }
    // Half the distances between centres: a point closer than half_between(a, c) to its own
    // centre a cannot be closer to c; closer than half_separation(a), to no other centre.
    k_ = k;
    half_between_.assign(size_t(k) * size_t(k), 0.0);
    half_separation_.assign(size_t(k), std::numeric_limits<double>::infinity());
    for (int a = 0; a < k; ++a) {
      for (int b = a + 1; b < k; ++b) {
        const double h =
            0.5 * std::sqrt(double(distance2(centers_.data() + size_t(a) * dim_,
                                             centers_.data() + size_t(b) * dim_, dim_)));
        half_between_[size_t(a) * size_t(k) + size_t(b)] =
            half_between_[size_t(b) * size_t(k) + size_t(a)] = h;
        half_separation_[size_t(a)] = std::min(half_separation_[size_t(a)], h);
        half_separation_[size_t(b)] = std::min(half_separation_[size_t(b)], h);
      }
    }
  }
  double half_between(uint32_t a, int c) const {
    return half_between_[size_t(a) * size_t(k_) + size_t(c)];
  }
  double distance(size_t i, int c) const {
    return distance2(points_ + i * dim_, centers_.data() + size_t(c) * dim_, dim_);
  }
  // Valid after recompute(): how far each centre moved, and half its distance to the nearest
  // other centre.
  static constexpr bool kHasBounds = true;
  const std::vector<double>& shift() const { return shift_; }
  const std::vector<double>& half_separation() const { return half_separation_; }

 private:
  const float* points_;
  size_t n_, dim_;
  std::vector<float> centers_;
  std::vector<double> sums_, shift_, half_separation_, half_between_;
  int k_ = 0;
  std::vector<uint32_t> assigned_;  // labels the sums are for; empty: none yet
};

// Points known only through their Gram matrix; a centre is the mean of a member set, and
// |x_i - m_C|^2 = G_ii - 2/|C| sum_{j in C} G_ij + 1/|C|^2 sum_{j,l in C} G_jl.
class GramSpace {
 public:
  GramSpace(const Eigen::MatrixXd& g, int k) : g_(g), cross_(g.rows(), k), self_(k) {}
  static constexpr bool kHasBounds = false;  // O(n^2) per iteration already: no bounds needed
  void begin_run() {}
  const std::vector<double>& shift() const { return none_; }
  const std::vector<double>& half_separation() const { return none_; }
  double half_between(uint32_t, int) const { return 0; }
  void set_center_to_point(int c, size_t i) {
    cross_.col(c) = g_.col(Eigen::Index(i));
    self_(c) = g_(Eigen::Index(i), Eigen::Index(i));
  }
  void recompute(const std::vector<uint32_t>& labels, const std::vector<uint32_t>& sizes, int k) {
    const Eigen::Index n = g_.rows();
    for (int c = 0; c < k; ++c) {
      if (sizes[c] == 0) continue;
      cross_.col(c).setZero();
      for (Eigen::Index j = 0; j < n; ++j) {
        if (labels[size_t(j)] == uint32_t(c)) cross_.col(c) += g_.col(j);
      }
      cross_.col(c) /= double(sizes[c]);
      double s = 0;
      for (Eigen::Index j = 0; j < n; ++j) {
        if (labels[size_t(j)] == uint32_t(c)) s += cross_(j, c);
      }
      self_(c) = s / double(sizes[c]);
    }
  }
  double distance(size_t i, int c) const {
    const auto ii = Eigen::Index(i);
    const double d = g_(ii, ii) - 2.0 * cross_(ii, c) + self_(c);
    return d > 0 ? d : 0.0;
  }

 private:
  const Eigen::MatrixXd& g_;
  Eigen::MatrixXd cross_;  // n x k: mean Gram entry of point i with the members of c
  Eigen::VectorXd self_;   // k: mean Gram entry among the members of c (|m_c|^2)
  std::vector<double> none_;
};

template <class Space>
KMeansResult run_once(Space& space, size_t n, int k, SplitMix64& rng, int max_iterations,
                      ThreadPool* pool) {
  KMeansResult r;
  r.labels.assign(n, 0);
  r.sizes.assign(size_t(k), 0);
  std::vector<double> dist(n);

  // k-means++ (Arthur & Vassilvitskii 2007): each next centre is a point drawn with probability
  // proportional to its squared distance to the nearest centre so far.
  space.begin_run();
  space.set_center_to_point(0, size_t(rng.next_below(n)));
  run_parallel(pool, n, [&](size_t b, size_t e) {
    for (size_t i = b; i < e; ++i) dist[i] = space.distance(i, 0);
  });
  int seeded = 1;
  for (int c = 1; c < k; ++c) {
    double total = 0;
    for (size_t i = 0; i < n; ++i) total += dist[i];
    if (!(total > 0)) break;  // every point sits on a centre: fewer distinct points than k
    const double u = rng.next_double() * total;
    double cum = 0;
    size_t pick = n;
    for (size_t i = 0; i < n; ++i) {
      if (dist[i] <= 0) continue;
      cum += dist[i];
      pick = i;
      if (cum > u) break;
    }
    space.set_center_to_point(c, pick);
    ++seeded;
    run_parallel(pool, n, [&](size_t b, size_t e) {
      for (size_t i = b; i < e; ++i) dist[i] = std::min(dist[i], space.distance(i, c));
    });
  }

  // Lloyd iterations. With kHasBounds, Elkan's bounds (Elkan 2003) skip most distance
  // evaluations: upper[i] >= |x_i - own centre|, lower[i k + c] <= |x_i - centre c| (not
  // squared). Elkan rather than Hamerly: the spatial rows have 10^2 dimensions, where a single
  // lower bound decays too fast to prune. Bounds are inflated by kSlack so float rounding never
  // lets a stale label survive a real change. Per-point work depends only on that point's
  // state, so the thread count cannot change results.
  constexpr double kSlack = 1e-5;
  const bool bounded = Space::kHasBounds;
  const size_t kk = size_t(k);
  std::vector<double> upper(bounded ? n : 0), lower(bounded ? n * kk : 0);
  std::vector<uint32_t> prev(n, 0);
  auto full_scan = [&](size_t i) {
    int best = 0;
    double best_d = std::numeric_limits<double>::infinity();
    for (int c = 0; c < seeded; ++c) {
      const double d = space.distance(i, c);
      if (bounded) lower[i * kk + size_t(c)] = std::sqrt(d) * (1 - kSlack);
      if (d < best_d) {  // ties keep the lower label
        best_d = d;
        best = c;
      }
    }
    r.labels[i] = uint32_t(best);
    dist[i] = best_d;
    if (bounded) upper[i] = std::sqrt(best_d) * (1 + kSlack);
  };
  auto bounded_scan = [&](size_t i) {
    uint32_t a = r.labels[i];
    if (upper[i] <= space.half_separation()[a]) return;
    double* low = lower.data() + i * kk;
    bool tight = false;
    double da = 0;
    for (int c = 0; c < seeded; ++c) {
      if (uint32_t(c) == a || upper[i] <= low[c] || upper[i] <= space.half_between(a, c)) continue;
      if (!tight) {
        da = std::sqrt(space.distance(i, int(a)));
        low[a] = da * (1 - kSlack);
        upper[i] = da * (1 + kSlack);
        tight = true;
        if (upper[i] <= low[c] || upper[i] <= space.half_between(a, c)) continue;
      }
      const double dc = std::sqrt(space.distance(i, c));
      low[c] = dc * (1 - kSlack);
      if (dc < da || (dc == da && uint32_t(c) < a)) {
        a = uint32_t(c);
        da = dc;
        upper[i] = da * (1 + kSlack);
      }
    }
    r.labels[i] = a;
  };
  int it = 0;
  for (; it < max_iterations; ++it) {
    run_parallel(pool, n, [&](size_t b, size_t e) {
      for (size_t i = b; i < e; ++i) {
        if (!bounded || it == 0) {
          full_scan(i);
        } else {
          bounded_scan(i);
        }
      }
    });
    bool changed = it == 0 || prev != r.labels;
    std::fill(r.sizes.begin(), r.sizes.end(), 0u);
    for (size_t i = 0; i < n; ++i) ++r.sizes[r.labels[i]];
    // An emptied cluster takes the point farthest from its centre (lowest index on ties), from
    // a cluster that keeps at least one member. Rare, so exact distances are recomputed here.
    if (std::find(r.sizes.begin(), r.sizes.begin() + seeded, 0u) != r.sizes.begin() + seeded) {
      run_parallel(pool, n, [&](size_t b, size_t e) {
        for (size_t i = b; i < e; ++i) dist[i] = space.distance(i, int(r.labels[i]));
      });
      for (int c = 0; c < seeded; ++c) {
        if (r.sizes[size_t(c)] != 0) continue;
        size_t far = n;
        for (size_t i = 0; i < n; ++i) {
          if (r.sizes[r.labels[i]] > 1 && dist[i] > 0 && (far == n || dist[i] > dist[far])) far = i;
        }
        if (far == n) continue;
        --r.sizes[r.labels[far]];
        r.labels[far] = uint32_t(c);
        r.sizes[size_t(c)] = 1;
        dist[far] = 0;
        if (bounded) {  // forces a rescan of this point next iteration
          upper[far] = std::numeric_limits<double>::infinity();
          std::fill(lower.begin() + far * kk, lower.begin() + (far + 1) * kk, 0.0);
        }
        changed = true;
      }
    }
    if (!changed) break;
    prev = r.labels;
    space.recompute(r.labels, r.sizes, seeded);
    if (bounded) {
      // Centres moved: widen the bounds by the shifts (triangle inequality).
      const std::vector<double>& shift = space.shift();
      run_parallel(pool, n, [&](size_t b, size_t e) {
        for (size_t i = b; i < e; ++i) {
          upper[i] += shift[r.labels[i]] * (1 + kSlack);
          double* low = lower.data() + i * kk;
          for (int c = 0; c < seeded; ++c) low[c] -= shift[size_t(c)] * (1 + kSlack);
        }
      });
    }
  }
  r.iterations = it;
  // Inertia against the means of the final labels.
  run_parallel(pool, n, [&](size_t b, size_t e) {
    for (size_t i = b; i < e; ++i) dist[i] = space.distance(i, int(r.labels[i]));
  });
  r.inertia = 0;
  for (size_t i = 0; i < n; ++i) r.inertia += dist[i];
  return r;
}

template <class Space>
KMeansResult run_restarts(Space& space, size_t n, const KMeansOptions& options, ThreadPool* pool) {
  assert(n >= 1 && options.k >= 1);
  const int k = std::max(1, options.k);
  KMeansResult best;
  const int restarts = std::max(1, options.restarts);
  for (int r = 0; r < restarts; ++r) {
    SplitMix64 rng(mix_seed(options.seed, uint64_t(r)));
    KMeansResult res = run_once(space, n, k, rng, std::max(1, options.max_iterations), pool);
    if (r == 0 || res.inertia < best.inertia) best = std::move(res);  // earlier wins ties
  }
  return best;
}

}  // namespace

KMeansResult kmeans_points(const float* points, size_t n, size_t dim, const KMeansOptions& options,
                           ThreadPool* pool) {
  assert(points != nullptr && dim >= 1);
  PointSpace space(points, n, dim, std::max(1, options.k));
  return run_restarts(space, n, options, pool);
}

KMeansResult kmeans_gram(const Eigen::MatrixXd& gram, const KMeansOptions& options) {
  assert(gram.rows() == gram.cols());
  GramSpace space(gram, std::max(1, options.k));
  return run_restarts(space, size_t(gram.rows()), options, nullptr);
}

double silhouette_gram(const Eigen::MatrixXd& gram, const std::vector<uint32_t>& labels, int k) {
  const Eigen::Index n = gram.rows();
  std::vector<uint32_t> sizes(size_t(k), 0);
  for (uint32_t l : labels) ++sizes[l];
  int nonempty = 0;
  for (uint32_t s : sizes) nonempty += s > 0;
  if (nonempty < 2) return 0;
  std::vector<double> sum(static_cast<size_t>(k));
  double total = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const uint32_t own = labels[size_t(i)];
    if (sizes[own] <= 1) continue;  // singleton: s(i) = 0
    std::fill(sum.begin(), sum.end(), 0.0);
    for (Eigen::Index j = 0; j < n; ++j) {
      if (j != i) sum[labels[size_t(j)]] += std::sqrt(gram_distance2(gram, i, j));
    }
    const double a = sum[own] / double(sizes[own] - 1);
    double b = std::numeric_limits<double>::infinity();
    for (int c = 0; c < k; ++c) {
      if (uint32_t(c) != own && sizes[size_t(c)] > 0)
        b = std::min(b, sum[size_t(c)] / double(sizes[size_t(c)]));
    }
    const double m = std::max(a, b);
    if (m > 0) total += (b - a) / m;
  }
  return total / double(n);
}

}  // namespace mocast
