// Principal trajectories of a group of vertices (encoder side): the singular value
// decomposition G = A W^T of the group's n x 3F matrix of GFT spectra over its cluster's
// frames, from the eigendecomposition of the smaller of G G^T and G^T G.
//
// Only the modes above a floor are computed when the caller gives one: the quantiser never
// reads a mode below a quarter of its step, and a partial (Lanczos) eigensolve of the few
// dozen modes a step keeps costs a fraction of the dense solve of all several hundred.
#pragma once

#include <Eigen/Dense>
#include <cstdint>

namespace mocast {

struct PrincipalTrajectories {
  Eigen::MatrixXd directions;  // 3F x k, orthonormal columns (the temporal modes)
  Eigen::VectorXd sigma;       // k singular values, descending
  // Every mode with a singular value of at least this is among the k (0: all modes down to
  // rel_floor times the largest are).
  double covered = 0;
};

// The modes whose singular value is at least rel_floor times the largest (at most max_modes),
// or, with sigma_floor > 0, at least those at or above sigma_floor (and maybe some below).
// Each direction's entries sum to a positive value (or zero), so the result does not depend on
// which eigensolver produced it.
// `gram` (optional) keeps the Gram matrix between calls on the same g: empty, it is filled in;
// filled, it is used (a caller lowering the floor step by step computes it once).
PrincipalTrajectories principal_trajectories(const Eigen::MatrixXd& g, uint32_t max_modes, double rel_floor = 1e-7,
                                             double sigma_floor = 0, Eigen::MatrixXd* gram = nullptr);

}  // namespace mocast
