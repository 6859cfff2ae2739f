#include "codec/stream_layout.h"

#include "codec/temporal.h"

#include <bit>
#include <cassert>
#include <algorithm>
#include <cstdlib>

namespace mocast {

std::vector<Unit> stream_units(const std::vector<int8_t>& block_top_plane) {
  int top = -1;
  for (int8_t p : block_top_plane) top = std::max<int>(top, p);
  std::vector<Unit> out;
  for (int plane = top; plane >= 0; --plane) {
    for (uint32_t b = 0; b < block_top_plane.size(); ++b) {
      if (block_top_plane[b] >= plane) out.push_back({b, plane});
    }
  }
  return out;
}

std::vector<Unit> StreamLayout::units() const { return stream_units(block_top_plane); }

std::vector<const std::vector<uint32_t>*> StreamLayout::segment_vertices() const {
  std::vector<const std::vector<uint32_t>*> out;
  for (const CodedSegment& segment : segments) out.push_back(&segment.vertices);
  return out;
}

StreamLayout make_stream_layout(uint32_t num_vertices, const std::vector<uint32_t>& cluster_of_frame,
                                const std::vector<std::vector<uint32_t>>& labels,
                                const std::vector<MotionClass>& classes) {
  StreamLayout layout;
  layout.num_vertices = num_vertices;
  layout.num_frames = uint32_t(cluster_of_frame.size());
  layout.cluster_of_frame = cluster_of_frame;
  layout.cluster_frames.resize(labels.size());
  for (uint32_t f = 0; f < layout.num_frames; ++f) layout.cluster_frames[cluster_of_frame[f]].push_back(f);

  for (uint32_t c = 0; c < labels.size(); ++c) {
    uint32_t count = 0;
    for (uint32_t label : labels[c]) count = std::max(count, label + 1);
    const size_t first = layout.segments.size();
    layout.segments.resize(first + count);
    for (uint32_t v = 0; v < num_vertices; ++v) layout.segments[first + labels[c][v]].vertices.push_back(v);
    for (uint32_t s = 0; s < count; ++s) {
      layout.segments[first + s].cluster = c;
      assert(first + s < classes.size());
      layout.segments[first + s].motion_class = classes[first + s];
    }
  }
  for (uint32_t s = 0; s < layout.segments.size(); ++s) {
    const auto& frames = layout.cluster_frames[layout.segments[s].cluster];
    for (uint32_t r = 0; r < frames.size(); ++r) layout.blocks.push_back({s, frames[r], r});
  }
  return layout;
}

namespace {

uint32_t skip_of(const CodedSegment& segment, const FrameSkip& skip) {
  switch (segment.motion_class) {
    case MotionClass::kGentle: return std::max<uint32_t>(1, skip.k1);
    case MotionClass::kSteady: return std::max<uint32_t>(1, skip.k2);
    case MotionClass::kDrastic: break;
  }
  return 1;
}

}  // namespace

bool is_block_sent(const StreamLayout& layout, const Block& block, const FrameSkip& skip) {
  return block.rank % temporal_spacing(skip_of(layout.segments[block.segment], skip)) == 0;
}

uint32_t lane_of_block(const StreamLayout& layout, const Block& block) {
  const MotionClass motion_class = layout.segments[block.segment].motion_class;
  if (motion_class == MotionClass::kDrastic) return 0;
  const int level = block.rank == 0 ? kMaxSkipLevel : std::min(kMaxSkipLevel, std::countr_zero(block.rank));
  const uint32_t first = motion_class == MotionClass::kGentle ? 1 : 1 + kMaxSkipLevel + 1;
  return first + uint32_t(kMaxSkipLevel - level);
}

int64_t reference_block(const StreamLayout& layout, uint32_t b) {
  const uint32_t rank = layout.blocks[b].rank;
  if (rank == 0) return -1;
  return int64_t(b) - int64_t(rank & (~rank + 1));  // blocks of a segment are consecutive by rank
}

bool is_lane_sent(uint32_t lane, const FrameSkip& skip) {
  if (lane == 0) return true;
  const bool gentle = lane <= uint32_t(kMaxSkipLevel) + 1;
  const int level = kMaxSkipLevel - int(lane - (gentle ? 1 : kMaxSkipLevel + 2));
  const uint32_t spacing = temporal_spacing(std::max<uint32_t>(1, gentle ? skip.k1 : skip.k2));
  return level >= std::countr_zero(spacing);
}

}  // namespace mocast
