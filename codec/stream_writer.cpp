#include "codec/stream_writer.h"

#include <algorithm>
#include <bit>
#include <map>

#include "codec/container.h"
#include "codec/decoder.h"
#include "codec/spiht.h"
#include "common/bitio.h"
#include "common/metrics.h"

namespace mocast {
namespace {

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

}  // namespace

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
  sections.emplace_back(kSectionMaps, write_maps(maps, *t.adjacency));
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

}  // namespace mocast
