#include "codec/encoder.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <limits>
#include <optional>

#include "codec/connectivity.h"
#include "codec/container.h"
#include "codec/decoder.h"
#include "codec/gft.h"
#include "codec/mesh_graph.h"
#include "codec/spiht.h"
#include "codec/stream_header.h"
#include "codec/stream_layout.h"
#include "codec/temporal.h"
#include "codec/trajectory_basis.h"
#include "codec/vertex_order.h"
#include "common/bitio.h"
#include "common/metrics.h"
#include "common/thread_pool.h"
#include "common/timer.h"

namespace mocast {
namespace {

// One group's signal (codec/stream_layout.h, the trajectory model): the GFT spectra of its
// segments stacked (rows in segment order, then vertex order; column 3r + a) and their
// principal trajectories.
struct GroupSignal {
  Eigen::MatrixXd spectrum;
  double energy = 0;                    // ||spectrum||^2
  // Computed by quantise() down to the floor its step needs (kModeFloor), again with a lower
  // floor when a finer step needs more: each group by the one thread quantising it.
  mutable PrincipalTrajectories modes;
  mutable bool has_modes = false;
  mutable Eigen::MatrixXd gram;  // kept for those recomputations
  std::vector<uint32_t> segment_rows;   // first row of each of the group's segments
};

// Everything that does not depend on the quantisation step: computed once per (K, S)
// candidate, reused by the step search.
struct Transformed {
  // Positions and triangles in the coded numbering. Shared by all candidates while they are
  // compared (the step search does not read it), then moved into the winner.
  Animation coded;
  std::vector<uint8_t> connectivity;
  std::vector<uint8_t> vertex_order;  // the VORD section (empty when not stored)
  AnalysisResult analysis;                  // without the motion features (shared as well)
  LayoutMaps maps;                          // without mode scales
  StreamLayout layout;                      // clusters, segments and groups; no modes yet
  std::vector<GroupSignal> groups;
  std::vector<std::vector<double>> rank_weights;  // per cluster: temporal_weights
  double signal_energy = 0;                  // ||B - E(B)||^2 for the KG error
  ThreadPool* pool = nullptr;                // the encoder's
};

// What neither the step nor the segmentation changes, computed once for every candidate:
// the connectivity coding, the animation in the coded numbering and its adjacency, the KG
// denominator, and (in `analysis`) the motion features and the current frame clustering.
struct Prepared {
  Animation coded;
  std::vector<uint8_t> connectivity;
  std::vector<uint32_t> new_to_old;
  std::vector<uint8_t> vertex_order;
  VertexAdjacency adjacency;
  double signal_energy = 0;
  AnalysisResult analysis;
  std::unique_ptr<ThreadPool> pool;  // the encoder's threads, for every stage
};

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
  if (options.store_vertex_order) p.vertex_order = write_vertex_order(p.new_to_old, p.coded.triangles);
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

// The candidate of p.analysis as segmented now: stream layout, GFT bases, coefficients.
void transform(const Prepared& p, const EncodeOptions& options, Transformed& t, EncodeReport& report) {
  t.connectivity = p.connectivity;
  t.vertex_order = p.vertex_order;
  t.signal_energy = p.signal_energy;
  t.pool = p.pool.get();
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

struct Quantised {
  LayoutMaps maps;                            // with the mode scales of this step
  StreamLayout layout;                        // its blocks
  std::vector<std::vector<int32_t>> blocks;  // per block: size * channels
  std::vector<int8_t> top_plane;
  double kg_error = 0;   // of the complete stream, from the coefficient-domain error
  uint64_t nonzero = 0;  // non-zero coefficients (vectors of a block's channels)
};

// Quantisation rounds magnitudes with this offset instead of 0.5: a dead zone a little wider
// than the step. Most coefficients are near zero, and turning the ones just above half a step
// into zeros saves more bits than the error it adds costs.
constexpr double kRoundingOffset = 0.4;

int32_t quantise_value(double value) {
  const double rounded = std::copysign(std::floor(std::abs(value) + kRoundingOffset), value);
  return int32_t(std::clamp(rounded, -1073741823.0, 1073741823.0));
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

// Quantises every group with `step` and lays out the blocks of the modes kept. The error of
// the complete stream is measured on the spectra: the GFT is orthonormal, so it is the
// position error.
// With error_only, only kg_error is filled in (what the KG step search reads).
Quantised quantise(const Transformed& t, double step, bool error_only = false) {
  Quantised q;
  std::vector<QuantisedGroup> groups(t.groups.size());
  t.pool->parallel_for(groups.size(), 1, [&](size_t begin, size_t end, int) {
    for (size_t g = begin; g < end; ++g) {
      const GroupSignal& signal = t.groups[g];
      if (!signal.has_modes || signal.modes.covered > kModeFloor * step) {
        // Half the floor this step needs: the step search's next tries are rarely finer than that.
        signal.modes = principal_trajectories(signal.spectrum, kMaxModes, 1e-7, 0.5 * kModeFloor * step, &signal.gram);
        signal.has_modes = true;
      }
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

// The units of the embedded stream in order, and how many coefficients are significant after
// each (the chunk cuts follow those counts).
struct EmbeddedStream {
  std::vector<Unit> units;
  std::vector<uint64_t> significant_after;
};

EmbeddedStream plan_units(const Quantised& q) {
  EmbeddedStream e;
  e.units = stream_units(q.layout, q.top_plane);
  // Per block and plane: how many coefficients become significant there.
  std::vector<std::map<int, uint32_t>> newly(q.blocks.size());
  for (uint32_t b = 0; b < q.blocks.size(); ++b) {
    const auto& c = q.blocks[b];
    const size_t channels = size_t(q.layout.blocks[b].channels());
    for (size_t i = 0; i < c.size(); i += channels) {
      int32_t m = 0;
      for (size_t k = 0; k < channels; ++k) m = std::max(m, std::abs(c[i + k]));
      if (m > 0) ++newly[b][int(std::bit_width(uint32_t(m))) - 1];
    }
  }
  uint64_t significant = 0;
  for (const Unit& unit : e.units) {
    const auto it = newly[unit.block].find(unit.plane);
    if (it != newly[unit.block].end()) significant += it->second;
    e.significant_after.push_back(significant);
  }
  return e;
}

// The SPIHT coder state of every block and the context model of every lane, carried from one
// chunk to the next exactly as the decoder carries its own.
class LaneCoder {
 public:
  LaneCoder(const Quantised& q, const StreamLayout& layout) : models_(kLaneCount, ContextProbabilities(kSpihtContextCount, RangeEncoder::kProbInit)) {
    encoders_.reserve(q.blocks.size());
    for (uint32_t b = 0; b < q.blocks.size(); ++b) {
      const int channels = layout.blocks[b].channels();
      encoders_.emplace_back(q.blocks[b].data(), uint32_t(q.blocks[b].size()) / uint32_t(channels), channels);
      lane_of_block_.push_back(lane_of_block(layout, layout.blocks[b]));
      reference_.push_back(reference_block(layout, b));
    }
  }

  // Range-codes units [begin, end) lane by lane; each lane is flushed on its own. With
  // `unit_bytes`, also records the coder's size growth per unit (an estimate of its cost).
  std::vector<std::vector<uint8_t>> code(const std::vector<Unit>& units, size_t begin, size_t end,
                                         std::vector<double>* unit_bytes = nullptr) {
    std::vector<std::vector<uint8_t>> lanes(kLaneCount);
    for (uint32_t lane = 0; lane < kLaneCount; ++lane) {
      RangeEncoder rc(std::move(models_[lane]));
      bool any = false;
      for (size_t u = begin; u < end; ++u) {
        if (lane_of_block_[units[u].block] != lane) continue;
        const size_t before = rc.size_estimate();
        const int64_t reference = reference_[units[u].block];
        encoders_[units[u].block].encode_plane(units[u].plane, rc, reference >= 0 ? &encoders_[size_t(reference)] : nullptr);
        if (unit_bytes) (*unit_bytes)[u] = double(rc.size_estimate() - before);
        any = true;
      }
      if (any) lanes[lane] = rc.finish();
      models_[lane] = rc.take_probabilities();
    }
    return lanes;
  }

 private:
  std::vector<SpihtEncoder> encoders_;
  std::vector<uint32_t> lane_of_block_;
  std::vector<int64_t> reference_;  // reference_block of each block
  std::vector<ContextProbabilities> models_;
};

// Unit index at which each chunk ends (exclusive). Cuts by size need each unit's cost, which
// only coding tells: one trial coding of the whole stream as a single chunk measures it.
std::vector<size_t> chunk_cuts(const Quantised& q, const StreamLayout& layout, const EmbeddedStream& e,
                               const EncodeOptions& options) {
  std::vector<size_t> cuts;
  const size_t count = e.units.size();
  if (count == 0) return {0};
  std::vector<double> unit_bytes;
  if (options.chunk_bytes > 0) {
    unit_bytes.resize(count);
    LaneCoder(q, layout).code(e.units, 0, count, &unit_bytes);
  }
  auto unit_reaching = [&](size_t from, double fraction) {
    const double goal = fraction * double(q.nonzero);
    size_t u = from;
    while (u < count && double(e.significant_after[u]) < goal) ++u;
    return std::min(count, u + 1);
  };
  size_t end = unit_reaching(0, options.base_fraction);
  cuts.push_back(end);
  double fraction = options.base_fraction;
  while (end < count) {
    size_t next;
    if (options.chunk_bytes > 0) {
      next = end;
      double bytes = 0;
      while (next < count && (bytes += unit_bytes[next]) < double(options.chunk_bytes)) ++next;
      next = std::min(count, next + 1);
    } else {
      fraction += options.chunk_fraction;
      next = fraction >= 1.0 - 1e-9 ? count : unit_reaching(end, fraction);
    }
    // Once every coefficient is significant the rest is refinement: one last chunk.
    if (options.chunk_bytes == 0 && e.significant_after[next - 1] >= q.nonzero) next = count;
    cuts.push_back(next);
    end = next;
  }
  return cuts;
}

// The CHNK payloads: each chunk's units coded lane by lane.
std::vector<std::vector<uint8_t>> encode_chunks(const Quantised& q, const StreamLayout& layout, const EmbeddedStream& e,
                                                const std::vector<size_t>& cuts) {
  LaneCoder coder(q, layout);
  std::vector<std::vector<uint8_t>> chunks;
  size_t begin = 0;
  for (size_t end : cuts) {
    ChunkHeader header;
    header.first_unit = begin;
    header.unit_count = end - begin;
    chunks.push_back(write_chunk(header, coder.code(e.units, begin, end)));
    begin = end;
  }
  return chunks;
}

struct Assembled {
  std::vector<uint8_t> file;
  uint64_t base_bytes = 0;
};

Assembled assemble(const Animation& anim, const EncodeOptions& options, const Transformed& t, const Quantised& q,
                   const std::vector<std::vector<uint8_t>>& chunks, double step, const std::vector<RdEntry>& rd,
                   EncodeReport& report) {
  StreamHeader header;
  header.name = anim.name;
  header.frame_rate = anim.frame_rate;
  header.num_vertices = anim.num_vertices;
  header.num_frames = anim.num_frames;
  header.num_triangles = uint32_t(anim.num_triangles());
  header.step = step;
  header.chunk_count = uint32_t(chunks.size());
  header.has_vertex_order = options.store_vertex_order;
  header.alpha = float(options.analysis.alpha);
  header.clusters = uint32_t(t.layout.cluster_frames.size());
  header.signal_energy = t.signal_energy;
  const BoundingBox box = bounding_box(anim);
  for (int a = 0; a < 3; ++a) {
    header.box_min[size_t(a)] = float(box.min[size_t(a)]);
    header.box_max[size_t(a)] = float(box.max[size_t(a)]);
  }

  StreamMaps maps;
  static_cast<LayoutMaps&>(maps) = q.maps;
  maps.block_top_plane = q.top_plane;

  std::vector<std::pair<uint32_t, std::vector<uint8_t>>> sections;
  sections.emplace_back(kSectionMeta, write_meta(header));
  sections.emplace_back(kSectionConnectivity, t.connectivity);
  sections.emplace_back(kSectionMaps, write_maps(maps));
  if (options.store_vertex_order) sections.emplace_back(kSectionVertexOrder, t.vertex_order);
  std::vector<RdEntry> table = rd;
  table.resize(chunks.size());
  sections.emplace_back(kSectionRdTable, write_rd_table(table));
  for (const auto& chunk : chunks) sections.emplace_back(kSectionChunk, chunk);
  report.connectivity_bytes = t.connectivity.size();
  report.maps_bytes = sections[2].second.size();
  report.vertex_order_bytes = options.store_vertex_order ? sections[3].second.size() : 0;
  Assembled a;
  a.file = write_container(sections);
  auto index = read_container_index(a.file.data(), a.file.size());
  a.base_bytes = index.ok() ? index->base_end : 0;
  return a;
}

// Decodes the file chunk by chunk and measures what a receiver has after each chunk.
StatusOr<std::vector<RdEntry>> measure_rd(const Animation& reference, const std::vector<uint8_t>& file,
                                          const EmbeddedStream& e, const std::vector<size_t>& cuts,
                                          uint64_t nonzero, const EncodeOptions& options) {
  ProgressiveDecoder decoder;
  DecoderOptions decoder_options;
  decoder_options.threads = options.threads;
  MOCAST_RETURN_IF_ERROR(decoder.open(file.data(), file.size(), decoder_options));
  const ContainerIndex& index = decoder.index();
  std::vector<RdEntry> table;
  Animation decoded;
  for (size_t c = 0; c < cuts.size(); ++c) {
    if (c > 0) {
      const SectionEntry& s = index.sections[index.chunk_sections[c]];
      MOCAST_RETURN_IF_ERROR(decoder.add_chunk(file.data() + s.offset, size_t(s.length)));
    }
    decoder.reconstruct(decoded);
    RdEntry entry;
    entry.end_byte = index.sections[index.chunk_sections[c]].offset + index.sections[index.chunk_sections[c]].length;
    entry.significant_fraction = nonzero ? float(double(e.significant_after[cuts[c] - 1]) / double(nonzero)) : 1.0f;
    entry.kg_error = float(kg_error(reference, decoded));
    table.push_back(entry);
    if (options.progress) options.progress("rate-distortion", double(c + 1) / double(cuts.size()));
  }
  return table;
}

// One encoding at a step: the quantised blocks, the embedded stream, its chunk cuts and the file
// laid out with an empty rate-distortion table (the table's values do not change the size).
struct Coded {
  Quantised q;
  EmbeddedStream e;
  std::vector<size_t> cuts;
  std::vector<std::vector<uint8_t>> chunks;
  Assembled draft;
  uint64_t bits() const { return 8 * uint64_t(draft.file.size()); }
};

Coded code_at(const Animation& anim, const Transformed& t, const EncodeOptions& options, double step) {
  Coded coded;
  coded.q = quantise(t, step);
  coded.e = plan_units(coded.q);
  coded.cuts = chunk_cuts(coded.q, coded.q.layout, coded.e, options);
  coded.chunks = encode_chunks(coded.q, coded.q.layout, coded.e, coded.cuts);
  EncodeReport unused;
  coded.draft = assemble(anim, options, t, coded.q, coded.chunks, step, {}, unused);
  return coded;
}

// The quantisation step: given, from a target KG error (the complete stream's error grows with
// the step: bisection in log space) or a target rate (the size falls as the step grows), or
// the default fraction of the bounding-box diagonal. `near_step` (0: none) is the step another
// candidate segmentation needed for the same target: the GFT is orthonormal, so the error of a
// step depends little on the segmentation (another S needs a step within 3 % on cow; another K
// up to 25 % off) and the search starts from a narrow bracket around it, widened until it
// holds the answer, instead of the whole range. Both searches stop at the
// same bracket ratio, so the steps they find differ by at most that ratio from the exact one.
double choose_step(const Transformed& t, const EncodeOptions& options, double diagonal, const Animation& anim,
                   double near_step = 0) {
  if (options.step > 0) return options.step;
  if (options.target_kg <= 0 && options.target_bpvf <= 0) return options.step_fraction * diagonal;
  const double budget_bits = options.target_bpvf * double(anim.num_vertices) * anim.num_frames;
  // True when the step is fine enough for the target: within the KG error, or over the budget
  // (then the answer is coarser). Both hold for every step below a threshold and for none
  // above it, so the steps tried so far bound it: a step at or below one found fine is fine,
  // at or above one found too coarse is not, without quantising again. The searches below are
  // the same bisections as without that memory and find the same step; it only lets a first
  // bracket (below) spare them the tries far from the answer, which are the expensive ones
  // (a fine step keeps hundreds of modes of every group).
  double known_fine = 0, known_coarse = std::numeric_limits<double>::infinity();
  auto fine_enough = [&](double step) {
    if (step <= known_fine) return true;
    if (step >= known_coarse) return false;
    const bool fine = options.target_kg > 0 ? quantise(t, step, true).kg_error <= options.target_kg
                                            : double(code_at(anim, t, options, step).bits()) > budget_bits;
    (fine ? known_fine : known_coarse) = step;
    return fine;
  };
  const double floor_step = diagonal * 1e-7, ceiling_step = diagonal * 0.5;
  double lo = floor_step, hi = ceiling_step;
  if (near_step == 0) {
    // First bracket, within a factor of 2, from the default step (about the error of KG 0.5 %
    // on the bench sequences), coarse steps first: they keep the fewest modes.
    double probe = std::clamp(options.step_fraction * diagonal * 4, floor_step, ceiling_step);
    if (fine_enough(probe)) {
      while (probe < ceiling_step && fine_enough(probe)) probe = std::min(ceiling_step, probe * 2);
    } else {
      while (probe > floor_step && !fine_enough(probe)) probe = std::max(floor_step, probe / 2);
    }
  }
  if (near_step > 0) {
    constexpr double kBracket = 1.03;
    lo = std::max(floor_step, near_step / kBracket);
    hi = std::min(ceiling_step, near_step * kBracket);
    while (lo > floor_step && !fine_enough(lo)) {
      hi = lo;
      lo = std::max(floor_step, lo / (kBracket * kBracket));
    }
    while (hi < ceiling_step && fine_enough(hi)) {
      lo = hi;
      hi = std::min(ceiling_step, hi * kBracket * kBracket);
    }
  }
  if (options.target_kg > 0) {
    for (int i = 0; i < 40 && hi / lo > 1.01; ++i) {
      const double mid = std::sqrt(lo * hi);
      (fine_enough(mid) ? lo : hi) = mid;
    }
    return lo;
  }
  for (int i = 0; i < 24 && hi / lo > 1.02; ++i) {
    const double mid = std::sqrt(lo * hi);
    (fine_enough(mid) ? lo : hi) = mid;
  }
  return hi;
}

}  // namespace

StatusOr<std::vector<uint8_t>> encode_animation(const Animation& anim, const EncodeOptions& options,
                                                EncodeReport* report_out) {
  const Stopwatch start;
  EncodeReport report;
  MOCAST_RETURN_IF_ERROR(validate_status(anim));
  if (options.target_kg > 0 && options.target_bpvf > 0) {
    return make_error(ErrorCode::kUsage, "give at most one of target KG and target bpvf");
  }
  if (!(options.base_fraction > 0 && options.base_fraction <= 1) || !(options.chunk_fraction > 0 && options.chunk_fraction <= 1)) {
    return make_error(ErrorCode::kUsage, "base and chunk fractions must be in (0, 1]");
  }
  if (options.analysis.max_segment_size == 0 || options.analysis.max_segment_size > kMaxSegmentVertices) {
    return make_error(ErrorCode::kUsage, "the segment size bound must be 1.." + std::to_string(kMaxSegmentVertices) +
                                             " (the largest GFT basis a decoder builds)");
  }
  const double diagonal = std::max(bounding_box(anim).diagonal(), 1e-12);

  Prepared prepared;
  MOCAST_RETURN_IF_ERROR(prepare(anim, options, prepared));
  if (options.progress) options.progress("analysis", 0);
  const Stopwatch analysis_start;
  AnalysisOptions analysis_options = options.analysis;
  // Automatic K is one cluster: with per-group temporal bases, splitting the frames splits the
  // trajectories each basis sees and repeats the bases (cow at KG 0.5 %: the analysis'
  // proposal K = 2 codes 51 % larger), so the frame clustering is used only when asked for.
  if (analysis_options.clusters == 0) analysis_options.clusters = 1;
  MOCAST_ASSIGN_OR_RETURN(prepared.analysis, analyze_temporal(prepared.coded, analysis_options));
  const double analysis_s = analysis_start.seconds();

  // Automatic S is chosen by rate-distortion: candidates are coded at equal quality and the
  // best wins (`better`): the rule's S (choose_segments), then the other values of
  // segment_candidates. Features, connectivity and the frame clustering are computed once;
  // each candidate reruns only the segmentation, the bases, the transform and a step search
  // that starts next to the best step so far (choose_step).
  struct Candidate {
    Transformed t;
    double step = 0;
    Coded coded;
    EncodeReport report;  // stage times
  };
  // Equal quality. With a target KG every candidate's step meets it (the bisections stop
  // within 1 % in step), so the smaller file wins; with a target rate every candidate is
  // within the budget, so the lower KG wins. With a given or the default step all candidates
  // are quantised with that one step; the GFT is orthonormal, so their errors are then nearly
  // equal, and the smaller file wins. A
  // Lagrangian would need a rate-distortion slope to weigh that spread against bytes; a user
  // who fixes the step has fixed the distortion and asks for the smallest file at it.
  // Ties keep the earlier candidate.
  const bool step_search = options.step <= 0 && (options.target_kg > 0 || options.target_bpvf > 0);
  auto better = [&](const Coded& a, const Coded& b) {
    if (step_search && options.target_bpvf > 0) return a.q.kg_error < b.q.kg_error;
    return a.bits() < b.bits();
  };
  std::optional<Candidate> best;
  auto try_candidate = [&]() -> Status {
    const Stopwatch candidate_start;
    MOCAST_RETURN_IF_ERROR(segment_clusters(prepared.coded, analysis_options, prepared.analysis));
    Candidate candidate;
    candidate.report.analysis_s = candidate_start.seconds();
    transform(prepared, options, candidate.t, candidate.report);
    if (options.progress) options.progress("coding", 0);
    const Stopwatch coding_start;
    candidate.step = choose_step(candidate.t, options, diagonal, anim, best ? best->step : 0);
    candidate.coded = code_at(anim, candidate.t, options, candidate.step);
    candidate.report.coding_s = coding_start.seconds();
    EncodeReport::Candidate tried;
    tried.clusters = uint32_t(candidate.t.layout.cluster_frames.size());
    tried.kmeans_segments = uint32_t(prepared.analysis.chosen_segments);
    tried.segments = uint32_t(candidate.t.layout.segments.size());
    tried.step = candidate.step;
    tried.draft_bytes = candidate.coded.draft.file.size();
    tried.kg_error = candidate.coded.q.kg_error;
    tried.seconds = candidate_start.seconds();
    report.candidates.push_back(tried);
    if (!best || better(candidate.coded, best->coded)) {
      best = std::move(candidate);
      report.chosen_candidate = uint32_t(report.candidates.size() - 1);
    }
    return {};
  };

  analysis_options.segments = options.analysis.segments > 0 ? options.analysis.segments
                                                            : choose_segments(anim.num_vertices);
  MOCAST_RETURN_IF_ERROR(try_candidate());
  if (options.analysis.segments == 0) {
    const int rule_segments = analysis_options.segments;
    for (int segments : segment_candidates(anim.num_vertices)) {
      if (segments == rule_segments) continue;
      analysis_options.segments = segments;
      MOCAST_RETURN_IF_ERROR(try_candidate());
    }
  }
  // The size is not monotone in the step at this scale (a mode crossing the floor or the
  // pruning slope moves it by a few tenths of a percent either way: samba's stream grows by
  // 0.25 % from step 0.02775 to 0.02783), so two finer steps within the bisection's bracket,
  // both within the target, are coded too and the smallest file kept.
  if (step_search && options.target_kg > 0) {
    const double searched = best->step;
    for (const double finer : {1.0033, 1.0066}) {
      const double step = searched / finer;
      Coded other = code_at(anim, best->t, options, step);
      if (other.q.kg_error <= options.target_kg && other.bits() < best->coded.bits()) {
        best->coded = std::move(other);
        best->step = step;
      }
    }
  }
  report.analysis_s = analysis_s + best->report.analysis_s;
  report.basis_s = best->report.basis_s;
  report.coding_s = best->report.coding_s;
  report.search_s = analysis_start.seconds();
  Transformed t = std::move(best->t);
  t.coded = std::move(prepared.coded);
  t.analysis.features = std::move(prepared.analysis.features);
  double step = best->step;
  Coded coded = std::move(best->coded);
  report.kmeans_segments = report.candidates[report.chosen_candidate].kmeans_segments;
  const Quantised& q = coded.q;
  const EmbeddedStream& e = coded.e;
  const std::vector<size_t>& cuts = coded.cuts;

  const Stopwatch rd_start;
  const Animation& reference = options.store_vertex_order ? anim : t.coded;
  MOCAST_ASSIGN_OR_RETURN(std::vector<RdEntry> rd, measure_rd(reference, coded.draft.file, e, cuts, q.nonzero, options));
  // The step search works with quantise()'s error, which the decoder's single-precision
  // synthesis can exceed in the fourth digit: a target KG is a promise about the decoded
  // stream, so step down until the decode keeps it (rarely more than once).
  for (int retry = 0; retry < 8 && options.target_kg > 0 && rd.back().kg_error > options.target_kg; ++retry) {
    step *= 0.998 * options.target_kg / rd.back().kg_error;
    coded = code_at(anim, t, options, step);
    MOCAST_ASSIGN_OR_RETURN(rd, measure_rd(reference, coded.draft.file, e, cuts, q.nonzero, options));
  }
  Assembled final_file = assemble(anim, options, t, q, coded.chunks, step, rd, report);
  report.rd_s = rd_start.seconds();

  report.bytes = final_file.file.size();
  report.bpvf = bits_per_vertex_frame(report.bytes, anim.num_vertices, anim.num_frames);
  report.kg_error = rd.back().kg_error;
  report.step = step;
  report.clusters = uint32_t(t.layout.cluster_frames.size());
  report.segments = uint32_t(t.layout.segments.size());
  report.chunks = uint32_t(cuts.size());
  report.base_bytes = final_file.base_bytes;
  report.connectivity_bits_per_triangle =
      anim.num_triangles() ? 8.0 * double(report.connectivity_bytes) / double(anim.num_triangles()) : 0;
  report.total_s = start.seconds();
  if (report_out) *report_out = report;
  return std::move(final_file.file);
}

}  // namespace mocast
