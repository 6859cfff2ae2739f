// Token bucket for bandwidth caps, in bytes. Tokens may go negative (a debt): a sender that took
// more than the bucket held waits longer next time, so the long-run rate is the configured one
// whatever the slice sizes.
#pragma once

#include <algorithm>
#include <chrono>
#include <mutex>

namespace mocast::server {

class TokenBucket {
 public:
  using Clock = std::chrono::steady_clock;

  // rate_bytes_per_s <= 0 means unlimited. The bucket holds at most `burst_bytes`; it starts full.
  void set_rate(double rate_bytes_per_s, double burst_bytes, Clock::time_point now = Clock::now()) {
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
  double wait_for(double bytes, Clock::time_point now) {
    if (unlimited()) return 0;
    refill(now);
    const double need = std::min(bytes, burst_);  // a request above the burst waits for a full bucket
    return tokens_ >= need ? 0.0 : (need - tokens_) / rate_;
  }
  // Takes `bytes` (the balance may go negative).
  void take(double bytes, Clock::time_point now) {
    if (unlimited()) return;
    refill(now);
    tokens_ -= bytes;
  }

 private:
  void refill(Clock::time_point now) {
    if (started_ && rate_ > 0) {
      const double dt = std::chrono::duration<double>(now - last_).count();
      if (dt > 0) tokens_ = std::min(burst_, tokens_ + dt * rate_);
    }
    last_ = now;
  }
  double rate_ = 0;
  double burst_ = 1;
  double tokens_ = 0;
  bool started_ = false;
  Clock::time_point last_{};
};

// A bucket shared by every session of a server (its own lock).
class SharedTokenBucket {
 public:
  void set_rate(double rate_bytes_per_s, double burst_bytes) {
    std::lock_guard lock(mutex_);
    bucket_.set_rate(rate_bytes_per_s, burst_bytes);
  }
  bool unlimited() const { return unlimited_cached(); }
  double wait_for(double bytes, TokenBucket::Clock::time_point now) {
    std::lock_guard lock(mutex_);
    return bucket_.wait_for(bytes, now);
  }
  void take(double bytes, TokenBucket::Clock::time_point now) {
    std::lock_guard lock(mutex_);
    bucket_.take(bytes, now);
  }
  double burst() const {
    std::lock_guard lock(mutex_);
    return bucket_.burst();
  }

 private:
  bool unlimited_cached() const {
    std::lock_guard lock(mutex_);
    return bucket_.unlimited();
  }
  mutable std::mutex mutex_;
  TokenBucket bucket_;
};

}  // namespace mocast::server
