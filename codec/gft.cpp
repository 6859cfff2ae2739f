#include "codec/gft.h"

#include <algorithm>
#include <cmath>
#include <map>

namespace mocast {
namespace {

Eigen::MatrixXf laplacian(const VertexAdjacency& local) {
  const uint32_t n = local.num_vertices();
  Eigen::MatrixXf L = Eigen::MatrixXf::Zero(n, n);
  for (uint32_t v = 0; v < n; ++v) {
    L(v, v) = float(local.degree(v));
    for (const uint32_t* w = local.begin(v); w != local.end(v); ++w) L(v, *w) = -1.0f;
  }
  return L;
}

// Replaces columns [first, first + m) of `vectors` by the canonical basis of their span.
void canonicalise_group(Eigen::MatrixXf& vectors, Eigen::Index first, Eigen::Index m) {
  // Pivoted Gram-Schmidt on the columns of the projector P = U U^T (codec/FORMAT.md), done in
  // the coordinates of the subspace: column j of P is U c_j with c_j = U^T e_j, every residual
  // stays in span(U), and U is orthonormal, so the residual norms and the chosen vectors are
  // those of the n x n computation at O(n m^2) cost and n x m memory (symmetric meshes have
  // many groups; an n x n double matrix per group was most of their basis time).
  const Eigen::MatrixXd U = vectors.middleCols(first, m).cast<double>();
  Eigen::MatrixXd residual = U.transpose();  // m x n: the coordinates of P's columns
  for (Eigen::Index k = 0; k < m; ++k) {
    Eigen::Index pivot = 0;
    double best = -1;
    for (Eigen::Index c = 0; c < residual.cols(); ++c) {
      const double norm = residual.col(c).squaredNorm();
      if (norm > best * (1 + 1e-4)) {  // strictly larger beyond float noise: lowest index wins ties
        best = norm;
        pivot = c;
      }
    }
    const Eigen::VectorXd a = residual.col(pivot) / std::sqrt(best);
    vectors.col(first + k) = (U * a).cast<float>();
    residual -= a * (a.transpose() * residual);
  }
}

void canonicalise_sign(Eigen::Ref<Eigen::VectorXf> v) {
  const float max_abs = v.cwiseAbs().maxCoeff();
  for (Eigen::Index i = 0; i < v.size(); ++i) {
    if (std::abs(v(i)) >= max_abs * (1 - 1e-4f)) {
      if (v(i) < 0) v = -v;
      return;
    }
  }
}

}  // namespace

SegmentBasis build_segment_basis(const VertexAdjacency& adjacency, const std::vector<uint32_t>& vertices) {
  SegmentBasis basis;
  const VertexAdjacency local = induced_subgraph(adjacency, vertices);
  const Eigen::Index n = Eigen::Index(vertices.size());
  if (n == 0) return basis;
  if (n == 1) {
    basis.eigenvalues = {0.0};
    basis.vectors = Eigen::MatrixXf::Ones(1, 1);
    return basis;
  }
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXf> solver(laplacian(local));
  basis.vectors = solver.eigenvectors();
  const Eigen::VectorXd values = solver.eigenvalues().cast<double>();
  basis.eigenvalues.assign(values.data(), values.data() + n);
  const double tolerance = kRepeatedTolerance * std::max(1.0, values(n - 1));
  for (Eigen::Index first = 0; first < n;) {
    Eigen::Index last = first + 1;
    while (last < n && values(last) - values(last - 1) <= tolerance) ++last;
    if (last - first > 1) canonicalise_group(basis.vectors, first, last - first);
    first = last;
  }
  for (Eigen::Index k = 0; k < n; ++k) canonicalise_sign(basis.vectors.col(k));
  return basis;
}

SharedBases build_shared_bases(const VertexAdjacency& adjacency,
                               const std::vector<const std::vector<uint32_t>*>& segments, ThreadPool& pool) {
  return SharedBasesBuild(adjacency, segments, pool).finish();
}

SharedBasesBuild::SharedBasesBuild(const VertexAdjacency& adjacency,
                                   const std::vector<const std::vector<uint32_t>*>& segments, ThreadPool& pool)
    : adjacency_(adjacency) {
  std::map<std::vector<uint32_t>, uint32_t> unique;
  for (const std::vector<uint32_t>* segment : segments) {
    auto [it, inserted] = unique.emplace(*segment, uint32_t(to_build_.size()));
    if (inserted) to_build_.push_back(segment);
    result_.basis_of_segment.push_back(it->second);
  }
  result_.bases.resize(to_build_.size());
  // Largest first so that the threads finish together.
  order_.resize(to_build_.size());
  for (size_t i = 0; i < order_.size(); ++i) order_[i] = i;
  std::stable_sort(order_.begin(), order_.end(),
                   [&](size_t a, size_t b) { return to_build_[a]->size() > to_build_[b]->size(); });
  job_ = pool.start(order_.size(), 1, [this](size_t begin, size_t end, int) {
    for (size_t i = begin; i < end; ++i) {
      result_.bases[order_[i]] = build_segment_basis(adjacency_, *to_build_[order_[i]]);
      if (done_.fetch_add(1) + 1 == order_.size()) seconds_ = clock_.seconds();
    }
  });
}

SharedBases SharedBasesBuild::finish() {
  job_.wait();
  return std::move(result_);
}

}  // namespace mocast
