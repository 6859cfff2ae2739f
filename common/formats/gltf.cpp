// The one translation unit that compiles tinygltf. Images are never needed (only geometry and
// animation are read), so stb_image is left out and image loading is a no-op. tinygltf includes
// the system <nlohmann/json.hpp> (Debian's nlohmann-json3-dev), with hidden visibility.
#define TINYGLTF_IMPLEMENTATION
#define TINYGLTF_NO_STB_IMAGE
#define TINYGLTF_NO_STB_IMAGE_WRITE
#define TINYGLTF_NO_EXTERNAL_IMAGE
#include "common/formats/gltf.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>
#include <sstream>

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wshadow"
#pragma GCC diagnostic ignored "-Wunused-parameter"
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#include <tiny_gltf.h>
#pragma GCC diagnostic pop

#include "common/atomic_file.h"
#include "common/formats/format_util.h"

namespace mocast::formats {

namespace {

constexpr uint32_t kGlbMagic = 0x46546C67;      // "glTF"
constexpr uint32_t kChunkJson = 0x4E4F534A;     // "JSON"
constexpr uint64_t kGlbHeaderSize = 12;
constexpr uint64_t kChunkHeaderSize = 8;
constexpr double kFrameCountSlack = 1e-4;       // frames; see gltf.h
constexpr double kKeySnap = 1e-5;               // seconds; see gltf.h

// ---------------------------------------------------------------------------------------------
// Loading
// ---------------------------------------------------------------------------------------------

// Checks the GLB header and walks the chunk table, so that a truncated or inconsistent file
// gets a precise error before tinygltf sees it. Returns the byte length declared by the header.
StatusOr<uint32_t> check_glb_layout(const ByteReader& bytes, const std::string& path) {
  uint32_t magic = 0, version = 0, length = 0;
  if (!bytes.u32_at(0, magic) || !bytes.u32_at(4, version) || !bytes.u32_at(8, length)) {
    return make_error(ErrorCode::kTruncated, path + ": file of " + std::to_string(bytes.size()) +
                                                 " bytes is shorter than the 12-byte GLB header");
  }
  if (magic != kGlbMagic) return make_error(ErrorCode::kParse, path + ": " + field_at("magic", 0) + " is not \"glTF\"");
  if (version != 2) {
    return make_error(ErrorCode::kVersion, path + ": " + field_at("version", 4) + ": GLB version " +
                                               std::to_string(version) + ", expected 2");
  }
  if (length > bytes.size()) {
    return make_error(ErrorCode::kTruncated,
                      path + ": " + field_at("length", 8) + ": the header declares " +
                          std::to_string(length) + " bytes but the file has " +
                          std::to_string(bytes.size()));
  }
  const ByteReader glb(bytes.data(), length);
  uint64_t offset = kGlbHeaderSize;
  for (int chunk = 0; offset < length; ++chunk) {
    uint32_t chunk_length = 0, chunk_type = 0;
    if (!glb.u32_at(offset, chunk_length) || !glb.u32_at(offset + 4, chunk_type)) {
      return make_error(ErrorCode::kTruncated, path + ": chunk " + std::to_string(chunk) +
                                                   " header at offset " + std::to_string(offset) +
                                                   " ends past the declared length");
    }
    if (chunk == 0 && chunk_type != kChunkJson) {
      return make_error(ErrorCode::kParse, path + ": " + field_at("chunk 0 type", offset + 4) +
                                               " is not JSON");
    }
    if (!glb.contains(offset + kChunkHeaderSize, chunk_length)) {
      return make_error(ErrorCode::kTruncated,
                        path + ": chunk " + std::to_string(chunk) + " " +
                            field_at("chunkLength", offset) + ": " + std::to_string(chunk_length) +
                            " bytes run past the end of the data (" + std::to_string(length) +
                            " bytes)");
    }
    offset += kChunkHeaderSize + chunk_length;
  }
  if (offset == kGlbHeaderSize) {
    return make_error(ErrorCode::kTruncated, path + ": GLB has no JSON chunk");
  }
  return length;
}

// Images are irrelevant here; accepting them unread lets textured files load.
bool skip_image(tinygltf::Image*, const int, std::string*, std::string*, int, int,
                const unsigned char*, int, void*) {
  return true;
}

// The JSON of a .glb: the first chunk, located by check_glb_layout.
std::string_view glb_json_chunk(const ByteReader& bytes) {
  uint32_t length = 0;
  if (!bytes.u32_at(kGlbHeaderSize, length)) return {};
  return {reinterpret_cast<const char*>(bytes.data()) + kGlbHeaderSize + kChunkHeaderSize, length};
}

// Buffers named by a relative URI are read through read_file_bytes, which refuses what is not
// a regular file (a FIFO there would block tinygltf's reader forever).
bool read_whole_file(std::vector<unsigned char>* out, std::string* err, const std::string& path, void*) {
  StatusOr<std::vector<uint8_t>> bytes = read_file_bytes(path);
  if (!bytes.ok()) {
    if (err) *err += bytes.status().message() + "\n";
    return false;
  }
  *out = std::move(bytes).value();
  return true;
}

StatusOr<tinygltf::Model> load_model(const std::string& path, const InputLimits& limits) {
  MOCAST_ASSIGN_OR_RETURN(std::vector<uint8_t> data, read_file_bytes(path));
  if (data.size() > UINT32_MAX) return make_error(ErrorCode::kLimit, path + ": larger than 4 GiB");
  const ByteReader bytes(data.data(), data.size());
  // A .glb is binary even when too short to show its magic, so a cut file reads as truncated.
  const bool binary = lower_extension(path) == ".glb" ||
                      (data.size() >= 4 && std::memcmp(data.data(), "glTF", 4) == 0);

  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(&skip_image, nullptr);
  loader.SetFsCallbacks({&tinygltf::FileExists, &tinygltf::ExpandFilePath, &read_whole_file,
                         &tinygltf::WriteWholeFile, nullptr});
  tinygltf::Model model;
  std::string err, warn;
  const std::string base_dir = std::filesystem::path(path).parent_path().string();
  bool loaded = false;
  try {
    if (binary) {
      MOCAST_ASSIGN_OR_RETURN(uint32_t length, check_glb_layout(bytes, path));
      // nlohmann::json parses recursively: a deep nest overflows the stack, so it is refused
      // before the parser sees it.
      MOCAST_RETURN_IF_ERROR(check_json_depth(glb_json_chunk(bytes), limits, path));
      loaded = loader.LoadBinaryFromMemory(&model, &err, &warn, data.data(), length, base_dir);
    } else {
      MOCAST_RETURN_IF_ERROR(
          check_json_depth({reinterpret_cast<const char*>(data.data()), data.size()}, limits, path));
      loaded = loader.LoadASCIIFromString(&model, &err, &warn,
                                          reinterpret_cast<const char*>(data.data()),
                                          uint32_t(data.size()), base_dir);
    }
  } catch (const std::exception& e) {
    // tinygltf mostly reports errors through `err`; a JSON type mismatch can still throw.
    return make_error(ErrorCode::kParse, path + ": " + e.what());
  }
  if (!loaded) {
    while (!err.empty() && (err.back() == '\n' || err.back() == ' ')) err.pop_back();
    return make_error(ErrorCode::kParse, path + ": " + (err.empty() ? "not valid glTF" : err));
  }
  return model;
}

// ---------------------------------------------------------------------------------------------
// Accessors
// ---------------------------------------------------------------------------------------------

// An accessor's elements located inside its buffer, every byte checked.
struct AccessorBytes {
  const uint8_t* first = nullptr;  // nullptr: no buffer view, the values are all zero
  uint64_t stride = 0;
  uint64_t count = 0;
  int component_type = 0;
  int components = 0;
  bool normalized = false;
};

StatusOr<AccessorBytes> locate_accessor(const tinygltf::Model& model, int index,
                                        const std::string& what) {
  const std::string where = "accessor " + std::to_string(index) + " (" + what + ")";
  if (index < 0 || size_t(index) >= model.accessors.size()) {
    return make_error(ErrorCode::kInvalid, where + " does not exist");
  }
  const tinygltf::Accessor& accessor = model.accessors[size_t(index)];
  if (accessor.sparse.isSparse) {
    return make_error(ErrorCode::kUnsupported, where + " is sparse");
  }
  AccessorBytes out;
  out.count = accessor.count;
  out.component_type = accessor.componentType;
  out.components = tinygltf::GetNumComponentsInType(uint32_t(accessor.type));
  out.normalized = accessor.normalized;
  const int component_size = tinygltf::GetComponentSizeInBytes(uint32_t(accessor.componentType));
  if (out.components <= 0 || component_size <= 0) {
    return make_error(ErrorCode::kInvalid, where + " has an unknown type or component type");
  }
  if (accessor.bufferView < 0) return out;  // glTF: no view means zeros
  if (size_t(accessor.bufferView) >= model.bufferViews.size()) {
    return make_error(ErrorCode::kInvalid, where + " uses buffer view " +
                                               std::to_string(accessor.bufferView) +
                                               ", which does not exist");
  }
  const tinygltf::BufferView& view = model.bufferViews[size_t(accessor.bufferView)];
  if (view.buffer < 0 || size_t(view.buffer) >= model.buffers.size()) {
    return make_error(ErrorCode::kInvalid, where + ": its buffer view uses a missing buffer");
  }
  const std::vector<unsigned char>& buffer = model.buffers[size_t(view.buffer)].data;
  const ByteReader buffer_bytes(buffer.data(), buffer.size());
  if (!buffer_bytes.contains(view.byteOffset, view.byteLength)) {
    return make_error(ErrorCode::kTruncated,
                      where + ": buffer view " + std::to_string(accessor.bufferView) +
                          " runs past the end of its buffer (" + std::to_string(buffer.size()) +
                          " bytes)");
  }
  const uint64_t element_size = uint64_t(component_size) * uint64_t(out.components);
  out.stride = view.byteStride != 0 ? view.byteStride : element_size;
  if (out.stride < element_size) {
    return make_error(ErrorCode::kInvalid, where + ": byteStride " + std::to_string(out.stride) +
                                               " is smaller than an element");
  }
  // count <= byteLength first, so that the products below cannot overflow.
  const ByteReader view_bytes(buffer.data() + view.byteOffset, view.byteLength);
  const bool fits = out.count == 0 ||
                    (out.count <= view.byteLength &&
                     view_bytes.contains(accessor.byteOffset,
                                         (out.count - 1) * out.stride + element_size));
  if (!fits) {
    return make_error(ErrorCode::kTruncated,
                      where + ": " + std::to_string(out.count) + " elements at byteOffset " +
                          std::to_string(accessor.byteOffset) + " run past its buffer view (" +
                          std::to_string(view.byteLength) + " bytes)");
  }
  out.first = view_bytes.data() + accessor.byteOffset;
  return out;
}

float component_as_float(const uint8_t* p, int component_type, bool normalized) {
  switch (component_type) {
    case TINYGLTF_COMPONENT_TYPE_FLOAT: {
      float v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return normalized ? float(*p) / 255.0f : float(*p);
    case TINYGLTF_COMPONENT_TYPE_BYTE: {
      const float v = float(int8_t(*p));
      return normalized ? std::max(v / 127.0f, -1.0f) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
      uint16_t v;
      std::memcpy(&v, p, 2);
      return normalized ? float(v) / 65535.0f : float(v);
    }
    case TINYGLTF_COMPONENT_TYPE_SHORT: {
      int16_t v;
      std::memcpy(&v, p, 2);
      return normalized ? std::max(float(v) / 32767.0f, -1.0f) : float(v);
    }
    default: return 0.0f;  // excluded by the callers
  }
}

// Reads a float accessor (or, when `allow_normalized`, a normalized integer one) of
// `components` components per element into `out`.
Status read_floats(const tinygltf::Model& model, int index, int components, bool allow_normalized,
                   const std::string& what, std::vector<float>& out) {
  MOCAST_ASSIGN_OR_RETURN(AccessorBytes a, locate_accessor(model, index, what));
  const bool is_float = a.component_type == TINYGLTF_COMPONENT_TYPE_FLOAT;
  const bool is_normalized_int = allow_normalized && a.normalized &&
                                 a.component_type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
  if (a.components != components || !(is_float || is_normalized_int)) {
    return make_error(ErrorCode::kUnsupported,
                      "accessor " + std::to_string(index) + " (" + what + ") must hold " +
                          std::to_string(components) + "-component floats");
  }
  const int component_size = tinygltf::GetComponentSizeInBytes(uint32_t(a.component_type));
  out.assign(a.count * uint64_t(components), 0.0f);
  if (a.first == nullptr) return {};
  for (uint64_t i = 0; i < a.count; ++i) {
    const uint8_t* element = a.first + i * a.stride;
    for (int c = 0; c < components; ++c) {
      out[i * uint64_t(components) + uint64_t(c)] =
          component_as_float(element + c * component_size, a.component_type, a.normalized);
    }
  }
  for (size_t i = 0; i < out.size(); ++i) {
    if (!std::isfinite(out[i])) {
      return make_error(ErrorCode::kInvalid, "accessor " + std::to_string(index) + " (" + what +
                                                 ") holds a non-finite value at element " +
                                                 std::to_string(i / size_t(components)));
    }
  }
  return {};
}

Status read_indices(const tinygltf::Model& model, int index, uint32_t num_vertices,
                    std::vector<uint32_t>& out) {
  MOCAST_ASSIGN_OR_RETURN(AccessorBytes a, locate_accessor(model, index, "indices"));
  if (a.components != 1 || a.first == nullptr ||
      (a.component_type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE &&
       a.component_type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
       a.component_type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT)) {
    return make_error(ErrorCode::kInvalid, "accessor " + std::to_string(index) +
                                               " (indices) must be unsigned integer scalars");
  }
  if (a.count % 3 != 0) {
    return make_error(ErrorCode::kInvalid, "accessor " + std::to_string(index) + " (indices) has " +
                                               std::to_string(a.count) +
                                               " indices, not a multiple of 3");
  }
  out.resize(a.count);
  for (uint64_t i = 0; i < a.count; ++i) {
    const uint8_t* p = a.first + i * a.stride;
    uint32_t value = 0;
    if (a.component_type == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE) {
      value = *p;
    } else if (a.component_type == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT) {
      uint16_t v;
      std::memcpy(&v, p, 2);
      value = v;
    } else {
      std::memcpy(&value, p, 4);
    }
    if (value >= num_vertices) {
      return make_error(ErrorCode::kInvalid, "accessor " + std::to_string(index) + " (indices): index " +
                                                 std::to_string(value) + " at element " +
                                                 std::to_string(i) + " is out of range (" +
                                                 std::to_string(num_vertices) + " vertices)");
    }
    out[i] = value;
  }
  return {};
}

// ---------------------------------------------------------------------------------------------
// The morph mesh and its weights
// ---------------------------------------------------------------------------------------------

struct MorphMesh {
  int mesh = -1;
  std::vector<float> base;                  // 3 per vertex
  std::vector<std::vector<float>> targets;  // per target, 3 per vertex (displacements)
  std::vector<uint32_t> triangles;
  uint32_t num_vertices() const { return uint32_t(base.size() / 3); }
};

struct WeightTrack {
  std::vector<float> times;    // key times, non-decreasing
  std::vector<float> weights;  // times.size() rows of one weight per target
  bool step = false;
};

StatusOr<MorphMesh> read_morph_mesh(const tinygltf::Model& model) {
  for (size_t m = 0; m < model.meshes.size(); ++m) {
    for (size_t p = 0; p < model.meshes[m].primitives.size(); ++p) {
      const tinygltf::Primitive& prim = model.meshes[m].primitives[p];
      if (prim.targets.empty() || !prim.targets[0].count("POSITION")) continue;
      const std::string where = "mesh " + std::to_string(m) + " primitive " + std::to_string(p);
      if (prim.mode != -1 && prim.mode != TINYGLTF_MODE_TRIANGLES) {
        return make_error(ErrorCode::kUnsupported,
                          where + ": mode " + std::to_string(prim.mode) + " (only TRIANGLES)");
      }
      const auto position = prim.attributes.find("POSITION");
      if (position == prim.attributes.end()) {
        return make_error(ErrorCode::kInvalid, where + " has no POSITION attribute");
      }
      MorphMesh out;
      out.mesh = int(m);
      MOCAST_RETURN_IF_ERROR(read_floats(model, position->second, 3, false, where + " POSITION", out.base));
      if (out.base.empty()) return make_error(ErrorCode::kInvalid, where + " has no vertices");
      if (out.base.size() / 3 > UINT32_MAX) return make_error(ErrorCode::kLimit, where + ": too many vertices");
      for (size_t t = 0; t < prim.targets.size(); ++t) {
        const std::string what = where + " target " + std::to_string(t) + " POSITION";
        const auto target = prim.targets[t].find("POSITION");
        out.targets.emplace_back();
        if (target == prim.targets[t].end()) {  // a target that moves other attributes only
          out.targets.back().assign(out.base.size(), 0.0f);
          continue;
        }
        MOCAST_RETURN_IF_ERROR(read_floats(model, target->second, 3, false, what, out.targets.back()));
        if (out.targets.back().size() != out.base.size()) {
          return make_error(ErrorCode::kInvalid, what + " has " +
                                                     std::to_string(out.targets.back().size() / 3) +
                                                     " vertices, the base has " +
                                                     std::to_string(out.base.size() / 3));
        }
      }
      if (prim.indices >= 0) {
        MOCAST_RETURN_IF_ERROR(read_indices(model, prim.indices, out.num_vertices(), out.triangles));
      } else {
        if (out.num_vertices() % 3 != 0) {
          return make_error(ErrorCode::kInvalid, where + ": without indices the vertex count " +
                                                     std::to_string(out.num_vertices()) +
                                                     " must be a multiple of 3");
        }
        out.triangles.resize(out.num_vertices());
        for (uint32_t i = 0; i < out.num_vertices(); ++i) out.triangles[i] = i;
      }
      return out;
    }
  }
  return make_error(ErrorCode::kUnsupported, "no mesh primitive has POSITION morph targets");
}

Status no_weights_animation(const std::string& detail) {
  return make_error(ErrorCode::kUnsupported, "no morph-target weights animation (" + detail + ")");
}

StatusOr<WeightTrack> read_weight_track(const tinygltf::Model& model, const MorphMesh& mesh,
                                        int animation_index) {
  if (model.animations.empty()) return no_weights_animation("the file has no animations");
  if (animation_index < 0 || size_t(animation_index) >= model.animations.size()) {
    return make_error(ErrorCode::kUsage, "animation " + std::to_string(animation_index) +
                                             " requested but the file has " +
                                             std::to_string(model.animations.size()));
  }
  const tinygltf::Animation& animation = model.animations[size_t(animation_index)];
  for (const tinygltf::AnimationChannel& channel : animation.channels) {
    if (channel.target_path != "weights") continue;
    if (channel.target_node < 0 || size_t(channel.target_node) >= model.nodes.size()) continue;
    if (model.nodes[size_t(channel.target_node)].mesh != mesh.mesh) continue;
    if (channel.sampler < 0 || size_t(channel.sampler) >= animation.samplers.size()) {
      return make_error(ErrorCode::kInvalid, "weights channel uses a missing sampler " +
                                                 std::to_string(channel.sampler));
    }
    const tinygltf::AnimationSampler& sampler = animation.samplers[size_t(channel.sampler)];
    WeightTrack track;
    if (sampler.interpolation == "STEP") {
      track.step = true;
    } else if (sampler.interpolation != "LINEAR" && !sampler.interpolation.empty()) {
      return make_error(ErrorCode::kUnsupported,
                        "weights sampler interpolation " + sampler.interpolation +
                            " (LINEAR and STEP are supported)");
    }
    MOCAST_RETURN_IF_ERROR(read_floats(model, sampler.input, 1, false, "weights key times", track.times));
    MOCAST_RETURN_IF_ERROR(read_floats(model, sampler.output, 1, true, "weights values", track.weights));
    if (track.times.empty()) return make_error(ErrorCode::kInvalid, "weights sampler has no keys");
    if (track.weights.size() != track.times.size() * mesh.targets.size()) {
      return make_error(ErrorCode::kInvalid,
                        "weights sampler has " + std::to_string(track.weights.size()) +
                            " values for " + std::to_string(track.times.size()) + " keys x " +
                            std::to_string(mesh.targets.size()) + " targets");
    }
    for (size_t k = 1; k < track.times.size(); ++k) {
      if (track.times[k] < track.times[k - 1]) {
        return make_error(ErrorCode::kInvalid, "weights key times decrease at key " + std::to_string(k));
      }
    }
    return track;
  }
  return no_weights_animation("animation " + std::to_string(animation_index) +
                              " has no weights channel for mesh " + std::to_string(mesh.mesh));
}

// ---------------------------------------------------------------------------------------------
// Baking
// ---------------------------------------------------------------------------------------------

// The weights at time t (rules in gltf.h) written to `out` (one per target).
void weights_at(const WeightTrack& track, double t, size_t targets, std::vector<float>& out) {
  const std::vector<float>& times = track.times;
  auto row = [&](size_t k) { return track.weights.begin() + std::ptrdiff_t(k * targets); };
  auto copy_row = [&](size_t k) { std::copy(row(k), row(k) + std::ptrdiff_t(targets), out.begin()); };
  if (t <= double(times.front()) + kKeySnap) return copy_row(0);
  if (t >= double(times.back()) - kKeySnap) return copy_row(times.size() - 1);
  // Last key at or before t; times.front() < t < times.back() here, so k + 1 exists.
  const auto after = std::upper_bound(times.begin(), times.end(), t,
                                      [](double value, float key) { return value < double(key); });
  const size_t k = size_t(after - times.begin()) - 1;
  const double t0 = times[k], t1 = times[k + 1];
  if (t - t0 <= kKeySnap) return copy_row(k);
  if (t1 - t <= kKeySnap) return copy_row(k + 1);
  if (track.step) return copy_row(k);
  const float a = float((t - t0) / (t1 - t0));
  for (size_t j = 0; j < targets; ++j) {
    out[j] = (1.0f - a) * row(k)[std::ptrdiff_t(j)] + a * row(k + 1)[std::ptrdiff_t(j)];
  }
}

void bake(const MorphMesh& mesh, const WeightTrack& track, float frame_rate, Animation& anim) {
  std::vector<float> weights(mesh.targets.size());
  const size_t floats = mesh.base.size();
  for (uint32_t f = 0; f < anim.num_frames; ++f) {
    weights_at(track, double(f) / double(frame_rate), mesh.targets.size(), weights);
    float* out = anim.frame(f);
    std::copy(mesh.base.begin(), mesh.base.end(), out);
    for (size_t k = 0; k < mesh.targets.size(); ++k) {
      if (weights[k] == 0.0f) continue;  // also keeps key poses exact (see gltf.h)
      const float w = weights[k];
      const float* target = mesh.targets[k].data();
      for (size_t i = 0; i < floats; ++i) out[i] += w * target[i];
    }
  }
}

std::string short_number(double value) {
  char text[32];
  std::snprintf(text, sizeof(text), "%g", value);
  return text;
}

}  // namespace

uint32_t gltf_baked_frame_count(double duration, double frame_rate) {
  if (!(duration > 0)) return 1;
  const double frames = std::floor(duration * frame_rate + kFrameCountSlack) + 1.0;
  return frames >= double(UINT32_MAX) ? UINT32_MAX : uint32_t(frames);
}

StatusOr<Animation> read_gltf(const std::string& path, const ReadOptions& options) {
  const float rate = options.gltf_frame_rate;
  if (!(rate > 0) || !std::isfinite(rate)) {
    return make_error(ErrorCode::kUsage, "glTF bake frame rate must be positive and finite");
  }
  MOCAST_ASSIGN_OR_RETURN(tinygltf::Model model, load_model(path, options.limits));
  auto in_file = [&](const Status& status) { return status.with_context(path); };
  StatusOr<MorphMesh> mesh = read_morph_mesh(model);
  if (!mesh.ok()) return in_file(mesh.status());
  StatusOr<WeightTrack> track = read_weight_track(model, *mesh, options.gltf_animation);
  if (!track.ok()) return in_file(track.status());

  // The key times decide the frame count: a 1 KB file with a last key at 1e6 s would bake
  // 30 million frames. Checked before the positions are allocated.
  const uint32_t frames = gltf_baked_frame_count(track->times.back(), rate);
  MOCAST_RETURN_IF_ERROR(check_animation_size(
      mesh->num_vertices(), frames, options.limits,
      path + ": the animation lasts " + short_number(track->times.back()) + " s, at " +
          short_number(rate) + " fps"));
  Animation anim;
  anim.name = path_stem(path);
  anim.source_format = "gltf";
  anim.frame_rate = rate;
  anim.num_vertices = mesh->num_vertices();
  anim.num_frames = frames;
  anim.allocate_positions();
  bake(*mesh, *track, rate, anim);
  anim.triangles = std::move(mesh->triangles);
  MOCAST_RETURN_IF_ERROR(in_file(validate_status(anim)));
  return anim;
}

}  // namespace mocast::formats

// ---------------------------------------------------------------------------------------------
// Writing
// ---------------------------------------------------------------------------------------------

namespace mocast {

namespace {

// Appends `bytes` to buffer 0 as a new buffer view (4-byte aligned, as accessors of floats and
// uint32 need) and returns the view's index.
int add_buffer_view(tinygltf::Model& model, const void* bytes, size_t size, int target) {
  std::vector<unsigned char>& data = model.buffers[0].data;
  data.resize((data.size() + 3) & ~size_t(3), 0);
  tinygltf::BufferView view;
  view.buffer = 0;
  view.byteOffset = data.size();
  view.byteLength = size;
  view.target = target;
  const auto* p = static_cast<const unsigned char*>(bytes);
  data.insert(data.end(), p, p + size);
  model.bufferViews.push_back(view);
  return int(model.bufferViews.size()) - 1;
}

int add_accessor(tinygltf::Model& model, int view, int component_type, size_t count, int type,
                 std::vector<double> min = {}, std::vector<double> max = {}) {
  tinygltf::Accessor accessor;
  accessor.bufferView = view;
  accessor.componentType = component_type;
  accessor.count = count;
  accessor.type = type;
  accessor.minValues = std::move(min);
  accessor.maxValues = std::move(max);
  model.accessors.push_back(accessor);
  return int(model.accessors.size()) - 1;
}

// A VEC3 float accessor over `values` (3 per vertex) with the min/max the spec requires of
// POSITION accessors (also of morph target POSITION displacements).
int add_vec3_accessor(tinygltf::Model& model, const std::vector<float>& values) {
  std::vector<double> lo(3, 0.0), hi(3, 0.0);
  for (size_t i = 0; i < values.size(); ++i) {
    const int axis = int(i % 3);
    if (i < 3 || values[i] < lo[axis]) lo[axis] = values[i];
    if (i < 3 || values[i] > hi[axis]) hi[axis] = values[i];
  }
  const int view = add_buffer_view(model, values.data(), values.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER);
  return add_accessor(model, view, TINYGLTF_COMPONENT_TYPE_FLOAT, values.size() / 3, TINYGLTF_TYPE_VEC3,
                      std::move(lo), std::move(hi));
}

}  // namespace

Status write_gltf(const Animation& anim, const std::string& path, const WriteOptions& options) {
  MOCAST_RETURN_IF_ERROR(validate_status(anim).with_context("cannot write " + path));
  if (!(anim.frame_rate > 0) || !std::isfinite(anim.frame_rate)) {
    return make_error(ErrorCode::kInvalid, path + ": the frame rate must be positive to time the weights");
  }
  const uint64_t n = anim.num_vertices, f = anim.num_frames;
  // Positions (frame 0 plus F - 1 targets; the frame-0 target is all zeros), indices, the F x F
  // weights and the times: all must fit a GLB's 32-bit lengths.
  const uint64_t payload = f * n * 12 + anim.triangles.size() * 4 + f * f * 4 + f * 4 + n * 12;
  if (payload >= (uint64_t(1) << 32) - (uint64_t(1) << 24)) {
    return make_error(ErrorCode::kLimit, path + ": " + std::to_string(f) + " frames of " +
                                             std::to_string(n) + " vertices exceed a GLB's 4 GiB");
  }
  MOCAST_RETURN_IF_ERROR(formats::check_output_file(path, options.overwrite));
  const bool binary = formats::lower_extension(path) == ".glb";

  tinygltf::Model model;
  model.asset.version = "2.0";
  model.asset.generator = "mocast";
  model.buffers.resize(1);

  tinygltf::Primitive primitive;
  primitive.mode = TINYGLTF_MODE_TRIANGLES;
  const std::vector<float> base(anim.frame(0), anim.frame(0) + n * 3);
  primitive.attributes["POSITION"] = add_vec3_accessor(model, base);
  const int index_view = add_buffer_view(model, anim.triangles.data(), anim.triangles.size() * 4,
                                         TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
  primitive.indices = add_accessor(model, index_view, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT,
                                   anim.triangles.size(), TINYGLTF_TYPE_SCALAR);
  // One target per frame, as three.js's MDDLoader builds them: frame k is the base plus target
  // k at weight 1, every other weight 0. glTF targets are displacements from the base.
  std::vector<float> delta(n * 3);
  for (uint32_t k = 0; k < f; ++k) {
    const float* p = anim.frame(k);
    for (size_t i = 0; i < n * 3; ++i) delta[i] = p[i] - base[i];
    primitive.targets.push_back({{"POSITION", add_vec3_accessor(model, delta)}});
  }
  tinygltf::Mesh mesh;
  mesh.name = anim.name;
  mesh.weights.assign(f, 0.0);
  mesh.weights[0] = 1.0;
  mesh.primitives.push_back(std::move(primitive));
  model.meshes.push_back(std::move(mesh));

  tinygltf::Node node;
  node.name = anim.name;
  node.mesh = 0;
  model.nodes.push_back(node);
  tinygltf::Scene scene;
  scene.nodes = {0};
  model.scenes.push_back(scene);
  model.defaultScene = 0;

  // The weights track: key k at k / rate is one-hot on target k; LINEAR blends neighbouring
  // frames in between (MDDLoader's NumberKeyframeTrack does the same).
  std::vector<float> times(f), weights(f * f, 0.0f);
  for (uint32_t k = 0; k < f; ++k) {
    times[k] = float(double(k) / double(anim.frame_rate));
    weights[size_t(k) * f + k] = 1.0f;
  }
  const int time_view = add_buffer_view(model, times.data(), times.size() * 4, 0);
  const int time_accessor = add_accessor(model, time_view, TINYGLTF_COMPONENT_TYPE_FLOAT, f, TINYGLTF_TYPE_SCALAR,
                                         {double(times.front())}, {double(times.back())});
  const int weight_view = add_buffer_view(model, weights.data(), weights.size() * 4, 0);
  const int weight_accessor =
      add_accessor(model, weight_view, TINYGLTF_COMPONENT_TYPE_FLOAT, weights.size(), TINYGLTF_TYPE_SCALAR);
  tinygltf::AnimationSampler sampler;
  sampler.input = time_accessor;
  sampler.output = weight_accessor;
  sampler.interpolation = "LINEAR";
  tinygltf::AnimationChannel channel;
  channel.sampler = 0;
  channel.target_node = 0;
  channel.target_path = "weights";
  tinygltf::Animation animation;
  animation.name = anim.name.empty() ? "animation" : anim.name;
  animation.samplers.push_back(sampler);
  animation.channels.push_back(channel);
  model.animations.push_back(std::move(animation));
  model.buffers[0].data.resize((model.buffers[0].data.size() + 3) & ~size_t(3), 0);

  std::ostringstream out;
  tinygltf::TinyGLTF writer;
  if (!writer.WriteGltfSceneToStream(&model, out, /*prettyPrint=*/!binary, /*writeBinary=*/binary)) {
    return make_error(ErrorCode::kIo, path + ": tinygltf could not serialise the model");
  }
  const std::string bytes = out.str();
  return write_file_atomically(path, bytes.data(), bytes.size(), options.overwrite);
}

}  // namespace mocast
