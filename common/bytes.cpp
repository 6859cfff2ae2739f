#include "common/bytes.h"

#include <array>

namespace mocast {
namespace {

std::array<uint32_t, 256> make_crc_table() {
  std::array<uint32_t, 256> table{};
  for (uint32_t i = 0; i < 256; ++i) {
    uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    table[i] = c;
  }
  return table;
}

Status truncated(const char* what, size_t need, size_t left) {
  return make_error(ErrorCode::kTruncated, std::string(what) + ": needs " + std::to_string(need) +
                                               " bytes, " + std::to_string(left) + " left");
}

}  // namespace

uint32_t crc32(const uint8_t* data, size_t size, uint32_t seed) {
  static const std::array<uint32_t, 256> table = make_crc_table();
  uint32_t c = seed ^ 0xFFFFFFFFu;
  for (size_t i = 0; i < size; ++i) c = table[(c ^ data[i]) & 0xFF] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

Status ByteReader::get_le(uint64_t& v, int n, const char* what) {
  if (left() < size_t(n)) return truncated(what, size_t(n), left());
  v = load_le(data_ + pos_, n);
  pos_ += size_t(n);
  return {};
}

Status ByteReader::varint(uint64_t& v, const char* what) {
  v = 0;
  for (int shift = 0; shift < 64; shift += 7) {
    if (left() == 0) return truncated(what, 1, 0);
    const uint8_t b = data_[pos_++];
    v |= uint64_t(b & 0x7F) << shift;
    if (!(b & 0x80)) return {};
  }
  return make_error(ErrorCode::kCorrupt, std::string(what) + ": varint longer than 10 bytes");
}

Status ByteReader::varint_max(uint64_t& v, uint64_t limit, const char* what) {
  MOCAST_RETURN_IF_ERROR(varint(v, what));
  if (v > limit) {
    return make_error(ErrorCode::kLimit, std::string(what) + " = " + std::to_string(v) +
                                             " exceeds the limit " + std::to_string(limit));
  }
  return {};
}

Status ByteReader::bytes(const uint8_t*& out, size_t size, const char* what) {
  if (left() < size) return truncated(what, size, left());
  out = data_ + pos_;
  pos_ += size;
  return {};
}

Status ByteReader::blob(std::vector<uint8_t>& out, size_t limit, const char* what) {
  uint64_t size = 0;
  MOCAST_RETURN_IF_ERROR(varint_max(size, std::min<uint64_t>(limit, left()), what));
  const uint8_t* p = nullptr;
  MOCAST_RETURN_IF_ERROR(bytes(p, size_t(size), what));
  out.assign(p, p + size);
  return {};
}

Status ByteReader::string(std::string& out, size_t limit, const char* what) {
  std::vector<uint8_t> b;
  MOCAST_RETURN_IF_ERROR(blob(b, limit, what));
  out.assign(b.begin(), b.end());
  return {};
}

}  // namespace mocast
