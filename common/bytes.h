// The one little-endian byte writer and bounds-checked byte reader (with LEB128 varints), and
// CRC32: for the .mocast sections, the connectivity coder and the binary file formats.
//
// ByteReader never reads past its buffer. Its sequential reads (a cursor, for streams of
// fields) check the bytes left and return an error Status (kTruncated) naming the field; its
// positional reads (for formats with offset tables: MD2, MD3, glTF, PC2) return false instead,
// so the format can name the field, offset and file in its own error. Safe on untrusted bytes.
#pragma once

#include <cassert>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "common/status.h"

namespace mocast {

// CRC-32 (IEEE 802.3, reflected, as zlib/PNG), `seed` for chaining.
uint32_t crc32(const uint8_t* data, size_t size, uint32_t seed = 0);

class ByteWriter {
 public:
  void reserve(size_t bytes) { bytes_.reserve(bytes); }
  void u8(uint8_t v) { bytes_.push_back(v); }
  void u16(uint16_t v) { put_le(v, 2); }
  void u32(uint32_t v) { put_le(v, 4); }
  void u64(uint64_t v) { put_le(v, 8); }
  void f32(float v) { uint32_t u; std::memcpy(&u, &v, 4); u32(u); }
  void f64(double v) { uint64_t u; std::memcpy(&u, &v, 8); u64(u); }
  void varint(uint64_t v) {
    while (v >= 0x80) { bytes_.push_back(uint8_t(v | 0x80)); v >>= 7; }
    bytes_.push_back(uint8_t(v));
  }
  // Zigzag-mapped signed varint.
  void svarint(int64_t v) { varint((uint64_t(v) << 1) ^ uint64_t(v >> 63)); }
  void bytes(const uint8_t* data, size_t size) { bytes_.insert(bytes_.end(), data, data + size); }
  void bytes(const std::vector<uint8_t>& data) { bytes(data.data(), data.size()); }
  // Length-prefixed (varint) string or blob.
  void blob(const std::vector<uint8_t>& data) { varint(data.size()); bytes(data); }
  void string(const std::string& s) { varint(s.size()); bytes(reinterpret_cast<const uint8_t*>(s.data()), s.size()); }

  size_t size() const { return bytes_.size(); }
  std::vector<uint8_t>& data() { return bytes_; }
  std::vector<uint8_t> take() { return std::move(bytes_); }

 private:
  void put_le(uint64_t v, int n) { for (int i = 0; i < n; ++i) bytes_.push_back(uint8_t(v >> (8 * i))); }
  std::vector<uint8_t> bytes_;
};

class ByteReader {
 public:
  ByteReader(const uint8_t* data, size_t size) : data_(data), size_(size) {}
  explicit ByteReader(const std::vector<uint8_t>& v) : ByteReader(v.data(), v.size()) {}

  size_t size() const { return size_; }
  const uint8_t* data() const { return data_; }

  // Positional reads (the cursor does not move).
  // True when [offset, offset + length) lies inside the buffer; no overflow for any inputs.
  bool contains(uint64_t offset, uint64_t length) const { return offset <= size_ && length <= size_ - offset; }
  // False (and `out` untouched) when the field does not lie inside the buffer.
  bool i16_at(uint64_t offset, int16_t& out) const { return read_at(offset, out); }
  bool i32_at(uint64_t offset, int32_t& out) const { return read_at(offset, out); }
  bool u32_at(uint64_t offset, uint32_t& out) const { return read_at(offset, out); }
  bool f32_at(uint64_t offset, float& out) const { return read_at(offset, out); }
  // Unchecked, for a region already checked with contains() (asserted).
  int16_t i16_at(uint64_t offset) const { return value_at<int16_t>(offset); }
  int32_t i32_at(uint64_t offset) const { return value_at<int32_t>(offset); }
  uint32_t u32_at(uint64_t offset) const { return value_at<uint32_t>(offset); }
  float f32_at(uint64_t offset) const { return value_at<float>(offset); }

  // Sequential reads from the cursor.
  size_t left() const { return size_ - pos_; }
  size_t position() const { return pos_; }
  const uint8_t* cursor() const { return data_ + pos_; }

  Status u8(uint8_t& v, const char* what) { uint64_t x = 0; MOCAST_RETURN_IF_ERROR(get_le(x, 1, what)); v = uint8_t(x); return {}; }
  Status u16(uint16_t& v, const char* what) { uint64_t x = 0; MOCAST_RETURN_IF_ERROR(get_le(x, 2, what)); v = uint16_t(x); return {}; }
  Status u32(uint32_t& v, const char* what) { uint64_t x = 0; MOCAST_RETURN_IF_ERROR(get_le(x, 4, what)); v = uint32_t(x); return {}; }
  Status u64(uint64_t& v, const char* what) { return get_le(v, 8, what); }
  Status f32(float& v, const char* what) { uint32_t u = 0; MOCAST_RETURN_IF_ERROR(u32(u, what)); std::memcpy(&v, &u, 4); return {}; }
  Status f64(double& v, const char* what) { uint64_t u = 0; MOCAST_RETURN_IF_ERROR(u64(u, what)); std::memcpy(&v, &u, 8); return {}; }
  Status varint(uint64_t& v, const char* what);
  // A varint that must not exceed `limit` (kLimit otherwise).
  Status varint_max(uint64_t& v, uint64_t limit, const char* what);
  Status svarint(int64_t& v, const char* what) {
    uint64_t u = 0; MOCAST_RETURN_IF_ERROR(varint(u, what));
    v = int64_t(u >> 1) ^ -int64_t(u & 1);
    return {};
  }
  // `size` raw bytes; returns a pointer into the buffer.
  Status bytes(const uint8_t*& out, size_t size, const char* what);
  // Length-prefixed blob or string, at most `limit` bytes.
  Status blob(std::vector<uint8_t>& out, size_t limit, const char* what);
  Status string(std::string& out, size_t limit, const char* what);

 private:
  Status get_le(uint64_t& v, int n, const char* what);
  // Assembled byte by byte, so a big-endian host reads the same values.
  static uint64_t load_le(const uint8_t* p, int n) {
    uint64_t v = 0;
    for (int i = 0; i < n; ++i) v |= uint64_t(p[i]) << (8 * i);
    return v;
  }
  template <class T>
  T value_at(uint64_t offset) const {
    static_assert(sizeof(T) == 2 || sizeof(T) == 4);
    assert(contains(offset, sizeof(T)));
    T out;
    if constexpr (sizeof(T) == 2) {
      const uint16_t bits = uint16_t(load_le(data_ + offset, 2));
      std::memcpy(&out, &bits, 2);
    } else {
      const uint32_t bits = uint32_t(load_le(data_ + offset, 4));
      std::memcpy(&out, &bits, 4);
    }
    return out;
  }
  template <class T>
  bool read_at(uint64_t offset, T& out) const {
    if (!contains(offset, sizeof(T))) return false;
    out = value_at<T>(offset);
    return true;
  }

  const uint8_t* data_;
  size_t size_;
  size_t pos_ = 0;
};

}  // namespace mocast
