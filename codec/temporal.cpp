#include "codec/temporal.h"

#include <bit>
#include <cmath>

namespace mocast {
namespace {

// Highest level: the smallest L with 2^L >= count.
int top_level(uint32_t count) { return count <= 1 ? 0 : int(std::bit_width(count - 1)); }

// Adds (sign = +1) or subtracts (sign = -1) the prediction of rank r at spacing h from `from`:
// the cubic (4-tap, -1/16 9/16 9/16 -1/16) interpolation where ranks r - 3h and r + 3h exist,
// the linear one where only r - h and r + h do, else the left neighbour.
template <class Matrix>
void apply_prediction(Matrix& to, const Matrix& from, uint32_t r, uint32_t h, uint32_t count,
                      typename Matrix::Scalar sign) {
  using Scalar = typename Matrix::Scalar;
  auto at = [&](uint32_t rank) { return from.middleCols(3 * rank, 3); };
  auto target = to.middleCols(3 * r, 3);
  if (r >= 3 * h && r + 3 * h < count) {
    target += sign * (Scalar(9.0 / 16.0) * (at(r - h) + at(r + h)) - Scalar(1.0 / 16.0) * (at(r - 3 * h) + at(r + 3 * h)));
  } else if (r + h < count) {
    target += sign * Scalar(0.5) * (at(r - h) + at(r + h));
  } else {
    target += sign * at(r - h);
  }
}

template <class Matrix>
void inverse(Matrix& m, uint32_t count) {
  if (count <= 1) return;
  // Coarse levels first: a rank is predicted from ranks of coarser levels, already rebuilt.
  for (int level = top_level(count) - 1; level >= 0; --level) {
    const uint32_t h = 1u << level;
    for (uint32_t r = h; r < count; r += 2 * h) apply_prediction(m, m, r, h, count, typename Matrix::Scalar(1));
  }
}

}  // namespace

void temporal_forward(Eigen::MatrixXd& m, uint32_t count) {
  if (count <= 1) return;
  const Eigen::MatrixXd original = m;
  for (int level = top_level(count) - 1; level >= 0; --level) {
    const uint32_t h = 1u << level;
    for (uint32_t r = h; r < count; r += 2 * h) apply_prediction(m, original, r, h, count, -1.0);
  }
}

void temporal_inverse(Eigen::MatrixXd& m, uint32_t count) { inverse(m, count); }
void temporal_inverse(Eigen::MatrixXf& m, uint32_t count) { inverse(m, count); }

std::vector<double> temporal_weights(uint32_t count) {
  std::vector<double> weights(count, 1.0);
  for (uint32_t r = 0; r < count; ++r) {
    Eigen::MatrixXd unit = Eigen::MatrixXd::Zero(1, 3 * Eigen::Index(count));
    unit(0, 3 * r) = 1.0;
    temporal_inverse(unit, count);
    double energy = 0;
    for (uint32_t f = 0; f < count; ++f) energy += unit(0, 3 * f) * unit(0, 3 * f);
    weights[r] = std::sqrt(energy);
  }
  return weights;
}

uint32_t temporal_spacing(uint32_t k) { return k <= 1 ? 1u : std::bit_floor(k); }

}  // namespace mocast
