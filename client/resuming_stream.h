// The one reconnect-and-resume loop of every client (mocast-fetch, the viewer's network source,
// over TCP or HTTP): a ChunkStream whose dropped connections are resumed from the last whole
// payload, with a growing back-off and a bounded number of attempts, and whose byte budget
// keeps counting across connections.
//
// One ResumingStream is used by one thread at a time.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "client/chunk_stream.h"
#include "common/status.h"

namespace mocast::client {

struct ResumeOptions {
  int max_reconnects = 5;                                  // attempts after drops, per start()
  std::chrono::milliseconds stall_timeout = std::chrono::seconds(15);  // no byte this long = dropped
  bool retry_first_connect = true;  // the first start() also retries an unreachable server
};

// Back-off before reconnect attempt n >= 1: 100 ms, doubling, at most 2 s (a restarting server
// needs a moment).
std::chrono::milliseconds reconnect_delay(int attempt);

class ResumingStream {
 public:
  ResumingStream(std::unique_ptr<ChunkStream> stream, ResumeOptions options = {});

  // Starts a new run from the base packet (a fresh stream: restart, new frame skipping) with
  // `settings`. Errors: the stream's (kIo once the attempts are spent).
  Status start(const StreamSettings& settings);
  // The next event. A drop while the run is going is resumed here from the last whole payload
  // (payloads already handed out never come again); a drop after the run ended is resumed by
  // continue_stream(). kIo when the attempts are spent; other errors are final.
  StatusOr<StreamEvent> next_event(std::chrono::milliseconds timeout);
  Status stop();
  // Continues an ended run (reconnecting where we were if the connection went meanwhile).
  Status continue_stream();
  // Unset values are kept; they also hold for later reconnects.
  Status update_settings(std::optional<double> target_kg, std::optional<uint64_t> bandwidth_bps);
  void close() { stream_->close(); }

  // Payloads of this stream handed out (the resume point).
  uint32_t delivered() const { return delivered_; }
  uint32_t reconnects() const { return reconnects_; }  // over the stream's life
  uint32_t connection() const { return connection_; }  // reconnects before the current connection
  uint64_t payload_bytes() const { return run_bytes_; }  // since start()
  bool run_ended() const { return run_ended_; }
  const ChunkStream& stream() const { return *stream_; }
  std::string where() const { return stream_->where(); }

 private:
  // Connects and starts from delivered_, retrying kIo with back-off until the attempts are
  // spent. May produce an end event at once (the budget is spent already).
  Status resume(std::optional<StreamEvent>* synthetic, bool after_drop);

  std::unique_ptr<ChunkStream> stream_;
  ResumeOptions options_;
  StreamSettings settings_;
  uint32_t delivered_ = 0;
  uint64_t run_bytes_ = 0;
  uint32_t reconnects_ = 0;
  uint32_t connection_ = 0;
  int attempts_left_ = 0;
  bool started_once_ = false;
  bool connected_once_ = false;
  bool run_ended_ = false;
  std::optional<StreamEvent> pending_;  // an event made here (end of budget) for next_event()
  Status last_error_;
};

}  // namespace mocast::client
