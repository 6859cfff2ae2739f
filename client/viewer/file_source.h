// FileSource: plays an encoded .mocast file as if it arrived over a link of a given bandwidth.
//
// It cuts the file exactly as the server does (the base packet [0, base_end), then every CHNK
// section as one payload), delivers a payload once the simulated link has carried all its
// bytes, and stops where the server would: at the quality target, on "stop here", or at the
// end. With frame skipping it sends the payloads a server would send (codec/chunk_filter.h),
// built once in the background (it reads and CRC-checks every chunk).
#pragma once

#include <functional>
#include <future>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "client/viewer/source.h"
#include "codec/chunk_filter.h"
#include "codec/container.h"
#include "codec/stream_header.h"
#include "codec/stream_policy.h"
#include "common/status.h"

namespace mocast::viewer {

class FileSource : public StreamSource {
 public:
  // Seconds on a monotonic clock; injectable so tests control time.
  using Clock = std::function<double()>;

  // Checks the container index, META and RDTB of `file` (untrusted bytes: errors are kParse,
  // kCorrupt, ... from the codec) without decoding it. `label` names the file in messages.
  // bandwidth 0 delivers one payload per poll (as fast as the viewer asks). `clock` defaults
  // to steady_clock.
  static StatusOr<std::unique_ptr<FileSource>> open(std::vector<uint8_t> file, std::string label,
                                                    const SourceSettings& settings, Clock clock = {});
  ~FileSource() override;

  std::vector<SourceEvent> poll() override;
  uint64_t bytes_received() const override;
  void stop() override;
  void resume() override;
  void update_settings(std::optional<double> target_kg, std::optional<uint64_t> bandwidth_bps) override;
  void restart(uint32_t k1, uint32_t k2) override;
  std::string description() const override;

  const StreamHeader& header() const { return header_; }
  const std::vector<RdEntry>& rd_table() const { return rd_; }

 private:
  FileSource() = default;
  // Size of payload `i` as sent (0 = base), filtered when frame skipping is active.
  uint64_t payload_size(uint32_t i) const;
  std::vector<uint8_t> payload(uint32_t i) const;
  // Sets the link's rate (and drains it when `drain`: a link that opens has carried nothing).
  void set_link(bool drain);
  void end_run(StreamEnd end);
  bool filter_needed() const { return settings_.k1 > 1 || settings_.k2 > 1; }
  // The filter and the KG table are ready for the current k1/k2.
  bool skipping_ready() const {
    return skipping_ && skipping_->skip.k1 == settings_.k1 && skipping_->skip.k2 == settings_.k2;
  }
  void start_skipping_job();
  // Payloads present in the file: all chunks, or those starting before a cut-short end.
  uint32_t payload_count() const;

  std::vector<uint8_t> file_;
  std::string label_;
  ContainerIndex index_;
  StreamHeader header_;
  std::vector<RdEntry> rd_;
  SourceSettings settings_;
  Clock clock_;

  // What goes next and when a run ends: the shared stream policy, as a server's session
  // decides it; the link is a token bucket at the session's bandwidth that a payload must
  // have carried whole before it is delivered.
  StreamRun run_;
  bool committed_ = false;    // run_.next_chunk() was decided on and is on the link
  bool end_pending_ = false;  // a kEnd to report at the next poll
  std::string end_message_;
  mutable TokenBucket link_;
  bool polled_ = false;
  uint64_t delivered_bytes_ = 0;  // whole payloads handed out, over all restarts

  // Frame skipping: the filter, the KG a session with these k1/k2 has after each chunk
  // (frame_skip_kg_table), and the future that prepares them.
  struct SkipPreparation {
    FrameSkip skip;
    ChunkFilter filter;
    std::vector<float> kg_after;
  };
  std::shared_ptr<const SkipPreparation> skipping_;
  std::future<StatusOr<SkipPreparation>> skipping_job_;
  std::optional<Status> filter_error_;
};

}  // namespace mocast::viewer
