// Blocking client of the mocast protocol (client/protocol.h), without decoding and without GL:
// connects, shakes hands, lists the catalog, subscribes, sends Stop / Continue /
// UpdateSettings, and hands out whole payloads (the base packet, each chunk) as events once
// all their parts are in. client/async_session.h is the same protocol for many sessions on
// one Boost.Asio io_context.
//
// Poll-driven and single-threaded so that a program owning its loop (the viewer: drain the
// network, decode, draw) calls next_event() with a zero or small timeout each frame, and a
// headless client blocks in it. One StreamClient is used by one thread at a time.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "client/protocol.h"
#include "common/status.h"
#include "proto/mocast.pb.h"

namespace mocast::client {

using namespace std::chrono_literals;

// "host:port" -> (host, port); kUsage when it does not parse. "[::1]:5000" is accepted.
StatusOr<std::pair<std::string, uint16_t>> parse_host_port(const std::string& text);

class StreamClient {
 public:
  StreamClient();
  ~StreamClient();
  StreamClient(const StreamClient&) = delete;
  StreamClient& operator=(const StreamClient&) = delete;

  // Connects and shakes hands (Hello / Welcome). Errors: kIo (unreachable, timeout, closed),
  // kVersion (the server refused our protocol version), kParse (not a mocast server).
  Status connect(const std::string& host, uint16_t port, std::chrono::milliseconds timeout = 5s);
  bool connected() const;
  // Drops the connection (no goodbye: the server treats it as a disconnect).
  void close();

  // Requests and waits for the catalog. Stream events arriving meanwhile are an error
  // (call it before subscribing).
  StatusOr<std::vector<wire::CatalogEntry>> list_catalog(std::chrono::milliseconds timeout = 5s);

  // Sends Subscribe; events follow through next_event().
  Status subscribe(const std::string& name, const StreamSettings& settings, uint32_t resume_from_chunk = 0);
  Status stop();
  Status continue_stream();
  // Unset optionals keep their value on the server.
  Status update_settings(std::optional<double> target_kg, std::optional<uint64_t> byte_budget,
                         std::optional<uint64_t> bandwidth_bps);
  // Sends any message (tests use it for protocol abuse).
  Status send(const wire::ClientMessage& message, std::chrono::milliseconds timeout = 5s);

  // Waits at most `timeout` for the next complete event. A dropped connection, a malformed or
  // oversized frame or a fatal server Error is a Status (kIo for the network, kParse for bad
  // frames, the mapped code for server errors) and the client is closed afterwards.
  StatusOr<StreamEvent> next_event(std::chrono::milliseconds timeout);

  // Payload bytes of complete payloads handed out since connect().
  uint64_t payload_bytes() const;
  // When bytes last arrived (connect time before any): a stalled connection detector.
  std::chrono::steady_clock::time_point last_receive_time() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mocast::client
