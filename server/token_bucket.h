// The server-wide bandwidth cap: one TokenBucket (codec/stream_policy.h) shared by every
// session of a server, behind its own lock, on the steady clock.
#pragma once

#include <chrono>
#include <mutex>

#include "codec/stream_policy.h"

namespace mocast::server {

using PaceClock = std::chrono::steady_clock;

// Seconds on the steady clock, the time base of the sessions' buckets.
inline double pace_seconds(PaceClock::time_point t) {
  return std::chrono::duration<double>(t.time_since_epoch()).count();
}

class SharedTokenBucket {
 public:
  void set_rate(double rate_bytes_per_s, double burst_bytes) {
    std::lock_guard lock(mutex_);
    bucket_.set_rate(rate_bytes_per_s, burst_bytes, pace_seconds(PaceClock::now()));
  }
  bool unlimited() const {
    std::lock_guard lock(mutex_);
    return bucket_.unlimited();
  }
  double wait_for(double bytes, PaceClock::time_point now) {
    std::lock_guard lock(mutex_);
    return bucket_.wait_for(bytes, pace_seconds(now));
  }
  void take(double bytes, PaceClock::time_point now) {
    std::lock_guard lock(mutex_);
    bucket_.take(bytes, pace_seconds(now));
  }
  double burst() const {
    std::lock_guard lock(mutex_);
    return bucket_.burst();
  }

 private:
  mutable std::mutex mutex_;
  TokenBucket bucket_;
};

}  // namespace mocast::server
