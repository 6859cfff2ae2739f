// The MDD writer (layout in common/formats/mdd.h).
#include "common/formats/mdd.h"

#include <climits>
#include <cstring>

#include "common/atomic_file.h"
#include "common/formats/format_util.h"

namespace mocast {

namespace {

void put_be32(std::vector<uint8_t>& out, uint32_t v) {
  for (int shift = 24; shift >= 0; shift -= 8) out.push_back(uint8_t(v >> shift));
}

void put_be_f32(std::vector<uint8_t>& out, float v) {
  uint32_t u = 0;
  std::memcpy(&u, &v, 4);
  put_be32(out, u);
}

}  // namespace

Status write_mdd(const Animation& anim, const std::string& path, const WriteOptions& options) {
  MOCAST_RETURN_IF_ERROR(validate_status(anim).with_context("cannot write " + path));
  if (anim.num_vertices > uint32_t(INT32_MAX) || anim.num_frames > uint32_t(INT32_MAX)) {
    return make_error(ErrorCode::kLimit, path + ": counts beyond the int32 fields of MDD");
  }
  if (!(anim.frame_rate > 0)) {
    return make_error(ErrorCode::kInvalid, path + ": the frame rate must be positive to time the frames");
  }
  MOCAST_RETURN_IF_ERROR(formats::check_output_file(path, options.overwrite));
  std::vector<uint8_t> bytes;
  bytes.reserve(formats::kMddHeaderSize + size_t(anim.num_frames) * 4 + anim.positions.size() * 4);
  put_be32(bytes, anim.num_frames);
  put_be32(bytes, anim.num_vertices);
  for (uint32_t k = 0; k < anim.num_frames; ++k) put_be_f32(bytes, float(double(k) / anim.frame_rate));
  for (float value : anim.positions) put_be_f32(bytes, value);
  return write_file_atomically(path, bytes.data(), bytes.size(), options.overwrite);
}

}  // namespace mocast
