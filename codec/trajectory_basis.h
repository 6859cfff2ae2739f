// Principal trajectories of a group of vertices (encoder side): the singular value
// decomposition G = A W^T of the group's n x 3F matrix of GFT spectra over its cluster's
// frames, from the eigendecomposition of the smaller of G G^T and G^T G.
#pragma once

#include <Eigen/Dense>
#include <cstdint>

namespace mocast {

struct PrincipalTrajectories {
  Eigen::MatrixXd directions;  // 3F x k, orthonormal columns (the temporal modes)
  Eigen::VectorXd sigma;       // k singular values, descending
};

// The modes whose singular value is at least rel_floor times the largest (at most max_modes).
PrincipalTrajectories principal_trajectories(const Eigen::MatrixXd& g, uint32_t max_modes, double rel_floor = 1e-7);

}  // namespace mocast
