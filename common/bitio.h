// The codec's entropy coder: an adaptive binary range coder with per-context probabilities.
// The decoder never reads past its buffer: a read beyond the end sets a sticky `exhausted()`
// flag and returns zeros, so a truncated progressive stream can be detected without undefined
// behaviour. (Byte I/O with varints is common/bytes.h.)
#pragma once

#include <cassert>
#include <cstddef>
#include <cstdint>
#include <algorithm>
#include <cstring>
#include <string>
#include <utility>
#include <vector>

namespace mocast {

// Adaptive binary range coder (the LZMA "rc" scheme: 32-bit range, 11-bit probabilities,
// shift-5 adaptation). Each decision names a context; every context has its own adaptive
// probability, so callers model their decisions by choosing contexts. Used by the SPIHT and
// connectivity coders. The encoder drops LZMA's always-zero first byte.
//
// Prefix safety: the decoder never reads past its buffer. Past the end it feeds zero bytes and
// remembers that it did; the first decision that would depend on such a byte sets
// `exhausted()` and returns 0, so every decision returned while !exhausted() equals the
// encoder's, and a truncated stream decodes to an exact prefix of the decisions.

// The adaptive probabilities of a set of contexts. A coder can start from the state another
// coder left (take_probabilities), so one model can adapt across separately flushed streams
// (the SPIHT lanes of successive chunks).
using ContextProbabilities = std::vector<uint16_t>;

class RangeEncoder {
 public:
  explicit RangeEncoder(int num_contexts) : probs_(size_t(num_contexts), kProbInit) {}
  explicit RangeEncoder(ContextProbabilities probabilities) : probs_(std::move(probabilities)) {}
  void put_bit(uint32_t bit, int context) {
    assert(context >= 0 && size_t(context) < probs_.size());
    uint16_t& p = probs_[size_t(context)];
    const uint32_t bound = (range_ >> kProbBits) * p;
    if ((bit & 1u) == 0) {
      range_ = bound;
      p = uint16_t(p + ((kProbOne - p) >> kAdaptShift));
    } else {
      low_ += bound;
      range_ -= bound;
      p = uint16_t(p - (p >> kAdaptShift));
    }
    while (range_ < kTop) { range_ <<= 8; shift_low(); }
    ++decisions_;
  }
  // Writes `count` low bits of `value` (MSB first), each with its own fixed 1/2 probability.
  void put_direct_bits(uint32_t value, int count) {
    for (int i = count - 1; i >= 0; --i) {
      range_ >>= 1;
      if ((value >> i) & 1u) low_ += range_;
      while (range_ < kTop) { range_ <<= 8; shift_low(); }
    }
  }
  uint64_t decisions() const { return decisions_; }
  // Bytes so far plus the flush; an estimate of the final size.
  size_t size_estimate() const { return bytes_.size() + size_t(cache_size_) + 4; }
  // Flushes the coder state (4 bytes at most beyond the data) and returns the stream.
  // No decision may be coded after finish().
  std::vector<uint8_t> finish() {
    for (int i = 0; i < 5; ++i) shift_low();
    return std::move(bytes_);
  }
  // The adapted probabilities (the coder must not be used afterwards).
  ContextProbabilities take_probabilities() { return std::move(probs_); }

  static constexpr int kProbBits = 11;
  static constexpr uint32_t kProbOne = 1u << kProbBits;
  static constexpr uint16_t kProbInit = uint16_t(kProbOne / 2);
  static constexpr int kAdaptShift = 5;
  static constexpr uint32_t kTop = 1u << 24;

 private:
  void emit(uint8_t byte) {
    if (skip_first_) { skip_first_ = false; return; }  // always 0: the decoder knows it
    bytes_.push_back(byte);
  }
  void shift_low() {
    if (uint32_t(low_) < 0xFF000000u || (low_ >> 32) != 0) {
      const uint8_t carry = uint8_t(low_ >> 32);
      uint8_t temp = cache_;
      do {
        emit(uint8_t(temp + carry));
        temp = 0xFF;
      } while (--cache_size_ != 0);
      cache_ = uint8_t(low_ >> 24);
    }
    ++cache_size_;
    low_ = (low_ & 0x00FFFFFFu) << 8;
  }

  std::vector<uint16_t> probs_;
  std::vector<uint8_t> bytes_;
  uint64_t low_ = 0;
  uint32_t range_ = 0xFFFFFFFFu;
  uint8_t cache_ = 0;
  uint64_t cache_size_ = 1;
  uint64_t decisions_ = 0;
  bool skip_first_ = true;
};

class RangeDecoder {
 public:
  // `data` must outlive the decoder. num_contexts must match the encoder's.
  RangeDecoder(const uint8_t* data, size_t size, int num_contexts)
      : RangeDecoder(data, size, ContextProbabilities(size_t(num_contexts), RangeEncoder::kProbInit)) {}
  // Continues from the probabilities an earlier decoder left, as the encoder did.
  RangeDecoder(const uint8_t* data, size_t size, ContextProbabilities probabilities)
      : probs_(std::move(probabilities)), data_(data), size_(size) {
    for (int i = 0; i < 4; ++i) code_ = (code_ << 8) | next_byte();
  }
  ContextProbabilities take_probabilities() { return std::move(probs_); }
  uint32_t get_bit(int context) {
    assert(context >= 0 && size_t(context) < probs_.size());
    if (past_end_) { exhausted_ = true; return 0; }
    uint16_t& p = probs_[size_t(context)];
    const uint32_t bound = (range_ >> RangeEncoder::kProbBits) * p;
    uint32_t bit;
    if (code_ < bound) {
      range_ = bound;
      p = uint16_t(p + ((RangeEncoder::kProbOne - p) >> RangeEncoder::kAdaptShift));
      bit = 0;
    } else {
      code_ -= bound;
      range_ -= bound;
      p = uint16_t(p - (p >> RangeEncoder::kAdaptShift));
      bit = 1;
    }
    normalize();
    return bit;
  }
  uint32_t get_direct_bits(int count) {
    uint32_t v = 0;
    for (int i = 0; i < count; ++i) {
      if (past_end_) { exhausted_ = true; return 0; }
      range_ >>= 1;
      uint32_t bit = 0;
      if (code_ >= range_) { code_ -= range_; bit = 1; }
      v = (v << 1) | bit;
      normalize();
    }
    return v;
  }
  bool exhausted() const { return exhausted_; }
  // Bytes consumed so far (including the 4 bytes of look-ahead).
  size_t position() const { return pos_; }

 private:
  void normalize() {
    while (range_ < RangeEncoder::kTop) { range_ <<= 8; code_ = (code_ << 8) | next_byte(); }
  }
  uint32_t next_byte() {
    if (pos_ >= size_) { past_end_ = true; ++pos_; return 0; }
    return data_[pos_++];
  }

  std::vector<uint16_t> probs_;
  const uint8_t* data_;
  size_t size_;
  size_t pos_ = 0;
  uint32_t range_ = 0xFFFFFFFFu;
  uint32_t code_ = 0;
  bool past_end_ = false;
  bool exhausted_ = false;
};

// Elias gamma of value + 1 over a range coder, for integers whose small values are common:
// the length L = bit_width(value + 1) (1..33) in unary, L - 1 ones and a zero (omitted for
// L = 33), the k-th of them with context length_contexts + k (33 contexts); then the L - 1
// bits of value + 1 below its leading one, MSB first, the first of them with context
// first_mantissa_contexts + L (contexts up to + 33; -1: no context, like the others, which
// are direct bits of probability 1/2).
inline void put_elias_gamma(RangeEncoder& rc, uint32_t value, int length_contexts, int first_mantissa_contexts = -1) {
  const uint64_t v = uint64_t(value) + 1;
  const int bits = int(64 - __builtin_clzll(v));  // 1..33
  for (int i = 1; i < bits; ++i) rc.put_bit(1, length_contexts + i - 1);
  if (bits < 33) rc.put_bit(0, length_contexts + bits - 1);
  for (int i = bits - 2; i >= 0; --i) {
    const uint32_t bit = uint32_t(v >> i) & 1u;
    if (i == bits - 2 && first_mantissa_contexts >= 0) rc.put_bit(bit, first_mantissa_contexts + bits);
    else rc.put_direct_bits(bit, 1);
  }
}
// The value put_elias_gamma wrote (up to 2^33 - 2 from corrupt bytes: callers bound it).
inline uint64_t get_elias_gamma(RangeDecoder& rc, int length_contexts, int first_mantissa_contexts = -1) {
  int bits = 1;
  while (bits < 33 && rc.get_bit(length_contexts + bits - 1)) ++bits;
  uint64_t v = 1;
  for (int i = bits - 2; i >= 0; --i) {
    const bool modelled = i == bits - 2 && first_mantissa_contexts >= 0;
    v = (v << 1) | (modelled ? rc.get_bit(first_mantissa_contexts + bits) : rc.get_direct_bits(1));
  }
  return v - 1;
}
inline constexpr int kEliasGammaLengthContexts = 33;
inline constexpr int kEliasGammaMantissaContexts = 34;  // indexed by L = 2..33

}  // namespace mocast
