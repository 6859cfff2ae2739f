#include "codec/stream_header.h"

#include "codec/container.h"
#include "common/bytes.h"
#include "common/zstd.h"

namespace mocast {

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
  if (h.num_vertices == 0 || h.num_frames == 0 || h.chunk_count == 0) {
    return make_error(ErrorCode::kCorrupt, "META: zero vertices, frames or chunks");
  }
  if (uint64_t(h.num_vertices) * h.num_frames > kMaxVertexFrames) {
    return make_error(ErrorCode::kLimit, "META: vertices x frames exceeds the decoder limit");
  }
  if (!(h.step > 0) || !(h.step < 1e30) || !(h.frame_rate > 0) || !(h.frame_rate < 1e6)) {
    return make_error(ErrorCode::kCorrupt, "META: step or frame rate out of range");
  }
  if (h.clusters == 0 || h.clusters > h.num_frames) {
    return make_error(ErrorCode::kCorrupt, "META: cluster count " + std::to_string(h.clusters) + " out of range");
  }
  return h;
}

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
  for (MotionClass c : maps.classes) w.u8(uint8_t(c));
  w.varint(maps.block_top_plane.size());
  for (int8_t p : maps.block_top_plane) w.svarint(p);
  const std::vector<uint8_t>& raw = w.data();
  ByteWriter out;
  out.varint(raw.size());
  zstd_compress_append(raw.data(), raw.size(), 19, out.data());
  return out.take();
}

StatusOr<StreamMaps> read_maps(const uint8_t* data, size_t size, const StreamHeader& h) {
  ByteReader outer(data, size);
  uint64_t raw_size = 0;
  // Every map entry takes at least one byte; bound the inflated size by what the header implies.
  const uint64_t bound = uint64_t(h.num_frames) * 6 + uint64_t(h.clusters) * (uint64_t(h.num_vertices) * 12 + 16) +
                         uint64_t(h.num_vertices) * h.clusters * 12 + 64;
  MOCAST_RETURN_IF_ERROR(outer.varint_max(raw_size, std::min<uint64_t>(bound, uint64_t(1) << 31), "MAPS size"));
  MOCAST_ASSIGN_OR_RETURN(const std::vector<uint8_t> raw,
                          zstd_decompress_exact(outer.cursor(), outer.left(), size_t(raw_size), "MAPS"));
  ByteReader r(raw);
  StreamMaps maps;
  uint64_t v = 0;
  maps.cluster_of_frame.resize(h.num_frames);
  std::vector<bool> cluster_used(h.clusters, false);
  for (uint32_t& c : maps.cluster_of_frame) {
    MOCAST_RETURN_IF_ERROR(r.varint_max(v, h.clusters - 1, "MAPS frame cluster"));
    c = uint32_t(v);
    cluster_used[c] = true;
  }
  for (bool used : cluster_used) {
    if (!used) return make_error(ErrorCode::kCorrupt, "MAPS: a cluster has no frames");
  }
  maps.labels.resize(h.clusters);
  size_t total_segments = 0;
  for (auto& labels : maps.labels) {
    labels.reserve(h.num_vertices);
    uint32_t count = 0;
    while (labels.size() < h.num_vertices) {
      uint64_t label = 0, run = 0;
      MOCAST_RETURN_IF_ERROR(r.varint_max(label, h.num_vertices - 1, "MAPS segment label"));
      MOCAST_RETURN_IF_ERROR(r.varint_max(run, h.num_vertices - 1 - labels.size(), "MAPS label run"));
      labels.insert(labels.end(), size_t(run + 1), uint32_t(label));
      count = std::max(count, uint32_t(label) + 1);
    }
    // Labels must be dense 0..count-1, every segment non-empty.
    std::vector<bool> seen(count, false);
    for (uint32_t l : labels) seen[l] = true;
    for (bool s : seen) {
      if (!s) return make_error(ErrorCode::kCorrupt, "MAPS: an empty segment label");
    }
    total_segments += count;
  }
  maps.classes.resize(total_segments);
  for (MotionClass& c : maps.classes) {
    uint8_t b = 0;
    MOCAST_RETURN_IF_ERROR(r.u8(b, "MAPS motion class"));
    if (b > 2) return make_error(ErrorCode::kCorrupt, "MAPS: motion class " + std::to_string(b));
    c = MotionClass(b);
  }
  MOCAST_RETURN_IF_ERROR(r.varint_max(v, uint64_t(total_segments) * h.num_frames, "MAPS block count"));
  maps.block_top_plane.resize(size_t(v));
  for (int8_t& p : maps.block_top_plane) {
    int64_t s = 0;
    MOCAST_RETURN_IF_ERROR(r.svarint(s, "MAPS block plane"));
    if (s < -1 || s > 40) return make_error(ErrorCode::kCorrupt, "MAPS: block plane " + std::to_string(s));
    p = int8_t(s);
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
