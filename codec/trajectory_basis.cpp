#include "codec/trajectory_basis.h"

#include <Spectra/MatOp/DenseSymMatProd.h>
#include <Spectra/SymEigsSolver.h>

#include <algorithm>
#include <cmath>

namespace mocast {
namespace {

// Below this side the dense solve is as fast as the partial one.
constexpr Eigen::Index kDenseSide = 96;

// The sign that makes the sum of the entries positive (the mode's mean trajectory; 0 keeps it).
void canonicalise_sign(Eigen::Ref<Eigen::VectorXd> v) {
  if (v.sum() < 0) v = -v;
}

// Eigenpairs of the Gram matrix, largest first: all of them (dense), or the top ones until one
// falls below floor^2 (partial). Returns false when the partial solve did not converge.
bool top_eigenpairs(const Eigen::MatrixXd& gram, double floor, uint32_t max_modes, Eigen::VectorXd& values,
                    Eigen::MatrixXd& vectors, bool& complete) {
  const Eigen::Index side = gram.rows();
  Eigen::Index nev = std::min<Eigen::Index>(48, Eigen::Index(max_modes));
  while (floor > 0 && side > kDenseSide && nev < side / 3) {
    Spectra::DenseSymMatProd<double> op(gram);
    const Eigen::Index ncv = std::min(side, std::max(2 * nev + 1, nev + 24));
    Spectra::SymEigsSolver<Spectra::DenseSymMatProd<double>> solver(op, nev, ncv);
    solver.init();
    solver.compute(Spectra::SortRule::LargestAlge, 1000, 1e-12);
    if (solver.info() != Spectra::CompInfo::Successful) break;
    values = solver.eigenvalues();
    if (!(values(nev - 1) >= floor * floor) || nev >= Eigen::Index(max_modes)) {
      vectors = solver.eigenvectors();
      complete = false;
      return true;
    }
    nev *= 2;
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(gram);
  values = eigen.eigenvalues().reverse();
  vectors = eigen.eigenvectors().rowwise().reverse();
  complete = true;
  return true;
}

}  // namespace

PrincipalTrajectories principal_trajectories(const Eigen::MatrixXd& g, uint32_t max_modes, double rel_floor,
                                             double sigma_floor, Eigen::MatrixXd* gram_cache) {
  PrincipalTrajectories out;
  const Eigen::Index n = g.rows(), m = g.cols();
  // The eigensolve is cubic in the Gram matrix's side: take the smaller one.
  const bool by_rows = n < m;
  Eigen::MatrixXd own;
  Eigen::MatrixXd& gram = gram_cache ? *gram_cache : own;
  if (gram.size() == 0) {
    // Only the lower triangle: the solvers read no other (half the products of a full G G^T).
    const Eigen::Index side = by_rows ? n : m;
    gram.setZero(side, side);
    if (by_rows) {
      gram.selfadjointView<Eigen::Lower>().rankUpdate(g);
    } else {
      gram.selfadjointView<Eigen::Lower>().rankUpdate(g.transpose());
    }
  }
  Eigen::VectorXd values;
  Eigen::MatrixXd vectors;
  bool complete = true;
  top_eigenpairs(gram, sigma_floor, max_modes, values, vectors, complete);
  const Eigen::Index side = values.size();
  const double top = side > 0 ? std::max(values(0), 0.0) : 0.0;
  Eigen::Index k = 0;
  while (k < side && k < Eigen::Index(max_modes)) {
    const double value = values(k);
    if (!(value > 0) || std::sqrt(value) < rel_floor * std::sqrt(top)) break;
    ++k;
  }
  // A partial solve covers the modes down to its smallest eigenvalue unless it stopped at the
  // relative floor (then it covers them all).
  out.covered = complete || k < side ? 0.0 : std::sqrt(std::max(values(side - 1), 0.0));
  out.sigma.resize(k);
  out.directions.resize(m, k);
  for (Eigen::Index j = 0; j < k; ++j) {
    out.sigma(j) = std::sqrt(values(j));
    if (by_rows) {
      // G^T u / sigma is the right singular vector of the left one u.
      out.directions.col(j) = g.transpose() * vectors.col(j) / out.sigma(j);
    } else {
      out.directions.col(j) = vectors.col(j);
    }
    canonicalise_sign(out.directions.col(j));
  }
  return out;
}

}  // namespace mocast
