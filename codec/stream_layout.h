// What the encoder and the decoder must agree on to walk the embedded stream: the coded
// segments, the blocks (one per segment and frame of its cluster), the order of the SPIHT
// units, and the frame-skipping rule. Derived from the transmitted maps only, so both sides
// build the same layout (codec/FORMAT.md, "Stream layout").
#pragma once

#include <bit>
#include <cstdint>
#include <vector>

#include "codec/motion_class.h"
#include "codec/temporal.h"

namespace mocast {

struct CodedSegment {
  uint32_t cluster = 0;
  std::vector<uint32_t> vertices;  // ascending (in the coded vertex numbering)
  MotionClass motion_class = MotionClass::kDrastic;
};

// A block is the GFT coefficients of one segment in one frame of its cluster.
struct Block {
  uint32_t segment = 0;  // index into StreamLayout::segments
  uint32_t frame = 0;    // global frame index
  uint32_t rank = 0;     // position of the frame among its cluster's frames (0-based)
};

// One SPIHT pass (sorting + refinement) of one block at one bit plane.
struct Unit {
  uint32_t block = 0;
  int plane = 0;
};

struct StreamLayout {
  uint32_t num_vertices = 0;
  uint32_t num_frames = 0;
  std::vector<uint32_t> cluster_of_frame;           // F entries
  std::vector<std::vector<uint32_t>> cluster_frames;  // ascending frames of each cluster
  std::vector<CodedSegment> segments;               // cluster-major, then by smallest vertex
  std::vector<Block> blocks;                        // segment-major, then by frame
  std::vector<int8_t> block_top_plane;              // per block; -1 for an all-zero block

  std::vector<Unit> units() const;
  // The vertex lists of the segments, in order (for build_shared_bases).
  std::vector<const std::vector<uint32_t>*> segment_vertices() const;
};

// Units in stream order: planes from the highest block top plane down to 0; within a plane,
// blocks in order; a block takes part from its own top plane down.
std::vector<Unit> stream_units(const std::vector<int8_t>& block_top_plane);

// Builds clusters, segments and blocks from the per-frame cluster map and per-cluster vertex
// labels (labels[c][v] = segment of vertex v in cluster c, segments numbered 0..S_c-1) and the
// classes of the segments (cluster-major). block_top_plane is left empty.
StreamLayout make_stream_layout(uint32_t num_vertices, const std::vector<uint32_t>& cluster_of_frame,
                                const std::vector<std::vector<uint32_t>>& labels,
                                const std::vector<MotionClass>& classes);

// Frame skipping of a session (paper §7.4.1): drastic segments send every frame of their
// cluster, gentle ones every k1-th, steady ones every k2-th, counted by rank within the cluster
// (so a cluster's first frame is always sent). The temporal transform can serve spacings that
// are powers of two up to 128 (temporal_spacing): k is rounded down to one (k = 3 sends every
// 2nd frame), never up, so a session never gets fewer frames than it asked for. k <= 1 sends
// every frame. The frames in between are rebuilt as the temporal interpolation of the sent ones
// of the same segment.
struct FrameSkip {
  uint32_t k1 = 1;
  uint32_t k2 = 1;
  bool active() const { return k1 > 1 || k2 > 1; }
};
bool is_block_sent(const StreamLayout& layout, const Block& block, const FrameSkip& skip);

// Lanes (codec/FORMAT.md, "CHNK"): every chunk carries the units of its blocks in kLaneCount
// separately range-coded lanes, so that a server can drop what a session skips by cutting
// byte ranges, with no decoding. A block's lane is fixed by its segment's motion class and its
// temporal level (trailing zeros of its rank, capped at kMaxSkipLevel; rank 0 at the cap):
// lane 0 holds every drastic block, lanes 1..8 the gentle ones, level 7 (the coarsest) first
// down to level 0, lanes 9..16 the steady ones alike. A session with spacing 2^j for a class receives that
// class's lanes of level >= j: exactly the blocks is_block_sent() says.
inline constexpr int kMaxSkipLevel = std::countr_zero(kMaxSpacing);  // 7
inline constexpr uint32_t kLaneCount = 1 + 2 * (kMaxSkipLevel + 1);
uint32_t lane_of_block(const StreamLayout& layout, const Block& block);
// The block whose SPIHT state selects the context copies of block b (codec/spiht.h): the same
// segment at its temporal parent, rank r - 2^(trailing zeros of r), or -1 for rank 0. Its lane
// is b's own or one of the same class at a coarser level, coded earlier in every chunk, and a
// session that receives b's lane receives the parent's too.
int64_t reference_block(const StreamLayout& layout, uint32_t b);
bool is_lane_sent(uint32_t lane, const FrameSkip& skip);

}  // namespace mocast
