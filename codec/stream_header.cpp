#include "codec/stream_header.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdlib>
#include <string>

#include "codec/container.h"
#include "common/bitio.h"
#include "common/bytes.h"

namespace mocast {

double StreamHeader::box_diagonal() const {
  double sum = 0;
  for (int a = 0; a < 3; ++a) sum += std::pow(double(box_max[a]) - double(box_min[a]), 2);
  return std::sqrt(sum);
}

std::vector<uint8_t> write_meta(const StreamHeader& h) {
  ByteWriter w;
  w.string(h.name);
  w.f32(h.frame_rate);
  w.varint(h.num_vertices);
  w.varint(h.num_frames);
  w.varint(h.num_triangles);
  w.f64(h.step);
  w.varint(h.chunk_count);
  w.u8(h.has_vertex_order ? 1 : 0);
  w.f32(h.alpha);
  w.varint(h.clusters);
  w.f64(h.signal_energy);
  for (float v : h.box_min) w.f32(v);
  for (float v : h.box_max) w.f32(v);
  return w.take();
}

StatusOr<StreamHeader> read_meta(const uint8_t* data, size_t size) {
  ByteReader r(data, size);
  StreamHeader h;
  uint64_t v = 0;
  MOCAST_RETURN_IF_ERROR(r.string(h.name, 4096, "META name"));
  MOCAST_RETURN_IF_ERROR(r.f32(h.frame_rate, "META frame rate"));
  MOCAST_RETURN_IF_ERROR(r.varint_max(v, kMaxVertices, "META vertex count"));
  h.num_vertices = uint32_t(v);
  MOCAST_RETURN_IF_ERROR(r.varint_max(v, kMaxFrames, "META frame count"));
  h.num_frames = uint32_t(v);
  MOCAST_RETURN_IF_ERROR(r.varint_max(v, kMaxTriangles, "META triangle count"));
  h.num_triangles = uint32_t(v);
  MOCAST_RETURN_IF_ERROR(r.f64(h.step, "META step"));
  MOCAST_RETURN_IF_ERROR(r.varint_max(v, kMaxSections, "META chunk count"));
  h.chunk_count = uint32_t(v);
  uint8_t flags = 0;
  MOCAST_RETURN_IF_ERROR(r.u8(flags, "META flags"));
  h.has_vertex_order = flags & 1;
  MOCAST_RETURN_IF_ERROR(r.f32(h.alpha, "META alpha"));
  MOCAST_RETURN_IF_ERROR(r.varint_max(v, kMaxFrames, "META cluster count"));
  h.clusters = uint32_t(v);
  MOCAST_RETURN_IF_ERROR(r.f64(h.signal_energy, "META signal energy"));
  if (!(h.signal_energy >= 0) || !(h.signal_energy < 1e300)) {
    return make_error(ErrorCode::kCorrupt, "META: signal energy out of range");
  }
  for (float& corner : h.box_min) MOCAST_RETURN_IF_ERROR(r.f32(corner, "META bounding box"));
  for (float& corner : h.box_max) MOCAST_RETURN_IF_ERROR(r.f32(corner, "META bounding box"));
  for (int a = 0; a < 3; ++a) {
    if (!std::isfinite(h.box_min[a]) || !std::isfinite(h.box_max[a]) || h.box_min[a] > h.box_max[a] ||
        std::fabs(h.box_min[a]) > 1e30f || std::fabs(h.box_max[a]) > 1e30f) {
      return make_error(ErrorCode::kCorrupt, "META: bounding box out of range");
    }
  }
  if (h.num_vertices == 0 || h.num_frames == 0 || h.chunk_count == 0) {
    return make_error(ErrorCode::kCorrupt, "META: zero vertices, frames or chunks");
  }
  if (uint64_t(h.num_vertices) * h.num_frames > kMaxVertexFrames) {
    return make_error(ErrorCode::kLimit, "META: vertices x frames exceeds the decoder limit");
  }
  if (!(h.step > 0) || !(h.step <= std::max(h.box_diagonal(), 1e-12)) || !(h.frame_rate > 0) || !(h.frame_rate < 1e6)) {
    return make_error(ErrorCode::kCorrupt, "META: step or frame rate out of range");
  }
  if (h.clusters == 0 || h.clusters > h.num_frames) {
    return make_error(ErrorCode::kCorrupt, "META: cluster count " + std::to_string(h.clusters) + " out of range");
  }
  return h;
}

namespace {

// MAPS is one range-coded stream (common/bitio.h), written and read by the same code
// (code_maps below, with a writing or a reading Io), so both sides make the same decisions in
// the same contexts. codec/FORMAT.md "MAPS" lists them.
namespace maps_context {
constexpr int kGamma = kEliasGammaLengthContexts + kEliasGammaMantissaContexts;  // one integer kind
constexpr int kFrameSame = 0;                            // cluster of frame f == that of f - 1
constexpr int kFrameCluster = kFrameSame + 1;            // gamma
constexpr int kLabelCandidate = kFrameCluster + kGamma;  // + 3 * (distinct labels - 1) + position (both < 3)
constexpr int kLabelNew = kLabelCandidate + 9;           // + (any decoded neighbour ? 1 : 0)
constexpr int kLabelValue = kLabelNew + 2;               // gamma
constexpr int kGroup = kLabelValue + kGamma;             // gamma
constexpr int kClass = kGroup + kGamma;                  // + 0 "not drastic", + 1 "steady"
constexpr int kModeCount = kClass + 2;                   // gamma
constexpr int kScaleSign = kModeCount + kGamma;
constexpr int kScaleFirst = kScaleSign + 1;              // gamma
constexpr int kScaleDrop = kScaleFirst + kGamma;         // gamma
constexpr int kPlaneChanged = kScaleDrop + kGamma;       // + 4 * spatial + 2 * has_reference + previous_changed
constexpr int kPlaneSign = kPlaneChanged + 8;            // + 2 * spatial + has_reference
constexpr int kPlaneMagnitude = kPlaneSign + 4;          // + kGamma * spatial
constexpr int kCount = kPlaneMagnitude + 2 * kGamma;
static_assert(kCount == 563, "the context numbers are part of the format (codec/FORMAT.md, MAPS)");
}  // namespace maps_context

// Both Io types: `bool bit(bool value, int context)` and `uint64_t gamma(uint64_t value, int
// contexts)` return the decision (the writer codes `value`, the reader ignores it), `bool
// ended()` says the reader ran out of bytes.
class MapsWriter {
 public:
  static constexpr bool kReading = false;
  bool bit(bool value, int context) {
    rc_.put_bit(value ? 1u : 0u, context);
    return value;
  }
  uint64_t gamma(uint64_t value, int contexts) {
    put_elias_gamma(rc_, uint32_t(value), contexts, contexts + kEliasGammaLengthContexts);
    return value;
  }
  bool ended() const { return false; }
  uint64_t decision_budget() const { return UINT64_MAX; }
  std::vector<uint8_t> finish() { return rc_.finish(); }

 private:
  RangeEncoder rc_{maps_context::kCount};
};

class MapsReader {
 public:
  static constexpr bool kReading = true;
  MapsReader(const uint8_t* data, size_t size) : rc_(data, size, maps_context::kCount), size_(size) {}
  bool bit(bool, int context) { return rc_.get_bit(context) != 0; }
  uint64_t gamma(uint64_t, int contexts) { return get_elias_gamma(rc_, contexts, contexts + kEliasGammaLengthContexts); }
  bool ended() const { return rc_.exhausted(); }
  // Every decision costs at least -log2(2017 / 2048) = 0.022 bits (the coder's probabilities
  // stop at 31 / 2048 from either end), so the section's bytes bound how many it holds: a
  // reader checks counts against this before it allocates for them.
  uint64_t decision_budget() const { return 364 * (uint64_t(size_) + 8); }

 private:
  RangeDecoder rc_;
  size_t size_;
};

Status maps_error(const std::string& what) { return make_error(ErrorCode::kCorrupt, "MAPS: " + what); }

template <class Io>
Status read_bounded(Io& io, uint64_t value, int contexts, uint64_t max, const char* what, uint64_t& out) {
  out = io.gamma(value, contexts);
  if (io.ended()) return maps_error("the section ends early");
  if (out > max) return maps_error(std::string(what) + " " + std::to_string(out) + " (at most " + std::to_string(max) + ")");
  return Status::ok_status();
}

// The segment labels of one cluster, coded against the mesh. Vertex i's decoded neighbours
// (adjacent vertices j < i) propose their labels, most frequent first (ties: smaller label);
// a miss is either the next new label (labels count up in order of first appearance, as the
// encoder numbers them: by smallest vertex) or the label itself.
template <class Io>
Status code_labels(Io& io, const VertexAdjacency& adj, std::vector<uint32_t>& labels) {
  using namespace maps_context;
  const uint32_t n = adj.num_vertices();
  if constexpr (Io::kReading) labels.clear();  // grows with the decisions read, not with N
  uint32_t next_new = 0;
  std::vector<std::pair<uint32_t, uint32_t>> votes;  // (label, count)
  for (uint32_t i = 0; i < n; ++i) {
    votes.clear();
    for (const uint32_t* j = adj.begin(i); j != adj.end(i) && *j < i; ++j) {
      auto it = std::find_if(votes.begin(), votes.end(), [&](const auto& v) { return v.first == labels[*j]; });
      if (it == votes.end()) votes.emplace_back(labels[*j], 1);
      else ++it->second;
    }
    std::sort(votes.begin(), votes.end(), [](const auto& x, const auto& y) {
      return x.second != y.second ? x.second > y.second : x.first < y.first;
    });
    const int distinct = int(std::min<size_t>(votes.size(), 3));
    uint32_t label = Io::kReading ? 0 : labels[i];
    bool found = false;
    for (int k = 0; k < distinct && !found; ++k) {
      found = io.bit(label == votes[size_t(k)].first, kLabelCandidate + 3 * (distinct - 1) + k);
      if (found) label = votes[size_t(k)].first;
    }
    if (!found) {
      if (io.bit(label == next_new, kLabelNew + (votes.empty() ? 0 : 1))) {
        label = next_new;
      } else {
        uint64_t value = 0;
        MOCAST_RETURN_IF_ERROR(read_bounded(io, label, kLabelValue, n - 1, "segment label", value));
        label = uint32_t(value);
      }
    }
    if (io.ended()) return maps_error("the section ends early");
    if constexpr (Io::kReading) labels.push_back(label);
    next_new = std::max(next_new, label + 1);
  }
  return Status::ok_status();
}

// The prediction of a block's top plane. With a reference block (the same block of the
// previous mode) and a sibling (the block before it in the same mode, of the same kind), the
// median of the reference, the sibling and the plane their gradient gives (LOCO-I's predictor
// on the mode x block grid); with a reference only, the reference; for mode 0 the block before
// (the previous group's first block for a group's first, 0 for the very first).
int predicted_plane(const StreamLayout& layout, const std::vector<int8_t>& planes, uint32_t b) {
  const int64_t reference = reference_block(layout, b);
  const Block& block = layout.blocks[b];
  const bool has_sibling = b > 0 && layout.blocks[b - 1].group == block.group &&
                           layout.blocks[b - 1].mode == block.mode && layout.blocks[b - 1].kind == block.kind;
  if (reference >= 0) {
    const int64_t sibling_reference = has_sibling ? reference_block(layout, b - 1) : -1;
    if (sibling_reference < 0) return planes[size_t(reference)];
    const int up = planes[size_t(reference)], left = planes[b - 1], corner = planes[size_t(sibling_reference)];
    return std::max(std::min(up, left), std::min(std::max(up, left), up + left - corner));
  }
  const uint32_t g = block.group;
  if (b > layout.groups[g].first_block) return planes[b - 1];
  return g > 0 ? planes[layout.groups[g - 1].first_block] : 0;
}

// Everything after the labels needs their segment sizes; `shape` is N, F and K.
struct MapsShape {
  uint32_t vertices = 0, frames = 0, clusters = 0;
};

template <class Io>
Status code_maps(Io& io, const MapsShape& shape, const VertexAdjacency& adj, StreamMaps& maps) {
  using namespace maps_context;
  uint64_t v = 0;
  // 1. The cluster of each frame.
  if constexpr (Io::kReading) maps.cluster_of_frame.assign(shape.frames, 0);
  std::vector<uint32_t> cluster_frame_count(shape.clusters, 0);
  for (uint32_t f = 0; f < shape.frames; ++f) {
    uint32_t& c = maps.cluster_of_frame[f];
    if (shape.clusters > 1) {
      if (f > 0 && io.bit(c == maps.cluster_of_frame[f - 1], kFrameSame)) {
        c = maps.cluster_of_frame[f - 1];
      } else {
        MOCAST_RETURN_IF_ERROR(read_bounded(io, c, kFrameCluster, shape.clusters - 1, "frame cluster", v));
        c = uint32_t(v);
      }
    }
    ++cluster_frame_count[c];
  }
  for (uint32_t count : cluster_frame_count) {
    if (count == 0) return maps_error("a cluster has no frames");
  }
  // 2. Segment labels per cluster: dense 0..count-1, every segment non-empty and within the
  // size bound.
  if constexpr (Io::kReading) maps.labels.assign(shape.clusters, {});
  std::vector<std::vector<uint32_t>> segment_sizes(shape.clusters);
  for (uint32_t c = 0; c < shape.clusters; ++c) {
    std::vector<uint32_t>& labels = maps.labels[c];
    MOCAST_RETURN_IF_ERROR(code_labels(io, adj, labels));
    uint32_t count = 0;
    for (uint32_t l : labels) count = std::max(count, l + 1);
    segment_sizes[c].assign(count, 0);
    for (uint32_t l : labels) ++segment_sizes[c][l];
    for (uint32_t size : segment_sizes[c]) {
      if (size == 0) return maps_error("an empty segment label");
      if (size > kMaxSegmentVertices) {
        return make_error(ErrorCode::kLimit, "MAPS: a segment of " + std::to_string(size) + " vertices (at most " +
                                                 std::to_string(kMaxSegmentVertices) + ")");
      }
    }
  }
  // 3. The group of each segment, dense per cluster.
  if constexpr (Io::kReading) maps.group_of_segment.assign(shape.clusters, {});
  struct GroupExtent {
    uint32_t cluster = 0, vertices = 0, segments = 0;
  };
  std::vector<GroupExtent> group_extent;
  for (uint32_t c = 0; c < shape.clusters; ++c) {
    const size_t segments = segment_sizes[c].size();
    std::vector<uint32_t>& groups = maps.group_of_segment[c];
    if constexpr (Io::kReading) groups.assign(segments, 0);
    if (groups.size() != segments) return maps_error("a group list does not match its segments");
    uint32_t count = 0;
    for (uint32_t& g : groups) {
      MOCAST_RETURN_IF_ERROR(read_bounded(io, g, kGroup, segments - 1, "segment group", v));
      g = uint32_t(v);
      count = std::max(count, g + 1);
    }
    const size_t first = group_extent.size();
    group_extent.resize(first + count, GroupExtent{c, 0, 0});
    for (size_t s = 0; s < segments; ++s) {
      group_extent[first + groups[s]].vertices += segment_sizes[c][s];
      ++group_extent[first + groups[s]].segments;
    }
    for (size_t g = first; g < group_extent.size(); ++g) {
      if (group_extent[g].segments == 0) return maps_error("an empty segment group");
    }
  }
  // 4. Per group: its motion class and its modes' scale codes (never increasing).
  if constexpr (Io::kReading) {
    maps.group_classes.assign(group_extent.size(), MotionClass::kDrastic);
    maps.scale_codes.assign(group_extent.size(), {});
  }
  if (maps.group_classes.size() != group_extent.size() || maps.scale_codes.size() != group_extent.size()) {
    return maps_error("classes or scales do not match the groups");
  }
  for (size_t g = 0; g < group_extent.size(); ++g) {
    const MotionClass cls = maps.group_classes[g];
    MotionClass& out = maps.group_classes[g];
    if (!io.bit(cls != MotionClass::kDrastic, kClass)) out = MotionClass::kDrastic;
    else out = io.bit(cls == MotionClass::kSteady, kClass + 1) ? MotionClass::kSteady : MotionClass::kGentle;
    const uint32_t frames = cluster_frame_count[group_extent[g].cluster];
    const uint64_t max_modes = std::min<uint64_t>({kMaxModes, 3 * uint64_t(frames), group_extent[g].vertices});
    std::vector<int32_t>& codes = maps.scale_codes[g];
    MOCAST_RETURN_IF_ERROR(read_bounded(io, codes.size(), kModeCount, max_modes, "mode count", v));
    if constexpr (Io::kReading) codes.assign(size_t(v), 0);
    for (size_t j = 0; j < codes.size(); ++j) {
      if (j == 0) {
        const bool negative = io.bit(codes[0] < 0, kScaleSign);
        MOCAST_RETURN_IF_ERROR(read_bounded(io, uint64_t(std::abs(codes[0])), kScaleFirst, kMaxScaleCode,
                                            "mode scale code", v));
        codes[0] = negative ? -int32_t(v) : int32_t(v);
      } else {
        MOCAST_RETURN_IF_ERROR(read_bounded(io, uint64_t(codes[j - 1] - codes[j]), kScaleDrop,
                                            uint64_t(codes[j - 1] + kMaxScaleCode), "mode scale drop", v));
        codes[j] = codes[j - 1] - int32_t(v);
      }
    }
  }
  // 5. The top plane of every block of the layout the maps define, against its prediction. Each
  // block costs a decision: a count the bytes cannot hold is refused before the layout is built.
  uint64_t total_blocks = 0;
  for (size_t g = 0; g < group_extent.size(); ++g) {
    const uint32_t frames = cluster_frame_count[group_extent[g].cluster];
    total_blocks += uint64_t(maps.scale_codes[g].size()) * (temporal_level_count(frames) + group_extent[g].segments);
  }
  if (total_blocks > io.decision_budget()) {
    return maps_error(std::to_string(total_blocks) + " blocks cannot be coded in the section's bytes");
  }
  const StreamLayout layout = make_stream_layout(shape.vertices, maps);
  std::vector<int8_t>& planes = maps.block_top_plane;
  if constexpr (Io::kReading) planes.assign(layout.blocks.size(), 0);
  if (planes.size() != layout.blocks.size()) return maps_error("the block planes do not match the blocks");
  bool previous_changed = false;
  for (uint32_t b = 0; b < planes.size(); ++b) {
    const int predicted = predicted_plane(layout, planes, b);
    const int spatial = layout.blocks[b].kind == BlockKind::kSpatial ? 1 : 0;
    const int has_reference = reference_block(layout, b) >= 0 ? 1 : 0;
    const int delta = planes[b] - predicted;
    int decoded = predicted;
    previous_changed = io.bit(delta != 0, kPlaneChanged + 4 * spatial + 2 * has_reference + (previous_changed ? 1 : 0));
    if (previous_changed) {
      const bool negative = io.bit(delta < 0, kPlaneSign + 2 * spatial + has_reference);
      MOCAST_RETURN_IF_ERROR(read_bounded(io, uint64_t(std::abs(delta)) - (delta != 0 ? 1 : 0),
                                          kPlaneMagnitude + kGamma * spatial, 31, "block plane change", v));
      decoded += negative ? -int(v) - 1 : int(v) + 1;
    }
    if (io.ended()) return maps_error("the section ends early");
    if (decoded < -1 || decoded > 30) return maps_error("block plane " + std::to_string(decoded));
    planes[b] = int8_t(decoded);
  }
  return Status::ok_status();
}

}  // namespace

std::vector<uint8_t> write_maps(const StreamMaps& maps, const VertexAdjacency& adjacency) {
  MapsShape shape;
  shape.vertices = adjacency.num_vertices();
  shape.frames = uint32_t(maps.cluster_of_frame.size());
  shape.clusters = uint32_t(maps.labels.size());
  StreamMaps coded = maps;
  MapsWriter writer;
  const Status status = code_maps(writer, shape, adjacency, coded);
  assert(status.ok() && "write_maps: maps the format cannot hold");
  (void)status;
  return writer.finish();
}

StatusOr<StreamMaps> read_maps(const uint8_t* data, size_t size, const StreamHeader& h,
                               const VertexAdjacency& adjacency) {
  if (adjacency.num_vertices() != h.num_vertices) return maps_error("the mesh does not match META");
  MapsShape shape;
  shape.vertices = h.num_vertices;
  shape.frames = h.num_frames;
  shape.clusters = h.clusters;
  StreamMaps maps;
  MapsReader reader(data, size);
  MOCAST_RETURN_IF_ERROR(code_maps(reader, shape, adjacency, maps));
  return maps;
}

std::vector<uint8_t> write_rd_table(const std::vector<RdEntry>& table) {
  ByteWriter w;
  for (const RdEntry& e : table) {
    w.u64(e.end_byte);
    w.f32(e.significant_fraction);
    w.f32(e.kg_error);
  }
  return w.take();
}

StatusOr<std::vector<RdEntry>> read_rd_table(const uint8_t* data, size_t size, uint32_t chunk_count) {
  if (size != size_t(chunk_count) * 16) {
    return make_error(ErrorCode::kCorrupt, "RDTB: " + std::to_string(size) + " bytes for " +
                                               std::to_string(chunk_count) + " chunks");
  }
  ByteReader r(data, size);
  std::vector<RdEntry> table(chunk_count);
  for (RdEntry& e : table) {
    MOCAST_RETURN_IF_ERROR(r.u64(e.end_byte, "RDTB end"));
    MOCAST_RETURN_IF_ERROR(r.f32(e.significant_fraction, "RDTB fraction"));
    MOCAST_RETURN_IF_ERROR(r.f32(e.kg_error, "RDTB kg"));
  }
  return table;
}

namespace {
void write_header_and_lane_table(ByteWriter& w, const ChunkHeader& header) {
  w.varint(header.first_unit);
  w.varint(header.unit_count);
  w.u8(header.flags);
  if (header.flags & kChunkFiltered) {
    w.varint(header.k1);
    w.varint(header.k2);
  }
  for (uint64_t length : header.lane_bytes) w.varint(length);
}
}  // namespace

uint64_t chunk_header_bytes(const ChunkHeader& header) {
  ByteWriter w;
  write_header_and_lane_table(w, header);
  return w.data().size();
}

std::vector<uint8_t> write_chunk(ChunkHeader header, const std::vector<std::vector<uint8_t>>& lanes) {
  for (uint32_t lane = 0; lane < kLaneCount; ++lane) header.lane_bytes[lane] = lanes[lane].size();
  ByteWriter w;
  write_header_and_lane_table(w, header);
  std::vector<uint8_t> out = std::move(w.data());
  for (const auto& lane : lanes) out.insert(out.end(), lane.begin(), lane.end());
  return out;
}

StatusOr<ChunkHeader> read_chunk_header(const uint8_t* data, size_t size, uint64_t total_units) {
  ByteReader r(data, size);
  ChunkHeader h;
  MOCAST_RETURN_IF_ERROR(r.varint_max(h.first_unit, total_units, "CHNK first unit"));
  MOCAST_RETURN_IF_ERROR(r.varint_max(h.unit_count, total_units - h.first_unit, "CHNK unit count"));
  MOCAST_RETURN_IF_ERROR(r.u8(h.flags, "CHNK flags"));
  if (h.flags & ~kChunkFiltered) return make_error(ErrorCode::kCorrupt, "CHNK: unknown flags");
  if (h.flags & kChunkFiltered) {
    uint64_t k = 0;
    MOCAST_RETURN_IF_ERROR(r.varint_max(k, 1u << 16, "CHNK k1"));
    h.k1 = uint32_t(k);
    MOCAST_RETURN_IF_ERROR(r.varint_max(k, 1u << 16, "CHNK k2"));
    h.k2 = uint32_t(k);
  }
  // A lane cannot be longer than a section can be (container.h bounds those far lower).
  for (uint64_t& length : h.lane_bytes) MOCAST_RETURN_IF_ERROR(r.varint_max(length, uint64_t(1) << 40, "CHNK lane length"));
  h.data_offset = r.position();
  return h;
}

}  // namespace mocast
