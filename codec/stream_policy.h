// The stream policy of every sender and receiver of a progressive stream: what goes next, when a
// run of the stream ends (complete, quality reached, byte budget, stopped), and how fast bytes
// may go (a token bucket and its write slice). The TCP server's sessions, the viewer's file
// source and the HTTP range client all decide with these, so a session ends at the same chunk
// for the same reason whichever way its bytes travel.
//
// Pure: no network, no threads, no clock of its own (callers pass the time), so it also
// compiles to WebAssembly. One object is used by one thread at a time.
#pragma once

#include <algorithm>
#include <cstdint>
#include <utility>
#include <vector>

namespace mocast {

// Why a run of the stream ended (the protocol's EndOfStream::Reason, proto/mocast.proto).
enum class StreamEnd : uint8_t { kNone, kComplete, kQualityReached, kBudgetReached, kStopped };
// "complete", "quality_reached", "budget_reached", "stopped_by_client" ("" for kNone).
const char* stream_end_name(StreamEnd end);

// A session's limits; 0 disables each.
struct StreamLimits {
  double target_kg = 0;      // end after the first payload whose KG (percent) is <= this
  uint64_t byte_budget = 0;  // never send a payload that would bring the run's bytes above this
};

// One subscription's run through the payloads 0 (the base packet), 1, 2, ... chunk_count - 1.
// The sender asks next() at every payload boundary; kNone means "send payload next_chunk()",
// after which it calls sent(). A run that ended can be continued (the client's Continue).
class StreamRun {
 public:
  StreamRun() = default;
  // A run from payload `from_chunk` (0, or a resume point <= chunk_count) of a stream with
  // `chunk_count` payloads. The quality rule applies at once: a resumed client may already
  // hold a chunk that meets its target.
  StreamRun(uint32_t chunk_count, StreamLimits limits, uint32_t from_chunk = 0);

  // The KG after each payload (index 0 = the base): what the quality rule reads. A receiver
  // that learns it from the base packet sets it once that arrived; entries missing from it
  // never meet a target.
  void set_kg_after(std::vector<float> kg_after) { kg_after_ = std::move(kg_after); }
  const std::vector<float>& kg_after() const { return kg_after_; }
  // KG after payload c, or -1 when unknown.
  float kg_after(uint32_t c) const { return c < kg_after_.size() ? kg_after_[c] : -1.0f; }

  StreamLimits& limits() { return limits_; }
  const StreamLimits& limits() const { return limits_; }

  // Takes effect at the next boundary, so a receiver only ever holds whole payloads.
  void request_stop() {
    if (active_) stop_requested_ = true;
  }
  void cancel_stop() { stop_requested_ = false; }
  // Continue after the run ended: at least one payload goes before the quality rule applies
  // again (the client asked for more). A no-op while the run is active.
  void continue_run();

  // The decision at a boundary, in this order: stop requested, complete (no payload left),
  // quality reached (the last payload held meets the target), budget (payload next_chunk() of
  // `next_size(next_chunk())` bytes would exceed it). Anything but kNone ends the run.
  // `next_size` is called only when the budget rule needs it.
  template <class SizeOf>
  StreamEnd next(SizeOf&& next_size) {
    if (!active_) return end_;
    StreamEnd end = StreamEnd::kNone;
    if (stop_requested_) {
      end = StreamEnd::kStopped;
    } else if (next_ >= chunk_count_) {
      end = StreamEnd::kComplete;
    } else if (quality_armed_ && limits_.target_kg > 0 && next_ > 0 && kg_after(next_ - 1) >= 0 &&
               kg_after(next_ - 1) <= limits_.target_kg) {
      end = StreamEnd::kQualityReached;
    } else if (limits_.byte_budget > 0 && bytes_sent_ + uint64_t(next_size(next_)) > limits_.byte_budget) {
      end = StreamEnd::kBudgetReached;
    }
    if (end != StreamEnd::kNone) {
      active_ = false;
      stop_requested_ = false;
      end_ = end;
    }
    return end;
  }
  // Payload next_chunk() of `bytes` bytes went out (or arrived) whole.
  void sent(uint64_t bytes) {
    bytes_sent_ += bytes;
    ++chunks_sent_;
    ++next_;
    quality_armed_ = true;
  }

  bool active() const { return active_; }
  StreamEnd end_reason() const { return end_; }  // of the last ended run; kNone while active
  uint32_t next_chunk() const { return next_; }
  uint32_t chunk_count() const { return chunk_count_; }
  uint64_t bytes_sent() const { return bytes_sent_; }    // this subscription's payload bytes
  uint32_t chunks_sent() const { return chunks_sent_; }  // this subscription's payloads

 private:
  uint32_t chunk_count_ = 0;
  StreamLimits limits_;
  std::vector<float> kg_after_;
  uint32_t next_ = 0;
  uint64_t bytes_sent_ = 0;
  uint32_t chunks_sent_ = 0;
  bool active_ = false;
  bool stop_requested_ = false;
  bool quality_armed_ = false;
  StreamEnd end_ = StreamEnd::kNone;
};

// Token bucket for bandwidth caps, in bytes, on the caller's clock (seconds). Tokens may go
// negative (a debt): a sender that took more than the bucket held waits longer next time, so
// the long-run rate is the configured one whatever the slice sizes.
class TokenBucket {
 public:
  // rate_bytes_per_s <= 0 means unlimited. The bucket holds at most `burst_bytes`; it starts full.
  void set_rate(double rate_bytes_per_s, double burst_bytes, double now) {
    refill(now);
    rate_ = rate_bytes_per_s;
    burst_ = std::max(1.0, burst_bytes);
    if (!started_) tokens_ = burst_;
    started_ = true;
    tokens_ = std::min(tokens_, burst_);
  }
  bool unlimited() const { return rate_ <= 0; }
  double rate() const { return rate_; }
  double burst() const { return burst_; }

  // Seconds to wait before `bytes` may be taken (0: now). Takes nothing.
  double wait_for(double bytes, double now) {
    if (unlimited()) return 0;
    refill(now);
    const double need = std::min(bytes, burst_);  // a request above the burst waits for a full bucket
    return tokens_ >= need ? 0.0 : (need - tokens_) / rate_;
  }
  // Takes `bytes` (the balance may go negative).
  void take(double bytes, double now) {
    if (unlimited()) return;
    refill(now);
    tokens_ -= bytes;
  }
  // The balance now (what a link has carried towards the next payload).
  double tokens(double now) {
    refill(now);
    return tokens_;
  }
  // Empties the bucket: a link that opens (or reopens after a pause) has carried nothing yet.
  void drain(double now) { set_tokens(0, now); }
  // Sets the balance, at most the burst: a sender's new run starts with a small allowance
  // rather than what the bucket saved up while idle.
  void set_tokens(double tokens, double now) {
    refill(now);
    tokens_ = std::min(tokens, burst_);
  }

 private:
  void refill(double now) {
    if (started_ && rate_ > 0) {
      const double dt = now - last_;
      if (dt > 0) tokens_ = std::min(burst_, tokens_ + dt * rate_);
    }
    last_ = now;
  }
  double rate_ = 0;
  double burst_ = 1;
  double tokens_ = 0;
  bool started_ = false;
  double last_ = 0;
};

// Pacing granularity of a capped stream: one pacing quantum's worth of data per write (or per
// paced read), within [1 KiB, 64 KiB]. The quantum is 10 ms, so a capped stream arrives smoothly
// (the throttling experiments time individual chunks); a server with many sessions lengthens it
// (server/server.h, ServerShared::pacing_quantum_seconds) to bound its wake-ups.
inline double pacing_slice_bytes(double bytes_per_s, double quantum_s = 0.010) {
  return std::clamp(bytes_per_s * quantum_s, 1024.0, 65536.0);
}

}  // namespace mocast
