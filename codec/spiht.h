// SPIHT embedded coding of one block of integer spectral coefficients (ALGORITHM.md §5).
//
// A block is n coefficients with C channels (C = 3 for x, y, z), stored as coeffs[i*C + c], in
// frequency order (index 0 lowest). The spatial-orientation tree is dyadic over indices: the
// root band is {0, 1}; 0 has no children; the children of i >= 1 are 2i and 2i+1 (when < n), so
// level k of the tree is the band [2^k, 2^(k+1)). Said & Pearlman's lists are kept, with the C
// channels sharing every set-significance decision (a set is significant at plane p if any
// channel of any coefficient in it has |c| >= 2^p).
//
// Single coefficients: a coefficient is tested as a C-vector (significant when any channel is);
// once it is, each channel is sent on its own (a significance bit then a sign, or a refinement
// bit, per plane), the last channel implied when none of the others became significant.
//
// Implementation note: LIP, LIS and LSP are not stored as lists. Each coefficient has a state
// byte (hidden in a set / in LIP / in LSP / in LSP since this plane, and its LIS entry type) and
// each pass scans the states in index order. Because children have larger indices than their
// parent, a scan visits entries added to the LIS during a pass in that same pass, exactly as the
// list algorithm does; only the order of the decisions inside a pass differs (index order, which
// also puts low frequencies first in the embedded stream). The per-block state is therefore
// n*C uint32 magnitudes plus 2 bytes per coefficient, with no per-node allocation.
//
// Thread safety: objects are independent; no shared state.
#pragma once

#include <bit>
#include <cassert>
#include <cstdint>
#include <vector>

#include "common/bitio.h"

namespace mocast {

// Highest bit plane p such that some |coeff| >= 2^p, or -1 if all zero.
int spiht_top_plane(const int32_t* coeffs, uint32_t n, int channels);

// Context numbers passed to Sink::put_bit / Source::get_bit. A range coder for SPIHT needs
// kSpihtContextCount contexts. Each decision type has its own contexts, split by a band: the tree
// level of the node relative to the plane (level + plane - first plane coded; magnitudes decay
// with frequency, so the chance of significance depends mostly on that), and by cheap
// neighbourhood facts that both sides know (parent / previous coefficient / sibling significant).
namespace spiht_context {
constexpr int kBands = 12;  // band = clamp(level + plane - first_plane + 6, 0, 11)
constexpr int kLip = 0;                                  // + band*4 + parent_sig*2 + prev_sig
constexpr int kChild = kLip + kBands * 4;         // + band*2 + sibling_sig
constexpr int kSetA = kChild + kBands * 2;        // + band*2 + node_sig
constexpr int kSetB = kSetA + kBands * 2;         // + band*2 + any_child_sig
constexpr int kChannel = kSetB + kBands * 2;      // + channel*8 + first_step*4 + other_sig
constexpr int kSign = kChannel + 32;                     // + channel
constexpr int kRefine = kSign + 4;                       // + (first refinement ? 0 : 1)
constexpr int kCount = kRefine + 2;
// Each of those contexts exists in four copies, chosen by what the reference block (the
// temporal parent, coded earlier; see PlaneCoder) says about the same node: copy 0 "not
// significant" / copy 1 "significant" (for a sign: copy 1 positive, copy 2 negative), copy 3
// "no reference". Details of neighbouring frames are alike, so this is a strong predictor.
constexpr int kReferenceCopies = 4;
}  // namespace spiht_context
constexpr int kSpihtContextCount = spiht_context::kCount * spiht_context::kReferenceCopies;
static_assert(kSpihtContextCount == 632, "the context count is part of the format (codec/FORMAT.md, SPIHT)");

// RangeEncoder / RangeDecoder (common/bitio.h) constructed with kSpihtContextCount contexts are
// the arithmetic Sink / Source.

namespace spiht_detail {

// Coefficient list state (low 2 bits of the state byte).
constexpr uint8_t kHidden = 0;     // inside a set of the LIS, not tested on its own yet
constexpr uint8_t kInLip = 1;      // in the LIP
constexpr uint8_t kActive = 2;     // in the LSP
constexpr uint8_t kActiveNew = 3;  // entered the LSP during the current plane's sorting pass
constexpr uint8_t kCoefMask = 3;
// LIS entry of the node (bits 2-3 of the state byte).
constexpr uint8_t kListNone = 0;
constexpr uint8_t kListA = 4;  // D(i): all descendants
constexpr uint8_t kListB = 8;  // L(i): descendants minus children
constexpr uint8_t kListMask = 12;

// The list state shared by encoder and decoder: the passes below change it identically on both
// sides. `chan` holds per-channel significance (bit c) and sign (bit 4+c).
struct State {
  uint32_t n = 0;
  int channels = 0;
  int first_plane = -1;  // the first plane coded: the reference for plane-relative contexts
  uint8_t* state = nullptr;  // n entries
  uint8_t* chan = nullptr;   // n entries
  std::vector<uint8_t> own_storage;  // of state and chan, unless init() was given memory

  State() = default;
  State(State&&) = default;  // the pointers stay valid: the storage moves with its buffer
  State& operator=(State&&) = default;

  void init(uint32_t count, int num_channels) {
    own_storage.assign(2 * size_t(count), 0);
    init(count, num_channels, own_storage.data());
  }
  // `zeroed`: 2 * count zero bytes that outlive the state.
  void init(uint32_t count, int num_channels, uint8_t* zeroed) {
    assert(num_channels >= 1 && num_channels <= 4);
    n = count;
    channels = num_channels;
    state = zeroed;  // kHidden
    chan = zeroed + count;
    if (n > 0) state[0] = kInLip;
    if (n > 1) state[1] = uint8_t(kInLip | (n > 2 ? kListA : kListNone));
  }
  uint8_t coef(uint32_t i) const { return state[i] & kCoefMask; }
  bool active(uint32_t i) const { return coef(i) >= kActive; }
  void set_coef(uint32_t i, uint8_t s) { state[i] = uint8_t((state[i] & ~kCoefMask) | s); }
  uint8_t set(uint32_t i) const { return state[i] & kListMask; }
  void set_set(uint32_t i, uint8_t s) { state[i] = uint8_t((state[i] & ~kListMask) | s); }
  bool has_children(uint32_t i) const { return i >= 1 && 2 * uint64_t(i) < n; }
  bool has_grandchildren(uint32_t i) const { return i >= 1 && 4 * uint64_t(i) < n; }
};

// One plane of SPIHT, written once for both sides. `Io` supplies each decision: the encoder's
// Io computes it from the data and emits it, the decoder's reads it and records magnitudes.
// Io: bool coef_sig(i, ctx), bool set_sig(i, is_type_b, ctx), bool channel_bit(i, c, ctx),
//     bool sign(i, c, ctx), bool refine_bit(i, c, ctx), bool stopped(),
//     void on_significant(i, c, negative), void on_refine(i, c, bit).
// Returns false as soon as Io reports stopped(); the state then reflects every decision that
// was completed (a significance is only recorded once its sign is known).
// `reference` (may be null) is the list state of another block of the same size that both
// sides have coded to the same point: its significance selects the copy of each context.
template <class Io>
class PlaneCoder {
 public:
  PlaneCoder(State& s, int plane, Io& io, const State* reference) : s_(s), plane_(plane), io_(io), ref_(reference) {
    assert(!ref_ || (ref_->n == s_.n && ref_->channels == s_.channels));
  }

  bool run() {
    using namespace spiht_context;
    if (s_.first_plane < 0) s_.first_plane = plane_;
    // Sorting pass, part 1: coefficients in the LIP at the start of the plane.
    for (uint32_t i = 0; i < s_.n; ++i) {
      if (s_.coef(i) != kInLip) continue;
      const int ctx = kLip + band(i) * 4 + (i >= 2 && s_.active(i >> 1) ? 2 : 0) +
                      (i >= 1 && s_.active(i - 1) ? 1 : 0);
      if (!test_listed(i, ctx + ref_coef(i))) return false;
    }
    // Sorting pass, part 2: the LIS, in index order (children are visited after parents).
    for (uint32_t i = 1; s_.has_children(i); ++i) {
      if (s_.set(i) == kListA && !process_set_a(i)) return false;
      if (s_.set(i) == kListB && !process_set_b(i)) return false;
    }
    // Refinement pass: coefficients that were in the LSP before this plane.
    for (uint32_t i = 0; i < s_.n; ++i) {
      const uint8_t c = s_.coef(i);
      if (c == kActiveNew) {
        s_.set_coef(i, kActive);
      } else if (c == kActive) {
        if (!channel_step(i, false)) return false;
      }
    }
    return true;
  }

 private:
  // A coefficient just taken from the LIP or from a significant set.
  bool test_listed(uint32_t i, int ctx) {
    const bool sig = io_.coef_sig(i, ctx);
    if (io_.stopped()) return false;
    if (!sig) return true;
    s_.set_coef(i, kActiveNew);
    return channel_step(i, true);
  }

  // Per-channel work on coefficient i at this plane: a refinement bit for significant channels,
  // a significance bit (and sign) for the others. `first` is the step that made the vector
  // significant: the last channel is then implied when all others are 0.
  bool channel_step(uint32_t i, bool first) {
    using namespace spiht_context;
    int sig_channels = std::popcount(unsigned(s_.chan[i] & 15u));
    bool any_new = false;
    for (int c = 0; c < s_.channels; ++c) {
      if (s_.chan[i] & (1u << c)) {
        const bool bit = io_.refine_bit(i, c, kRefine + (io_.first_refinement(i, c) ? 0 : 1));
        if (io_.stopped()) return false;
        io_.on_refine(i, c, bit);
        continue;
      }
      bool bit;
      if (first && c == s_.channels - 1 && !any_new) {
        bit = true;  // the vector is significant and no other channel was
      } else {
        bit = io_.channel_bit(i, c, kChannel + c * 8 + (first ? 0 : 4) + (sig_channels < 3 ? sig_channels : 3) +
                                    ref_channel(i, c));
        if (io_.stopped()) return false;
      }
      if (!bit) continue;
      const bool negative = io_.sign(i, c, kSign + c + ref_sign(i, c));
      if (io_.stopped()) return false;
      s_.chan[i] = uint8_t(s_.chan[i] | (1u << c) | (negative ? 1u << (4 + c) : 0u));
      io_.on_significant(i, c, negative);
      any_new = true;
      ++sig_channels;
    }
    return true;
  }

  bool process_set_a(uint32_t i) {
    using namespace spiht_context;
    const bool sig = io_.set_sig(i, false, kSetA + band(i) * 2 + (s_.active(i) ? 1 : 0) +
                                 ref_copy(ref_ && ref_->set(i) != kListA));
    if (io_.stopped()) return false;
    if (!sig) return true;
    bool sibling_sig = false;
    for (uint32_t k = 2 * i; k <= 2 * i + 1 && k < s_.n; ++k) {
      s_.set_coef(k, kInLip);
      if (!test_listed(k, kChild + band(k) * 2 + (sibling_sig ? 1 : 0) + ref_coef(k))) return false;
      sibling_sig = s_.active(k);
    }
    s_.set_set(i, s_.has_grandchildren(i) ? kListB : kListNone);
    return true;
  }

  bool process_set_b(uint32_t i) {
    using namespace spiht_context;
    const uint32_t k0 = 2 * i, k1 = 2 * i + 1;
    const bool child_sig = s_.active(k0) || (k1 < s_.n && s_.active(k1));
    const bool sig = io_.set_sig(i, true, kSetB + band(i) * 2 + (child_sig ? 1 : 0) +
                                 ref_copy(ref_ && ref_->set(i) == kListNone));
    if (io_.stopped()) return false;
    if (!sig) return true;
    s_.set_set(i, kListNone);
    for (uint32_t k = k0; k <= k1 && k < s_.n; ++k) {
      if (s_.has_children(k)) s_.set_set(k, kListA);
    }
    return true;
  }

  // Context bucket of node i: its tree level relative to the plane. With magnitudes decaying
  // like a power of the frequency, significance at plane p is likely when level + p is small
  // compared with the first (top) plane, so this one number carries most of the prediction.
  static constexpr int kBandOffset = 6;  // puts the usual significance boundary mid-range
  int band(uint32_t i) const {
    const int rel = int(std::bit_width(i)) + plane_ - s_.first_plane  + kBandOffset;
    return rel < 0 ? 0 : (rel >= spiht_context::kBands ? spiht_context::kBands - 1 : rel);
  }

  // Offset of the context copy (spiht_context::kReferenceCopies) for what the reference says.
  int ref_copy(bool significant) const {
    return spiht_context::kCount * (ref_ ? (significant ? 1 : 0) : 3);
  }
  int ref_coef(uint32_t i) const { return ref_copy(ref_ && ref_->active(i)); }
  int ref_channel(uint32_t i, int c) const { return ref_copy(ref_ && (ref_->chan[i] >> c) & 1u); }
  int ref_sign(uint32_t i, int c) const {
    if (!ref_ || !((ref_->chan[i] >> c) & 1u)) return ref_copy(false);
    return spiht_context::kCount * (((ref_->chan[i] >> (4 + c)) & 1u) ? 2 : 1);
  }

  State& s_;
  int plane_;
  Io& io_;
  const State* ref_;
};

}  // namespace spiht_detail

// Encodes one block plane by plane. Copies what it needs from the coefficients.
class SpihtEncoder {
 public:
  SpihtEncoder(const int32_t* coeffs, uint32_t n, int channels);

  // Emits the sorting and refinement pass of `plane` (0..31). Planes are called in strictly
  // decreasing order; the first call may be with any plane >= the top plane (each leading
  // empty plane costs one decision per root entry: 3 when n > 2). The decoder must start at the
  // same plane (the caller transmits it). Sink: put_bit(uint32_t bit, int context); the same
  // Sink (e.g. one RangeEncoder) may be shared by many blocks, interleaved plane by plane.
  // `reference`: another block's encoder (same size) whose state selects context copies; the
  // decoder must pass the decoder of that block at the same point of the stream.
  template <class Sink>
  void encode_plane(int plane, Sink& out, const SpihtEncoder* reference = nullptr) {
    assert(plane >= 0 && plane < 32 && plane < last_plane_);
    last_plane_ = plane;
    EncoderIo<Sink> io{*this, out, plane};
    spiht_detail::PlaneCoder<EncoderIo<Sink>>(state_, plane, io, reference ? &reference->state_ : nullptr).run();
  }

  uint32_t size() const { return state_.n; }
  int channels() const { return state_.channels; }

 private:
  template <class Sink>
  struct EncoderIo {
    SpihtEncoder& e;
    Sink& out;
    int plane;
    bool emit(bool bit, int ctx) { out.put_bit(bit ? 1u : 0u, ctx); return bit; }
    uint32_t mag(uint32_t i, int c) const { return e.magnitude_[size_t(i) * e.state_.channels + c]; }
    bool coef_sig(uint32_t i, int ctx) { return emit((e.vector_max_[i] >> plane) != 0, ctx); }
    bool set_sig(uint32_t i, bool type_b, int ctx) {
      return emit(((type_b ? e.grand_max_[i] : e.desc_max_[i]) >> plane) != 0, ctx);
    }
    bool channel_bit(uint32_t i, int c, int ctx) { return emit((mag(i, c) >> plane) != 0, ctx); }
    bool sign(uint32_t i, int c, int ctx) {
      return emit(e.negative_[i] & (1u << c), ctx);
    }
    bool refine_bit(uint32_t i, int c, int ctx) { return emit((mag(i, c) >> plane) & 1u, ctx); }
    bool first_refinement(uint32_t i, int c) const { return (uint64_t(mag(i, c)) >> (plane + 2)) == 0; }
    bool stopped() const { return false; }
    void on_significant(uint32_t, int, bool) {}
    void on_refine(uint32_t, int, bool) {}
  };

  spiht_detail::State state_;
  std::vector<uint32_t> magnitude_;   // |coeff|, n*C
  std::vector<uint8_t> negative_;     // bit c: channel c is negative
  std::vector<uint32_t> vector_max_;  // max over channels of |coeff i|
  std::vector<uint32_t> desc_max_;    // max over D(i)
  std::vector<uint32_t> grand_max_;   // max over L(i) = D(i) minus children
  int last_plane_ = 32;
};

// Decodes one block plane by plane and reconstructs it at any point.
class SpihtDecoder {
 public:
  SpihtDecoder(uint32_t n, int channels);
  // The same in caller-owned memory: `zeroed` is storage_bytes(n, channels) zero bytes, aligned
  // for uint32_t, that outlive the decoder. Lets the thousands of blocks of a stream share one
  // allocation (ProgressiveDecoder) instead of three each.
  SpihtDecoder(uint32_t n, int channels, uint8_t* zeroed);
  // Bytes of decoder state for a block, a multiple of sizeof(uint32_t).
  static size_t storage_bytes(uint32_t n, int channels);

  // Mirrors encode_plane (same planes in the same order). Source: get_bit(int context) and
  // exhausted(). Returns false if the source ran out mid-pass: the state stays a valid coarser
  // reconstruction (every decision read before the end is applied) and no further plane may
  // be decoded (later calls return false). The plane comes from the stream (MAPS), so one
  // outside 0..31 (magnitudes are 32-bit: a shift by it would be undefined) also returns false
  // and ends the block.
  template <class Source>
  bool decode_plane(int plane, Source& in, const SpihtDecoder* reference = nullptr) {
    if (plane < 0 || plane >= 32) failed_ = true;
    if (failed_ || plane >= last_plane_) return false;
    last_plane_ = plane;
    DecoderIo<Source> io{*this, in, plane};
    if (!spiht_detail::PlaneCoder<DecoderIo<Source>>(state_, plane, io, reference ? &reference->state_ : nullptr).run()) {
      failed_ = true;
    }
    return !failed_;
  }

  // Current reconstruction, out[i*C + c]: a significant channel whose magnitude is known to lie
  // in [m, m + 2^k) is put at m + 2^(k-1) (m when k = 0, i.e. exact), sign applied; other
  // channels are 0. So after complete plane p, |coeff - out| <= 2^(p-1) for significant
  // channels and < 2^p for the others; after plane 0 the block is exact.
  void reconstruct(int32_t* out) const;
  // Coefficients (not channels) with at least one significant channel.
  uint32_t significant_count() const;
  uint32_t size() const { return state_.n; }
  int channels() const { return state_.channels; }
  // The lowest plane fully or partly decoded so far (32 before any).
  int last_plane() const { return last_plane_; }

 private:
  template <class Source>
  struct DecoderIo {
    SpihtDecoder& d;
    Source& in;
    int plane;
    bool read(int ctx) { return in.get_bit(ctx) != 0 && !in.exhausted(); }
    uint32_t& mag(uint32_t i, int c) { return d.value_[size_t(i) * d.state_.channels + c]; }
    bool coef_sig(uint32_t, int ctx) { return read(ctx); }
    bool set_sig(uint32_t, bool, int ctx) { return read(ctx); }
    bool channel_bit(uint32_t, int, int ctx) { return read(ctx); }
    bool sign(uint32_t, int, int ctx) { return read(ctx); }
    bool refine_bit(uint32_t, int, int ctx) { return read(ctx); }
    // Same test as the encoder's: known value (midpoint included) below 2^(plane+2).
    bool first_refinement(uint32_t i, int c) { return (uint64_t(mag(i, c)) >> (plane + 2)) == 0; }
    bool stopped() const { return in.exhausted(); }
    // The value is kept as "known bits + half of the remaining interval" so it is its own
    // midpoint reconstruction; the half bit sits at bit (plane - 1).
    void on_significant(uint32_t i, int c, bool) {
      mag(i, c) = (1u << plane) | (plane > 0 ? 1u << (plane - 1) : 0u);
    }
    void on_refine(uint32_t i, int c, bool bit) {
      uint32_t& v = mag(i, c);
      v = (v & ~(1u << plane)) | (bit ? 1u << plane : 0u) | (plane > 0 ? 1u << (plane - 1) : 0u);
    }
  };

  spiht_detail::State state_;
  uint32_t* value_ = nullptr;  // magnitude reconstruction (midpoint encoded), n*C
  std::vector<uint32_t> own_storage_;  // of value_ and the state, unless given memory
  int last_plane_ = 32;
  bool failed_ = false;
};

}  // namespace mocast
