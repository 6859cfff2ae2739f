// NetworkSource: a StreamSource over the network: the mocast protocol to a mocast-server, or
// HTTP range requests to a static .mocast file (client/chunk_stream.h).
//
// The transport runs on a thread of its own, so connecting again, waiting on the socket and
// assembling payloads never touch the render loop; poll() only drains a queue. A dropped
// connection is resumed from the last complete chunk by the clients' one reconnect-and-resume
// loop (client/resuming_stream.h), a few times, before the source gives up with a fatal error.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "client/resuming_stream.h"
#include "client/viewer/source.h"
#include "common/status.h"

namespace mocast::viewer {

class NetworkSource : public StreamSource {
 public:
  // Connects to host:port, checks that `name` is in the server's catalog and subscribes.
  // Errors, before any thread starts: kIo when the server is unreachable, kInvalid for a name
  // the catalog does not have (the message lists what it has), kVersion / kParse for a server
  // that does not speak our protocol.
  static StatusOr<std::unique_ptr<NetworkSource>> connect(const std::string& host, uint16_t port,
                                                          const std::string& name, const SourceSettings& settings,
                                                          std::chrono::milliseconds timeout = std::chrono::seconds(5));
  // Reads the header and index of the .mocast file at `url` (http:// or https://). Errors,
  // before any thread starts: those of client/http_stream.h (404, not a mocast stream, a
  // server that ignores Range, unreachable).
  static StatusOr<std::unique_ptr<NetworkSource>> open_url(const std::string& url, const SourceSettings& settings,
                                                           std::chrono::milliseconds timeout = std::chrono::seconds(5));
  ~NetworkSource() override;  // interrupts the transport and joins

  std::vector<SourceEvent> poll() override;
  uint64_t bytes_received() const override;
  void stop() override;
  void resume() override;
  void update_settings(std::optional<double> target_kg, std::optional<uint64_t> bandwidth_bps) override;
  void restart(uint32_t k1, uint32_t k2) override;
  std::string description() const override;

 private:
  struct Command {
    enum class Kind { kStop, kContinue, kSettings, kRestart } kind;
    std::optional<double> target_kg;
    std::optional<uint64_t> bandwidth_bps;
    uint32_t k1 = 1, k2 = 1;
    uint32_t epoch = 0;  // kRestart: the epoch the new stream's events carry
  };
  NetworkSource() = default;
  // Starts the stream (errors before the thread) and the thread.
  static StatusOr<std::unique_ptr<NetworkSource>> begin(std::unique_ptr<client::ChunkStream> transport,
                                                        std::string label, const SourceSettings& settings);
  void run();
  void push(SourceEvent event, uint32_t epoch);

  std::string label_;
  client::StreamSettings settings_;  // the thread's copy; changed by commands
  std::unique_ptr<client::ResumingStream> stream_;
  client::ChunkStream* transport_ = nullptr;  // owned by stream_; interrupt() only
  mutable std::mutex mutex_;
  // Events tagged with the restart epoch they belong to: poll() drops those of an old stream
  // that the thread queued before it saw the restart.
  std::deque<std::pair<uint32_t, SourceEvent>> events_;
  uint32_t epoch_ = 0;  // guarded by mutex_
  std::deque<Command> commands_;
  std::atomic<bool> quit_{false};
  std::atomic<uint64_t> bytes_before_{0};  // payload bytes of earlier streams (restarts)
  std::atomic<uint64_t> bytes_now_{0};     // of the current one
  std::atomic<bool> resubscribing_{false};
  std::thread thread_;
};

}  // namespace mocast::viewer
