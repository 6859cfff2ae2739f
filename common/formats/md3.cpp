#include "common/formats/md3.h"

#include <cstring>

#include "common/formats/format_util.h"

namespace mocast::formats {

namespace {

constexpr int32_t kVersion = 15;
constexpr uint64_t kHeaderSize = 108;   // ident, version, name[64], 9 int32
constexpr uint64_t kSurfaceHeaderSize = 108;  // ident, name[64], 10 int32
constexpr uint64_t kTriangleSize = 12;  // int32[3]
constexpr uint64_t kVertexSize = 8;     // int16 x, y, z, packed normal
constexpr float kCoordinateScale = 1.0f / 64.0f;

// Offsets of the file header fields used here.
constexpr uint64_t kOfsVersion = 4;
constexpr uint64_t kOfsNumFrames = 76;
constexpr uint64_t kOfsNumSurfaces = 84;
constexpr uint64_t kOfsSurfaces = 100;

// Offsets inside a surface header, relative to the surface start.
constexpr uint64_t kSurfName = 4;
constexpr uint64_t kSurfNumFrames = 72;
constexpr uint64_t kSurfNumVerts = 80;
constexpr uint64_t kSurfNumTriangles = 84;
constexpr uint64_t kSurfOfsTriangles = 88;
constexpr uint64_t kSurfOfsXyz = 100;
constexpr uint64_t kSurfOfsEnd = 104;

// A surface whose header has been checked: its sections lie inside the file.
struct Surface {
  std::string name;
  uint64_t start = 0;
  uint32_t num_vertices = 0;
  uint32_t num_triangles = 0;
  uint64_t triangles = 0;  // absolute offsets
  uint64_t vertices = 0;
};

struct Md3File {
  uint32_t num_frames = 0;
  std::vector<Surface> surfaces;
};

Status field_error(ErrorCode code, const std::string& where, const char* field, uint64_t offset,
                   const std::string& what) {
  return make_error(code, where + ": " + field_at(field, offset) + ": " + what);
}

// Reads a non-negative int32 field.
Status read_count(const ByteReader& bytes, const std::string& where, const char* field,
                  uint64_t offset, uint32_t& out) {
  int32_t value = 0;
  if (!bytes.i32_at(offset, value)) {
    return field_error(ErrorCode::kTruncated, where, field, offset, "past the end of the file");
  }
  if (value < 0) {
    return field_error(ErrorCode::kParse, where, field, offset,
                       "negative value " + std::to_string(value));
  }
  out = uint32_t(value);
  return {};
}

std::string fixed_string(const ByteReader& bytes, uint64_t offset, size_t max_length) {
  const char* text = reinterpret_cast<const char*>(bytes.data() + offset);
  return std::string(text, strnlen(text, max_length));
}

// Checks that `count` records of `size` bytes at `offset` (relative to `base`) lie in the file.
Status check_section(const ByteReader& bytes, const std::string& where, const char* offset_field,
                     uint64_t field_offset, uint64_t base, uint32_t relative, uint64_t count,
                     uint64_t size) {
  const uint64_t start = base + relative;
  const uint64_t length = count * size;
  if (bytes.contains(start, length)) return {};
  return field_error(ErrorCode::kTruncated, where, offset_field, field_offset,
                     "section spans bytes [" + std::to_string(start) + ", " +
                         std::to_string(start + length) + ") past the end of the file (" +
                         std::to_string(bytes.size()) + " bytes)");
}

StatusOr<Surface> read_surface_header(const ByteReader& bytes, const std::string& path,
                                      uint32_t index, uint64_t start, uint32_t num_frames) {
  const std::string where = path + " surface " + std::to_string(index);
  if (!bytes.contains(start, kSurfaceHeaderSize)) {
    return make_error(ErrorCode::kTruncated,
                      where + ": header at offset " + std::to_string(start) +
                          " ends past the end of the file (" + std::to_string(bytes.size()) +
                          " bytes)");
  }
  if (std::memcmp(bytes.data() + start, "IDP3", 4) != 0) {
    return field_error(ErrorCode::kParse, where, "ident", start, "magic is not \"IDP3\"");
  }
  Surface s;
  s.start = start;
  s.name = fixed_string(bytes, start + kSurfName, 64);
  uint32_t frames = 0, ofs_triangles = 0, ofs_xyz = 0;
  MOCAST_RETURN_IF_ERROR(read_count(bytes, where, "num_frames", start + kSurfNumFrames, frames));
  MOCAST_RETURN_IF_ERROR(read_count(bytes, where, "num_verts", start + kSurfNumVerts, s.num_vertices));
  MOCAST_RETURN_IF_ERROR(
      read_count(bytes, where, "num_triangles", start + kSurfNumTriangles, s.num_triangles));
  MOCAST_RETURN_IF_ERROR(
      read_count(bytes, where, "ofs_triangles", start + kSurfOfsTriangles, ofs_triangles));
  MOCAST_RETURN_IF_ERROR(read_count(bytes, where, "ofs_xyznormal", start + kSurfOfsXyz, ofs_xyz));
  if (frames != num_frames) {
    return field_error(ErrorCode::kInvalid, where, "num_frames", start + kSurfNumFrames,
                       std::to_string(frames) + " frames but the file header says " +
                           std::to_string(num_frames));
  }
  MOCAST_RETURN_IF_ERROR(check_section(bytes, where, "ofs_triangles", start + kSurfOfsTriangles,
                                       start, ofs_triangles, s.num_triangles, kTriangleSize));
  MOCAST_RETURN_IF_ERROR(check_section(bytes, where, "ofs_xyznormal", start + kSurfOfsXyz, start,
                                       ofs_xyz, uint64_t(s.num_vertices) * num_frames, kVertexSize));
  s.triangles = start + ofs_triangles;
  s.vertices = start + ofs_xyz;
  return s;
}

StatusOr<Md3File> read_structure(const ByteReader& bytes, const std::string& path) {
  if (!bytes.contains(0, kHeaderSize)) {
    return make_error(ErrorCode::kTruncated, path + ": file of " + std::to_string(bytes.size()) +
                                                 " bytes is shorter than the 108-byte MD3 header");
  }
  if (std::memcmp(bytes.data(), "IDP3", 4) != 0) {
    return field_error(ErrorCode::kParse, path, "ident", 0, "magic is not \"IDP3\"");
  }
  const int32_t version = bytes.i32_at(kOfsVersion);
  if (version != kVersion) {
    return field_error(ErrorCode::kVersion, path, "version", kOfsVersion,
                       "version " + std::to_string(version) + ", expected 15");
  }
  Md3File file;
  uint32_t num_surfaces = 0, ofs_surfaces = 0;
  MOCAST_RETURN_IF_ERROR(read_count(bytes, path, "num_frames", kOfsNumFrames, file.num_frames));
  MOCAST_RETURN_IF_ERROR(read_count(bytes, path, "num_surfaces", kOfsNumSurfaces, num_surfaces));
  MOCAST_RETURN_IF_ERROR(read_count(bytes, path, "ofs_surfaces", kOfsSurfaces, ofs_surfaces));
  if (file.num_frames == 0) {
    return field_error(ErrorCode::kInvalid, path, "num_frames", kOfsNumFrames, "no frames");
  }
  if (num_surfaces == 0) {
    return field_error(ErrorCode::kInvalid, path, "num_surfaces", kOfsNumSurfaces, "no surfaces");
  }
  // Each surface needs at least its header: this bounds the allocation below by the file size.
  if (uint64_t(num_surfaces) * kSurfaceHeaderSize > bytes.size()) {
    return field_error(ErrorCode::kTruncated, path, "num_surfaces", kOfsNumSurfaces,
                       std::to_string(num_surfaces) + " surfaces cannot fit in " +
                           std::to_string(bytes.size()) + " bytes");
  }
  file.surfaces.reserve(num_surfaces);
  uint64_t start = ofs_surfaces;
  for (uint32_t s = 0; s < num_surfaces; ++s) {
    MOCAST_ASSIGN_OR_RETURN(Surface surface,
                            read_surface_header(bytes, path, s, start, file.num_frames));
    uint32_t ofs_end = 0;
    MOCAST_RETURN_IF_ERROR(read_count(bytes, path + " surface " + std::to_string(s), "ofs_end",
                                      start + kSurfOfsEnd, ofs_end));
    // A surface cannot be shorter than its header; this also guarantees progress.
    if (ofs_end < kSurfaceHeaderSize && s + 1 < num_surfaces) {
      return field_error(ErrorCode::kParse, path + " surface " + std::to_string(s), "ofs_end",
                         start + kSurfOfsEnd,
                         std::to_string(ofs_end) + " is shorter than the surface header");
    }
    file.surfaces.push_back(std::move(surface));
    start += ofs_end;
  }
  return file;
}

StatusOr<Md3File> load(const std::string& path, std::vector<uint8_t>& data) {
  MOCAST_ASSIGN_OR_RETURN(data, read_file_bytes(path));
  return read_structure(ByteReader(data.data(), data.size()), path);
}

// Appends the triangles of `s` with indices offset by `first_vertex`.
Status append_triangles(const ByteReader& bytes, const std::string& path, uint32_t index,
                        const Surface& s, uint32_t first_vertex, std::vector<uint32_t>& out) {
  for (uint64_t i = 0; i < uint64_t(s.num_triangles) * 3; ++i) {
    const uint64_t offset = s.triangles + 4 * i;
    const int32_t vertex = bytes.i32_at(offset);
    if (vertex < 0 || uint32_t(vertex) >= s.num_vertices) {
      return make_error(ErrorCode::kInvalid,
                        path + " surface " + std::to_string(index) + " (" + s.name + ") triangle " +
                            std::to_string(i / 3) + " " + field_at("index", offset) + ": " +
                            std::to_string(vertex) + " is out of range (" +
                            std::to_string(s.num_vertices) + " vertices)");
    }
    out.push_back(first_vertex + uint32_t(vertex));
  }
  return {};
}

// Writes the positions of `s` into vertices [first_vertex, first_vertex + s.num_vertices) of
// every frame of `anim`.
void copy_positions(const ByteReader& bytes, const Surface& s, uint32_t first_vertex,
                    Animation& anim) {
  for (uint32_t f = 0; f < anim.num_frames; ++f) {
    const uint64_t frame = s.vertices + uint64_t(f) * s.num_vertices * kVertexSize;
    float* out = anim.frame(f) + size_t(first_vertex) * 3;
    for (uint32_t v = 0; v < s.num_vertices; ++v) {
      for (int a = 0; a < 3; ++a) {
        out[3 * size_t(v) + a] =
            float(bytes.i16_at(frame + v * kVertexSize + 2 * uint64_t(a))) * kCoordinateScale;
      }
    }
  }
}

}  // namespace

StatusOr<std::vector<Md3SurfaceInfo>> list_md3_surfaces(const std::string& path) {
  std::vector<uint8_t> data;
  MOCAST_ASSIGN_OR_RETURN(Md3File file, load(path, data));
  std::vector<Md3SurfaceInfo> infos;
  for (const Surface& s : file.surfaces) infos.push_back({s.name, s.num_vertices, s.num_triangles});
  return infos;
}

StatusOr<Animation> read_md3(const std::string& path, const ReadOptions& options) {
  std::vector<uint8_t> data;
  MOCAST_ASSIGN_OR_RETURN(Md3File file, load(path, data));
  const ByteReader bytes(data.data(), data.size());

  const int requested = options.md3_surface;
  if (requested < -1 || requested >= int64_t(file.surfaces.size())) {
    return make_error(ErrorCode::kUsage, path + ": surface " + std::to_string(requested) +
                                             " requested but the file has " +
                                             std::to_string(file.surfaces.size()) +
                                             " surfaces (-1 merges all)");
  }
  const size_t first = requested < 0 ? 0 : size_t(requested);
  const size_t last = requested < 0 ? file.surfaces.size() : first + 1;

  uint64_t total_vertices = 0, section_bytes = 0;
  for (size_t s = first; s < last; ++s) {
    total_vertices += file.surfaces[s].num_vertices;
    section_bytes += uint64_t(file.surfaces[s].num_vertices) * file.num_frames * kVertexSize +
                     uint64_t(file.surfaces[s].num_triangles) * kTriangleSize;
  }
  // Sections were checked one by one; surfaces sharing one section could still make the
  // allocation a multiple of the file size, so their sum must fit in the file too.
  if (section_bytes > bytes.size()) {
    return make_error(ErrorCode::kLimit, path + ": the surfaces' sections add up to " +
                                             std::to_string(section_bytes) +
                                             " bytes, more than the file holds (" +
                                             std::to_string(bytes.size()) + ")");
  }
  if (total_vertices == 0) return make_error(ErrorCode::kInvalid, path + ": no vertices");
  if (total_vertices > UINT32_MAX) return make_error(ErrorCode::kLimit, path + ": too many vertices");
  MOCAST_RETURN_IF_ERROR(check_animation_size(total_vertices, file.num_frames, options.limits, path));

  Animation anim;
  anim.name = path_stem(path);
  anim.source_format = "md3";
  anim.frame_rate = kMd3FrameRate;
  anim.num_vertices = uint32_t(total_vertices);
  anim.num_frames = file.num_frames;
  uint32_t first_vertex = 0;
  for (size_t s = first; s < last; ++s) {
    MOCAST_RETURN_IF_ERROR(append_triangles(bytes, path, uint32_t(s), file.surfaces[s],
                                            first_vertex, anim.triangles));
    first_vertex += file.surfaces[s].num_vertices;
  }
  anim.allocate_positions();
  first_vertex = 0;
  for (size_t s = first; s < last; ++s) {
    copy_positions(bytes, file.surfaces[s], first_vertex, anim);
    first_vertex += file.surfaces[s].num_vertices;
  }
  MOCAST_RETURN_IF_ERROR(validate_status(anim).with_context(path));
  return anim;
}

}  // namespace mocast::formats
