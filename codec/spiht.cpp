// SPIHT block coder: the non-template parts (see spiht.h for the algorithm and contracts).
#include "codec/spiht.h"

#include <algorithm>
#include <cstdlib>

namespace mocast {

namespace {
uint32_t magnitude_of(int32_t v) {
  // Written without std::abs so INT32_MIN gives 2^31 instead of undefined behaviour.
  return v < 0 ? uint32_t(0) - uint32_t(v) : uint32_t(v);
}
}  // namespace

int spiht_top_plane(const int32_t* coeffs, uint32_t n, int channels) {
  uint32_t all = 0;
  for (size_t k = 0; k < size_t(n) * size_t(channels); ++k) all |= magnitude_of(coeffs[k]);
  return int(std::bit_width(all)) - 1;
}

SpihtEncoder::SpihtEncoder(const int32_t* coeffs, uint32_t n, int channels) {
  state_.init(n, channels);
  magnitude_.resize(size_t(n) * size_t(channels));
  negative_.assign(n, 0);
  vector_max_.assign(n, 0);
  for (uint32_t i = 0; i < n; ++i) {
    for (int c = 0; c < channels; ++c) {
      const int32_t v = coeffs[size_t(i) * size_t(channels) + size_t(c)];
      const uint32_t m = magnitude_of(v);
      magnitude_[size_t(i) * size_t(channels) + size_t(c)] = m;
      if (v < 0) negative_[i] = uint8_t(negative_[i] | (1u << c));
      vector_max_[i] = std::max(vector_max_[i], m);
    }
  }
  // Set maxima bottom-up: children have larger indices than their parent.
  desc_max_.assign(n, 0);
  grand_max_.assign(n, 0);
  for (uint32_t i = n; i-- > 1;) {
    for (uint64_t k = 2 * uint64_t(i); k <= 2 * uint64_t(i) + 1 && k < n; ++k) {
      desc_max_[i] = std::max({desc_max_[i], vector_max_[k], desc_max_[k]});
      grand_max_[i] = std::max(grand_max_[i], desc_max_[k]);
    }
  }
}

SpihtDecoder::SpihtDecoder(uint32_t n, int channels) : own_storage_(storage_bytes(n, channels) / sizeof(uint32_t), 0) {
  value_ = own_storage_.data();
  state_.init(n, channels, reinterpret_cast<uint8_t*>(value_ + size_t(n) * size_t(channels)));
}

SpihtDecoder::SpihtDecoder(uint32_t n, int channels, uint8_t* zeroed) {
  assert(reinterpret_cast<uintptr_t>(zeroed) % alignof(uint32_t) == 0);
  value_ = reinterpret_cast<uint32_t*>(zeroed);
  state_.init(n, channels, zeroed + size_t(n) * size_t(channels) * sizeof(uint32_t));
}

size_t SpihtDecoder::storage_bytes(uint32_t n, int channels) {
  // Magnitudes, then the state and channel bytes of the list state.
  const size_t bytes = size_t(n) * size_t(channels) * sizeof(uint32_t) + 2 * size_t(n);
  return (bytes + sizeof(uint32_t) - 1) / sizeof(uint32_t) * sizeof(uint32_t);
}

void SpihtDecoder::reconstruct(int32_t* out) const {
  const int channels = state_.channels;
  for (uint32_t i = 0; i < state_.n; ++i) {
    const uint8_t flags = state_.chan[i];
    for (int c = 0; c < channels; ++c) {
      const size_t k = size_t(i) * size_t(channels) + size_t(c);
      const uint32_t v = (flags & (1u << c)) ? value_[k] : 0u;
      // v <= 2^31; the negative side holds it, the positive side saturates at INT32_MAX.
      out[k] = (flags & (1u << (4 + c))) ? int32_t(uint32_t(0) - v)
                                          : int32_t(std::min<uint32_t>(v, 0x7FFFFFFFu));
    }
  }
}

uint32_t SpihtDecoder::significant_count() const {
  uint32_t count = 0;
  for (uint32_t i = 0; i < state_.n; ++i) count += (state_.chan[i] & 15u) != 0;
  return count;
}

}  // namespace mocast
