#include "codec/encoder_model.h"

#include <algorithm>
#include <cmath>

#include "codec/connectivity.h"
#include "codec/gft.h"
#include "codec/spiht.h"
#include "codec/stream_header.h"
#include "codec/temporal.h"
#include "codec/vertex_order.h"

namespace mocast {
namespace {

// Quantisation rounds magnitudes with this offset instead of 0.5: a dead zone a little wider
// than the step. Most coefficients are near zero, and turning the ones just above half a step
// into zeros saves more bits than the error it adds costs.
constexpr double kRoundingOffset = 0.4;

int32_t quantise_value(double value) {
  const double rounded = std::copysign(std::floor(std::abs(value) + kRoundingOffset), value);
  return int32_t(std::clamp(rounded, -1073741823.0, 1073741823.0));
}

// SPIHT codes a +-1 that sits alone in its tree (its parent and children zero) with the set
// decisions of its whole path: several bits. Below this magnitude (in steps) the distortion it
// removes is worth less than those bits, so the encoder zeroes such spatial coefficients.
constexpr double kLoneOneThreshold = 0.8;

// Zeroes the lone +-1 coefficients of one spatial block: `q` its quantised coefficients (one
// segment's spectrum, lowest frequency first, in spiht.h's tree: the children of t >= 1 are 2t
// and 2t + 1), `value` what they were quantised from.
void zero_lone_ones(Eigen::Ref<Eigen::VectorXi> q, const Eigen::Ref<const Eigen::VectorXd>& value, double step) {
  const Eigen::Index n = q.size();
  const Eigen::VectorXi quantised = q;
  auto zero = [&](Eigen::Index t) { return t >= n || quantised(t) == 0; };
  for (Eigen::Index t = 2; t < n; ++t) {
    if (std::abs(quantised(t)) == 1 && std::abs(value(t)) < kLoneOneThreshold * step && zero(t / 2) &&
        zero(2 * t) && zero(2 * t + 1)) {
      q(t) = 0;
    }
  }
}

// Modes whose scale is below this many steps are not tried: every coefficient of both of their
// factors is below the dead zone.
constexpr double kModeFloor = 0.25;

// One group quantised at a step: the temporal factor (k x 3F, wavelet coefficients weighted
// per rank) and the spatial factor (n x k) as integers, the scale codes of the k modes, and
// the squared error of the group's decoded spectrum.
struct QuantisedGroup {
  std::vector<int32_t> codes;
  Eigen::Matrix<int32_t, Eigen::Dynamic, Eigen::Dynamic> temporal, spatial;
  double error = 0;
};

// The decoder's temporal factor B' (3F x k) from quantised temporal coefficients: dequantised,
// unweighted, temporal inverse, divided by the mode scales (codec/FORMAT.md, "Trajectory
// model"). Written once for both sides' arithmetic in double.
Eigen::MatrixXd decoded_directions(const Eigen::Matrix<int32_t, Eigen::Dynamic, Eigen::Dynamic>& temporal,
                                   const std::vector<double>& sigma, const std::vector<double>& weights, double step) {
  const uint32_t count = uint32_t(temporal.cols() / 3);
  Eigen::MatrixXd h = temporal.cast<double>() * step;
  for (uint32_t r = 0; r < count; ++r) h.middleCols(3 * r, 3) /= weights[r];
  temporal_inverse(h, count);
  for (Eigen::Index j = 0; j < h.rows(); ++j) h.row(j) /= sigma[size_t(j)];
  return h.transpose();
}

// Rate-distortion pruning of weak modes: a mode whose few significant spatial coefficients
// need a whole temporal factor (or the reverse) buys less distortion than its bits are worth at
// the slope of the rest of the stream. The distortion it removes is about
// ||A'_j||^2 ||B'_j||^2 (B' is near orthonormal); its bits are estimated as log2|q| + 2 per
// non-zero coefficient (magnitude, significance and sign bits of SPIHT). kPruneSlope is the
// slope in step^2 per bit: a uniform quantiser's dD/dR is 2 ln 2 D, with D = step^2 / 12 per
// coefficient about 0.12 step^2, and 0.15 coded smallest.
constexpr double kPruneSlope = 0.15;

double estimated_bits(const Eigen::Ref<const Eigen::Matrix<int32_t, Eigen::Dynamic, 1>>& values) {
  double bits = 0;
  for (Eigen::Index i = 0; i < values.size(); ++i) {
    if (values(i) != 0) bits += std::log2(double(std::abs(values(i)))) + 2.0;
  }
  return bits;
}

bool prune_mode(const QuantisedGroup& q, const Eigen::MatrixXd& b, Eigen::Index j, double step) {
  const double spatial_energy = q.spatial.col(j).cast<double>().squaredNorm() * step * step;
  const double decrease = spatial_energy * b.col(j).squaredNorm();
  const Eigen::Matrix<int32_t, Eigen::Dynamic, 1> temporal = q.temporal.row(j).transpose();
  const double bits = estimated_bits(q.spatial.col(j)) + estimated_bits(temporal);
  return decrease < kPruneSlope * step * step * bits;
}

QuantisedGroup quantise_group(const GroupSignal& signal, const std::vector<double>& weights, double step) {
  QuantisedGroup out;
  const Eigen::Index columns = signal.spectrum.cols();
  const uint32_t count = uint32_t(columns / 3);
  Eigen::Index k = 0;
  while (k < signal.modes.sigma.size() && signal.modes.sigma(k) >= kModeFloor * step) ++k;
  std::vector<double> sigma;
  for (Eigen::Index j = 0; j < k; ++j) {
    out.codes.push_back(scale_code(signal.modes.sigma(j)));
    sigma.push_back(mode_scale(out.codes.back()));
  }
  // Temporal factor: each mode's trajectory at the norm of its (quantised) scale, so that both
  // factors of a mode carry the same energy and one step serves both.
  Eigen::MatrixXd h(k, columns);
  for (Eigen::Index j = 0; j < k; ++j) h.row(j) = sigma[size_t(j)] * signal.modes.directions.col(j).transpose();
  temporal_forward(h, count);
  out.temporal.resize(k, columns);
  for (uint32_t r = 0; r < count; ++r) {
    for (Eigen::Index j = 0; j < k; ++j) {
      for (int a = 0; a < 3; ++a) out.temporal(j, 3 * r + a) = quantise_value(h(j, 3 * r + a) * weights[r] / step);
    }
  }
  Eigen::MatrixXd b = decoded_directions(out.temporal, sigma, weights, step);
  // Spatial factor fitted to the decoded temporal one (least squares, G ~ A B'^T), so that it
  // absorbs part of the temporal quantisation error; modes without temporal data get none.
  std::vector<Eigen::Index> live;
  for (Eigen::Index j = 0; j < k; ++j) {
    if (out.temporal.row(j).any()) live.push_back(j);
  }
  const Eigen::MatrixXd gb = signal.spectrum * b;  // n x k
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(signal.spectrum.rows(), k);
  if (!live.empty()) {
    const Eigen::Index l = Eigen::Index(live.size());
    Eigen::MatrixXd m(l, l), rhs(signal.spectrum.rows(), l);
    for (Eigen::Index x = 0; x < l; ++x) {
      rhs.col(x) = gb.col(live[size_t(x)]);
      for (Eigen::Index y = 0; y < l; ++y) m(x, y) = b.col(live[size_t(x)]).dot(b.col(live[size_t(y)]));
    }
    const Eigen::MatrixXd fitted = m.ldlt().solve(rhs.transpose()).transpose();
    for (Eigen::Index x = 0; x < l; ++x) a.col(live[size_t(x)]) = fitted.col(x);
  }
  out.spatial.resize(a.rows(), k);
  for (Eigen::Index j = 0; j < k; ++j) {
    for (Eigen::Index i = 0; i < a.rows(); ++i) out.spatial(i, j) = quantise_value(a(i, j) / step);
  }
  for (size_t s = 0; s < signal.segment_rows.size(); ++s) {
    const Eigen::Index first = signal.segment_rows[s];
    const Eigen::Index end = s + 1 < signal.segment_rows.size() ? Eigen::Index(signal.segment_rows[s + 1]) : a.rows();
    for (Eigen::Index j = 0; j < k; ++j) {
      zero_lone_ones(out.spatial.col(j).segment(first, end - first), a.col(j).segment(first, end - first), step);
    }
  }
  // A mode needs both factors: drop the temporal data of a mode whose spatial factor quantised
  // to zero, a mode whose distortion decrease does not pay for its bits (prune_mode), and the
  // modes after the last one kept.
  Eigen::Index useful = 0;
  for (Eigen::Index j = 0; j < k; ++j) {
    if (out.spatial.col(j).any() && out.temporal.row(j).any() && !prune_mode(out, b, j, step)) {
      useful = j + 1;
    } else {
      out.temporal.row(j).setZero();
      out.spatial.col(j).setZero();
      b.col(j).setZero();
    }
  }
  out.codes.resize(size_t(useful));
  out.temporal.conservativeResize(useful, columns);
  out.spatial.conservativeResize(Eigen::NoChange, useful);
  // ||G - A' B'^T||^2 = ||G||^2 - 2 tr(A'^T G B') + tr(A'^T A' B'^T B').
  const Eigen::MatrixXd ad = out.spatial.cast<double>() * step;
  const Eigen::MatrixXd bu = b.leftCols(useful);
  const double cross = (ad.array() * gb.leftCols(useful).array()).sum();
  const double quadratic = ((ad.transpose() * ad).array() * (bu.transpose() * bu).array()).sum();
  out.error = std::max(0.0, signal.energy - 2 * cross + quadratic);
  return out;
}

// The group's principal trajectories down to the floor `step` needs, computed again when a
// finer step needs more than the last computation covered.
void ensure_modes(const GroupSignal& signal, double step) {
  if (!signal.has_modes || signal.modes.covered > kModeFloor * step) {
    // Half the floor this step needs: the step search's next tries are rarely finer than that.
    signal.modes = principal_trajectories(signal.spectrum, kMaxModes, 1e-7, 0.5 * kModeFloor * step, &signal.gram);
    signal.has_modes = true;
  }
}

}  // namespace

void prepare_modes(const Transformed& t, double step) {
  t.pool->parallel_for(t.groups.size(), 1, [&](size_t begin, size_t end, int) {
    for (size_t g = begin; g < end; ++g) ensure_modes(t.groups[g], step);
  });
}

Status prepare(const Animation& anim, const EncodeOptions& options, Prepared& p) {
  p.pool = std::make_unique<ThreadPool>(options.threads);
  if (options.progress) options.progress("connectivity", 0);
  ConnectivityEncoding conn = encode_connectivity(anim.triangles, anim.num_vertices);
  MOCAST_ASSIGN_OR_RETURN(DecodedConnectivity decoded,
                          decode_connectivity(conn.bytes.data(), conn.bytes.size(), anim.num_vertices,
                                              uint32_t(anim.num_triangles())));
  p.connectivity = std::move(conn.bytes);
  p.new_to_old = std::move(conn.new_to_old);

  // Work in the coded numbering, with exactly the triangles the decoder will see.
  p.coded = anim;
  p.coded.triangles = std::move(decoded.triangles);
  const uint32_t n_all = anim.num_vertices;
  for (uint32_t f = 0; f < anim.num_frames; ++f) {
    const float* src = anim.frame(f);
    float* dst = p.coded.frame(f);
    for (uint32_t v = 0; v < n_all; ++v) std::copy(src + size_t(p.new_to_old[v]) * 3, src + size_t(p.new_to_old[v]) * 3 + 3, dst + size_t(v) * 3);
  }
  p.adjacency = build_vertex_adjacency(n_all, p.coded.triangles);
  if (options.store_vertex_order) p.vertex_order = write_vertex_order(p.new_to_old, p.coded.triangles, p.adjacency);
  // ||B - E(B)||^2, the KG error's denominator.
  for (uint32_t f = 0; f < anim.num_frames; ++f) {
    double centroid[3] = {0, 0, 0};
    for (uint32_t v = 0; v < n_all; ++v) for (int k = 0; k < 3; ++k) centroid[k] += anim.vertex(f, v)[k];
    for (double& c : centroid) c /= n_all;
    for (uint32_t v = 0; v < n_all; ++v) {
      for (int k = 0; k < 3; ++k) {
        const double d = anim.vertex(f, v)[k] - centroid[k];
        p.signal_energy += d * d;
      }
    }
  }
  return {};
}

void transform(const Prepared& p, const EncodeOptions& options, Transformed& t, EncodeReport& report) {
  t.connectivity = p.connectivity;
  t.vertex_order = p.vertex_order;
  t.signal_energy = p.signal_energy;
  t.pool = p.pool.get();
  t.adjacency = &p.adjacency;
  t.analysis.cluster_of_frame = p.analysis.cluster_of_frame;
  t.analysis.clusters = p.analysis.clusters;
  t.analysis.times = p.analysis.times;
  t.analysis.chosen_clusters = p.analysis.chosen_clusters;
  t.analysis.chosen_segments = p.analysis.chosen_segments;
  t.analysis.drastic_threshold = p.analysis.drastic_threshold;
  t.analysis.steady_threshold = p.analysis.steady_threshold;

  const uint32_t n_all = p.coded.num_vertices;
  t.maps.cluster_of_frame = t.analysis.cluster_of_frame;
  for (const Cluster& cluster : t.analysis.clusters) {
    t.maps.labels.push_back(cluster.segment_of_vertex);
    t.maps.group_of_segment.push_back(cluster.group_of_segment);
    for (const SegmentGroup& group : cluster.groups) {
      t.maps.group_classes.push_back(group.motion_class);
      t.maps.scale_codes.emplace_back();
    }
  }
  t.layout = make_stream_layout(n_all, t.maps);

  if (options.progress) options.progress("basis", 0);
  const Stopwatch basis_start;
  ThreadPool& pool = *p.pool;
  const SharedBases bases = build_shared_bases(p.adjacency, t.layout.segment_vertices(), pool);
  report.basis_s = basis_start.seconds();

  // Forward GFT of every frame of every segment, G = V^T X, stacked per group, then the
  // group's principal trajectories.
  for (const auto& frames : t.layout.cluster_frames) t.rank_weights.push_back(temporal_weights(uint32_t(frames.size())));
  t.groups.resize(t.layout.groups.size());
  pool.parallel_for(t.layout.groups.size(), 1, [&](size_t begin, size_t end, int) {
    for (size_t g = begin; g < end; ++g) {
      const CodedGroup& group = t.layout.groups[g];
      const auto& frames = t.layout.cluster_frames[group.cluster];
      GroupSignal& signal = t.groups[g];
      signal.spectrum.resize(group.num_vertices, 3 * Eigen::Index(frames.size()));
      uint32_t row = 0;
      for (uint32_t s : group.segments) {
        const CodedSegment& segment = t.layout.segments[s];
        Eigen::MatrixXd x(segment.vertices.size(), 3 * frames.size());
        for (uint32_t r = 0; r < frames.size(); ++r) {
          for (uint32_t i = 0; i < segment.vertices.size(); ++i) {
            const float* q = p.coded.vertex(frames[r], segment.vertices[i]);
            for (int k = 0; k < 3; ++k) x(i, 3 * r + k) = q[k];
          }
        }
        signal.segment_rows.push_back(row);
        signal.spectrum.middleRows(row, x.rows()).noalias() =
            bases.bases[bases.basis_of_segment[s]].vectors.cast<double>().transpose() * x;
        row += uint32_t(x.rows());
      }
      signal.energy = signal.spectrum.squaredNorm();
    }
  });
}

Quantised quantise(const Transformed& t, double step, bool error_only) {
  Quantised q;
  std::vector<QuantisedGroup> groups(t.groups.size());
  t.pool->parallel_for(groups.size(), 1, [&](size_t begin, size_t end, int) {
    for (size_t g = begin; g < end; ++g) {
      ensure_modes(t.groups[g], step);
      groups[g] = quantise_group(t.groups[g], t.rank_weights[t.layout.groups[g].cluster], step);
    }
  });
  q.maps = t.maps;
  double error = 0;
  for (size_t g = 0; g < groups.size(); ++g) {
    q.maps.scale_codes[g] = groups[g].codes;
    error += groups[g].error;
  }
  q.kg_error = t.signal_energy > 0 ? 100.0 * std::sqrt(error / t.signal_energy) : 0.0;
  if (error_only) return q;
  q.layout = make_stream_layout(t.layout.num_vertices, q.maps);
  q.blocks.resize(q.layout.blocks.size());
  q.top_plane.resize(q.layout.blocks.size());
  std::vector<std::vector<uint32_t>> ranks_of_level(size_t(kMaxSkipLevel) + 1);
  for (uint32_t b = 0; b < q.layout.blocks.size(); ++b) {
    const Block& block = q.layout.blocks[b];
    const QuantisedGroup& group = groups[block.group];
    std::vector<int32_t>& out = q.blocks[b];
    out.resize(size_t(block.size) * size_t(block.channels()));
    if (block.kind == BlockKind::kTemporal) {
      const std::vector<uint32_t> ranks = level_ranks(q.layout.frames_of_group(block.group), block.level);
      for (size_t i = 0; i < ranks.size(); ++i) {
        for (int a = 0; a < 3; ++a) out[3 * i + size_t(a)] = group.temporal(block.mode, 3 * ranks[i] + a);
      }
    } else {
      const uint32_t row = t.groups[block.group].segment_rows[q.layout.segments[block.segment].position_in_group];
      for (uint32_t i = 0; i < block.size; ++i) out[i] = group.spatial(row + i, block.mode);
    }
    const int channels = block.channels();
    for (uint32_t i = 0; i < block.size; ++i) {
      bool nonzero = false;
      for (int c = 0; c < channels; ++c) nonzero |= out[size_t(i) * size_t(channels) + size_t(c)] != 0;
      q.nonzero += nonzero;
    }
    q.top_plane[b] = int8_t(spiht_top_plane(out.data(), block.size, channels));
  }
  return q;
}

}  // namespace mocast
