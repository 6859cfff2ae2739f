// One client connection of the server: the protocol state machine, the stream of one
// subscription, the write queue and the deadlines.
//
// Every handler runs on the session's strand, so the state needs no lock. Invariants: at most
// one async_write in flight; stream parts are produced only while the queue is below
// ServerOptions::stream_queue_bytes; any error closes this session only.
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <deque>
#include <memory>
#include <string>
#include <vector>

#include <utility>  // before Asio: Boost 1.74 awaitable.hpp uses std::exchange without it under C++20
#include <boost/asio.hpp>

#include "proto/mocast.pb.h"
#include "server/server.h"
#include "codec/stream_policy.h"
#include "server/token_bucket.h"

namespace mocast::server {

class Session : public std::enable_shared_from_this<Session> {
 public:
  using Clock = std::chrono::steady_clock;

  Session(boost::asio::ip::tcp::socket socket, ServerShared& shared, uint64_t id);
  // Starts reading and the watchdog (posted to the session strand).
  void start();
  // Thread-safe: ends the session with Error{SHUTTING_DOWN}.
  void shutdown();
  // Thread-safe: refuses the session (too many) with Error{OVERLOADED}.
  void refuse(const std::string& message);
  // Counts the session against its address's limit (ServerOptions::max_sessions_per_address);
  // false when the address is at it. Before start(), from the accepting thread.
  bool admit_address();

 private:
  // Reading.
  void read_header();
  void read_body(uint32_t length);
  bool reserve_body(size_t bytes);  // grows body_ to `bytes`, within the server-wide cap
  void release_body();
  void classify();  // slow or fast (ServerOptions::reserved_sessions); may close the session
  bool bandwidth_allowed(uint64_t bps);  // >= min_bandwidth_bps or 0; an Error otherwise
  void check_delivered_rate(Clock::time_point now);
  bool client_reading(Clock::time_point now);  // false: nothing acknowledged for write_timeout
  void on_message(const wire::ClientMessage& message);
  void on_hello(const wire::Hello& hello);
  void on_subscribe(const wire::Subscribe& subscribe);
  void on_stop();
  void on_continue();
  void on_update(const wire::UpdateSettings& update);

  // Writing.
  void enqueue(const wire::ServerMessage& message);
  void enqueue_frame(std::string frame);
  void write_next();
  void set_bandwidth(uint64_t bps);
  void start_pacing();          // a run starts: the bucket holds its small start allowance
  size_t slice_bytes() const;   // bytes per paced write now; 0 when not paced

  // Streaming.
  void pump();
  bool start_next_payload();  // false when the run ended instead
  void end_run(StreamEnd reason);

  // Ending.
  void send_error(wire::Error::Code code, const std::string& message);  // not fatal
  void fail(wire::Error::Code code, const std::string& message);        // Error, flush, close
  void close(const std::string& reason);
  void arm_watchdog();
  void on_watchdog();

  void log(const std::string& event) const;

  boost::asio::ip::tcp::socket socket_;
  boost::asio::steady_timer watchdog_;
  boost::asio::steady_timer pace_timer_;
  ServerShared& shared_;
  const uint64_t id_;
  std::string peer_;
  Clock::time_point connected_at_;
  Clock::time_point last_activity_;

  // Reading state. A frame (header and body) must arrive within frame_timeout of its first
  // byte; body_ grows with the bytes received (accounted in ServerShared::read_buffer_bytes).
  std::array<uint8_t, 4> header_{};
  size_t header_have_ = 0;
  std::vector<uint8_t> body_;
  size_t body_have_ = 0;
  size_t body_accounted_ = 0;
  bool reading_frame_ = false;
  Clock::time_point frame_started_;
  bool hello_done_ = false;

  // Abuse limits (ServerOptions): the address counted, the slow slot held, the delivered-rate
  // window of the running stream.
  std::string address_;
  bool address_counted_ = false;
  bool slow_ = false;
  Clock::time_point no_run_since_;
  Clock::time_point window_start_;
  uint64_t window_bytes_ = 0;
  uint64_t acked_ = 0, unread_ = 0;  // of bytes_written_, as the socket's send queue tells
  Clock::time_point acked_progress_;

  // Write queue.
  std::deque<std::string> queue_;
  size_t front_offset_ = 0;
  size_t queued_bytes_ = 0;
  bool writing_ = false;
  size_t writing_bytes_ = 0;
  bool pacing_ = false;
  Clock::time_point write_started_;
  TokenBucket bucket_;
  bool paced_ = false;        // a session cap or a server cap applies
  bool first_write_ = false;  // the run's first paced write has not gone yet
  uint64_t bytes_written_ = 0;

  // Ending state.
  bool closing_ = false;  // a fatal error is being flushed: no more reads or stream
  Clock::time_point closing_since_;
  std::string closing_reason_;  // for the close log line
  bool closed_ = false;

  // Subscription and current run: what goes next and when the run ends is the shared
  // stream policy's (codec/stream_policy.h), fed the KG table of the session's frame skipping.
  const CatalogItem* item_ = nullptr;
  FrameSkip skip_;
  std::shared_ptr<const std::vector<float>> kg_after_;  // per chunk, for skip_ (CatalogItem::kg_table)
  uint64_t bandwidth_bps_ = 0;
  StreamRun run_;
  Clock::time_point run_started_;
  // The payload being sent: parts [0, part_count_), next part_.
  const uint8_t* payload_data_ = nullptr;
  size_t payload_size_ = 0;
  std::shared_ptr<const std::vector<uint8_t>> payload_hold_;
  uint32_t part_ = 0, part_count_ = 0;
  bool payload_active_ = false;
};

}  // namespace mocast::server
