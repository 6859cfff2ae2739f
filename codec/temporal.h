// Temporal decorrelation inside a cluster: a dyadic lifting wavelet over the ranks
// 0..count-1 of the cluster's frames (codec/FORMAT.md, "Temporal transform").
//
// Each level (spacing h = 1, 2, 4, ...) splits the ranks that are multiples of h into odd ones
// (r = h mod 2h) and even ones (multiples of 2h): an odd rank becomes its residual against the
// cubic interpolation of the even ranks beside it (predict), then each even rank adds a quarter
// of the two residuals beside it (update), so the even ranks carry a low-pass of the frames to
// the next level. Rank 0 ends up holding the coarsest low-pass. Useful for streaming: the
// coefficients of the ranks that are multiples of 2^j alone give a smoothed animation sampled
// at those ranks, so a session that skips frames just omits the finer levels, and the frames in
// between come back as the interpolation of their neighbours.
//
// Columns [3r, 3r + 3) of a matrix are rank r (x, y, z).
#pragma once

#include <Eigen/Dense>
#include <cstdint>
#include <vector>

namespace mocast {

// Replaces frames by temporal coefficients.
void temporal_forward(Eigen::MatrixXd& m, uint32_t count);
// Replaces temporal coefficients by frames (double for the encoder's measurements, float for
// the decoder's synthesis, in its reused working memory).
void temporal_inverse(Eigen::MatrixXd& m, uint32_t count);
void temporal_inverse(Eigen::Map<Eigen::MatrixXf> m, uint32_t count);
// The L2 norm of the frame-domain response to a unit coefficient at each rank. Coefficients are
// multiplied by these before quantisation with the common step, so that a bit plane of any
// rank buys about the same distortion decrease: SPIHT's plane order then stays rate-distortion
// ordered across ranks.
std::vector<double> temporal_weights(uint32_t count);
// Largest power of two <= min(k, kMaxSpacing) (k >= 1): the frame spacing a skip factor k is
// served with. The cap keeps the number of lanes of a chunk fixed (codec/stream_layout.h).
inline constexpr uint32_t kMaxSpacing = 128;
uint32_t temporal_spacing(uint32_t k);

}  // namespace mocast
