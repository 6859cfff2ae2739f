// glTF morph-target anchor of bench_codec (issue 11): a mesh animation as gltfpack ships it for
// the web, then zstd -19 over the .glb as a web server or CDN would transfer it. Not part of the
// codec: a baseline mocast is judged against.
//
// The file, as gltfpack -c (meshoptimizer's glTF packer) lays out a mesh with POSITION morph
// targets (its gltf/stream.cpp and mesh.cpp):
//   - vertices reordered for the GPU as gltfpack does (meshopt_optimizeVertexCache, then
//     meshopt_optimizeVertexFetchRemap; unreferenced vertices are dropped: they are filled with
//     their original positions for the KG, in the anchor's favour, and counted);
//   - KHR_mesh_quantization: one scale for all axes (the largest extent of the base positions'
//     box, padded per axis by the largest |delta| of the targets), the box minimum as offset,
//     both in the node transform; base positions uint16 unorm of b bits (vec3 + pad, stride 8);
//     morph deltas quantised with the same scale, sign * unorm(|d| / scale, b), int8 (stride 4)
//     when every value fits, else int16 (stride 8). No meshopt filter applies: gltfpack filters
//     normals, tangents and rotations, and positions only when stored as floats;
//   - every buffer view through the meshopt vertex codec (meshopt_encodeVertexBuffer, the
//     EXT_meshopt_compression ATTRIBUTES mode), the indices once through meshopt_encodeIndexBuffer
//     (index codec version 1, as gltfpack writes) in the TRIANGLES mode;
//   - the animation: one target per frame, a STEP `weights` channel of one-hot float keys at the
//     sequence's frame rate (input and output also through the vertex codec);
//   - a real GLB: the glTF JSON (asset, extensions, buffers with the fallback buffer, buffer
//     views, accessors with min/max, mesh, node, scene, animation) and the BIN chunk.
// Two layouts of the frames, the better reported per bit depth:
//   "deltas":    base = frame 0, target f = frame f - frame 0 (F - 1 targets);
//   "positions": base = the box minimum (all zero integers), target f = frame f quantised as
//                unorm over the box (F targets): what a morph-target exporter of absolute
//                poses writes.
// The KG is measured on the decoded buffers (meshopt_decodeVertexBuffer, dequantised in float as
// a renderer does, the morph of frame f applied with weight 1, the vertex order mapped back).
#pragma once

#include <cstdint>
#include <string>

#include "common/animation.h"

namespace mocast::bench {

struct GltfPoint {
  int bits = 0;
  std::string layout;  // "deltas" or "positions"
  bool ok = false;
  std::string error;
  uint64_t glb_bytes = 0;  // the .glb as written
  uint64_t bytes = 0;      // the .glb after zstd -19: the rate
  uint64_t json_bytes = 0, index_bytes = 0, vertex_bytes = 0, animation_bytes = 0;  // parts of the GLB
  int delta_width = 0;  // bytes per morph component (1 or 2)
  double bpvf = 0, kg = 0;
  uint32_t dropped = 0;  // unreferenced vertices
};

// One layout at `bits` (1..16; "positions" needs bits <= 15, the targets being int16).
// Precondition: anim passes validate().
GltfPoint run_gltf_anchor(const Animation& anim, int bits, bool deltas);

}  // namespace mocast::bench
