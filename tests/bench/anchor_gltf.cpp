// glTF morph-target anchor (anchor_gltf.h has the layout and what is measured).
#include "tests/bench/anchor_gltf.h"

#include <meshoptimizer.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <nlohmann/json.hpp>
#include <vector>

#include "common/metrics.h"
#include "common/zstd.h"

namespace mocast::bench {

namespace {

constexpr int kZstdLevel = 19;

// The GLB's binary chunk with the EXT_meshopt_compression buffer views that point into it.
struct Packer {
  std::vector<uint8_t> bin;          // buffer 0: the compressed views, each 4-byte aligned
  uint64_t fallback = 0;             // buffer 1 (fallback, no bytes): the uncompressed layout
  nlohmann::json views = nlohmann::json::array();

  // Adds one view; `target` 0 for non-vertex data (animation), `stride` its element size.
  int add(const std::vector<uint8_t>& encoded, uint64_t raw_bytes, uint32_t count, uint32_t stride,
          const char* mode, int target) {
    while (bin.size() % 4) bin.push_back(0);
    nlohmann::json v = {{"buffer", 1}, {"byteOffset", fallback}, {"byteLength", raw_bytes}};
    if (target == 34962) v["byteStride"] = stride;
    if (target) v["target"] = target;
    v["extensions"]["EXT_meshopt_compression"] = {{"buffer", 0},         {"byteOffset", bin.size()},
                                                  {"byteLength", encoded.size()}, {"byteStride", stride},
                                                  {"count", count},      {"mode", mode}};
    bin.insert(bin.end(), encoded.begin(), encoded.end());
    fallback += (raw_bytes + 3) / 4 * 4;
    views.push_back(v);
    return int(views.size() - 1);
  }
};

std::vector<uint8_t> encode_vertices(const void* data, size_t count, size_t stride) {
  std::vector<uint8_t> out(meshopt_encodeVertexBufferBound(count, stride));
  out.resize(meshopt_encodeVertexBuffer(out.data(), out.size(), data, count, stride));
  return out;
}

}  // namespace

GltfPoint run_gltf_anchor(const Animation& anim, int bits, bool deltas) {
  GltfPoint p;
  p.bits = bits;
  p.layout = deltas ? "deltas" : "positions";
  const uint32_t N = anim.num_vertices, F = anim.num_frames;
  if (bits < 1 || bits > 16 || (!deltas && bits > 15)) {
    p.error = "bit depth out of range for this layout";
    return p;
  }

  // gltfpack's vertex order: vertex cache order of the triangles, then vertices by first use.
  const size_t index_count = anim.triangles.size();
  std::vector<uint32_t> cache(index_count), indices(index_count), remap(N);
  meshopt_optimizeVertexCache(cache.data(), anim.triangles.data(), index_count, N);
  const uint32_t used = uint32_t(meshopt_optimizeVertexFetchRemap(remap.data(), cache.data(), index_count, N));
  meshopt_remapIndexBuffer(indices.data(), cache.data(), index_count, remap.data());
  std::vector<uint32_t> old_of(used);
  for (uint32_t v = 0; v < N; ++v)
    if (remap[v] != ~0u) old_of[remap[v]] = v;
  p.dropped = N - used;

  // KHR_mesh_quantization as gltfpack's prepareQuantizationPosition: the base box padded by the
  // largest |delta| per axis, one scale (the largest extent), the minimum as offset.
  double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300}, pad[3] = {0, 0, 0};
  for (uint32_t i = 0; i < used; ++i)
    for (int a = 0; a < 3; ++a) {
      const uint32_t v = old_of[i];
      if (deltas) {
        lo[a] = std::min(lo[a], double(anim.vertex(0, v)[a]));
        hi[a] = std::max(hi[a], double(anim.vertex(0, v)[a]));
        for (uint32_t f = 1; f < F; ++f)
          pad[a] = std::max(pad[a], std::abs(double(anim.vertex(f, v)[a]) - anim.vertex(0, v)[a]));
      } else {
        for (uint32_t f = 0; f < F; ++f) {
          lo[a] = std::min(lo[a], double(anim.vertex(f, v)[a]));
          hi[a] = std::max(hi[a], double(anim.vertex(f, v)[a]));
        }
      }
    }
  for (int a = 0; a < 3; ++a) {
    lo[a] -= pad[a];
    hi[a] += pad[a];
  }
  const float scale = float(std::max({hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]}));
  const float rscale = scale == 0.f ? 0.f : 1.f / scale;
  const float offset[3] = {float(lo[0]), float(lo[1]), float(lo[2])};
  const double unit = double(scale) / double((1 << bits) - 1);  // the node scale

  // Base positions (uint16 vec3 + pad) and the morph targets.
  std::vector<uint16_t> base(size_t(used) * 4, 0);
  if (deltas)
    for (uint32_t i = 0; i < used; ++i)
      for (int a = 0; a < 3; ++a)
        base[i * 4 + a] = uint16_t(meshopt_quantizeUnorm((anim.vertex(0, old_of[i])[a] - offset[a]) * rscale, bits));
  const uint32_t first = deltas ? 1 : 0, targets = F - first;
  std::vector<std::vector<int32_t>> target(targets, std::vector<int32_t>(size_t(used) * 4, 0));
  int32_t max_abs = 0;
  for (uint32_t t = 0; t < targets; ++t)
    for (uint32_t i = 0; i < used; ++i)
      for (int a = 0; a < 3; ++a) {
        const float x = anim.vertex(first + t, old_of[i])[a];
        int32_t q;
        if (deltas) {
          const float d = x - anim.vertex(0, old_of[i])[a];
          q = (d >= 0.f ? 1 : -1) * meshopt_quantizeUnorm(std::fabs(d) * rscale, bits);
        } else {
          q = meshopt_quantizeUnorm((x - offset[a]) * rscale, bits);
        }
        target[t][i * 4 + a] = q;
        max_abs = std::max(max_abs, std::abs(q));
      }
  if (max_abs > 32767) {
    p.error = "morph targets overflow int16 at this depth";
    return p;
  }
  p.delta_width = max_abs <= 127 ? 1 : 2;
  const uint32_t stride = p.delta_width == 1 ? 4 : 8;

  Packer pack;
  nlohmann::json accessors = nlohmann::json::array();
  // Vertex buffers: encode, decode back (what a loader gets) and keep the decoded integers.
  std::vector<uint16_t> base_dec(base.size());
  {
    const auto enc = encode_vertices(base.data(), used, 8);
    if (meshopt_decodeVertexBuffer(base_dec.data(), used, 8, enc.data(), enc.size()) != 0) {
      p.error = "meshopt_decodeVertexBuffer failed (base)";
      return p;
    }
    p.vertex_bytes += enc.size();
    int mn[3] = {65535, 65535, 65535}, mx[3] = {0, 0, 0};
    for (uint32_t i = 0; i < used; ++i)
      for (int a = 0; a < 3; ++a) {
        mn[a] = std::min<int>(mn[a], base[i * 4 + a]);
        mx[a] = std::max<int>(mx[a], base[i * 4 + a]);
      }
    const int view = pack.add(enc, uint64_t(used) * 8, used, 8, "ATTRIBUTES", 34962);
    accessors.push_back({{"bufferView", view}, {"componentType", 5123}, {"count", used}, {"type", "VEC3"},
                         {"min", {mn[0], mn[1], mn[2]}}, {"max", {mx[0], mx[1], mx[2]}}});
  }
  std::vector<std::vector<int32_t>> target_dec(targets);
  nlohmann::json target_refs = nlohmann::json::array();
  for (uint32_t t = 0; t < targets; ++t) {
    std::vector<uint8_t> raw(size_t(used) * stride), dec(raw.size());
    for (size_t j = 0; j < size_t(used) * 4; ++j) {
      if (p.delta_width == 1) {
        raw[j] = uint8_t(int8_t(target[t][j]));
      } else {
        const int16_t v = int16_t(target[t][j]);
        std::memcpy(&raw[j * 2], &v, 2);
      }
    }
    const auto enc = encode_vertices(raw.data(), used, stride);
    if (meshopt_decodeVertexBuffer(dec.data(), used, stride, enc.data(), enc.size()) != 0) {
      p.error = "meshopt_decodeVertexBuffer failed (target)";
      return p;
    }
    p.vertex_bytes += enc.size();
    target_dec[t].resize(size_t(used) * 4);
    int mn[3] = {1 << 20, 1 << 20, 1 << 20}, mx[3] = {-(1 << 20), -(1 << 20), -(1 << 20)};
    for (size_t j = 0; j < size_t(used) * 4; ++j) {
      int16_t v;
      if (p.delta_width == 1) {
        v = int8_t(dec[j]);
      } else {
        std::memcpy(&v, &dec[j * 2], 2);
      }
      target_dec[t][j] = v;
      if (j % 4 < 3) {
        mn[j % 4] = std::min<int>(mn[j % 4], v);
        mx[j % 4] = std::max<int>(mx[j % 4], v);
      }
    }
    const int view = pack.add(enc, raw.size(), used, stride, "ATTRIBUTES", 34962);
    accessors.push_back({{"bufferView", view}, {"componentType", p.delta_width == 1 ? 5120 : 5122},
                         {"count", used}, {"type", "VEC3"}, {"min", {mn[0], mn[1], mn[2]}},
                         {"max", {mx[0], mx[1], mx[2]}}});
    target_refs.push_back({{"POSITION", accessors.size() - 1}});
  }
  // Indices, once, through the index codec.
  {
    meshopt_encodeIndexVersion(1);
    std::vector<uint8_t> enc(meshopt_encodeIndexBufferBound(index_count, used));
    enc.resize(meshopt_encodeIndexBuffer(enc.data(), enc.size(), indices.data(), index_count));
    p.index_bytes = enc.size();
    const bool wide = used >= 65535;
    const int view = pack.add(enc, index_count * (wide ? 4 : 2), uint32_t(index_count), wide ? 4 : 2, "TRIANGLES",
                              34963);
    accessors.push_back({{"bufferView", view}, {"componentType", wide ? 5125 : 5123}, {"count", index_count},
                         {"type", "SCALAR"}});
  }
  // The animation: STEP keys at the frame rate, one-hot weights.
  {
    std::vector<float> times(F), weights(size_t(F) * targets, 0.f);
    for (uint32_t f = 0; f < F; ++f) {
      times[f] = float(f) / anim.frame_rate;
      if (f >= first) weights[size_t(f) * targets + (f - first)] = 1.f;
    }
    const auto enc_t = encode_vertices(times.data(), F, 4);
    const auto enc_w = encode_vertices(weights.data(), weights.size(), 4);
    p.animation_bytes = enc_t.size() + enc_w.size();
    const int vt = pack.add(enc_t, uint64_t(F) * 4, F, 4, "ATTRIBUTES", 0);
    accessors.push_back({{"bufferView", vt}, {"componentType", 5126}, {"count", F}, {"type", "SCALAR"},
                         {"min", {0.0}}, {"max", {times.back()}}});
    const int vw = pack.add(enc_w, weights.size() * 4, uint32_t(weights.size()), 4, "ATTRIBUTES", 0);
    accessors.push_back({{"bufferView", vw}, {"componentType", 5126}, {"count", weights.size()}, {"type", "SCALAR"}});
  }
  const size_t n_acc = accessors.size();
  nlohmann::json gltf = {
      {"asset", {{"version", "2.0"}, {"generator", "mocast bench_codec (gltfpack layout)"}}},
      {"extensionsUsed", {"KHR_mesh_quantization", "EXT_meshopt_compression"}},
      {"extensionsRequired", {"KHR_mesh_quantization", "EXT_meshopt_compression"}},
      {"buffers",
       {{{"byteLength", pack.bin.size()}},
        {{"byteLength", pack.fallback}, {"extensions", {{"EXT_meshopt_compression", {{"fallback", true}}}}}}}},
      {"bufferViews", pack.views},
      {"accessors", accessors},
      {"meshes",
       {{{"primitives",
          {{{"attributes", {{"POSITION", 0}}}, {"indices", n_acc - 3}, {"targets", target_refs}, {"mode", 4}}}},
         {"weights", std::vector<int>(targets, 0)}}}},
      {"nodes",
       {{{"mesh", 0}, {"translation", {offset[0], offset[1], offset[2]}}, {"scale", {unit, unit, unit}}}}},
      {"scenes", {{{"nodes", {0}}}}},
      {"scene", 0},
      {"animations",
       {{{"samplers", {{{"input", n_acc - 2}, {"output", n_acc - 1}, {"interpolation", "STEP"}}}},
         {"channels", {{{"sampler", 0}, {"target", {{"node", 0}, {"path", "weights"}}}}}}}}}};
  std::string json = gltf.dump();
  while (json.size() % 4) json.push_back(' ');
  while (pack.bin.size() % 4) pack.bin.push_back(0);
  p.json_bytes = json.size();

  std::vector<uint8_t> glb;
  auto u32 = [&](uint32_t v) {
    for (int i = 0; i < 4; ++i) glb.push_back(uint8_t(v >> (8 * i)));
  };
  u32(0x46546C67);  // "glTF"
  u32(2);
  u32(uint32_t(12 + 8 + json.size() + 8 + pack.bin.size()));
  u32(uint32_t(json.size()));
  u32(0x4E4F534A);  // "JSON"
  glb.insert(glb.end(), json.begin(), json.end());
  u32(uint32_t(pack.bin.size()));
  u32(0x004E4942);  // "BIN\0"
  glb.insert(glb.end(), pack.bin.begin(), pack.bin.end());
  p.glb_bytes = glb.size();
  p.bytes = zstd_compress(glb.data(), glb.size(), kZstdLevel).size();
  p.bpvf = bits_per_vertex_frame(p.bytes, N, F);

  // What a renderer shows at frame f: (base + target_f) * unit + offset, in float.
  std::vector<float> shown(anim.positions);  // dropped vertices keep their original positions
  for (uint32_t f = 0; f < F; ++f)
    for (uint32_t i = 0; i < used; ++i)
      for (int a = 0; a < 3; ++a) {
        double q = base_dec[i * 4 + a];
        if (f >= first) q += target_dec[f - first][i * 4 + a];
        shown[(size_t(f) * N + old_of[i]) * 3 + a] = float(q * unit + offset[a]);
      }
  p.kg = kg_error(anim.positions.data(), shown.data(), N, F);
  p.ok = true;
  return p;
}

}  // namespace mocast::bench
