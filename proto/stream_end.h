// The protocol's EndOfStream reasons are the stream policy's ends (codec/stream_policy.h), value
// for value, so every sender and receiver converts them the same way.
#pragma once

#include "codec/stream_policy.h"
#include "proto/mocast.pb.h"

namespace mocast::wire {

static_assert(int(StreamEnd::kNone) == EndOfStream::REASON_UNSPECIFIED &&
              int(StreamEnd::kComplete) == EndOfStream::COMPLETE &&
              int(StreamEnd::kQualityReached) == EndOfStream::QUALITY_REACHED &&
              int(StreamEnd::kBudgetReached) == EndOfStream::BUDGET_REACHED &&
              int(StreamEnd::kStopped) == EndOfStream::STOPPED_BY_CLIENT);

inline EndOfStream::Reason to_wire(StreamEnd end) { return EndOfStream::Reason(int(end)); }
inline StreamEnd from_wire(EndOfStream::Reason reason) {
  return reason >= EndOfStream::COMPLETE && reason <= EndOfStream::STOPPED_BY_CLIENT ? StreamEnd(int(reason))
                                                                                      : StreamEnd::kNone;
}

}  // namespace mocast::wire
