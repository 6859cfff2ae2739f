#include "codec/encoder.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>

#include "codec/connectivity.h"
#include "codec/container.h"
#include "codec/decoder.h"
#include "codec/gft.h"
#include "codec/mesh_graph.h"
#include "codec/spiht.h"
#include "codec/stream_header.h"
#include "codec/stream_layout.h"
#include "codec/temporal.h"
#include "codec/vertex_order.h"
#include "common/bitio.h"
#include "common/metrics.h"

namespace mocast {
namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

// Everything that does not depend on the quantisation step: computed once, reused by the
// step search.
struct Transformed {
  Animation coded;                          // positions and triangles in the coded numbering
  std::vector<uint8_t> connectivity;
  std::vector<uint32_t> new_to_old;
  AnalysisResult analysis;
  StreamMaps maps;                          // without block planes
  StreamLayout layout;
  // Per segment: n x (3 * cluster frames) weighted temporal coefficients of the GFT spectrum.
  std::vector<Eigen::MatrixXd> coefficients;
  std::vector<std::vector<double>> rank_weights;  // per cluster: temporal_weights
  double signal_energy = 0;                  // ||B - E(B)||^2 for the KG error
};

Status transform(const Animation& anim, const EncodeOptions& options, Transformed& t, EncodeReport& report) {
  auto progress = [&](const char* stage, double f) { if (options.progress) options.progress(stage, f); };
  progress("connectivity", 0);
  ConnectivityEncoding conn = encode_connectivity(anim.triangles, anim.num_vertices);
  MOCAST_ASSIGN_OR_RETURN(DecodedConnectivity decoded,
                          decode_connectivity(conn.bytes.data(), conn.bytes.size(), anim.num_vertices,
                                              uint32_t(anim.num_triangles())));
  t.connectivity = std::move(conn.bytes);
  t.new_to_old = std::move(conn.new_to_old);

  // Work in the coded numbering, with exactly the triangles the decoder will see.
  t.coded = anim;
  t.coded.triangles = std::move(decoded.triangles);
  const uint32_t n_all = anim.num_vertices;
  for (uint32_t f = 0; f < anim.num_frames; ++f) {
    const float* src = anim.frame(f);
    float* dst = t.coded.frame(f);
    for (uint32_t v = 0; v < n_all; ++v) std::copy(src + size_t(t.new_to_old[v]) * 3, src + size_t(t.new_to_old[v]) * 3 + 3, dst + size_t(v) * 3);
  }

  progress("analysis", 0);
  const auto analysis_start = Clock::now();
  MOCAST_ASSIGN_OR_RETURN(t.analysis, analyze(t.coded, options.analysis));
  report.analysis_s = seconds_since(analysis_start);

  t.maps.cluster_of_frame = t.analysis.cluster_of_frame;
  for (const Cluster& cluster : t.analysis.clusters) {
    t.maps.labels.push_back(cluster.segment_of_vertex);
    for (const Segment& segment : cluster.segments) t.maps.classes.push_back(segment.motion_class);
  }
  t.layout = make_stream_layout(n_all, t.maps.cluster_of_frame, t.maps.labels, t.maps.classes);

  progress("basis", 0);
  const auto basis_start = Clock::now();
  const VertexAdjacency adjacency = build_vertex_adjacency(n_all, t.coded.triangles);
  const SharedBases bases = build_shared_bases(adjacency, t.layout.segment_vertices(), options.threads);
  report.basis_s = seconds_since(basis_start);

  // Forward GFT of every frame of every segment, G = V^T X, then the temporal transform over
  // the cluster's frames and the per-rank weights (codec/temporal.h).
  for (const auto& frames : t.layout.cluster_frames) t.rank_weights.push_back(temporal_weights(uint32_t(frames.size())));
  for (uint32_t s = 0; s < t.layout.segments.size(); ++s) {
    const CodedSegment& segment = t.layout.segments[s];
    const auto& frames = t.layout.cluster_frames[segment.cluster];
    Eigen::MatrixXd x(segment.vertices.size(), 3 * frames.size());
    for (uint32_t r = 0; r < frames.size(); ++r) {
      for (uint32_t i = 0; i < segment.vertices.size(); ++i) {
        const float* p = t.coded.vertex(frames[r], segment.vertices[i]);
        for (int k = 0; k < 3; ++k) x(i, 3 * r + k) = p[k];
      }
    }
    Eigen::MatrixXd g = bases.bases[bases.basis_of_segment[s]].vectors.cast<double>().transpose() * x;
    temporal_forward(g, uint32_t(frames.size()));
    const auto& weights = t.rank_weights[segment.cluster];
    for (uint32_t r = 0; r < frames.size(); ++r) g.middleCols(3 * r, 3) *= weights[r];
    t.coefficients.push_back(std::move(g));
  }
  // ||B - E(B)||^2, the KG error's denominator.
  for (uint32_t f = 0; f < anim.num_frames; ++f) {
    double centroid[3] = {0, 0, 0};
    for (uint32_t v = 0; v < n_all; ++v) for (int k = 0; k < 3; ++k) centroid[k] += anim.vertex(f, v)[k];
    for (double& c : centroid) c /= n_all;
    for (uint32_t v = 0; v < n_all; ++v) {
      for (int k = 0; k < 3; ++k) {
        const double d = anim.vertex(f, v)[k] - centroid[k];
        t.signal_energy += d * d;
      }
    }
  }
  return {};
}

struct Quantised {
  std::vector<std::vector<int32_t>> blocks;  // per block: n * 3
  std::vector<int8_t> top_plane;
  double kg_error = 0;   // of the complete stream, from the coefficient-domain error
  uint64_t nonzero = 0;
};

// Quantisation rounds magnitudes with this offset instead of 0.5: a dead zone a little wider
// than the step. Most coefficients are near zero, and turning the ones just above half a step
// into zeros saves more bits than the error it adds costs (at the same KG 0.5 %: cow -3 %,
// dance -4 % of the rate; 0.4 beat 0.35 and 0.25).
constexpr double kRoundingOffset = 0.4;

// Quantises every coefficient with `step`. The error of the complete stream is measured in
// the frame domain: the GFT is orthonormal, so undoing the weights and the temporal transform
// of the coefficient error gives the position error exactly, without decoding.
Quantised quantise(const Transformed& t, double step) {
  Quantised q;
  double error = 0;
  q.blocks.resize(t.layout.blocks.size());
  q.top_plane.resize(t.layout.blocks.size());
  uint32_t b = 0;
  for (uint32_t s = 0; s < t.layout.segments.size(); ++s) {
    const Eigen::MatrixXd& g = t.coefficients[s];
    const uint32_t n = uint32_t(g.rows());
    const uint32_t count = uint32_t(g.cols() / 3);
    const auto& weights = t.rank_weights[t.layout.segments[s].cluster];
    Eigen::MatrixXd residual(g.rows(), g.cols());
    for (uint32_t r = 0; r < count; ++r, ++b) {
      std::vector<int32_t>& out = q.blocks[b];
      out.resize(size_t(n) * 3);
      for (uint32_t i = 0; i < n; ++i) {
        bool nonzero = false;
        for (int k = 0; k < 3; ++k) {
          const double value = g(i, 3 * r + k) / step;
          const double rounded = std::clamp(std::copysign(std::floor(std::abs(value) + kRoundingOffset), value),
                                            -1073741823.0, 1073741823.0);
          out[size_t(i) * 3 + size_t(k)] = int32_t(rounded);
          nonzero |= rounded != 0;
          residual(i, 3 * r + k) = (value - rounded) * step / weights[r];
        }
        q.nonzero += nonzero;
      }
      q.top_plane[b] = int8_t(spiht_top_plane(out.data(), n, 3));
    }
    temporal_inverse(residual, count);
    error += residual.squaredNorm();
  }
  q.kg_error = t.signal_energy > 0 ? 100.0 * std::sqrt(error / t.signal_energy) : 0.0;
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
  e.units = stream_units(q.top_plane);
  // Per block and plane: how many coefficients become significant there.
  std::vector<std::map<int, uint32_t>> newly(q.blocks.size());
  for (uint32_t b = 0; b < q.blocks.size(); ++b) {
    const auto& c = q.blocks[b];
    for (size_t i = 0; i < c.size(); i += 3) {
      const int32_t m = std::max({std::abs(c[i]), std::abs(c[i + 1]), std::abs(c[i + 2])});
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
      encoders_.emplace_back(q.blocks[b].data(), uint32_t(q.blocks[b].size() / 3), 3);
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

  StreamMaps maps = t.maps;
  maps.block_top_plane = q.top_plane;

  std::vector<std::pair<uint32_t, std::vector<uint8_t>>> sections;
  sections.emplace_back(kSectionMeta, write_meta(header));
  sections.emplace_back(kSectionConnectivity, t.connectivity);
  sections.emplace_back(kSectionMaps, write_maps(maps));
  if (options.store_vertex_order) sections.emplace_back(kSectionVertexOrder, write_vertex_order(t.new_to_old));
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
  coded.cuts = chunk_cuts(coded.q, t.layout, coded.e, options);
  coded.chunks = encode_chunks(coded.q, t.layout, coded.e, coded.cuts);
  EncodeReport unused;
  coded.draft = assemble(anim, options, t, coded.q, coded.chunks, step, {}, unused);
  return coded;
}

// The quantisation step: given, from a target KG error (the complete stream's error grows with
// the step: bisection in log space) or a target rate (the size falls as the step grows), or
// the default fraction of the bounding-box diagonal.
double choose_step(const Transformed& t, const EncodeOptions& options, double diagonal, const Animation& anim) {
  if (options.step > 0) return options.step;
  if (options.target_kg > 0) {
    double lo = diagonal * 1e-7, hi = diagonal * 0.5;
    for (int i = 0; i < 40 && hi / lo > 1.01; ++i) {
      const double mid = std::sqrt(lo * hi);
      (quantise(t, mid).kg_error <= options.target_kg ? lo : hi) = mid;
    }
    return lo;
  }
  if (options.target_bpvf > 0) {
    const double budget_bits = options.target_bpvf * double(anim.num_vertices) * anim.num_frames;
    double lo = diagonal * 1e-7, hi = diagonal * 0.5;
    for (int i = 0; i < 24 && hi / lo > 1.02; ++i) {
      const double mid = std::sqrt(lo * hi);
      (double(code_at(anim, t, options, mid).bits()) > budget_bits ? lo : hi) = mid;
    }
    return hi;
  }
  return options.step_fraction * diagonal;
}

}  // namespace

StatusOr<std::vector<uint8_t>> encode_animation(const Animation& anim, const EncodeOptions& options,
                                                EncodeReport* report_out) {
  const auto start = Clock::now();
  EncodeReport report;
  MOCAST_RETURN_IF_ERROR(validate_status(anim));
  if (options.target_kg > 0 && options.target_bpvf > 0) {
    return make_error(ErrorCode::kUsage, "give at most one of target KG and target bpvf");
  }
  if (!(options.base_fraction > 0 && options.base_fraction <= 1) || !(options.chunk_fraction > 0 && options.chunk_fraction <= 1)) {
    return make_error(ErrorCode::kUsage, "base and chunk fractions must be in (0, 1]");
  }
  const double diagonal = std::max(bounding_box(anim).diagonal(), 1e-12);
  // The number of temporal clusters, when automatic, is chosen by rate: the analysis proposes
  // one (codec/analysis.h, choose_clusters), and one cluster (the whole sequence in time order,
  // which the temporal transform likes best) is tried beside it; the smaller stream at the same
  // quality wins.
  Transformed t;
  double step = 0;
  Coded coded;
  std::vector<int> candidates = {options.analysis.clusters};
  for (size_t c = 0; c < candidates.size(); ++c) {
    EncodeOptions candidate_options = options;
    candidate_options.analysis.clusters = candidates[c];
    Transformed candidate;
    EncodeReport candidate_report;
    MOCAST_RETURN_IF_ERROR(transform(anim, candidate_options, candidate, candidate_report));
    if (options.progress) options.progress("coding", 0);
    const auto coding_start = Clock::now();
    const double candidate_step = choose_step(candidate, options, diagonal, anim);
    Coded candidate_coded = code_at(anim, candidate, options, candidate_step);
    candidate_report.coding_s = seconds_since(coding_start);
    if (c == 0 || candidate_coded.bits() < coded.bits()) {
      report = candidate_report;
      t = std::move(candidate);
      step = candidate_step;
      coded = std::move(candidate_coded);
    }
    if (options.analysis.clusters == 0 && c == 0 && t.analysis.chosen_clusters != 1) candidates.push_back(1);
  }
  const Quantised& q = coded.q;
  const EmbeddedStream& e = coded.e;
  const std::vector<size_t>& cuts = coded.cuts;

  const auto rd_start = Clock::now();
  MOCAST_ASSIGN_OR_RETURN(std::vector<RdEntry> rd, measure_rd(options.store_vertex_order ? anim : t.coded, coded.draft.file, e, cuts, q.nonzero, options));
  Assembled final_file = assemble(anim, options, t, q, coded.chunks, step, rd, report);
  report.rd_s = seconds_since(rd_start);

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
  report.total_s = seconds_since(start);
  if (report_out) *report_out = report;
  return std::move(final_file.file);
}

}  // namespace mocast
