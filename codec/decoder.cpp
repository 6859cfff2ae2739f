#include "codec/decoder.h"

#include <algorithm>
#include <cmath>

#include "codec/connectivity.h"
#include "codec/mesh_graph.h"
#include "codec/temporal.h"
#include "codec/vertex_order.h"
#include "common/bytes.h"
#include "common/fresh_memory.h"
#include "common/thread_pool.h"
#include "common/timer.h"

namespace mocast {
namespace {

const uint8_t* section_data(const uint8_t* file, const SectionEntry& e) { return file + e.offset; }

}  // namespace

struct ProgressiveDecoder::State {
  DecoderOptions options;
  // The threads of the basis rebuild and reconstruct(): options.pool, or one started by open()
  // and kept for the decoder's life. Declared first so that it outlives basis_build's job.
  std::unique_ptr<ThreadPool> own_pool;
  ThreadPool* pool = nullptr;
  ContainerIndex index;
  StreamHeader header;
  StreamLayout layout;
  std::vector<Unit> units;
  std::vector<RdEntry> rd_table;
  std::vector<uint32_t> coded_triangles;  // coded numbering
  std::vector<uint32_t> output_triangles;
  std::vector<uint32_t> new_to_old;       // empty when the order is not restored
  VertexAdjacency adjacency;  // coded numbering; read by basis_build
  // Builds the bases while the chunks are decoded; finished by the first reconstruct().
  std::unique_ptr<SharedBasesBuild> basis_build;
  SharedBases bases;
  // The state of every block, in one zero-filled buffer: the blocks of a stream are thousands,
  // and one mapping with huge pages is touched with a few page faults instead of one per 4 KiB.
  ZeroedBuffer block_memory;
  std::vector<SpihtDecoder> blocks;  // in block_memory, so declared after it
  std::vector<uint32_t> lane_of_block;
  std::vector<int64_t> reference_of_block;  // reference_block()
  std::vector<ContextProbabilities> lane_models;  // per lane: carried from chunk to chunk
  std::vector<std::vector<double>> rank_weights;  // per cluster: temporal_weights
  // Per group: its decoded temporal factor, k x 3F (row j: mode j's trajectory divided by its
  // scale), rebuilt when a temporal block of the group changed.
  std::vector<Eigen::MatrixXf> directions;
  std::vector<bool> group_dirty;
  std::vector<bool> segment_dirty;
  // F * N * 3 in the output vertex numbering; allocated by the first reconstruct().
  std::vector<float> positions;
  // Working memory of reconstruct_segment(), one per reconstruction thread, sized for the
  // largest segment and kept: allocated per segment it would be faulted in again every time.
  struct SynthesisScratch {
    std::vector<float> synthesis;       // n x 3F, column-major
    std::vector<float> factor;          // n x k, column-major: the spatial factor
    std::vector<float> spectrum;        // n x k, column-major: its GFT spectrum
    std::vector<int32_t> coefficients;  // one block
  };
  std::vector<SynthesisScratch> scratch;
  uint64_t next_unit = 0;
  uint32_t chunks_received = 0;
  bool ended = false;
  DecoderTimes times;

  Status decode_chunk_payload(const uint8_t* payload, size_t size, bool truncated);
  uint32_t spatial_block(uint32_t segment, uint32_t mode) const {
    const CodedSegment& s = layout.segments[segment];
    return layout.groups[s.group].spatial_block(mode, s.position_in_group);
  }
  // The temporal factor of group g from the temporal blocks `take` accepts.
  template <class Take>
  Eigen::MatrixXf synthesise_directions(uint32_t g, Take take) const;
  // Synthesises the segment's frames of ranks [rank_begin, rank_end) in its cluster and writes
  // rank r's frame at frame_out(r) (num_vertices * 3 floats, output numbering).
  template <class FrameOut>
  void reconstruct_segment(uint32_t segment, SynthesisScratch& scratch, uint32_t rank_begin, uint32_t rank_end,
                           FrameOut frame_out);
  void finish_bases();
  // The temporal factors of the dirty groups `want` accepts (their segments become dirty).
  template <class Want>
  void update_directions(Want want);
  void update_positions();
  void describe(Animation& out) const;
};

ProgressiveDecoder::ProgressiveDecoder() = default;
ProgressiveDecoder::~ProgressiveDecoder() = default;
ProgressiveDecoder::ProgressiveDecoder(ProgressiveDecoder&&) noexcept = default;
ProgressiveDecoder& ProgressiveDecoder::operator=(ProgressiveDecoder&&) noexcept = default;

StatusOr<uint64_t> ProgressiveDecoder::base_packet_size(const uint8_t* data, size_t size) {
  MOCAST_ASSIGN_OR_RETURN(const ContainerIndex index, read_container_index(data, size));
  return index.base_end;
}

Status ProgressiveDecoder::open(const uint8_t* data, size_t size, const DecoderOptions& options) {
  const Stopwatch start;
  auto s = std::make_unique<State>();
  s->options = options;
  MOCAST_ASSIGN_OR_RETURN(StreamDescription description, describe_stream(data, size));
  s->index = std::move(description.index);
  s->header = std::move(description.header);
  s->layout = std::move(description.layout);
  s->rd_table = std::move(description.rd_table);
  s->units = s->layout.units();
  const StreamHeader& h = s->header;
  s->coded_triangles = std::move(description.coded_triangles);
  s->adjacency = std::move(description.adjacency);

  if (h.has_vertex_order && options.restore_vertex_order) {
    const SectionEntry* order = s->index.find(kSectionVertexOrder);
    if (!order || order->offset >= s->index.base_end) {
      return make_error(ErrorCode::kCorrupt, "META announces a vertex order but the base has no VORD");
    }
    MOCAST_ASSIGN_OR_RETURN(s->new_to_old, read_vertex_order(section_data(data, *order), size_t(order->length),
                                                             s->coded_triangles, s->adjacency));
  }
  s->output_triangles = s->coded_triangles;
  if (!s->new_to_old.empty()) {
    for (uint32_t& v : s->output_triangles) v = s->new_to_old[v];
  }
  s->times.parse_s = start.seconds();

  // GFT bases: one per distinct vertex set (clusters often share segments). Helper threads
  // start on them now; SPIHT decoding needs none, so the calling thread decodes the chunks
  // meanwhile and joins in on the bases at the first reconstruct().
  if (options.pool) {
    s->pool = options.pool;
  } else {
    s->own_pool = std::make_unique<ThreadPool>(options.threads);
    s->pool = s->own_pool.get();
  }
  s->basis_build = std::make_unique<SharedBasesBuild>(s->adjacency, s->layout.segment_vertices(), *s->pool);

  size_t block_bytes = 0;
  for (const Block& block : s->layout.blocks) block_bytes += SpihtDecoder::storage_bytes(block.size, block.channels());
  s->block_memory = ZeroedBuffer(block_bytes);
  s->blocks.reserve(s->layout.blocks.size());
  uint8_t* memory = s->block_memory.data();
  for (const Block& block : s->layout.blocks) {
    s->blocks.emplace_back(block.size, block.channels(), memory);
    memory += SpihtDecoder::storage_bytes(block.size, block.channels());
  }
  for (uint32_t b = 0; b < s->layout.blocks.size(); ++b) {
    s->lane_of_block.push_back(lane_of_block(s->layout, s->layout.blocks[b]));
    s->reference_of_block.push_back(reference_block(s->layout, b));
  }
  s->lane_models.assign(kLaneCount, ContextProbabilities(kSpihtContextCount, RangeEncoder::kProbInit));
  for (const auto& frames : s->layout.cluster_frames) s->rank_weights.push_back(temporal_weights(uint32_t(frames.size())));
  const size_t group_count = s->layout.groups.size();
  s->directions.resize(group_count);
  s->group_dirty.assign(group_count, true);
  s->segment_dirty.assign(s->layout.segments.size(), true);

  const SectionEntry& base_chunk = s->index.sections[s->index.chunk_sections[0]];
  MOCAST_RETURN_IF_ERROR(s->decode_chunk_payload(section_data(data, base_chunk), size_t(base_chunk.length), false));
  s->chunks_received = 1;
  if (s->chunks_received == h.chunk_count) s->ended = true;
  state_ = std::move(s);
  return {};
}

Status ProgressiveDecoder::State::decode_chunk_payload(const uint8_t* payload, size_t size, bool truncated) {
  const Stopwatch start;
  StatusOr<ChunkHeader> parsed = read_chunk_header(payload, size, units.size());
  if (!parsed.ok() && truncated && parsed.status().code() == ErrorCode::kTruncated) {
    ended = true;  // cut inside the chunk header: nothing of this chunk arrived
    return {};
  }
  if (!parsed.ok()) return parsed.status();
  const ChunkHeader& chunk = *parsed;
  if (chunk.first_unit != next_unit) {
    return make_error(ErrorCode::kCorrupt, "chunk starts at unit " + std::to_string(chunk.first_unit) +
                                               ", expected " + std::to_string(next_unit));
  }
  const bool filtered = chunk.flags & kChunkFiltered;
  // A filter records the spacings it served (k rounded down to a power of two): k1 = 3 and
  // k1 = 2 receive the same chunks.
  if (filtered && (temporal_spacing(chunk.k1) != temporal_spacing(options.skip.k1) ||
                   temporal_spacing(chunk.k2) != temporal_spacing(options.skip.k2))) {
    return make_error(ErrorCode::kInvalid, "chunk filtered for k1=" + std::to_string(chunk.k1) + " k2=" +
                                               std::to_string(chunk.k2) + " but the decoder was opened for k1=" +
                                               std::to_string(options.skip.k1) + " k2=" + std::to_string(options.skip.k2));
  }
  // Lanes in order; each decodes its units of the chunk with the context model it left at the
  // end of the previous chunk. A truncated chunk has whole lanes, then one cut short, then none.
  const uint64_t end = chunk.first_unit + chunk.unit_count;
  size_t offset = chunk.data_offset;
  for (uint32_t lane = 0; lane < kLaneCount; ++lane) {
    const uint64_t length = chunk.lane_bytes[lane];
    const size_t available = offset < size ? size_t(std::min<uint64_t>(length, size - offset)) : 0;
    if (!truncated && available < length) {
      return make_error(ErrorCode::kCorrupt, "chunk lane " + std::to_string(lane) + " runs past the chunk's end");
    }
    const bool sent = !filtered || is_lane_sent(lane, options.skip);
    if (!sent && length > 0) {
      return make_error(ErrorCode::kCorrupt, "filtered chunk carries lane " + std::to_string(lane) +
                                                 ", which its k1/k2 do not receive");
    }
    bool has_units = false;
    if (sent) {
      RangeDecoder source(payload + offset, available, std::move(lane_models[lane]));
      for (uint64_t u = chunk.first_unit; u < end; ++u) {
        const Unit& unit = units[size_t(u)];
        if (lane_of_block[unit.block] != lane) continue;
        has_units = true;
        const int64_t reference = reference_of_block[unit.block];
        const bool complete =
            blocks[unit.block].decode_plane(unit.plane, source, reference >= 0 ? &blocks[size_t(reference)] : nullptr);
        const Block& block = layout.blocks[unit.block];
        if (block.kind == BlockKind::kTemporal) {
          group_dirty[block.group] = true;
        } else {
          segment_dirty[block.segment] = true;
        }
        if (!complete) {
          // The bytes ran out inside a unit: a truncated transfer decodes as far as it went
          // and the stream ends; a whole lane that does so is malformed.
          lane_models[lane] = source.take_probabilities();
          next_unit = u;
          ended = true;
          times.spiht_s += start.seconds();
          if (truncated && available < length) return {};
          return make_error(ErrorCode::kCorrupt, "chunk lane " + std::to_string(lane) + " ends inside unit " + std::to_string(u));
        }
      }
      lane_models[lane] = source.take_probabilities();
    }
    if (length > 0 && !has_units) {
      return make_error(ErrorCode::kCorrupt, "chunk lane " + std::to_string(lane) + " has bytes but no units");
    }
    offset += size_t(std::min<uint64_t>(length, size - std::min(size, offset)));
  }
  if (!truncated && offset != size) {
    return make_error(ErrorCode::kCorrupt, "chunk has " + std::to_string(size - offset) + " bytes after its lanes");
  }
  next_unit = end;
  times.spiht_s += start.seconds();
  return {};
}

Status ProgressiveDecoder::add_chunk(const uint8_t* payload, size_t size) {
  if (!state_) return make_error(ErrorCode::kInvalid, "add_chunk before open");
  State& s = *state_;
  if (s.ended) return make_error(ErrorCode::kInvalid, "the stream has ended; no more chunks");
  const SectionEntry& entry = s.index.sections[s.index.chunk_sections[s.chunks_received]];
  // A filtered chunk (server-side frame skipping) is shorter than its index entry by design:
  // it is not a truncated transfer, and it cannot be checked against the file's CRC.
  StatusOr<ChunkHeader> peek = read_chunk_header(payload, size, s.units.size());
  const bool filtered = peek.ok() && (peek->flags & kChunkFiltered);
  const bool truncated = !filtered && size < entry.length;
  if (size > entry.length) {
    // A filtered chunk is never longer than the original one.
    return make_error(ErrorCode::kCorrupt, "chunk " + std::to_string(s.chunks_received) + " has " +
                                               std::to_string(size) + " bytes, the index says " +
                                               std::to_string(entry.length));
  }
  if (!filtered && !truncated && size > 0 && crc32(payload, size) != entry.crc) {
    return make_error(ErrorCode::kCorrupt, "chunk " + std::to_string(s.chunks_received) + " CRC mismatch");
  }
  MOCAST_RETURN_IF_ERROR(s.decode_chunk_payload(payload, size, truncated));
  ++s.chunks_received;
  if (truncated || s.chunks_received == s.header.chunk_count) s.ended = true;
  return {};
}

bool ProgressiveDecoder::is_open() const { return state_ != nullptr; }
uint32_t ProgressiveDecoder::chunks_received() const { return state_ ? state_->chunks_received : 0; }
uint32_t ProgressiveDecoder::chunk_count() const { return state_ ? state_->header.chunk_count : 0; }
bool ProgressiveDecoder::stream_ended() const { return state_ && state_->ended; }
const StreamHeader& ProgressiveDecoder::header() const { return state_->header; }
const StreamLayout& ProgressiveDecoder::layout() const { return state_->layout; }
const ContainerIndex& ProgressiveDecoder::index() const { return state_->index; }
const std::vector<RdEntry>& ProgressiveDecoder::rd_table() const { return state_->rd_table; }
const DecoderTimes& ProgressiveDecoder::times() const { return state_->times; }
const std::vector<uint32_t>& ProgressiveDecoder::triangles() const { return state_->output_triangles; }
const std::vector<uint32_t>& ProgressiveDecoder::vertex_order() const { return state_->new_to_old; }

template <class Take>
Eigen::MatrixXf ProgressiveDecoder::State::synthesise_directions(uint32_t g, Take take) const {
  const CodedGroup& group = layout.groups[g];
  const uint32_t count = layout.frames_of_group(g);
  const auto& weights = rank_weights[group.cluster];
  const uint32_t modes = uint32_t(group.sigma.size());
  Eigen::MatrixXf h = Eigen::MatrixXf::Zero(modes, 3 * Eigen::Index(count));
  std::vector<int32_t> coefficients;
  std::vector<std::vector<uint32_t>> ranks(size_t(kMaxSkipLevel) + 1);
  for (int level = 0; level <= kMaxSkipLevel; ++level) ranks[size_t(level)] = level_ranks(count, level);
  for (uint32_t j = 0; j < modes; ++j) {
    for (uint32_t t = 0; t < group.temporal_blocks; ++t) {
      const uint32_t b = group.temporal_block(j, t);
      const Block& block = layout.blocks[b];
      if (!take(block) || layout.block_top_plane[b] < 0) continue;
      coefficients.resize(size_t(block.size) * 3);
      blocks[b].reconstruct(coefficients.data());
      const std::vector<uint32_t>& at = ranks[size_t(block.level)];
      for (size_t i = 0; i < at.size(); ++i) {
        const double scale = header.step / weights[at[i]];
        for (int a = 0; a < 3; ++a) h(j, 3 * at[i] + a) = float(double(coefficients[3 * i + size_t(a)]) * scale);
      }
    }
  }
  temporal_inverse(Eigen::Map<Eigen::MatrixXf>(h.data(), h.rows(), h.cols()), count);
  for (uint32_t j = 0; j < modes; ++j) h.row(j) *= float(1.0 / group.sigma[j]);
  return h;
}

double ProgressiveDecoder::skipped_energy(const FrameSkip& skip) const {
  const State& s = *state_;
  double energy = 0;
  std::vector<int32_t> coefficients;
  for (uint32_t g = 0; g < s.layout.groups.size(); ++g) {
    const CodedGroup& group = s.layout.groups[g];
    const uint32_t modes = uint32_t(group.sigma.size());
    bool any = false;
    for (uint32_t j = 0; j < modes && !any; ++j) {
      for (uint32_t t = 0; t < group.temporal_blocks; ++t) {
        any |= !is_block_sent(s.layout, s.layout.blocks[group.temporal_block(j, t)], skip);
      }
    }
    if (!any) continue;
    // The part of the decoded trajectories the session does not receive, and the Gram matrix of
    // the spatial factor (the GFT is orthonormal: spectra carry the energy).
    const Eigen::MatrixXd missing =
        s.synthesise_directions(g, [&](const Block& block) { return !is_block_sent(s.layout, block, skip); }).cast<double>();
    Eigen::MatrixXd gram = Eigen::MatrixXd::Zero(modes, modes);
    for (uint32_t seg : group.segments) {
      const uint32_t n = uint32_t(s.layout.segments[seg].vertices.size());
      Eigen::MatrixXd factor(n, modes);
      for (uint32_t j = 0; j < modes; ++j) {
        coefficients.resize(n);
        s.blocks[s.spatial_block(seg, j)].reconstruct(coefficients.data());
        for (uint32_t i = 0; i < n; ++i) factor(i, j) = double(coefficients[i]) * s.header.step;
      }
      gram.noalias() += factor.transpose() * factor;
    }
    energy += (gram.array() * (missing * missing.transpose()).array()).sum();
  }
  return energy;
}

template <class FrameOut>
void ProgressiveDecoder::State::reconstruct_segment(uint32_t seg, SynthesisScratch& memory, uint32_t rank_begin,
                                                    uint32_t rank_end, FrameOut frame_out) {
  const CodedSegment& segment = layout.segments[seg];
  // Synthesis runs in single precision, like the basis (the output is float anyway).
  const Eigen::MatrixXf& basis = bases.bases[bases.basis_of_segment[seg]].vectors;
  const uint32_t n = uint32_t(segment.vertices.size());
  const auto& frames = layout.cluster_frames[segment.cluster];
  const Eigen::MatrixXf& b = directions[segment.group];
  const uint32_t modes = uint32_t(b.rows());
  // The spatial factor's spectrum, multiplied by the basis only up to its last non-zero
  // coefficient (weak modes have short bands), then by the temporal factor.
  Eigen::Map<Eigen::MatrixXf> spectrum(memory.spectrum.data(), n, modes);
  Eigen::Map<Eigen::MatrixXf> factor(memory.factor.data(), n, modes);
  // The columns of the ranks asked for, widened to whole multiples of 4 from column 0 (or to
  // the last column): the product kernel then treats every output element as it does in the
  // product of all frames, which makes one frame's values bit for bit those of all frames'.
  const Eigen::Index all_columns = 3 * Eigen::Index(frames.size());
  const Eigen::Index first_column = 3 * Eigen::Index(rank_begin) / 4 * 4;
  const Eigen::Index end_column = std::min(all_columns, (3 * Eigen::Index(rank_end) + 3) / 4 * 4);
  Eigen::Map<Eigen::MatrixXf> synthesis(memory.synthesis.data(), n, end_column - first_column);
  int32_t* coefficients = memory.coefficients.data();
  uint32_t band = 0;
  for (uint32_t j = 0; j < modes; ++j) {
    blocks[spatial_block(seg, j)].reconstruct(coefficients);
    for (uint32_t i = 0; i < n; ++i) {
      spectrum(i, j) = float(double(coefficients[i]) * header.step);
      if (coefficients[i] != 0) band = std::max(band, i + 1);
    }
  }
  if (band == 0 || modes == 0) {
    synthesis.setZero();
  } else {
    factor.noalias() = basis.leftCols(band) * spectrum.topRows(band);
    synthesis.noalias() = factor * b.middleCols(first_column, end_column - first_column);
  }
  // Clamped to the declared box (META): a hostile step or scale cannot produce absurd or
  // non-finite positions (NaN compares false and becomes the box's lower corner).
  const float margin = float(kBoxMargin * header.box_diagonal());
  float low[3], high[3];
  for (int k = 0; k < 3; ++k) {
    low[k] = header.box_min[size_t(k)] - margin;
    high[k] = header.box_max[size_t(k)] + margin;
  }
  for (uint32_t r = rank_begin; r < rank_end; ++r) {
    float* frame = frame_out(r);
    for (uint32_t i = 0; i < n; ++i) {
      const uint32_t v = segment.vertices[i];
      float* p = frame + size_t(new_to_old.empty() ? v : new_to_old[v]) * 3;
      for (int k = 0; k < 3; ++k) {
        const float x = synthesis(i, 3 * r + k - first_column);
        p[k] = x >= low[k] ? (x <= high[k] ? x : high[k]) : low[k];
      }
    }
  }
}

void ProgressiveDecoder::State::finish_bases() {
  if (basis_build) {
    bases = basis_build->finish();
    times.basis_s = basis_build->seconds();
    basis_build.reset();
  }
}

template <class Want>
void ProgressiveDecoder::State::update_directions(Want want) {
  std::vector<uint32_t> dirty_groups;
  for (uint32_t g = 0; g < layout.groups.size(); ++g) {
    if (!group_dirty[g] || !want(g)) continue;
    dirty_groups.push_back(g);
    group_dirty[g] = false;
    for (uint32_t seg : layout.groups[g].segments) segment_dirty[seg] = true;
  }
  pool->parallel_for(dirty_groups.size(), 1, [&](size_t begin, size_t end, int) {
    for (size_t k = begin; k < end; ++k) {
      directions[dirty_groups[k]] =
          synthesise_directions(dirty_groups[k], [&](const Block& block) { return is_block_sent(layout, block, options.skip); });
    }
  });
}

void ProgressiveDecoder::State::update_positions() {
  finish_bases();
  const Stopwatch start;
  if (positions.empty()) {
    // Huge pages for the ~10 MB of a typical animation (see common/fresh_memory.h). Reserving
    // 2 MiB more than is used lets the last huge page lie wholly inside the allocation, so only
    // the part before the first 2 MiB boundary is faulted in small pages. Below 2 MiB no huge
    // page fits, and the slack would only cost every small decode a 2 MiB mapping.
    const size_t count = size_t(header.num_frames) * header.num_vertices * 3;
    constexpr size_t kHugePage = size_t(2) << 20;
    if (count * sizeof(float) >= kHugePage) {
      positions.reserve(count + kHugePage / sizeof(float));
      advise_huge_pages(positions.data(), positions.capacity() * sizeof(float));
    }
    positions.resize(count);
    std::fill(segment_dirty.begin(), segment_dirty.end(), true);
  }
  // Temporal factors first (a group's segments all read it), then the segments.
  update_directions([](uint32_t) { return true; });
  std::vector<uint32_t> dirty;
  size_t synthesis_size = 0, factor_size = 0, block_size = 0;
  for (uint32_t seg = 0; seg < layout.segments.size(); ++seg) {
    if (!segment_dirty[seg]) continue;
    dirty.push_back(seg);
    segment_dirty[seg] = false;
    const CodedSegment& segment = layout.segments[seg];
    const size_t n = segment.vertices.size();
    block_size = std::max(block_size, n);
    factor_size = std::max(factor_size, n * layout.groups[segment.group].sigma.size());
    synthesis_size = std::max(synthesis_size, n * 3 * layout.cluster_frames[segment.cluster].size());
  }
  // Segments write disjoint vertices of their cluster's frames: they run in parallel, each
  // thread in its own scratch (slot), kept across calls.
  if (scratch.size() < size_t(pool->size())) scratch.resize(size_t(pool->size()));
  pool->parallel_for(dirty.size(), 1, [&](size_t begin, size_t end, int slot) {
    SynthesisScratch& memory = scratch[size_t(slot)];
    // Grown by the thread that uses it, so that the threads fault their memory in in parallel.
    if (memory.synthesis.size() < synthesis_size) memory.synthesis.resize(synthesis_size);
    if (memory.factor.size() < factor_size) {
      memory.factor.resize(factor_size);
      memory.spectrum.resize(factor_size);
    }
    if (memory.coefficients.size() < block_size) memory.coefficients.resize(block_size);
    for (size_t k = begin; k < end; ++k) {
      const CodedSegment& segment = layout.segments[dirty[k]];
      const auto& frames = layout.cluster_frames[segment.cluster];
      reconstruct_segment(dirty[k], memory, 0, uint32_t(frames.size()), [&](uint32_t r) {
        return positions.data() + size_t(frames[r]) * header.num_vertices * 3;
      });
    }
  });
  times.reconstruct_s = start.seconds();
}

void ProgressiveDecoder::State::describe(Animation& out) const {
  out.name = header.name;
  out.source_format = "mocast";
  out.frame_rate = header.frame_rate;
  out.num_vertices = header.num_vertices;
  out.num_frames = header.num_frames;
  out.triangles = output_triangles;
}

void ProgressiveDecoder::reconstruct(Animation& out) {
  state_->update_positions();
  state_->describe(out);
  out.positions = state_->positions;
}

void ProgressiveDecoder::reconstruct_frame(uint32_t f, std::vector<float>& out) {
  State& s = *state_;
  s.finish_bases();
  const uint32_t cluster = s.layout.cluster_of_frame.at(f);
  const auto& frames = s.layout.cluster_frames[cluster];
  const uint32_t rank = uint32_t(std::lower_bound(frames.begin(), frames.end(), f) - frames.begin());
  s.update_directions([&](uint32_t g) { return s.layout.groups[g].cluster == cluster; });
  // The segments stay dirty: reconstruct() still synthesises all their frames.
  out.assign(size_t(s.header.num_vertices) * 3, 0.0f);
  if (s.scratch.empty()) s.scratch.resize(1);
  State::SynthesisScratch& memory = s.scratch[0];
  for (uint32_t seg = 0; seg < s.layout.segments.size(); ++seg) {
    const CodedSegment& segment = s.layout.segments[seg];
    if (segment.cluster != cluster) continue;
    const size_t n = segment.vertices.size(), modes = s.layout.groups[segment.group].sigma.size();
    if (memory.synthesis.size() < n * 8) memory.synthesis.resize(n * 8);  // at most 8 columns
    if (memory.factor.size() < n * modes) {
      memory.factor.resize(n * modes);
      memory.spectrum.resize(n * modes);
    }
    if (memory.coefficients.size() < n) memory.coefficients.resize(n);
    s.reconstruct_segment(seg, memory, rank, rank + 1, [&](uint32_t) { return out.data(); });
  }
}

Animation ProgressiveDecoder::release_reconstruction() {
  state_->update_positions();
  Animation out;
  state_->describe(out);
  out.positions = std::move(state_->positions);
  state_->positions.clear();  // the next reconstruct() rebuilds every segment
  return out;
}

StatusOr<Animation> decode_file(const std::vector<uint8_t>& file, const DecodeLimits& limits, DecodeSummary* summary) {
  const size_t available = limits.max_bytes ? std::min<uint64_t>(limits.max_bytes, file.size()) : file.size();
  ProgressiveDecoder decoder;
  MOCAST_RETURN_IF_ERROR(decoder.open(file.data(), available, limits.options));
  const ContainerIndex& index = decoder.index();
  uint64_t used = index.base_end;
  while (!decoder.stream_ended() && (limits.max_chunks == 0 || decoder.chunks_received() < limits.max_chunks)) {
    const SectionEntry& e = index.sections[index.chunk_sections[decoder.chunks_received()]];
    if (e.offset >= available) break;
    const size_t length = size_t(std::min<uint64_t>(e.length, available - e.offset));
    MOCAST_RETURN_IF_ERROR(decoder.add_chunk(file.data() + e.offset, length));
    used = e.offset + length;
  }
  Animation out = decoder.release_reconstruction();
  if (summary) {
    summary->bytes_used = used;
    summary->chunks = decoder.chunks_received();
    summary->times = decoder.times();
  }
  return out;
}

StatusOr<std::vector<float>> frame_skip_kg_table(const std::vector<uint8_t>& file, const FrameSkip& skip) {
  if (!skip.active()) {
    MOCAST_ASSIGN_OR_RETURN(StreamDescription description, describe_stream(file.data(), file.size()));
    std::vector<float> table;
    for (const RdEntry& r : description.rd_table) table.push_back(r.kg_error);
    return table;
  }
  ProgressiveDecoder decoder;
  DecoderOptions options;
  options.threads = 1;                    // the bases are never waited for here
  options.restore_vertex_order = false;  // positions are never looked at here
  MOCAST_RETURN_IF_ERROR(decoder.open(file.data(), file.size(), options));
  const ContainerIndex& index = decoder.index();
  const double signal = decoder.header().signal_energy;
  std::vector<float> table;
  for (uint32_t c = 0; c < decoder.chunk_count(); ++c) {
    if (c > 0) {
      const SectionEntry& e = index.sections[index.chunk_sections[c]];
      MOCAST_RETURN_IF_ERROR(decoder.add_chunk(file.data() + e.offset, size_t(e.length)));
    }
    const double kg = decoder.rd_table()[c].kg_error;
    table.push_back(signal > 0 ? float(std::sqrt(kg * kg + 1e4 * decoder.skipped_energy(skip) / signal)) : float(kg));
  }
  return table;
}

}  // namespace mocast
