// Where a client's payloads come from: the mocast protocol over TCP (a mocast-server decides
// what to send) or HTTP byte ranges of a static .mocast file (the client decides, with the same
// stream policy, codec/stream_policy.h). Both hand out the same events, so a fetch, the viewer
// and the reconnect-and-resume loop (client/resuming_stream.h) work with either.
//
// One ChunkStream is used by one thread at a time.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "client/stream_client.h"
#include "common/status.h"

namespace mocast::client {

// What a transport cost beyond the payload bytes (the figures of the HTTP comparison).
struct TransportStats {
  uint64_t requests = 0;       // HTTP requests (TCP: Subscribe messages)
  uint64_t header_bytes = 0;   // HTTP request and response headers (TCP: 0, not counted)
  uint64_t body_bytes = 0;     // bytes received in bodies (HTTP: all ranges, probes included)
};

class ChunkStream {
 public:
  virtual ~ChunkStream() = default;
  // Connects when not connected and starts a run of the stream from payload `from_chunk` (0 =
  // the base packet; n > 0 = a resume point: payloads 0..n-1 are held already) with
  // `settings`. kIo: unreachable or dropped (worth a retry); any other code is final.
  virtual Status start(const StreamSettings& settings, uint32_t from_chunk) = 0;
  // The next event within about `timeout`: a whole payload, the end of the run, a non-fatal
  // error, or kNone. kIo Status = the connection dropped (resume with start()); any other
  // code is final (a malformed payload, a server error, a changed file).
  virtual StatusOr<StreamEvent> next_event(std::chrono::milliseconds timeout) = 0;
  // Control of the running stream, as the protocol's Stop / Continue / UpdateSettings.
  virtual Status stop() = 0;
  virtual Status continue_stream() = 0;
  virtual Status update_settings(std::optional<double> target_kg, std::optional<uint64_t> byte_budget,
                                 std::optional<uint64_t> bandwidth_bps) = 0;
  virtual void close() = 0;
  // Thread-safe: a next_event() blocked in a transfer returns soon (kIo), and so does every
  // later one. For an owner shutting down.
  virtual void interrupt() {}
  virtual bool connected() const = 0;
  // When bytes last arrived (a stalled-connection detector).
  virtual std::chrono::steady_clock::time_point last_receive_time() const = 0;
  // "host:port / name" or the URL, for messages.
  virtual std::string where() const = 0;
  virtual TransportStats stats() const = 0;
};

// The mocast protocol (client/stream_client.h) to a mocast-server.
class TcpChunkStream : public ChunkStream {
 public:
  TcpChunkStream(std::string host, uint16_t port, std::string name,
                 std::chrono::milliseconds connect_timeout = std::chrono::seconds(5));
  Status start(const StreamSettings& settings, uint32_t from_chunk) override;
  StatusOr<StreamEvent> next_event(std::chrono::milliseconds timeout) override;
  Status stop() override { return client_.stop(); }
  Status continue_stream() override { return client_.continue_stream(); }
  Status update_settings(std::optional<double> target_kg, std::optional<uint64_t> byte_budget,
                         std::optional<uint64_t> bandwidth_bps) override {
    return client_.update_settings(target_kg, byte_budget, bandwidth_bps);
  }
  void close() override { client_.close(); }
  bool connected() const override { return client_.connected(); }
  std::chrono::steady_clock::time_point last_receive_time() const override { return client_.last_receive_time(); }
  std::string where() const override;
  TransportStats stats() const override { return stats_; }

  // Connects (handshake) without subscribing; start() then uses this connection.
  Status connect() { return client_.connect(host_, port_, connect_timeout_); }
  // The protocol client (the catalog, before start()).
  StreamClient& client() { return client_; }

 private:
  std::string host_;
  uint16_t port_;
  std::string name_;
  std::chrono::milliseconds connect_timeout_;
  StreamClient client_;
  TransportStats stats_;
  uint64_t counted_ = 0;  // payload bytes of the current connection already in stats_
};

}  // namespace mocast::client
