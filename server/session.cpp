#include "server/session.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include <sys/ioctl.h>

#include "proto/framing.h"
#include "proto/stream_end.h"

namespace mocast::server {

namespace asio = boost::asio;
using boost::system::error_code;

namespace {

// A capped session's bucket saves up to half a second of its rate, so a pacing timer that
// fires late (a loaded machine) is caught up on rather than lost; a run starts with 10 ms
// worth, written at once, so the first bytes never wait a whole quantum and a short session is
// not served above its cap.
constexpr double kBurstSeconds = 0.5;
constexpr double kStartSeconds = 0.010;

double seconds(Session::Clock::duration d) { return std::chrono::duration<double>(d).count(); }

}  // namespace

Session::Session(asio::ip::tcp::socket socket, ServerShared& shared, uint64_t id)
    : socket_(std::move(socket)),
      watchdog_(socket_.get_executor()),
      pace_timer_(socket_.get_executor()),
      shared_(shared),
      id_(id) {
  error_code ec;
  const auto remote = socket_.remote_endpoint(ec);
  address_ = ec ? std::string("?") : remote.address().to_string();
  peer_ = ec ? std::string("?") : address_ + ":" + std::to_string(remote.port());
  connected_at_ = last_activity_ = no_run_since_ = acked_progress_ = Clock::now();
  socket_.set_option(asio::ip::tcp::no_delay(true), ec);
  if (shared_.options.socket_send_buffer > 0) {
    socket_.set_option(asio::socket_base::send_buffer_size(shared_.options.socket_send_buffer), ec);
  }
}

void Session::log(const std::string& event) const {
  shared_.log("session " + std::to_string(id_) + " " + peer_ + " " + event);
}

void Session::start() {
  asio::post(socket_.get_executor(), [self = shared_from_this()] {
    self->log("connect");
    self->arm_watchdog();
    self->read_header();
  });
}

void Session::shutdown() {
  asio::post(socket_.get_executor(), [self = shared_from_this()] {
    if (!self->closed_ && !self->closing_) self->fail(wire::Error::SHUTTING_DOWN, "server shutting down");
  });
}

bool Session::admit_address() {
  address_counted_ = shared_.acquire_address(address_);
  return address_counted_;
}

void Session::refuse(const std::string& message) {
  asio::post(socket_.get_executor(), [self = shared_from_this(), message] {
    self->log("connect");
    self->arm_watchdog();
    self->fail(wire::Error::OVERLOADED, message);
  });
}

// ------------------------------------------------------------------------------- reading

void Session::read_header() {
  if (closing_ || closed_) return;
  // Read as it comes, so that the frame's deadline starts at its first byte: a client that
  // dribbles a header a byte at a time is cut off like one that dribbles a body.
  socket_.async_read_some(
      asio::buffer(header_.data() + header_have_, header_.size() - header_have_),
      [self = shared_from_this()](error_code ec, size_t n) {
        if (self->closed_ || self->closing_) return;
        if (ec) {
          if (self->header_have_ > 0 && ec == asio::error::eof) {
            self->close("client closed inside a frame");
          } else if (ec == asio::error::eof || ec == asio::error::connection_reset) {
            self->close(self->run_.active()
                            ? "client disconnected mid-stream at chunk " + std::to_string(self->run_.next_chunk())
                            : "client closed the connection");
          } else {
            self->close("read error: " + ec.message());
          }
          return;
        }
        if (self->header_have_ == 0 && n > 0) {
          self->reading_frame_ = true;
          self->frame_started_ = Clock::now();
        }
        self->header_have_ += n;
        if (self->header_have_ < self->header_.size()) {
          self->read_header();
          return;
        }
        self->header_have_ = 0;
        const uint32_t length = wire::decode_frame_length(self->header_.data());
        if (length > wire::kMaxFrameBytes) {
          // Refused before reading the body: the cap is what protects the server's memory.
          self->fail(wire::Error::FRAME_TOO_LARGE, "frame of " + std::to_string(length) +
                                                       " bytes exceeds the limit of " +
                                                       std::to_string(wire::kMaxFrameBytes));
          return;
        }
        self->body_have_ = 0;
        self->read_body(length);
      });
}

bool Session::reserve_body(size_t bytes) {
  if (bytes <= body_accounted_) {
    body_.resize(bytes);
    return true;
  }
  if (!shared_.acquire_read_buffer(bytes - body_accounted_)) return false;
  body_.resize(bytes);
  body_accounted_ = bytes;
  return true;
}

void Session::release_body() {
  body_ = {};
  body_have_ = 0;
  shared_.release_read_buffer(body_accounted_);
  body_accounted_ = 0;
}

void Session::read_body(uint32_t length) {
  if (body_have_ == length) {
    reading_frame_ = false;
    last_activity_ = Clock::now();
    wire::ClientMessage message;
    const bool parsed = message.ParseFromArray(body_.data(), int(length));
    // Client messages are small: the buffer is not kept between frames.
    release_body();
    if (!parsed || message.body_case() == wire::ClientMessage::BODY_NOT_SET) {
      fail(wire::Error::MALFORMED, "frame of " + std::to_string(length) + " bytes is not a ClientMessage");
      return;
    }
    on_message(message);
    read_header();
    return;
  }
  // The buffer at most doubles what has arrived (4 KiB at first), so a length prefix that
  // announces a megabyte costs 4 KiB until the bytes really come.
  const size_t want = std::min<size_t>(length, std::max<size_t>(2 * body_have_, 4096));
  if (want > body_.size() && !reserve_body(want)) {
    fail(wire::Error::OVERLOADED, "the server's receive buffers are full (" +
                                      std::to_string(shared_.options.max_read_buffer_bytes) + " bytes)");
    return;
  }
  socket_.async_read_some(asio::buffer(body_.data() + body_have_, want - body_have_),
                          [self = shared_from_this(), length](error_code ec, size_t n) {
                            if (self->closed_ || self->closing_) return;
                            if (ec) {
                              self->close(ec == asio::error::eof ? "client closed inside a frame"
                                                                 : "read error: " + ec.message());
                              return;
                            }
                            self->body_have_ += n;
                            self->read_body(length);
                          });
}

void Session::on_message(const wire::ClientMessage& message) {
  if (!hello_done_ && message.body_case() != wire::ClientMessage::kHello) {
    fail(wire::Error::BAD_STATE, "the first message must be Hello");
    return;
  }
  switch (message.body_case()) {
    case wire::ClientMessage::kHello: on_hello(message.hello()); break;
    case wire::ClientMessage::kListCatalog: enqueue_frame(shared_.catalog_frame); write_next(); break;
    case wire::ClientMessage::kSubscribe: on_subscribe(message.subscribe()); break;
    case wire::ClientMessage::kStop: on_stop(); break;
    case wire::ClientMessage::kContinueStream: on_continue(); break;
    case wire::ClientMessage::kUpdateSettings: on_update(message.update_settings()); break;
    case wire::ClientMessage::BODY_NOT_SET: break;  // refused above
  }
}

void Session::on_hello(const wire::Hello& hello) {
  if (hello_done_) {
    fail(wire::Error::BAD_STATE, "second Hello");
    return;
  }
  if (hello.protocol_version() != wire::kProtocolVersion) {
    fail(wire::Error::VERSION_MISMATCH, "protocol version " + std::to_string(hello.protocol_version()) +
                                            " is not supported; this server speaks version " +
                                            std::to_string(wire::kProtocolVersion));
    return;
  }
  hello_done_ = true;
  wire::ServerMessage reply;
  wire::Welcome* welcome = reply.mutable_welcome();
  welcome->set_protocol_version(wire::kProtocolVersion);
  welcome->set_software("mocast-server");
  welcome->set_max_frame_bytes(wire::kMaxFrameBytes);
  enqueue(reply);
  write_next();
}

void Session::on_subscribe(const wire::Subscribe& s) {
  if (run_.active()) {
    send_error(wire::Error::BAD_STATE, "a stream is running; Stop it and wait for EndOfStream before subscribing again");
    return;
  }
  const CatalogItem* item = shared_.catalog->find(s.name());
  if (!item) {
    send_error(wire::Error::UNKNOWN_SEQUENCE,
               "unknown sequence '" + s.name() + "'; the catalog has: " + shared_.catalog->names());
    return;
  }
  if (s.resume_from_chunk() > item->chunk_count()) {
    send_error(wire::Error::INVALID_ARGUMENT, "resume_from_chunk " + std::to_string(s.resume_from_chunk()) +
                                                  " is past the " + std::to_string(item->chunk_count()) + " chunks");
    return;
  }
  if (!std::isfinite(s.target_kg()) || s.target_kg() < 0) {
    send_error(wire::Error::INVALID_ARGUMENT, "target_kg must be a finite number >= 0");
    return;
  }
  if (!bandwidth_allowed(s.bandwidth_bps())) return;
  item_ = item;
  skip_ = FrameSkip{std::max(1u, s.k1()), std::max(1u, s.k2())};
  set_bandwidth(s.bandwidth_bps());
  run_ = StreamRun(item->chunk_count(), StreamLimits{s.target_kg(), s.byte_budget()}, s.resume_from_chunk());
  payload_active_ = false;
  kg_after_ = item->ready_kg_table(skip_);
  if (kg_after_) {
    run_.set_kg_after(*kg_after_);
  } else {
    // The first session of a new spacing pair: the table takes a SPIHT decode of the file, done
    // on the server's worker; the stream starts when it is back (Stop and settings queue meanwhile).
    asio::post(*shared_.work, [self = shared_from_this(), item, skip = skip_] {
      auto table = item->kg_table(skip);
      asio::post(self->socket_.get_executor(), [self, item, table] {
        if (self->closed_ || self->item_ != item) return;
        self->kg_after_ = table;
        self->run_.set_kg_after(*table);
        self->pump();
      });
    });
  }
  run_started_ = Clock::now();
  start_pacing();
  std::ostringstream line;
  line << "subscribe name=" << item->name() << " k1=" << skip_.k1 << " k2=" << skip_.k2
       << " target_kg=" << run_.limits().target_kg << " budget=" << run_.limits().byte_budget
       << " bandwidth_bps=" << bandwidth_bps_ << " resume_from=" << run_.next_chunk();
  log(line.str());
  pump();
}

void Session::on_stop() {
  // Takes effect at the next chunk boundary so the client only ever holds whole chunks. A Stop
  // with nothing running is a no-op (the client may race an EndOfStream).
  if (run_.active()) {
    run_.request_stop();
    pump();
  }
}

void Session::on_continue() {
  if (!item_) {
    send_error(wire::Error::BAD_STATE, "Continue before Subscribe");
    return;
  }
  const bool was_active = run_.active();
  run_.continue_run();
  if (was_active) return;
  run_started_ = Clock::now();
  start_pacing();
  log("continue from chunk " + std::to_string(run_.next_chunk()));
  pump();
}

void Session::on_update(const wire::UpdateSettings& u) {
  if (u.has_target_kg()) {
    if (!std::isfinite(u.target_kg()) || u.target_kg() < 0) {
      send_error(wire::Error::INVALID_ARGUMENT, "target_kg must be a finite number >= 0");
      return;
    }
    run_.limits().target_kg = u.target_kg();
  }
  if (u.has_bandwidth_bps() && !bandwidth_allowed(u.bandwidth_bps())) return;
  if (u.has_byte_budget()) run_.limits().byte_budget = u.byte_budget();
  if (u.has_bandwidth_bps()) set_bandwidth(u.bandwidth_bps());
  classify();
  if (closing_) return;
  std::ostringstream line;
  line << "settings target_kg=" << run_.limits().target_kg << " budget=" << run_.limits().byte_budget
       << " bandwidth_bps=" << bandwidth_bps_;
  log(line.str());
  pump();
}

bool Session::bandwidth_allowed(uint64_t bps) {
  const uint64_t minimum = shared_.options.min_bandwidth_bps;
  if (bps == 0 || bps >= minimum) return true;
  // At 1 bit/s a stream would hold its slot for weeks.
  send_error(wire::Error::INVALID_ARGUMENT, "bandwidth_bps " + std::to_string(bps) +
                                                " is below this server's minimum of " + std::to_string(minimum) +
                                                " (0 = uncapped)");
  return false;
}

void Session::classify() {
  if (closed_ || closing_) return;
  const ServerOptions& o = shared_.options;
  const auto now = Clock::now();
  const bool slow = run_.active() ? (bandwidth_bps_ > 0 && bandwidth_bps_ < o.fast_bandwidth_bps)
                                  : now - no_run_since_ > o.handshake_timeout;
  if (slow == slow_) return;
  if (!slow) {
    slow_ = false;
    shared_.release_slow_slot();
    return;
  }
  if (!shared_.acquire_slow_slot()) {
    fail(wire::Error::OVERLOADED, "too many slow sessions: " + std::to_string(o.reserved()) +
                                      " of the server's " + std::to_string(o.max_sessions) +
                                      " slots are kept for sessions streaming at " +
                                      std::to_string(o.fast_bandwidth_bps) + " bit/s or more");
    return;
  }
  slow_ = true;
}

// ------------------------------------------------------------------------------- writing

void Session::set_bandwidth(uint64_t bps) {
  bandwidth_bps_ = bps;
  const double rate = double(bps) / 8.0;
  // At least two pacing quanta, so a slice never waits for a full bucket.
  const double burst_s = std::max(kBurstSeconds, 2 * shared_.pacing_quantum_seconds());
  bucket_.set_rate(rate, std::clamp(rate * burst_s, 2048.0, 131072.0), pace_seconds(Clock::now()));
  paced_ = bps > 0 || shared_.options.server_bandwidth_bps > 0;
}

void Session::start_pacing() {
  window_start_ = Clock::now();
  window_bytes_ = bytes_written_;
  classify();
  if (!paced_) return;
  bucket_.set_tokens(std::max(1024.0, double(bandwidth_bps_) / 8.0 * kStartSeconds), pace_seconds(Clock::now()));
  first_write_ = true;
}

size_t Session::slice_bytes() const {
  if (!paced_) return 0;
  const double quantum = shared_.pacing_quantum_seconds();
  size_t slice = bandwidth_bps_ ? size_t(pacing_slice_bytes(double(bandwidth_bps_) / 8.0, quantum)) : 0;
  const double global_rate = double(shared_.options.server_bandwidth_bps) / 8.0;
  if (global_rate > 0) {
    const size_t global_slice = size_t(pacing_slice_bytes(global_rate, quantum));
    slice = slice ? std::min(slice, global_slice) : global_slice;
  }
  return slice;
}

void Session::enqueue(const wire::ServerMessage& message) { enqueue_frame(wire::encode_frame(message)); }

void Session::enqueue_frame(std::string frame) {
  if (closed_) return;
  queued_bytes_ += frame.size();
  queue_.push_back(std::move(frame));
  if (queued_bytes_ > shared_.options.max_queue_bytes && !closing_) {
    close("send queue over " + std::to_string(shared_.options.max_queue_bytes) + " bytes (client not reading)");
  }
}

void Session::write_next() {
  if (closed_ || writing_ || pacing_) return;
  if (queue_.empty()) {
    if (closing_) close(closing_reason_);
    return;
  }
  const std::string& front = queue_.front();
  size_t n = front.size() - front_offset_;
  const auto now = Clock::now();
  if (paced_) {
    n = std::min(n, slice_bytes());
    double wait =
        std::max(bucket_.wait_for(double(n), pace_seconds(now)), shared_.global_bucket.wait_for(double(n), now));
    if (wait > 0 && first_write_) {
      // A run's first write goes at once with the allowance it starts with.
      const double have = bucket_.unlimited() ? double(n) : std::floor(bucket_.tokens(pace_seconds(now)));
      if (have >= 1 && shared_.global_bucket.wait_for(have, now) == 0) {
        n = std::min(n, size_t(have));
        wait = 0;
      }
    }
    if (wait > 0) {
      pacing_ = true;
      pace_timer_.expires_after(std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(wait)));
      pace_timer_.async_wait([self = shared_from_this()](error_code) {
        self->pacing_ = false;
        self->write_next();
      });
      return;
    }
    bucket_.take(double(n), pace_seconds(now));
    shared_.global_bucket.take(double(n), now);
    first_write_ = false;
  }
  writing_ = true;
  writing_bytes_ = n;
  write_started_ = now;
  asio::async_write(socket_, asio::buffer(front.data() + front_offset_, n),
                    [self = shared_from_this()](error_code ec, size_t written) {
                      self->writing_ = false;
                      if (self->closed_) return;
                      if (ec) {
                        self->close("write error: " + ec.message());
                        return;
                      }
                      self->bytes_written_ += written;
                      self->shared_.add_bytes(written);
                      self->queued_bytes_ -= written;
                      self->front_offset_ += written;
                      if (self->front_offset_ == self->queue_.front().size()) {
                        self->queue_.pop_front();
                        self->front_offset_ = 0;
                      }
                      self->pump();
                      self->write_next();
                    });
}

// ------------------------------------------------------------------------------- streaming

void Session::pump() {
  // A throttled session queues about two pacing slices ahead, so Stop and new settings take
  // effect at the next chunk boundary rather than after a long queue drains at the capped rate.
  const size_t slice = slice_bytes();
  const size_t watermark = slice > 0 ? std::min(shared_.options.stream_queue_bytes, 2 * slice)
                                     : shared_.options.stream_queue_bytes;
  while (run_.active() && kg_after_ && !closing_ && !closed_ && queued_bytes_ < watermark) {
    if (!payload_active_ && !start_next_payload()) break;
    const size_t offset = size_t(part_) * wire::kMaxPartBytes;
    const size_t length = std::min(wire::kMaxPartBytes, payload_size_ - offset);
    wire::ServerMessage message;
    const uint32_t next = run_.next_chunk();
    if (next == 0) {
      wire::BasePacket* base = message.mutable_base();
      base->set_total_bytes(payload_size_);
      base->set_part(part_);
      base->set_part_count(part_count_);
      base->set_data(payload_data_ + offset, length);
      base->set_kg_after((*kg_after_)[0]);
    } else {
      wire::Chunk* chunk = message.mutable_chunk();
      chunk->set_index(next);
      chunk->set_total_bytes(payload_size_);
      chunk->set_part(part_);
      chunk->set_part_count(part_count_);
      chunk->set_data(payload_data_ + offset, length);
      chunk->set_kg_after((*kg_after_)[next]);
      chunk->set_significant_fraction(item_->rd_table()[next].significant_fraction);
    }
    enqueue(message);
    if (++part_ == part_count_) {
      run_.sent(payload_size_);
      payload_active_ = false;
      payload_hold_.reset();
    }
  }
  write_next();
}

bool Session::start_next_payload() {
  const auto size_of = [this](uint32_t c) { return c == 0 ? item_->base_bytes() : item_->chunk_payload_size(c, skip_); };
  if (const StreamEnd end = run_.next(size_of); end != StreamEnd::kNone) {
    end_run(end);
    return false;
  }
  const uint32_t next = run_.next_chunk();
  if (next == 0) {
    payload_hold_.reset();
    payload_data_ = item_->file().data();
  } else {
    payload_hold_ = item_->chunk_payload(next, skip_);
    payload_data_ = payload_hold_->data();
  }
  payload_size_ = size_t(size_of(next));
  part_ = 0;
  part_count_ = wire::part_count(payload_size_);
  payload_active_ = true;
  return true;
}

void Session::end_run(StreamEnd reason) {
  wire::ServerMessage message;
  wire::EndOfStream* end = message.mutable_end();
  end->set_reason(wire::to_wire(reason));
  end->set_bytes_sent(run_.bytes_sent());
  end->set_chunks_sent(run_.chunks_sent());
  end->set_next_chunk(run_.next_chunk());
  enqueue(message);
  last_activity_ = no_run_since_ = Clock::now();
  std::ostringstream line;
  line << "end reason=" << stream_end_name(reason) << " name=" << item_->name() << " bytes=" << run_.bytes_sent()
       << " chunks=" << run_.chunks_sent() << " next_chunk=" << run_.next_chunk()
       << " duration=" << seconds(Clock::now() - run_started_) << "s";
  log(line.str());
}

// ------------------------------------------------------------------------------- ending

void Session::send_error(wire::Error::Code code, const std::string& message) {
  wire::ServerMessage reply;
  reply.mutable_error()->set_code(code);
  reply.mutable_error()->set_message(message);
  reply.mutable_error()->set_fatal(false);
  enqueue(reply);
  log("error " + wire::Error::Code_Name(code) + ": " + message);
  write_next();
}

void Session::fail(wire::Error::Code code, const std::string& message) {
  if (closing_ || closed_) return;
  log("error " + wire::Error::Code_Name(code) + " (closing): " + message);
  closing_ = true;
  closing_since_ = Clock::now();
  closing_reason_ = "sent error " + wire::Error::Code_Name(code) + ": " + message;
  run_ = StreamRun();  // no more stream
  // Queued stream data is dropped (but not a frame already partly written, which would leave
  // the client mid-frame) so the error goes out right away.
  const bool keep_front = !queue_.empty() && (front_offset_ > 0 || writing_);
  while (queue_.size() > (keep_front ? 1u : 0u)) {
    queued_bytes_ -= queue_.back().size();
    queue_.pop_back();
  }
  wire::ServerMessage reply;
  reply.mutable_error()->set_code(code);
  reply.mutable_error()->set_message(message);
  reply.mutable_error()->set_fatal(true);
  enqueue(reply);
  // Further reading is pointless; a client still sending would only be ignored. Shutting the
  // receive side lets the kernel drop what it sends.
  error_code ec;
  socket_.shutdown(asio::socket_base::shutdown_receive, ec);
  write_next();
}

void Session::close(const std::string& reason) {
  if (closed_) return;
  closed_ = true;
  error_code ec;
  watchdog_.cancel();
  pace_timer_.cancel();
  socket_.shutdown(asio::socket_base::shutdown_both, ec);
  socket_.close(ec);
  queue_.clear();
  queued_bytes_ = 0;
  // The buffer itself stays until the session is destroyed (a read into it may still complete
  // as cancelled); the server-wide count is given back now.
  shared_.release_read_buffer(body_accounted_);
  body_accounted_ = 0;
  if (slow_) shared_.release_slow_slot();
  slow_ = false;
  if (address_counted_) shared_.release_address(address_);
  address_counted_ = false;
  std::ostringstream line;
  line << "close reason=\"" << reason << "\" bytes_written=" << bytes_written_
       << " duration=" << seconds(Clock::now() - connected_at_) << "s";
  log(line.str());
  shared_.session_closed(id_, reason, bytes_written_);
}

void Session::arm_watchdog() {
  watchdog_.expires_after(shared_.watchdog_period());
  watchdog_.async_wait([self = shared_from_this()](error_code ec) {
    if (ec || self->closed_) return;
    self->on_watchdog();
  });
}

bool Session::client_reading(Clock::time_point now) {
  // Writes complete as soon as the kernel takes the bytes, so a client that never reads is only
  // seen in the socket: what it acknowledged (written minus the send queue) stops growing. At a
  // low rate the kernel would otherwise hold the stream for it until the idle timeout.
  int queued = 0;
  if (::ioctl(socket_.native_handle(), TIOCOUTQ, &queued) != 0 || queued <= 0) {
    unread_ = 0;
    acked_progress_ = now;
    return true;
  }
  unread_ = uint64_t(queued);
  const uint64_t acked = bytes_written_ - std::min<uint64_t>(bytes_written_, unread_);
  if (acked > acked_) {
    acked_ = acked;
    acked_progress_ = now;
    return true;
  }
  return now - acked_progress_ <= shared_.options.write_timeout;
}

void Session::check_delivered_rate(Clock::time_point now) {
  const ServerOptions& o = shared_.options;
  // Only while the stream is waiting on the client (running with its KG table ready, or its
  // end still queued), not when the server's own cap leaves a session less than the minimum.
  const bool waiting = run_.active() ? bool(kg_after_) : !queue_.empty();
  const bool measurable = waiting && o.min_bandwidth_bps > 0 &&
                          (o.server_bandwidth_bps == 0 ||
                           o.server_bandwidth_bps / std::max<size_t>(1, shared_.open_sessions.load()) >=
                               o.min_bandwidth_bps);
  if (!measurable) {
    window_start_ = now;
    window_bytes_ = bytes_written_;
    return;
  }
  const double window = seconds(now - window_start_);
  if (window < seconds(o.rate_window)) return;
  const double bps = 8.0 * double(bytes_written_ - window_bytes_) / window;
  if (bps < 0.5 * double(o.min_bandwidth_bps)) {
    std::ostringstream message;
    message << "the client took " << uint64_t(bps) << " bit/s over the last " << uint64_t(window)
            << " s, below half the server's minimum of " << o.min_bandwidth_bps;
    // Closed at once: an Error would wait behind the stream the client does not take.
    close(message.str());
    return;
  }
  window_start_ = now;
  window_bytes_ = bytes_written_;
}

void Session::on_watchdog() {
  const auto now = Clock::now();
  const ServerOptions& o = shared_.options;
  if (writing_ && now - write_started_ > o.write_timeout) {
    close("write timeout: the client stopped reading");
    return;
  }
  if (closing_ && now - closing_since_ > o.write_timeout) {
    close(closing_reason_ + " (not delivered in time)");
    return;
  }
  if (!closing_) {
    if (!hello_done_ && now - connected_at_ > o.handshake_timeout) {
      fail(wire::Error::TIMEOUT, "no Hello within the handshake timeout");
    } else if (reading_frame_ && now - frame_started_ > o.frame_timeout) {
      fail(wire::Error::TIMEOUT, "frame not received within the frame timeout");
    } else if (!run_.active() && queue_.empty() && now - last_activity_ > o.idle_timeout) {
      fail(wire::Error::TIMEOUT, "idle for longer than the idle timeout");
    } else if (o.max_session_time.count() > 0 && now - connected_at_ > o.max_session_time) {
      fail(wire::Error::TIMEOUT, "session longer than the server's maximum of " +
                                     std::to_string(o.max_session_time.count() / 1000) + " s");
    } else if (!client_reading(now)) {
      close("write timeout: the client stopped reading (" + std::to_string(unread_) +
            " bytes unread in the socket)");
      return;
    } else {
      check_delivered_rate(now);
      if (!closed_) classify();
    }
  }
  if (!closed_) arm_watchdog();
}

}  // namespace mocast::server
