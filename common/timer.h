// The one wall-clock timer of the project (std::chrono::steady_clock, so never moved by clock
// adjustments): stage times of the analysis, encoder and decoder, benchmark figures, session
// deadlines.
#pragma once

#include <chrono>

namespace mocast {

class Stopwatch {
 public:
  Stopwatch() : start_(std::chrono::steady_clock::now()) {}
  // Seconds since construction or the last restart().
  double seconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }
  double milliseconds() const { return 1e3 * seconds(); }
  void restart() { start_ = std::chrono::steady_clock::now(); }

 private:
  std::chrono::steady_clock::time_point start_;
};

// Seconds on the steady clock since an arbitrary fixed origin: for timestamps compared with each
// other (arrival times, rate measurements).
inline double steady_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace mocast
