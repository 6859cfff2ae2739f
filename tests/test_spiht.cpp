// SPIHT block coder: lossless round trips, per-plane error bounds, prefix safety for the raw and
// arithmetic forms, determinism, edge sizes, and the gain of the arithmetic coder over raw bits.
// Raw bits (one bit per decision, the context ignored) exist only here: they make every
// decision visible, so a cut after any decision can be tested.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "codec/spiht.h"
#include "common/fresh_memory.h"

using namespace mocast;

namespace {

enum class Form { kRaw, kArith };

// Raw-bit Sink: one bit per decision, most significant bit of each byte first.
class RawBitWriter {
 public:
  void put_bit(uint32_t bit, int /*context*/) {
    if (count_ % 8 == 0) bytes_.push_back(0);
    if (bit & 1u) bytes_.back() = uint8_t(bytes_.back() | (0x80u >> (count_ % 8)));
    ++count_;
  }
  uint64_t bit_count() const { return count_; }
  std::vector<uint8_t> finish() { return std::move(bytes_); }

 private:
  std::vector<uint8_t> bytes_;
  uint64_t count_ = 0;
};

// Raw-bit Source over the first `bit_end` bits of a buffer; past them it returns zeros and
// reports exhausted().
class RawBitReader {
 public:
  RawBitReader(const uint8_t* data, size_t size_bytes, uint64_t bit_end = UINT64_MAX)
      : data_(data), end_(std::min<uint64_t>(bit_end, uint64_t(size_bytes) * 8)) {}
  uint32_t get_bit(int /*context*/) {
    if (pos_ >= end_) {
      exhausted_ = true;
      return 0;
    }
    const uint32_t bit = (data_[pos_ >> 3] >> (7 - (pos_ & 7))) & 1u;
    ++pos_;
    return bit;
  }
  bool exhausted() const { return exhausted_; }

 private:
  const uint8_t* data_;
  uint64_t end_;
  uint64_t pos_ = 0;
  bool exhausted_ = false;
};

struct Encoded {
  std::vector<uint8_t> bytes;
  uint64_t decisions = 0;
};

// Codes planes top..0 of a block in one stream.
Encoded encode_block(const std::vector<int32_t>& coeffs, int channels, int top, Form form) {
  const uint32_t n = uint32_t(coeffs.size() / size_t(channels));
  SpihtEncoder enc(coeffs.data(), n, channels);
  Encoded out;
  if (form == Form::kRaw) {
    RawBitWriter w;
    for (int p = top; p >= 0; --p) enc.encode_plane(p, w);
    out.decisions = w.bit_count();
    out.bytes = w.finish();
  } else {
    RangeEncoder rc(kSpihtContextCount);
    for (int p = top; p >= 0; --p) enc.encode_plane(p, rc);
    out.decisions = rc.decisions();
    out.bytes = rc.finish();
  }
  return out;
}

// Decodes planes top..0 (stopping when the source runs out); returns the reconstruction.
std::vector<int32_t> decode_block(const uint8_t* data, size_t size, uint32_t n, int channels, int top, Form form,
                                  uint32_t* significant = nullptr) {
  SpihtDecoder dec(n, channels);
  if (form == Form::kRaw) {
    RawBitReader src(data, size);
    for (int p = top; p >= 0; --p)
      if (!dec.decode_plane(p, src)) break;
  } else {
    RangeDecoder rc(data, size, kSpihtContextCount);
    for (int p = top; p >= 0; --p)
      if (!dec.decode_plane(p, rc)) break;
  }
  std::vector<int32_t> rec(size_t(n) * size_t(channels));
  dec.reconstruct(rec.data());
  if (significant) *significant = dec.significant_count();
  return rec;
}

// Quantised synthetic GFT-like spectrum: channel values ~ N(0, (s / (1 + i))^2).
std::vector<int32_t> synthetic_spectrum(uint32_t n, int channels, double s, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<int32_t> v(size_t(n) * size_t(channels));
  for (uint32_t i = 0; i < n; ++i)
    for (int c = 0; c < channels; ++c)
      v[size_t(i) * size_t(channels) + size_t(c)] = int32_t(std::lround(normal(rng) * s / (1.0 + i)));
  return v;
}

std::vector<int32_t> random_block(uint32_t n, int channels, int32_t range, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int32_t> dist(-range, range);
  std::vector<int32_t> v(size_t(n) * size_t(channels));
  for (auto& x : v) x = dist(rng);
  return v;
}

double squared_error(const std::vector<int32_t>& a, const std::vector<int32_t>& b) {
  double e = 0;
  for (size_t k = 0; k < a.size(); ++k) {
    const double d = double(a[k]) - double(b[k]);
    e += d * d;
  }
  return e;
}

// A prefix reconstruction is consistent with the truth: never the wrong sign, and a
// significant value is at most 1.5x its true magnitude (midpoint of [m, 2m)).
void check_consistent_prefix(const std::vector<int32_t>& truth, const std::vector<int32_t>& rec) {
  for (size_t k = 0; k < truth.size(); ++k) {
    const double t = truth[k], r = rec[k];
    REQUIRE(t * r >= 0);
    REQUIRE(std::fabs(r) <= 1.5 * std::fabs(t));
  }
}

}  // namespace

TEST_CASE("spiht top plane", "[spiht]") {
  std::vector<int32_t> v = {0, 0, 0, 0};
  CHECK(spiht_top_plane(v.data(), 4, 1) == -1);
  v[2] = -1;
  CHECK(spiht_top_plane(v.data(), 4, 1) == 0);
  v[3] = 5;
  CHECK(spiht_top_plane(v.data(), 2, 2) == 2);
  v[0] = INT32_MIN;
  CHECK(spiht_top_plane(v.data(), 4, 1) == 31);
}

TEST_CASE("spiht lossless round trip, both forms and channel counts", "[spiht]") {
  for (Form form : {Form::kRaw, Form::kArith}) {
    for (int channels : {1, 3}) {
      for (uint32_t n : {1u, 2u, 3u, 4u, 5u, 7u, 8u, 9u, 31u, 100u, 1023u, 2000u}) {
        for (int kind = 0; kind < 2; ++kind) {
          const auto v = kind == 0 ? synthetic_spectrum(n, channels, 5000.0, n * 7 + uint32_t(channels))
                                   : random_block(n, channels, 70000, n + 13u);
          const int top = spiht_top_plane(v.data(), n, channels);
          const auto enc = encode_block(v, channels, top, form);
          uint32_t sig = 0;
          const auto rec = decode_block(enc.bytes.data(), enc.bytes.size(), n, channels, top, form, &sig);
          INFO("n=" << n << " C=" << channels << " kind=" << kind << " form=" << int(form));
          REQUIRE(rec == v);
          uint32_t nonzero = 0;
          for (uint32_t i = 0; i < n; ++i) {
            bool any = false;
            for (int c = 0; c < channels; ++c) any |= v[size_t(i) * size_t(channels) + size_t(c)] != 0;
            nonzero += any;
          }
          CHECK(sig == nonzero);
        }
      }
    }
  }
}

TEST_CASE("spiht negative values and extremes", "[spiht]") {
  std::vector<int32_t> v = {-1, -2, -3, INT32_MIN, INT32_MAX, -7, 0, 1, -65536};
  for (Form form : {Form::kRaw, Form::kArith}) {
    for (int channels : {1, 3}) {
      const uint32_t n = uint32_t(v.size()) / uint32_t(channels);
      const int top = spiht_top_plane(v.data(), n, channels);
      CHECK(top == 31);
      const auto enc = encode_block(v, channels, top, form);
      CHECK(decode_block(enc.bytes.data(), enc.bytes.size(), n, channels, top, form) == v);
    }
  }
}

TEST_CASE("spiht error bound after each plane and non-increasing error", "[spiht]") {
  const int channels = 3;
  const uint32_t n = 1500;
  const auto v = synthetic_spectrum(n, channels, 20000.0, 42);
  const int top = spiht_top_plane(v.data(), n, channels);
  SpihtEncoder enc(v.data(), n, channels);
  SpihtDecoder dec(n, channels);
  RangeEncoder rc(kSpihtContextCount);
  // Encode everything first, then decode plane by plane from the finished stream.
  for (int p = top; p >= 0; --p) enc.encode_plane(p, rc);
  const auto bytes = rc.finish();
  RangeDecoder in(bytes.data(), bytes.size(), kSpihtContextCount);
  std::vector<int32_t> rec(v.size());
  double previous = squared_error(v, std::vector<int32_t>(v.size(), 0));
  for (int p = top; p >= 0; --p) {
    REQUIRE(dec.decode_plane(p, in));
    dec.reconstruct(rec.data());
    for (size_t k = 0; k < v.size(); ++k) REQUIRE(std::fabs(double(v[k]) - double(rec[k])) < std::ldexp(1.0, p));
    const double err = squared_error(v, rec);
    CHECK(err <= previous);
    previous = err;
  }
  CHECK(previous == 0.0);
  CHECK_FALSE(in.exhausted());
}

TEST_CASE("spiht leading empty planes are cheap and decode", "[spiht]") {
  const auto v = synthetic_spectrum(64, 3, 100.0, 3);
  const int top = spiht_top_plane(v.data(), 64, 3);
  for (Form form : {Form::kRaw, Form::kArith}) {
    const auto a = encode_block(v, 3, top, form);
    const auto b = encode_block(v, 3, top + 5, form);
    CHECK(b.decisions == a.decisions + 5 * 3);  // three root entries: LIP {0, 1} and the set D(1)
    CHECK(decode_block(b.bytes.data(), b.bytes.size(), 64, 3, top + 5, form) == v);
  }
}

TEST_CASE("spiht all-zero block", "[spiht]") {
  std::vector<int32_t> v(30 * 3, 0);
  CHECK(spiht_top_plane(v.data(), 30, 3) == -1);
  for (Form form : {Form::kRaw, Form::kArith}) {
    const auto enc = encode_block(v, 3, 4, form);
    CHECK(enc.decisions == 5 * 3);
    uint32_t sig = 99;
    CHECK(decode_block(enc.bytes.data(), enc.bytes.size(), 30, 3, 4, form, &sig) == v);
    CHECK(sig == 0);
    // Nothing coded at all (top plane -1): the decoder reconstructs zeros.
    const auto none = encode_block(v, 3, -1, form);
    CHECK(decode_block(none.bytes.data(), none.bytes.size(), 30, 3, -1, form) == v);
  }
}

TEST_CASE("spiht every prefix decodes to a consistent coarser block", "[spiht]") {
  for (int channels : {1, 3}) {
    const uint32_t n = 23;
    const auto v = synthetic_spectrum(n, channels, 3000.0, 11u + uint32_t(channels));
    const int top = spiht_top_plane(v.data(), n, channels);
    // Arithmetic form: every byte prefix.
    const auto arith = encode_block(v, channels, top, Form::kArith);
    uint32_t last_sig = 0;
    for (size_t len = 0; len <= arith.bytes.size(); ++len) {
      std::vector<uint8_t> prefix(arith.bytes.begin(), arith.bytes.begin() + long(len));  // exact size for ASan
      uint32_t sig = 0;
      const auto rec = decode_block(prefix.data(), prefix.size(), n, channels, top, Form::kArith, &sig);
      check_consistent_prefix(v, rec);
      CHECK(sig >= last_sig);
      last_sig = sig;
      if (len == arith.bytes.size()) CHECK(rec == v);
    }
    // Raw form: every bit prefix.
    const auto raw = encode_block(v, channels, top, Form::kRaw);
    for (uint64_t bits = 0; bits <= raw.decisions; ++bits) {
      std::vector<uint8_t> prefix(raw.bytes.begin(), raw.bytes.begin() + long((bits + 7) / 8));
      SpihtDecoder dec(n, channels);
      RawBitReader src(prefix.data(), prefix.size(), bits);
      for (int p = top; p >= 0; --p)
        if (!dec.decode_plane(p, src)) break;
      std::vector<int32_t> rec(v.size());
      dec.reconstruct(rec.data());
      check_consistent_prefix(v, rec);
      if (bits == raw.decisions) CHECK(rec == v);
    }
  }
}

TEST_CASE("spiht decoding stops for good after running out", "[spiht]") {
  const auto v = synthetic_spectrum(40, 3, 1000.0, 5);
  const int top = spiht_top_plane(v.data(), 40, 3);
  const auto enc = encode_block(v, 3, top, Form::kRaw);
  RawBitReader src(enc.bytes.data(), enc.bytes.size(), enc.decisions / 2);
  SpihtDecoder dec(40, 3);
  int p = top;
  while (p >= 0 && dec.decode_plane(p, src)) --p;
  REQUIRE(p >= 0);
  CHECK_FALSE(dec.decode_plane(p > 0 ? p - 1 : 0, src));
}

TEST_CASE("spiht: a plane from the stream outside 0..31 ends the block instead of shifting past 32 bits",
          "[spiht]") {
  const std::vector<uint8_t> bits(64, 0xA5);
  for (int plane : {40, 32, -1}) {
    RawBitReader src(bits.data(), bits.size());
    SpihtDecoder dec(40, 3);
    CHECK_FALSE(dec.decode_plane(plane, src));
    CHECK_FALSE(dec.decode_plane(3, src));  // and no later plane is decoded
    std::vector<int32_t> out(120, 7);
    dec.reconstruct(out.data());
    CHECK(std::all_of(out.begin(), out.end(), [](int32_t x) { return x == 0; }));
  }
}

TEST_CASE("spiht decoders side by side in one buffer decode like decoders owning their memory", "[spiht]") {
  // As in a stream: blocks of several sizes (odd ones too, for the alignment of the next
  // block), coded and decoded interleaved plane by plane.
  const std::vector<uint32_t> sizes = {1, 2, 3, 17, 228, 5, 64};
  std::vector<std::vector<int32_t>> values;
  std::vector<SpihtEncoder> encoders;
  int top = -1;
  for (size_t b = 0; b < sizes.size(); ++b) {
    values.push_back(synthetic_spectrum(sizes[b], 3, 4000.0, 100u + uint32_t(b)));
    top = std::max(top, spiht_top_plane(values[b].data(), sizes[b], 3));
  }
  for (size_t b = 0; b < sizes.size(); ++b) encoders.emplace_back(values[b].data(), sizes[b], 3);
  RawBitWriter w;
  for (int p = top; p >= 0; --p)
    for (auto& e : encoders) e.encode_plane(p, w);
  const uint64_t bits = w.bit_count();
  const auto bytes = w.finish();

  size_t total = 0;
  for (uint32_t n : sizes) total += SpihtDecoder::storage_bytes(n, 3);
  // A cut inside a plane must leave the same state as in decoders of their own.
  for (uint64_t available : {bits / 2, bits}) {
    ZeroedBuffer memory(total);
    std::vector<SpihtDecoder> shared, owning;
    uint8_t* next = memory.data();
    for (uint32_t n : sizes) {
      shared.emplace_back(n, 3, next);
      next += SpihtDecoder::storage_bytes(n, 3);
      owning.emplace_back(n, 3);
    }
    for (auto* decoders : {&shared, &owning}) {
      RawBitReader src(bytes.data(), bytes.size(), available);
      for (int p = top; p >= 0; --p)
        for (auto& d : *decoders) d.decode_plane(p, src);
    }
    for (size_t k = 0; k < sizes.size(); ++k) {
      std::vector<int32_t> from_shared(values[k].size()), from_owning(values[k].size());
      shared[k].reconstruct(from_shared.data());
      owning[k].reconstruct(from_owning.data());
      CHECK(from_shared == from_owning);
      CHECK(shared[k].significant_count() == owning[k].significant_count());
      if (available == bits) CHECK(from_shared == values[k]);
    }
  }
}

TEST_CASE("spiht encoding is deterministic", "[spiht]") {
  const auto v = synthetic_spectrum(777, 3, 9000.0, 77);
  const int top = spiht_top_plane(v.data(), 777, 3);
  for (Form form : {Form::kRaw, Form::kArith}) {
    CHECK(encode_block(v, 3, top, form).bytes == encode_block(v, 3, top, form).bytes);
  }
}

TEST_CASE("spiht arithmetic coding costs fewer bits than raw decisions", "[spiht]") {
  // A decaying spectrum N(0, (s/(1+i))^2) per channel, n = 1000, C = 3, ten blocks through one
  // range coder (contexts keep learning, one flush, as in a chunk's lane), coded to 4 and 8
  // planes below the top and to the end: the context models must pay for themselves.
  for (double scale : {300.0, 3000.0, 30000.0}) {
    for (int below : {4, 8, -1}) {
      RangeEncoder rc(kSpihtContextCount);
      RawBitWriter raw;
      for (uint32_t b = 0; b < 10; ++b) {
        const auto v = synthetic_spectrum(1000, 3, scale, 1000u + b);
        const int top = spiht_top_plane(v.data(), 1000, 3);
        const int stop = below < 0 ? 0 : std::max(0, top - below);
        SpihtEncoder for_raw(v.data(), 1000, 3), for_rc(v.data(), 1000, 3);
        for (int p = top; p >= stop; --p) {
          for_raw.encode_plane(p, raw);
          for_rc.encode_plane(p, rc);
        }
      }
      const uint64_t raw_bits = raw.bit_count(), arith_bits = 8 * uint64_t(rc.finish().size());
      INFO("s " << scale << " planes below top " << below << ": raw " << raw_bits << ", arithmetic " << arith_bits);
      CHECK(arith_bits < raw_bits);
    }
  }
}
