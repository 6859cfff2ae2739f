// A whole progressive fetch: connect, subscribe, decode every payload as it arrives, and on a
// dropped connection reconnect and resume from the last complete chunk (client/resuming_stream.h).
// From a mocast-server (host, port, name) or a static file by HTTP range requests (url).
// Used by mocast-fetch, the experiments and the tests.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "client/chunk_stream.h"
#include "client/stream_client.h"
#include "codec/decoder.h"
#include "common/status.h"

namespace mocast::client {

// One payload that arrived and was decoded.
struct ChunkArrival {
  uint32_t index = 0;          // 0 = the base packet
  double arrival_ms = 0;       // since the first Subscribe
  double decoded_ms = 0;       // since the first Subscribe, once decoded and reconstructed
                               // (bases rebuilt, every frame ready to draw)
  uint64_t bytes = 0;          // payload bytes received so far, over all connections
  float kg_reported = 0;       // the server's recorded KG error after it (percent)
  float significant_fraction = 0;
  uint32_t connection = 0;     // 0 for the first connection, n after n reconnects
};

struct FetchOptions {
  std::string host = "127.0.0.1";
  uint16_t port = 0;
  std::string name;
  std::string url;  // non-empty: http(s)://... of a .mocast file instead of host/port/name
  StreamSettings settings;
  int max_reconnects = 5;                      // reconnect attempts after a drop, in total
  std::chrono::milliseconds connect_timeout = 5s;
  std::chrono::milliseconds stall_timeout = 15s;  // no byte for this long = a dead connection
  int decoder_threads = 0;
  // Called after each payload is decoded (the decoder holds it). May be empty.
  std::function<void(const ChunkArrival&, ProgressiveDecoder&)> on_payload;
};

struct FetchResult {
  ProgressiveDecoder decoder;     // open unless nothing arrived (the budget was below the base)
  std::vector<ChunkArrival> arrivals;
  wire::EndOfStream::Reason reason = wire::EndOfStream::REASON_UNSPECIFIED;
  uint64_t bytes = 0;             // payload bytes over all connections
  uint32_t reconnects = 0;
  double total_ms = 0;
  TransportStats transport;       // requests and header bytes (HTTP)
};

// Errors: kIo when the server cannot be reached (after the retries) or drops for good;
// kInvalid for an unknown name or refused settings (the server's message) or an HTTP 4xx;
// kVersion on a protocol mismatch; the HTTP stream's errors (client/http_stream.h); a decoder
// error (kCorrupt, ...) when a payload does not decode.
StatusOr<FetchResult> fetch(const FetchOptions& options);

}  // namespace mocast::client
