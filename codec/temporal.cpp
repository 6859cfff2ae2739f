#include "codec/temporal.h"

#include <bit>
#include <algorithm>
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

// Adds (sign = +1) or subtracts (sign = -1) the update of the even ranks (multiples of 2h) at
// spacing h from the detail coefficients beside them: a quarter of each neighbour's, or half of
// the one neighbour at the ends. The update makes the coarse ranks a low-pass of the frames
// instead of a subsample, which is what cuts the rate (README, "What the codec does beyond the
// paper", has the figures against the prediction-only transform).
template <class Matrix>
void apply_update(Matrix& m, uint32_t h, uint32_t count, typename Matrix::Scalar sign) {
  using Scalar = typename Matrix::Scalar;
  for (uint32_t e = 0; e < count; e += 2 * h) {
    auto target = m.middleCols(3 * e, 3);
    const bool left = e >= h, right = e + h < count;
    if (left && right) {
      target += sign * Scalar(0.25) * (m.middleCols(3 * (e - h), 3) + m.middleCols(3 * (e + h), 3));
    } else if (left) {
      target += sign * Scalar(0.5) * m.middleCols(3 * (e - h), 3);
    } else if (right) {
      target += sign * Scalar(0.5) * m.middleCols(3 * (e + h), 3);
    }
  }
}

template <class Matrix>
void inverse(Matrix& m, uint32_t count) {
  if (count <= 1) return;
  // Coarse levels first: undo the update of the even ranks, then add back the prediction of
  // the odd ones from the even ones (already rebuilt).
  using Scalar = typename Matrix::Scalar;
  for (int level = top_level(count) - 1; level >= 0; --level) {
    const uint32_t h = 1u << level;
    apply_update(m, h, count, Scalar(-1));
    for (uint32_t r = h; r < count; r += 2 * h) apply_prediction(m, m, r, h, count, Scalar(1));
  }
}

}  // namespace

void temporal_forward(Eigen::MatrixXd& m, uint32_t count) {
  if (count <= 1) return;
  // Lifting, finest level first: predict the odd ranks of the level from the even ones, then
  // update the even ones from the new details; the next level works on the updated evens.
  for (int level = 0; level < top_level(count); ++level) {
    const uint32_t h = 1u << level;
    // Predictions read only even ranks and write only odd ones, so they can work in place.
    for (uint32_t r = h; r < count; r += 2 * h) apply_prediction(m, m, r, h, count, -1.0);
    apply_update(m, h, count, 1.0);
  }
}

void temporal_inverse(Eigen::MatrixXd& m, uint32_t count) { inverse(m, count); }
void temporal_inverse(Eigen::Map<Eigen::MatrixXf> m, uint32_t count) { inverse(m, count); }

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

uint32_t temporal_spacing(uint32_t k) { return k <= 1 ? 1u : std::min(kMaxSpacing, std::bit_floor(k)); }

}  // namespace mocast
