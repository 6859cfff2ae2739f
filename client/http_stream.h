// A progressive stream read from a static .mocast file on any HTTP server or CDN by byte ranges
// (libcurl, HTTP/1.1 keep-alive; https:// too). The client makes the decisions a mocast-server
// makes (codec/stream_policy.h) and hands out the same events as the TCP protocol:
// - one range request for the header and index (the first 4 KiB, enough for 169 sections; a
//   second one only for a longer index), then the rest of the base packet as one range;
// - each refinement chunk as one range; with frame skipping (k1/k2) its header first, then
//   only the ranges of the lanes the session receives, rebuilt into exactly the bytes a
//   server's ChunkFilter sends (codec/chunk_filter.h, sent_chunk);
// - stops at the quality target, before the byte budget would be exceeded, on stop, or at the
//   end; --bandwidth paces the reading on the client (codec/stream_policy.h TokenBucket).
// The KG it reports and stops at is the file's recorded one (RDTB). With frame skipping a
// server adds the energy of the skipped blocks, which takes the whole file; a range client
// does not fetch those lanes, so it reports the recorded value, a lower bound.
//
// Errors (all final, not retried): HTTP 404 and other 4xx (kInvalid), a server that ignores
// Range and answers 200 with the whole file (kUnsupported: refused, the transfer is cut at the
// status line), a file that is not a mocast stream (the codec's kParse / kVersion / kCorrupt),
// a file shorter than its index or a response shorter than its range (kTruncated), a file that
// changed between requests (ETag, Last-Modified or size; kCorrupt). Network errors and 5xx are
// kIo: the resume loop (client/resuming_stream.h) reconnects and goes on.
#pragma once

#include <chrono>
#include <memory>
#include <string>

#include "client/chunk_stream.h"

namespace mocast::client {

// Does `text` name an http:// or https:// URL?
bool is_http_url(const std::string& text);
// The name a URL's file gives a sequence: "pcow" for http://h/a/pcow.mocast.
std::string url_sequence_name(const std::string& url);

class HttpChunkStream : public ChunkStream {
 public:
  explicit HttpChunkStream(std::string url, std::chrono::milliseconds connect_timeout = std::chrono::seconds(5),
                           std::chrono::milliseconds stall_timeout = std::chrono::seconds(15));
  ~HttpChunkStream() override;

  Status start(const StreamSettings& settings, uint32_t from_chunk) override;
  StatusOr<StreamEvent> next_event(std::chrono::milliseconds timeout) override;
  Status stop() override;
  Status continue_stream() override;
  Status update_settings(std::optional<double> target_kg, std::optional<uint64_t> byte_budget,
                         std::optional<uint64_t> bandwidth_bps) override;
  void close() override;
  void interrupt() override;
  bool connected() const override;
  std::chrono::steady_clock::time_point last_receive_time() const override;
  std::string where() const override;
  TransportStats stats() const override;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mocast::client
