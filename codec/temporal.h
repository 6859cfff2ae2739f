// Temporal decorrelation inside a cluster: an interpolating (prediction-only) dyadic wavelet
// over the ranks 0..count-1 of the cluster's frames (codec/FORMAT.md, "Temporal transform").
//
// Rank 0 is kept as is; a rank r > 0 at level l = (trailing zeros of r) holds the residual of
// its frame against the prediction from ranks r - 2^l and r + 2^l (their mean; the left one
// alone past the end). The transform is open-loop: the encoder predicts from the original
// values, the decoder from what it has. Its useful property for streaming: the coefficients
// of the ranks that are multiples of 2^j alone reconstruct exactly the frames at those ranks,
// so a session that skips frames just omits the finer levels, and the frames in between come
// back as the temporal interpolation of their neighbours.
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
// the decoder's synthesis).
void temporal_inverse(Eigen::MatrixXd& m, uint32_t count);
void temporal_inverse(Eigen::MatrixXf& m, uint32_t count);
// The L2 norm of the frame-domain response to a unit coefficient at each rank. Coefficients are
// multiplied by these before quantisation with the common step, so that a bit plane of any
// rank buys about the same distortion decrease: SPIHT's plane order then stays rate-distortion
// ordered across ranks.
std::vector<double> temporal_weights(uint32_t count);
// Largest power of two <= k (k >= 1): the frame spacing a skip factor k can be served with.
uint32_t temporal_spacing(uint32_t k);

}  // namespace mocast
