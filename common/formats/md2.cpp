#include "common/formats/md2.h"

#include <cstring>

#include "common/formats/format_util.h"

namespace mocast::formats {

namespace {

// Layout of the 68-byte header: 17 little-endian int32 after nothing else.
constexpr uint64_t kHeaderSize = 68;
constexpr int32_t kVersion = 8;
constexpr uint64_t kTriangleSize = 12;       // int16 vertex[3], int16 texcoord[3]
constexpr uint64_t kFrameHeaderSize = 40;    // float scale[3], translate[3], char name[16]
constexpr uint64_t kFrameVertexSize = 4;     // uint8 x, y, z, normal index
constexpr uint64_t kSkinNameSize = 64;       // char[64]
constexpr uint64_t kTexcoordSize = 4;        // int16 s, t

// Header fields in file order, so the offset of field i is 4 * i.
enum Field {
  kIdent, kVersionField, kSkinWidth, kSkinHeight, kFrameSize, kNumSkins, kNumVertices,
  kNumTexcoords, kNumTriangles, kNumGlCommands, kNumFrames, kOfsSkins, kOfsTexcoords,
  kOfsTriangles, kOfsFrames, kOfsGlCommands, kOfsEnd, kFieldCount
};
constexpr const char* kFieldNames[kFieldCount] = {
    "ident", "version", "skinwidth", "skinheight", "framesize", "num_skins", "num_vertices",
    "num_st", "num_tris", "num_glcmds", "num_frames", "ofs_skins", "ofs_st", "ofs_tris",
    "ofs_frames", "ofs_glcmds", "ofs_end"};

struct Header {
  int32_t field[kFieldCount];
};

Status header_error(ErrorCode code, const std::string& path, Field f, const std::string& what) {
  return make_error(code, path + ": " + field_at(kFieldNames[f], 4 * uint64_t(f)) + ": " + what);
}

StatusOr<Header> read_header(const ByteReader& bytes, const std::string& path) {
  if (!bytes.contains(0, kHeaderSize)) {
    return make_error(ErrorCode::kTruncated, path + ": file of " + std::to_string(bytes.size()) +
                                                 " bytes is shorter than the 68-byte MD2 header");
  }
  if (std::memcmp(bytes.data(), "IDP2", 4) != 0) {
    return header_error(ErrorCode::kParse, path, kIdent, "magic is not \"IDP2\"");
  }
  Header h{};
  for (int f = 0; f < kFieldCount; ++f) h.field[f] = bytes.i32_at(4 * uint64_t(f));
  if (h.field[kVersionField] != kVersion) {
    return header_error(ErrorCode::kVersion, path, kVersionField,
                        "version " + std::to_string(h.field[kVersionField]) + ", expected 8");
  }
  for (int f = kFrameSize; f < kFieldCount; ++f) {
    if (h.field[f] < 0) {
      return header_error(ErrorCode::kParse, path, Field(f),
                          "negative value " + std::to_string(h.field[f]));
    }
  }
  return h;
}

// A section of `count` records of `record_size` bytes at the offset held by `offset_field`
// must end inside the file.
Status check_section(const ByteReader& bytes, const std::string& path, const Header& h,
                     Field offset_field, Field count_field, uint64_t record_size) {
  const uint64_t offset = uint64_t(h.field[offset_field]);
  const uint64_t length = uint64_t(h.field[count_field]) * record_size;
  if (bytes.contains(offset, length)) return {};
  return header_error(ErrorCode::kTruncated, path, offset_field,
                      "section of " + std::to_string(h.field[count_field]) + " " +
                          kFieldNames[count_field] + " records spans bytes [" +
                          std::to_string(offset) + ", " + std::to_string(offset + length) +
                          ") past the end of the file (" + std::to_string(bytes.size()) +
                          " bytes)");
}

Status read_triangles(const ByteReader& bytes, const std::string& path, const Header& h,
                      Animation& anim) {
  const uint64_t base = uint64_t(h.field[kOfsTriangles]);
  const uint32_t count = uint32_t(h.field[kNumTriangles]);
  anim.triangles.resize(size_t(count) * 3);
  for (uint32_t t = 0; t < count; ++t) {
    for (int corner = 0; corner < 3; ++corner) {
      const uint64_t offset = base + t * kTriangleSize + 2 * uint64_t(corner);
      const int16_t index = bytes.i16_at(offset);
      // Stored as signed shorts; anything outside [0, num_vertices) is corrupt.
      if (index < 0 || uint32_t(index) >= anim.num_vertices) {
        return make_error(ErrorCode::kInvalid,
                          path + ": triangle " + std::to_string(t) + " " +
                              field_at("vertex index", offset) + ": " + std::to_string(index) +
                              " is out of range (" + std::to_string(anim.num_vertices) +
                              " vertices)");
      }
      anim.triangles[size_t(t) * 3 + corner] = uint32_t(index);
    }
  }
  return {};
}

void read_frames(const ByteReader& bytes, const Header& h, Animation& anim) {
  const uint64_t frame_size = uint64_t(h.field[kFrameSize]);
  for (uint32_t f = 0; f < anim.num_frames; ++f) {
    const uint64_t frame = uint64_t(h.field[kOfsFrames]) + f * frame_size;
    float scale[3], translate[3];
    for (int a = 0; a < 3; ++a) {
      scale[a] = bytes.f32_at(frame + 4 * uint64_t(a));
      translate[a] = bytes.f32_at(frame + 12 + 4 * uint64_t(a));
    }
    const uint8_t* packed = bytes.data() + frame + kFrameHeaderSize;
    float* out = anim.frame(f);
    for (uint32_t v = 0; v < anim.num_vertices; ++v) {
      for (int a = 0; a < 3; ++a) {
        out[3 * size_t(v) + a] = scale[a] * float(packed[kFrameVertexSize * v + a]) + translate[a];
      }
    }
  }
}

}  // namespace

StatusOr<Animation> read_md2(const std::string& path, const ReadOptions& options) {
  MOCAST_ASSIGN_OR_RETURN(std::vector<uint8_t> data, read_file_bytes(path));
  const ByteReader bytes(data.data(), data.size());
  MOCAST_ASSIGN_OR_RETURN(Header h, read_header(bytes, path));

  if (h.field[kNumVertices] == 0) {
    return header_error(ErrorCode::kInvalid, path, kNumVertices, "the model has no vertices");
  }
  if (h.field[kNumFrames] == 0) {
    return header_error(ErrorCode::kInvalid, path, kNumFrames, "the model has no frames");
  }
  const uint64_t min_frame_size =
      kFrameHeaderSize + kFrameVertexSize * uint64_t(h.field[kNumVertices]);
  if (uint64_t(h.field[kFrameSize]) < min_frame_size) {
    return header_error(ErrorCode::kParse, path, kFrameSize,
                        std::to_string(h.field[kFrameSize]) + " bytes cannot hold " +
                            std::to_string(h.field[kNumVertices]) + " vertices (" +
                            std::to_string(min_frame_size) + " needed)");
  }
  // Sections that are not read are checked too: a file cut anywhere is reported as truncated.
  if (uint64_t(h.field[kOfsEnd]) > bytes.size()) {
    return header_error(ErrorCode::kTruncated, path, kOfsEnd,
                        "the header declares " + std::to_string(h.field[kOfsEnd]) +
                            " bytes but the file has " + std::to_string(bytes.size()));
  }
  MOCAST_RETURN_IF_ERROR(check_section(bytes, path, h, kOfsSkins, kNumSkins, kSkinNameSize));
  MOCAST_RETURN_IF_ERROR(check_section(bytes, path, h, kOfsTexcoords, kNumTexcoords, kTexcoordSize));
  MOCAST_RETURN_IF_ERROR(check_section(bytes, path, h, kOfsGlCommands, kNumGlCommands, 4));
  MOCAST_RETURN_IF_ERROR(check_section(bytes, path, h, kOfsTriangles, kNumTriangles, kTriangleSize));
  MOCAST_RETURN_IF_ERROR(
      check_section(bytes, path, h, kOfsFrames, kNumFrames, uint64_t(h.field[kFrameSize])));

  MOCAST_RETURN_IF_ERROR(check_animation_size(uint64_t(h.field[kNumVertices]),
                                              uint64_t(h.field[kNumFrames]), options.limits, path));

  Animation anim;
  anim.name = path_stem(path);
  anim.source_format = "md2";
  anim.frame_rate = kMd2FrameRate;
  anim.num_vertices = uint32_t(h.field[kNumVertices]);
  anim.num_frames = uint32_t(h.field[kNumFrames]);
  MOCAST_RETURN_IF_ERROR(read_triangles(bytes, path, h, anim));
  anim.allocate_positions();
  read_frames(bytes, h, anim);
  MOCAST_RETURN_IF_ERROR(validate_status(anim).with_context(path));
  return anim;
}

}  // namespace mocast::formats
