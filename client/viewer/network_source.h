// NetworkSource: a StreamSource over the mocast protocol (client/stream_client.h).
//
// The StreamClient runs on a thread of its own, so connecting again, waiting on the socket and
// reassembling payload parts never touch the render loop; poll() only drains a queue. A
// dropped connection is resumed from the last complete chunk (like client/fetch.h), a few
// times, before the source gives up with a fatal error.
#pragma once

#include <atomic>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "client/stream_client.h"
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
  ~NetworkSource() override;  // closes the connection and joins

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
  void run();
  void push(SourceEvent event, uint32_t epoch);
  // Reconnects and subscribes from chunk `resume` (0: from the base). Runs on the thread.
  Status reconnect(uint32_t resume);

  std::string host_, name_;
  uint16_t port_ = 0;
  client::StreamSettings settings_;  // the thread's copy; changed by commands
  std::chrono::milliseconds timeout_{5000};

  std::unique_ptr<client::StreamClient> client_;
  mutable std::mutex mutex_;
  // Events tagged with the restart epoch they belong to: poll() drops those of an old stream
  // that the thread queued before it saw the restart.
  std::deque<std::pair<uint32_t, SourceEvent>> events_;
  uint32_t epoch_ = 0;  // guarded by mutex_
  std::deque<Command> commands_;
  std::atomic<bool> quit_{false};
  std::atomic<uint64_t> bytes_before_{0};  // payload bytes of earlier connections
  std::atomic<uint64_t> bytes_now_{0};     // of the current connection
  std::atomic<bool> resubscribing_{false};
  std::thread thread_;
};

}  // namespace mocast::viewer
