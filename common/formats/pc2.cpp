#include "common/formats/pc2.h"

#include <cmath>
#include <cstring>
#include <filesystem>

#include "common/atomic_file.h"
#include "common/formats/format_util.h"
#include "common/formats/obj_sequence.h"

namespace mocast::formats {

namespace {

constexpr char kMagic[12] = {'P', 'O', 'I', 'N', 'T', 'C', 'A', 'C', 'H', 'E', '2', '\0'};
constexpr uint64_t kHeaderSize = 32;
constexpr int32_t kVersion = 1;
constexpr uint64_t kOfsVersion = 12;
constexpr uint64_t kOfsNumPoints = 16;
constexpr uint64_t kOfsNumSamples = 28;

Status field_error(ErrorCode code, const std::string& path, const char* field, uint64_t offset,
                   const std::string& what) {
  return make_error(code, path + ": " + field_at(field, offset) + ": " + what);
}

}  // namespace

std::string pc2_connectivity_path(const std::string& pc2_path) {
  return std::filesystem::path(pc2_path).replace_extension(".obj").string();
}

StatusOr<Animation> read_pc2(const std::string& path, const ReadOptions& options) {
  if (!(options.default_frame_rate > 0) || !std::isfinite(options.default_frame_rate)) {
    return make_error(ErrorCode::kUsage, "frame rate must be positive and finite");
  }
  MOCAST_ASSIGN_OR_RETURN(std::vector<uint8_t> data, read_file_bytes(path));
  const ByteReader bytes(data.data(), data.size());
  if (!bytes.contains(0, kHeaderSize)) {
    return make_error(ErrorCode::kTruncated, path + ": file of " + std::to_string(data.size()) +
                                                 " bytes is shorter than the 32-byte PC2 header");
  }
  if (std::memcmp(data.data(), kMagic, sizeof(kMagic)) != 0) {
    return field_error(ErrorCode::kParse, path, "signature", 0, "is not \"POINTCACHE2\"");
  }
  const int32_t version = bytes.i32_at(kOfsVersion);
  if (version != kVersion) {
    return field_error(ErrorCode::kVersion, path, "version", kOfsVersion,
                       "version " + std::to_string(version) + ", expected 1");
  }
  const int32_t points = bytes.i32_at(kOfsNumPoints);
  const int32_t samples = bytes.i32_at(kOfsNumSamples);
  if (points <= 0) {
    return field_error(ErrorCode::kInvalid, path, "numPoints", kOfsNumPoints,
                       std::to_string(points) + " (at least one point is needed)");
  }
  if (samples <= 0) {
    return field_error(ErrorCode::kInvalid, path, "numSamples", kOfsNumSamples,
                       std::to_string(samples) + " (at least one sample is needed)");
  }
  MOCAST_RETURN_IF_ERROR(check_animation_size(uint64_t(points), uint64_t(samples), options.limits, path));
  const uint64_t expected = kHeaderSize + uint64_t(points) * uint64_t(samples) * 12;
  if (data.size() != expected) {
    return make_error(data.size() < expected ? ErrorCode::kTruncated : ErrorCode::kParse,
                      path + ": " + std::to_string(points) + " points x " +
                          std::to_string(samples) + " samples need " + std::to_string(expected) +
                          " bytes but the file has " + std::to_string(data.size()));
  }

  const std::string obj_path =
      options.connectivity_obj.empty() ? pc2_connectivity_path(path) : options.connectivity_obj;
  if (!std::filesystem::exists(obj_path)) {
    return make_error(ErrorCode::kIo, path + ": connectivity OBJ " + obj_path +
                                          " not found (a point cache holds no triangles)");
  }
  MOCAST_ASSIGN_OR_RETURN(ObjMesh connectivity, read_obj_file(obj_path));
  if (connectivity.num_vertices() != uint32_t(points)) {
    return make_error(ErrorCode::kInvalid, path + ": connectivity OBJ " + obj_path + " has " +
                                               std::to_string(connectivity.num_vertices()) +
                                               " vertices, the point cache has " +
                                               std::to_string(points));
  }

  Animation anim;
  anim.name = path_stem(path);
  anim.source_format = "pc2";
  anim.frame_rate = options.default_frame_rate;
  anim.num_vertices = uint32_t(points);
  anim.num_frames = uint32_t(samples);
  anim.allocate_positions();
  for (size_t i = 0; i < anim.positions.size(); ++i) {
    anim.positions[i] = bytes.f32_at(kHeaderSize + 4 * uint64_t(i));
  }
  anim.triangles = std::move(connectivity.triangles);
  MOCAST_RETURN_IF_ERROR(validate_status(anim).with_context(path));
  return anim;
}

}  // namespace mocast::formats

namespace mocast {

Status write_pc2(const Animation& anim, const std::string& path, const WriteOptions& options) {
  MOCAST_RETURN_IF_ERROR(validate_status(anim).with_context("cannot write " + path));
  if (anim.num_vertices > uint32_t(INT32_MAX) || anim.num_frames > uint32_t(INT32_MAX)) {
    return make_error(ErrorCode::kLimit, path + ": counts beyond the int32 fields of PC2");
  }
  const std::string obj_path = formats::pc2_connectivity_path(path);
  // Both outputs are checked before either is written, so a refusal leaves nothing behind.
  MOCAST_RETURN_IF_ERROR(formats::check_output_file(path, options.overwrite));
  MOCAST_RETURN_IF_ERROR(formats::check_output_file(obj_path, options.overwrite));

  ByteWriter bytes;
  bytes.reserve(formats::kHeaderSize + anim.positions.size() * 4);
  bytes.bytes(reinterpret_cast<const uint8_t*>(formats::kMagic), sizeof(formats::kMagic));
  bytes.u32(uint32_t(formats::kVersion));
  bytes.u32(anim.num_vertices);
  bytes.f32(0.0f);  // startFrame
  bytes.f32(1.0f);  // sampleRate: one sample per frame
  bytes.u32(anim.num_frames);
  for (float value : anim.positions) bytes.f32(value);
  // Both files are complete before either replaces an old one (common/atomic_file.h).
  std::vector<AtomicFile> files;
  MOCAST_ASSIGN_OR_RETURN(AtomicFile pc2, AtomicFile::create(path, options.overwrite));
  MOCAST_RETURN_IF_ERROR(pc2.write(bytes.data().data(), bytes.size()));
  files.push_back(std::move(pc2));
  MOCAST_ASSIGN_OR_RETURN(AtomicFile obj, AtomicFile::create(obj_path, options.overwrite));
  MOCAST_RETURN_IF_ERROR(obj.write(formats::obj_text(
      anim.frame(0), anim.num_vertices, anim.triangles,
      anim.name + " connectivity for " + std::filesystem::path(path).filename().string() + ", written by mocast")));
  files.push_back(std::move(obj));
  return commit_all(files);
}

}  // namespace mocast
