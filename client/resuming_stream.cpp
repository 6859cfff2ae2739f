#include "client/resuming_stream.h"

#include <algorithm>
#include <thread>

namespace mocast::client {

using Clock = std::chrono::steady_clock;

std::chrono::milliseconds reconnect_delay(int attempt) {
  return std::chrono::milliseconds(std::min(2000, 100 << std::clamp(attempt - 1, 0, 5)));
}

ResumingStream::ResumingStream(std::unique_ptr<ChunkStream> stream, ResumeOptions options)
    : stream_(std::move(stream)), options_(options) {}

Status ResumingStream::start(const StreamSettings& settings) {
  settings_ = settings;
  delivered_ = 0;
  run_bytes_ = 0;
  run_ended_ = false;
  pending_.reset();
  attempts_left_ = options_.max_reconnects;
  const bool retry = started_once_ || options_.retry_first_connect;
  if (started_once_) stream_->close();  // a fresh stream: nothing of the old run may arrive
  started_once_ = true;
  if (!retry) attempts_left_ = 0;
  MOCAST_RETURN_IF_ERROR(resume(&pending_, false));
  attempts_left_ = options_.max_reconnects;  // the drops of this run get their own attempts
  return {};
}

Status ResumingStream::resume(std::optional<StreamEvent>* synthetic, bool after_drop) {
  StreamSettings settings = settings_;
  if (settings.byte_budget > 0) {
    if (run_bytes_ >= settings.byte_budget) {
      // Nothing more fits; a budget of 0 would mean "no budget" to the other side.
      StreamEvent end;
      end.kind = StreamEvent::Kind::kEnd;
      end.end.set_reason(wire::EndOfStream::BUDGET_REACHED);
      end.end.set_next_chunk(delivered_);
      *synthetic = std::move(end);
      run_ended_ = true;
      return {};
    }
    settings.byte_budget -= run_bytes_;  // the other side counts this subscription only
  }
  for (bool wait = after_drop;; wait = true) {
    if (wait) {
      if (attempts_left_ <= 0) {
        if (!connected_once_) return make_error(ErrorCode::kIo, "cannot reach " + stream_->where() + ": " + last_error_.message());
        return make_error(ErrorCode::kIo, "connection to " + stream_->where() + " lost: " + last_error_.message() +
                                              " (after " + std::to_string(reconnects_) + " reconnects)");
      }
      --attempts_left_;
      std::this_thread::sleep_for(reconnect_delay(options_.max_reconnects - attempts_left_));
    }
    if (after_drop) stream_->close();
    const Status s = stream_->start(settings, delivered_);
    if (s.ok()) {
      if (after_drop) ++reconnects_;
      connected_once_ = true;
      connection_ = reconnects_;
      return {};
    }
    if (s.code() != ErrorCode::kIo) return s;
    last_error_ = s;
  }
}

StatusOr<StreamEvent> ResumingStream::next_event(std::chrono::milliseconds timeout) {
  if (pending_) {
    StreamEvent e = std::move(*pending_);
    pending_.reset();
    return e;
  }
  if (!stream_->connected() && run_ended_) {
    std::this_thread::sleep_for(std::min(timeout, std::chrono::milliseconds(20)));
    return StreamEvent{};
  }
  StatusOr<StreamEvent> next = stream_->connected()
                                   ? stream_->next_event(timeout)
                                   : StatusOr<StreamEvent>(make_error(ErrorCode::kIo, "not connected"));
  if (next.ok() && next->kind == StreamEvent::Kind::kNone && !run_ended_ &&
      Clock::now() - stream_->last_receive_time() > options_.stall_timeout) {
    stream_->close();
    next = make_error(ErrorCode::kIo, "no data from " + stream_->where() + " for the stall timeout");
  }
  if (!next.ok()) {
    if (next.status().code() != ErrorCode::kIo) return next.status();
    last_error_ = next.status();
    stream_->close();
    if (run_ended_) return StreamEvent{};  // resumed by continue_stream()
    std::optional<StreamEvent> synthetic;
    MOCAST_RETURN_IF_ERROR(resume(&synthetic, true));
    if (synthetic) return std::move(*synthetic);
    return StreamEvent{};
  }
  StreamEvent& e = *next;
  switch (e.kind) {
    case StreamEvent::Kind::kBase:
    case StreamEvent::Kind::kChunk:
      delivered_ = e.chunk_index + 1;
      run_bytes_ += e.payload.size();
      break;
    case StreamEvent::Kind::kEnd: run_ended_ = true; break;
    default: break;
  }
  return next;
}

Status ResumingStream::stop() { return stream_->connected() ? stream_->stop() : Status(); }

Status ResumingStream::continue_stream() {
  if (!run_ended_) return stream_->connected() ? stream_->continue_stream() : Status();
  run_ended_ = false;
  if (stream_->connected()) {
    const Status s = stream_->continue_stream();
    if (s.ok() || s.code() != ErrorCode::kIo) return s;
  }
  // An idle server may have closed a stopped session: reconnect where we were.
  attempts_left_ = options_.max_reconnects;
  return resume(&pending_, true);
}

Status ResumingStream::update_settings(std::optional<double> target_kg, std::optional<uint64_t> bandwidth_bps) {
  if (target_kg) settings_.target_kg = *target_kg;
  if (bandwidth_bps) settings_.bandwidth_bps = *bandwidth_bps;
  return stream_->connected() ? stream_->update_settings(target_kg, std::nullopt, bandwidth_bps) : Status();
}

}  // namespace mocast::client
