#include "codec/stream_policy.h"

namespace mocast {

const char* stream_end_name(StreamEnd end) {
  switch (end) {
    case StreamEnd::kComplete: return "complete";
    case StreamEnd::kQualityReached: return "quality_reached";
    case StreamEnd::kBudgetReached: return "budget_reached";
    case StreamEnd::kStopped: return "stopped_by_client";
    case StreamEnd::kNone: break;
  }
  return "";
}

StreamRun::StreamRun(uint32_t chunk_count, StreamLimits limits, uint32_t from_chunk)
    : chunk_count_(chunk_count), limits_(limits), next_(from_chunk), active_(true), quality_armed_(true) {}

void StreamRun::continue_run() {
  if (active_) {
    stop_requested_ = false;  // a Stop not yet in effect is cancelled
    return;
  }
  active_ = true;
  end_ = StreamEnd::kNone;
  quality_armed_ = false;
}

}  // namespace mocast
