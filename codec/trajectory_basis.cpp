#include "codec/trajectory_basis.h"

#include <algorithm>
#include <cmath>

namespace mocast {

PrincipalTrajectories principal_trajectories(const Eigen::MatrixXd& g, uint32_t max_modes, double rel_floor) {
  PrincipalTrajectories out;
  const Eigen::Index n = g.rows(), m = g.cols();
  // The eigensolve is cubic in the Gram matrix's side: take the smaller one.
  const bool by_rows = n < m;
  const Eigen::MatrixXd gram = by_rows ? Eigen::MatrixXd(g * g.transpose()) : Eigen::MatrixXd(g.transpose() * g);
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(gram);
  const Eigen::Index side = gram.rows();
  const double top = side > 0 ? std::max(eigen.eigenvalues()(side - 1), 0.0) : 0.0;
  Eigen::Index k = 0;
  while (k < side && k < Eigen::Index(max_modes)) {
    const double value = eigen.eigenvalues()(side - 1 - k);
    if (!(value > 0) || std::sqrt(value) < rel_floor * std::sqrt(top)) break;
    ++k;
  }
  out.sigma.resize(k);
  out.directions.resize(m, k);
  for (Eigen::Index j = 0; j < k; ++j) {
    const double value = eigen.eigenvalues()(side - 1 - j);
    out.sigma(j) = std::sqrt(value);
    if (by_rows) {
      // G^T u / sigma is the right singular vector of the left one u.
      out.directions.col(j) = g.transpose() * eigen.eigenvectors().col(side - 1 - j) / out.sigma(j);
    } else {
      out.directions.col(j) = eigen.eigenvectors().col(side - 1 - j);
    }
  }
  return out;
}

}  // namespace mocast
