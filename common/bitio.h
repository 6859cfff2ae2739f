// Bit and byte I/O for the codec: a bit writer/reader (MSB first) and little-endian byte
// helpers with bounds checks. Readers never read past their buffer: a read beyond the end
// sets a sticky `exhausted()` flag and returns zeros, so a truncated progressive stream can
// be detected without undefined behaviour.
#pragma once

#include <cstddef>
#include <cstdint>
#include <algorithm>
#include <cstring>
#include <string>
#include <vector>

namespace mocast {

class BitWriter {
 public:
  void put_bit(uint32_t bit) {
    current_ = uint8_t((current_ << 1) | (bit & 1u));
    if (++used_ == 8) flush_byte();
    ++bit_count_;
  }
  // Writes the `count` low bits of `value`, most significant first (count <= 32).
  void put_bits(uint32_t value, int count) {
    for (int i = count - 1; i >= 0; --i) put_bit((value >> i) & 1u);
  }
  uint64_t bit_count() const { return bit_count_; }
  // Pads the last byte with zero bits and returns the bytes.
  std::vector<uint8_t> finish() {
    while (used_ != 0) { current_ = uint8_t(current_ << 1); if (++used_ == 8) flush_byte(); }
    return std::move(bytes_);
  }

 private:
  void flush_byte() { bytes_.push_back(current_); current_ = 0; used_ = 0; }
  std::vector<uint8_t> bytes_;
  uint8_t current_ = 0;
  int used_ = 0;
  uint64_t bit_count_ = 0;
};

class BitReader {
 public:
  BitReader(const uint8_t* data, size_t size_bytes) : data_(data), size_bits_(uint64_t(size_bytes) * 8) {}
  BitReader(const uint8_t* data, size_t size_bytes, uint64_t bit_offset, uint64_t bit_end)
      : data_(data), size_bits_(std::min<uint64_t>(bit_end, uint64_t(size_bytes) * 8)), pos_(bit_offset) {}
  uint32_t get_bit() {
    if (pos_ >= size_bits_) { exhausted_ = true; return 0; }
    const uint32_t bit = (data_[pos_ >> 3] >> (7 - (pos_ & 7))) & 1u;
    ++pos_;
    return bit;
  }
  uint32_t get_bits(int count) {
    uint32_t v = 0;
    for (int i = 0; i < count; ++i) v = (v << 1) | get_bit();
    return v;
  }
  bool exhausted() const { return exhausted_; }
  uint64_t position() const { return pos_; }
  uint64_t bits_left() const { return pos_ < size_bits_ ? size_bits_ - pos_ : 0; }

 private:
  const uint8_t* data_;
  uint64_t size_bits_;
  uint64_t pos_ = 0;
  bool exhausted_ = false;
};

}  // namespace mocast
