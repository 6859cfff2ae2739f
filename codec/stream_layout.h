// What the encoder and the decoder must agree on to walk the embedded stream: the coded
// segments, their groups, the blocks of the trajectory model, the order of the SPIHT units,
// and the frame-skipping rule. Derived from the transmitted maps only, so both sides build the
// same layout (codec/FORMAT.md, "Stream layout" and "Trajectory model").
//
// The trajectory model: the GFT spectra of a group's segments over its cluster's frames form
// an n x 3F matrix G (column 3r + a: rank r, axis a), coded as G ~ A diag(1/sigma) H^T with k
// modes. Mode j has a spatial factor (column j of A, the spectrum of each segment: one block
// per segment, one channel) and a temporal factor (column j of H, a trajectory of F ranks x 3
// axes scaled to norm sigma_j, lifting-wavelet transformed: one block per temporal level,
// three channels). Both factors of a mode carry the same energy, so one quantisation step
// buys the same distortion in either.
#pragma once

#include <bit>
#include <cstdint>
#include <vector>

#include "codec/motion_class.h"
#include "codec/temporal.h"

namespace mocast {

struct CodedSegment {
  uint32_t cluster = 0;
  uint32_t group = 0;              // index into StreamLayout::groups
  uint32_t position_in_group = 0;  // index into its group's segments
  std::vector<uint32_t> vertices;  // ascending (in the coded vertex numbering)
  MotionClass motion_class = MotionClass::kDrastic;  // the group's
};

// Segments of one cluster that share a temporal basis (the k-means segment they came from).
struct CodedGroup {
  uint32_t cluster = 0;
  std::vector<uint32_t> segments;  // ascending indices into StreamLayout::segments
  MotionClass motion_class = MotionClass::kDrastic;
  std::vector<double> sigma;       // per mode, the dequantised scale (mode_scale)
  uint32_t num_vertices = 0;       // over its segments
  // Its blocks: mode j's start at first_block + j * blocks_per_mode, its temporal blocks
  // (one per existing level, coarsest first) before its spatial ones (one per segment).
  uint32_t first_block = 0;
  uint32_t temporal_blocks = 0;
  uint32_t blocks_per_mode = 0;
  uint32_t spatial_block(uint32_t mode, uint32_t position_in_group) const {
    return first_block + mode * blocks_per_mode + temporal_blocks + position_in_group;
  }
  uint32_t temporal_block(uint32_t mode, uint32_t index) const { return first_block + mode * blocks_per_mode + index; }
};

// Levels of the temporal transform a block can hold: rank r > 0 is at level
// min(trailing zeros of r, kMaxSkipLevel), rank 0 at kMaxSkipLevel (it holds the coarsest
// low-pass). A session that keeps every 2^j-th frame receives the levels >= j.
inline constexpr int kMaxSkipLevel = std::countr_zero(kMaxSpacing);  // 7
int level_of_rank(uint32_t rank);
// Ranks of `count` at `level`, ascending.
std::vector<uint32_t> level_ranks(uint32_t count, int level);
// Levels that hold a rank of `count` frames: level l < kMaxSkipLevel iff count > 2^l, and
// kMaxSkipLevel always (rank 0).
uint32_t temporal_level_count(uint32_t count);

enum class BlockKind : uint8_t { kTemporal = 0, kSpatial = 1 };

struct Block {
  BlockKind kind = BlockKind::kSpatial;
  uint32_t group = 0;
  uint32_t mode = 0;
  uint32_t segment = 0;  // spatial blocks: index into StreamLayout::segments
  int level = 0;         // temporal blocks
  uint32_t size = 0;     // coefficients: the segment's vertices, or the level's ranks
  int channels() const { return kind == BlockKind::kTemporal ? 3 : 1; }
};

// One SPIHT pass (sorting + refinement) of one block at one bit plane.
struct Unit {
  uint32_t block = 0;
  int plane = 0;
};

// What MAPS transmits beyond the frame clusters and labels (codec/stream_header.h).
struct LayoutMaps {
  std::vector<uint32_t> cluster_of_frame;             // F entries
  std::vector<std::vector<uint32_t>> labels;          // per cluster: N segment labels
  std::vector<std::vector<uint32_t>> group_of_segment;  // per cluster: its segments' groups
  std::vector<MotionClass> group_classes;             // per group, cluster-major
  std::vector<std::vector<int32_t>> scale_codes;      // per group: one code per mode
};

struct StreamLayout {
  uint32_t num_vertices = 0;
  uint32_t num_frames = 0;
  std::vector<uint32_t> cluster_of_frame;           // F entries
  std::vector<std::vector<uint32_t>> cluster_frames;  // ascending frames of each cluster
  std::vector<CodedSegment> segments;               // cluster-major, then by smallest vertex
  std::vector<CodedGroup> groups;                   // cluster-major, numbered as in the maps
  // Group-major; within a group mode-major; within a mode the temporal levels from the coarsest
  // (kMaxSkipLevel) down to 0 (levels without ranks omitted), then the spatial blocks of its
  // segments in order.
  std::vector<Block> blocks;
  std::vector<int8_t> block_top_plane;              // per block; -1 for an all-zero block

  std::vector<Unit> units() const;
  // The vertex lists of the segments, in order (for build_shared_bases).
  std::vector<const std::vector<uint32_t>*> segment_vertices() const;
  uint32_t frames_of_group(uint32_t g) const { return uint32_t(cluster_frames[groups[g].cluster].size()); }
};

// Units in stream order: planes from the highest block top plane down to 0; within a plane,
// blocks by decreasing mode scale (ties in block order); a block takes part from its own top
// plane down.
std::vector<Unit> stream_units(const StreamLayout& layout, const std::vector<int8_t>& block_top_plane);

// The scale of a mode from its code: 2^(code / 64). Codes are bounded by kMaxScaleCode.
inline constexpr int32_t kMaxScaleCode = 6400;
double mode_scale(int32_t code);
int32_t scale_code(double sigma);  // nearest code, clamped

// Builds clusters, segments, groups and blocks from the maps (block_top_plane left empty).
// Preconditions (read_maps checks them): labels dense per cluster, group_of_segment dense per
// cluster, one class and one scale list per group.
StreamLayout make_stream_layout(uint32_t num_vertices, const LayoutMaps& maps);

// Frame skipping of a session (paper §7.4.1): drastic segments send every frame of their
// cluster, gentle ones every k1-th, steady ones every k2-th, counted by rank within the cluster
// (so a cluster's first frame is always sent). The temporal transform can serve spacings that
// are powers of two up to 128 (temporal_spacing): k is rounded down to one (k = 3 sends every
// 2nd frame), never up, so a session never gets fewer frames than it asked for. k <= 1 sends
// every frame. A skipping session omits the temporal blocks of the finer levels of its gentle
// and steady groups; the frames in between come back as the temporal interpolation of the sent
// ones.
struct FrameSkip {
  uint32_t k1 = 1;
  uint32_t k2 = 1;
  bool active() const { return k1 > 1 || k2 > 1; }
};
bool is_block_sent(const StreamLayout& layout, const Block& block, const FrameSkip& skip);

// Lanes (codec/FORMAT.md, "CHNK"): every chunk carries the units of its blocks in kLaneCount
// separately range-coded lanes, so that a server can drop what a session skips by cutting
// byte ranges, with no decoding. Lane 0 holds every spatial block and the temporal blocks of
// drastic groups; lanes 1..8 the temporal blocks of gentle groups, level 7 (the coarsest) first
// down to level 0; lanes 9..16 the steady ones alike. A session with spacing 2^j for a class
// receives that class's lanes of level >= j: exactly the blocks is_block_sent() says.
inline constexpr uint32_t kLaneCount = 1 + 2 * (kMaxSkipLevel + 1);
uint32_t lane_of_block(const StreamLayout& layout, const Block& block);
// The block whose SPIHT state selects the context copies of block b (codec/spiht.h): the same
// block (segment or level) of the previous mode of its group, or -1 for mode 0. It has the same
// size and lane and comes earlier in the stream order, so a session that receives b's lane
// has it too.
int64_t reference_block(const StreamLayout& layout, uint32_t b);
bool is_lane_sent(uint32_t lane, const FrameSkip& skip);

}  // namespace mocast
