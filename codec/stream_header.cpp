#include "codec/stream_header.h"

#include <algorithm>
#include <cmath>

#include "codec/container.h"
#include "common/bytes.h"
#include "common/zstd.h"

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

// Block planes are written as differences to the same block of the previous mode (the
// reference block), which they follow closely; mode 0 blocks as they are.
int reference_plane(const StreamLayout& layout, const std::vector<int8_t>& planes, uint32_t b) {
  const int64_t reference = reference_block(layout, b);
  return reference >= 0 ? planes[size_t(reference)] : 0;
}

}  // namespace

std::vector<uint8_t> write_maps(const StreamMaps& maps) {
  ByteWriter w;
  for (uint32_t c : maps.cluster_of_frame) w.varint(c);
  for (const auto& labels : maps.labels) {
    // Labels of consecutive vertices (in traversal order) repeat: code run lengths.
    for (size_t v = 0; v < labels.size();) {
      size_t run = 1;
      while (v + run < labels.size() && labels[v + run] == labels[v]) ++run;
      w.varint(labels[v]);
      w.varint(run - 1);
      v += run;
    }
  }
  for (const auto& groups : maps.group_of_segment) {
    for (uint32_t g : groups) w.varint(g);
  }
  for (size_t g = 0; g < maps.group_classes.size(); ++g) {
    w.u8(uint8_t(maps.group_classes[g]));
    const std::vector<int32_t>& codes = maps.scale_codes[g];
    w.varint(codes.size());
    for (size_t j = 0; j < codes.size(); ++j) {
      if (j == 0) {
        w.svarint(codes[0]);
      } else {
        w.varint(uint64_t(codes[j - 1] - codes[j]));  // modes come in decreasing scale
      }
    }
  }
  const uint32_t num_vertices = maps.labels.empty() ? 0 : uint32_t(maps.labels[0].size());
  const StreamLayout layout = make_stream_layout(num_vertices, maps);
  w.varint(maps.block_top_plane.size());
  for (uint32_t b = 0; b < maps.block_top_plane.size(); ++b) {
    w.svarint(maps.block_top_plane[b] - reference_plane(layout, maps.block_top_plane, b));
  }
  const std::vector<uint8_t>& raw = w.data();
  ByteWriter out;
  out.varint(raw.size());
  zstd_compress_append(raw.data(), raw.size(), 19, out.data());
  return out.take();
}

StatusOr<StreamMaps> read_maps(const uint8_t* data, size_t size, const StreamHeader& h) {
  ByteReader outer(data, size);
  uint64_t raw_size = 0;
  // Every map entry takes at least one byte: bound the inflated size by what the header
  // implies (frames, labels, groups, and at most min(kMaxModes, 3F) modes of planes per
  // vertex and level), and by a ratio to the compressed bytes no real map comes near.
  const uint64_t n = h.num_vertices, f = h.num_frames, k = h.clusters;
  const uint64_t header_bound = f * 6 + k * (n * 12 + 16) + n * k * 12 + 64 +
                                2 * (n + 8 * k) * std::min<uint64_t>(kMaxModes, 3 * f) * 6;
  const uint64_t ratio_bound = uint64_t(size) * 4096 + (uint64_t(1) << 20);
  MOCAST_RETURN_IF_ERROR(outer.varint_max(raw_size, std::min({header_bound, ratio_bound, uint64_t(1) << 31}),
                                          "MAPS size"));
  MOCAST_ASSIGN_OR_RETURN(const std::vector<uint8_t> raw,
                          zstd_decompress_exact(outer.cursor(), outer.left(), size_t(raw_size), "MAPS"));
  ByteReader r(raw);
  StreamMaps maps;
  uint64_t v = 0;
  maps.cluster_of_frame.resize(h.num_frames);
  std::vector<uint32_t> cluster_frame_count(h.clusters, 0);
  for (uint32_t& c : maps.cluster_of_frame) {
    MOCAST_RETURN_IF_ERROR(r.varint_max(v, h.clusters - 1, "MAPS frame cluster"));
    c = uint32_t(v);
    ++cluster_frame_count[c];
  }
  for (uint32_t count : cluster_frame_count) {
    if (count == 0) return make_error(ErrorCode::kCorrupt, "MAPS: a cluster has no frames");
  }
  maps.labels.resize(h.clusters);
  std::vector<std::vector<uint32_t>> segment_sizes(h.clusters);
  for (uint32_t c = 0; c < h.clusters; ++c) {
    auto& labels = maps.labels[c];
    labels.reserve(h.num_vertices);
    uint32_t count = 0;
    while (labels.size() < h.num_vertices) {
      uint64_t label = 0, run = 0;
      MOCAST_RETURN_IF_ERROR(r.varint_max(label, h.num_vertices - 1, "MAPS segment label"));
      MOCAST_RETURN_IF_ERROR(r.varint_max(run, h.num_vertices - 1 - labels.size(), "MAPS label run"));
      labels.insert(labels.end(), size_t(run + 1), uint32_t(label));
      count = std::max(count, uint32_t(label) + 1);
    }
    // Labels must be dense 0..count-1, every segment non-empty and within the size bound.
    segment_sizes[c].assign(count, 0);
    for (uint32_t l : labels) ++segment_sizes[c][l];
    for (uint32_t s : segment_sizes[c]) {
      if (s == 0) return make_error(ErrorCode::kCorrupt, "MAPS: an empty segment label");
      if (s > kMaxSegmentVertices) {
        return make_error(ErrorCode::kLimit, "MAPS: a segment of " + std::to_string(s) + " vertices (at most " +
                                                 std::to_string(kMaxSegmentVertices) + ")");
      }
    }
  }
  maps.group_of_segment.resize(h.clusters);
  struct GroupExtent {
    uint32_t cluster = 0, vertices = 0, segments = 0;
  };
  std::vector<GroupExtent> group_extent;
  for (uint32_t c = 0; c < h.clusters; ++c) {
    const size_t segments = segment_sizes[c].size();
    auto& groups = maps.group_of_segment[c];
    groups.resize(segments);
    uint32_t count = 0;
    for (uint32_t& g : groups) {
      MOCAST_RETURN_IF_ERROR(r.varint_max(v, segments - 1, "MAPS segment group"));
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
      if (group_extent[g].segments == 0) return make_error(ErrorCode::kCorrupt, "MAPS: an empty segment group");
    }
  }
  maps.group_classes.resize(group_extent.size());
  maps.scale_codes.resize(group_extent.size());
  uint64_t total_blocks = 0;
  for (size_t g = 0; g < group_extent.size(); ++g) {
    uint8_t b = 0;
    MOCAST_RETURN_IF_ERROR(r.u8(b, "MAPS motion class"));
    if (b > 2) return make_error(ErrorCode::kCorrupt, "MAPS: motion class " + std::to_string(b));
    maps.group_classes[g] = MotionClass(b);
    const uint32_t frames = cluster_frame_count[group_extent[g].cluster];
    const uint64_t max_modes = std::min<uint64_t>({kMaxModes, 3 * uint64_t(frames), group_extent[g].vertices});
    MOCAST_RETURN_IF_ERROR(r.varint_max(v, max_modes, "MAPS mode count"));
    std::vector<int32_t>& codes = maps.scale_codes[g];
    codes.resize(size_t(v));
    for (size_t j = 0; j < codes.size(); ++j) {
      if (j == 0) {
        int64_t code = 0;
        MOCAST_RETURN_IF_ERROR(r.svarint(code, "MAPS mode scale"));
        if (code < -kMaxScaleCode || code > kMaxScaleCode) {
          return make_error(ErrorCode::kCorrupt, "MAPS: mode scale code " + std::to_string(code));
        }
        codes[0] = int32_t(code);
      } else {
        MOCAST_RETURN_IF_ERROR(r.varint_max(v, uint64_t(codes[j - 1] + kMaxScaleCode), "MAPS mode scale drop"));
        codes[j] = codes[j - 1] - int32_t(v);
      }
    }
    total_blocks += uint64_t(codes.size()) * (temporal_level_count(frames) + group_extent[g].segments);
  }
  MOCAST_RETURN_IF_ERROR(r.varint_max(v, std::min<uint64_t>(total_blocks, r.left()), "MAPS block count"));
  if (v != total_blocks) {
    return make_error(ErrorCode::kCorrupt, "MAPS has " + std::to_string(v) + " block planes for " +
                                               std::to_string(total_blocks) + " blocks");
  }
  const StreamLayout layout = make_stream_layout(h.num_vertices, maps);
  maps.block_top_plane.resize(size_t(v));
  for (uint32_t b = 0; b < maps.block_top_plane.size(); ++b) {
    int64_t s = 0;
    MOCAST_RETURN_IF_ERROR(r.svarint(s, "MAPS block plane"));
    s += reference_plane(layout, maps.block_top_plane, b);
    if (s < -1 || s > 30) return make_error(ErrorCode::kCorrupt, "MAPS: block plane " + std::to_string(s));
    maps.block_top_plane[b] = int8_t(s);
  }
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
