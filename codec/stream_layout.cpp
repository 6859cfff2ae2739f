#include "codec/stream_layout.h"

#include <algorithm>
#include <bit>
#include <cassert>
#include <cmath>
#include <numeric>

#include "codec/temporal.h"

namespace mocast {

int level_of_rank(uint32_t rank) {
  return rank == 0 ? kMaxSkipLevel : std::min(kMaxSkipLevel, std::countr_zero(rank));
}

std::vector<uint32_t> level_ranks(uint32_t count, int level) {
  std::vector<uint32_t> out;
  for (uint32_t r = 0; r < count; ++r) {
    if (level_of_rank(r) == level) out.push_back(r);
  }
  return out;
}

uint32_t temporal_level_count(uint32_t count) {
  uint32_t levels = 1;  // kMaxSkipLevel
  for (int level = 0; level < kMaxSkipLevel; ++level) levels += count > (1u << level);
  return levels;
}

std::vector<Unit> stream_units(const StreamLayout& layout, const std::vector<int8_t>& block_top_plane) {
  // Inside a plane, the blocks of stronger modes come first, across groups (block order breaks
  // ties, so a mode's blocks keep their order and follow those of its reference, the previous
  // mode): a chunk that ends inside a plane then holds the strong modes of every group rather
  // than every mode of the first groups.
  std::vector<uint32_t> order(block_top_plane.size());
  std::iota(order.begin(), order.end(), 0u);
  const auto scale = [&](uint32_t b) {
    const Block& block = layout.blocks[b];
    return layout.groups[block.group].sigma[block.mode];
  };
  std::stable_sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) { return scale(a) > scale(b); });
  int top = -1;
  for (int8_t p : block_top_plane) top = std::max<int>(top, p);
  std::vector<Unit> out;
  for (int plane = top; plane >= 0; --plane) {
    for (uint32_t b : order) {
      if (block_top_plane[b] >= plane) out.push_back({b, plane});
    }
  }
  return out;
}

std::vector<Unit> StreamLayout::units() const { return stream_units(*this, block_top_plane); }

std::vector<const std::vector<uint32_t>*> StreamLayout::segment_vertices() const {
  std::vector<const std::vector<uint32_t>*> out;
  for (const CodedSegment& segment : segments) out.push_back(&segment.vertices);
  return out;
}

double mode_scale(int32_t code) { return std::exp2(double(code) / 64.0); }

int32_t scale_code(double sigma) {
  if (!(sigma > 0)) return -kMaxScaleCode;
  const double code = std::round(64.0 * std::log2(sigma));
  return int32_t(std::clamp(code, double(-kMaxScaleCode), double(kMaxScaleCode)));
}

StreamLayout make_stream_layout(uint32_t num_vertices, const LayoutMaps& maps) {
  StreamLayout layout;
  layout.num_vertices = num_vertices;
  layout.num_frames = uint32_t(maps.cluster_of_frame.size());
  layout.cluster_of_frame = maps.cluster_of_frame;
  layout.cluster_frames.resize(maps.labels.size());
  for (uint32_t f = 0; f < layout.num_frames; ++f) layout.cluster_frames[maps.cluster_of_frame[f]].push_back(f);

  for (uint32_t c = 0; c < maps.labels.size(); ++c) {
    uint32_t count = 0;
    for (uint32_t label : maps.labels[c]) count = std::max(count, label + 1);
    const size_t first_segment = layout.segments.size();
    const uint32_t first_group = uint32_t(layout.groups.size());
    layout.segments.resize(first_segment + count);
    for (uint32_t v = 0; v < num_vertices; ++v) layout.segments[first_segment + maps.labels[c][v]].vertices.push_back(v);
    uint32_t groups = 0;
    for (uint32_t g : maps.group_of_segment[c]) groups = std::max(groups, g + 1);
    layout.groups.resize(first_group + groups);
    for (uint32_t g = first_group; g < layout.groups.size(); ++g) {
      CodedGroup& group = layout.groups[g];
      group.cluster = c;
      assert(g < maps.group_classes.size() && g < maps.scale_codes.size());
      group.motion_class = maps.group_classes[g];
      for (int32_t code : maps.scale_codes[g]) group.sigma.push_back(mode_scale(code));
    }
    for (uint32_t s = 0; s < count; ++s) {
      CodedSegment& segment = layout.segments[first_segment + s];
      segment.cluster = c;
      segment.group = first_group + maps.group_of_segment[c][s];
      CodedGroup& group = layout.groups[segment.group];
      segment.motion_class = group.motion_class;
      segment.position_in_group = uint32_t(group.segments.size());
      group.segments.push_back(uint32_t(first_segment + s));
      group.num_vertices += uint32_t(segment.vertices.size());
    }
  }
  for (uint32_t g = 0; g < layout.groups.size(); ++g) {
    CodedGroup& group = layout.groups[g];
    const uint32_t frames = layout.frames_of_group(g);
    group.first_block = uint32_t(layout.blocks.size());
    group.temporal_blocks = temporal_level_count(frames);
    group.blocks_per_mode = group.temporal_blocks + uint32_t(group.segments.size());
    std::vector<uint32_t> level_sizes(kMaxSkipLevel + 1);
    for (uint32_t r = 0; r < frames; ++r) ++level_sizes[size_t(level_of_rank(r))];
    for (uint32_t mode = 0; mode < group.sigma.size(); ++mode) {
      for (int level = kMaxSkipLevel; level >= 0; --level) {
        if (level_sizes[size_t(level)] == 0) continue;
        Block block;
        block.kind = BlockKind::kTemporal;
        block.group = g;
        block.mode = mode;
        block.level = level;
        block.size = level_sizes[size_t(level)];
        layout.blocks.push_back(block);
      }
      for (uint32_t s : group.segments) {
        Block block;
        block.kind = BlockKind::kSpatial;
        block.group = g;
        block.mode = mode;
        block.segment = s;
        block.size = uint32_t(layout.segments[s].vertices.size());
        layout.blocks.push_back(block);
      }
    }
  }
  return layout;
}

namespace {

uint32_t skip_of(MotionClass motion_class, const FrameSkip& skip) {
  switch (motion_class) {
    case MotionClass::kGentle: return std::max<uint32_t>(1, skip.k1);
    case MotionClass::kSteady: return std::max<uint32_t>(1, skip.k2);
    case MotionClass::kDrastic: break;
  }
  return 1;
}

}  // namespace

bool is_block_sent(const StreamLayout& layout, const Block& block, const FrameSkip& skip) {
  if (block.kind == BlockKind::kSpatial) return true;
  const uint32_t spacing = temporal_spacing(skip_of(layout.groups[block.group].motion_class, skip));
  return block.level >= std::countr_zero(spacing);
}

uint32_t lane_of_block(const StreamLayout& layout, const Block& block) {
  const MotionClass motion_class = layout.groups[block.group].motion_class;
  if (block.kind == BlockKind::kSpatial || motion_class == MotionClass::kDrastic) return 0;
  const uint32_t first = motion_class == MotionClass::kGentle ? 1 : 1 + kMaxSkipLevel + 1;
  return first + uint32_t(kMaxSkipLevel - block.level);
}

int64_t reference_block(const StreamLayout& layout, uint32_t b) {
  const Block& block = layout.blocks[b];
  if (block.mode == 0) return -1;
  return int64_t(b) - int64_t(layout.groups[block.group].blocks_per_mode);
}

bool is_lane_sent(uint32_t lane, const FrameSkip& skip) {
  if (lane == 0) return true;
  const bool gentle = lane <= uint32_t(kMaxSkipLevel) + 1;
  const int level = kMaxSkipLevel - int(lane - (gentle ? 1 : kMaxSkipLevel + 2));
  const uint32_t spacing = temporal_spacing(std::max<uint32_t>(1, gentle ? skip.k1 : skip.k2));
  return level >= std::countr_zero(spacing);
}

}  // namespace mocast
