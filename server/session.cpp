#include "server/session.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "proto/framing.h"

namespace mocast::server {

namespace asio = boost::asio;
using boost::system::error_code;

namespace {

constexpr auto kWatchdogPeriod = std::chrono::milliseconds(200);

const char* reason_name(wire::EndOfStream::Reason reason) {
  switch (reason) {
    case wire::EndOfStream::COMPLETE: return "complete";
    case wire::EndOfStream::QUALITY_REACHED: return "quality_reached";
    case wire::EndOfStream::BUDGET_REACHED: return "budget_reached";
    case wire::EndOfStream::STOPPED_BY_CLIENT: return "stopped_by_client";
    default: return "unspecified";
  }
}

double seconds(Session::Clock::duration d) { return std::chrono::duration<double>(d).count(); }

// Pacing granularity: about 10 ms of data per write, within [1 KiB, 64 KiB], so a capped
// stream arrives smoothly (the throttling experiments time individual chunks).
size_t slice_for_rate(double bytes_per_s) {
  return size_t(std::clamp(bytes_per_s * 0.01, 1024.0, 65536.0));
}

}  // namespace

Session::Session(asio::ip::tcp::socket socket, ServerShared& shared, uint64_t id)
    : socket_(std::move(socket)),
      watchdog_(socket_.get_executor()),
      pace_timer_(socket_.get_executor()),
      shared_(shared),
      id_(id) {
  error_code ec;
  const auto remote = socket_.remote_endpoint(ec);
  peer_ = ec ? std::string("?") : remote.address().to_string() + ":" + std::to_string(remote.port());
  connected_at_ = last_activity_ = Clock::now();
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
  asio::async_read(socket_, asio::buffer(header_), [self = shared_from_this()](error_code ec, size_t) {
    if (self->closed_ || self->closing_) return;
    if (ec) {
      if (ec == asio::error::eof || ec == asio::error::connection_reset) {
        self->close(self->run_active_ ? "client disconnected mid-stream at chunk " + std::to_string(self->next_chunk_)
                                      : "client closed the connection");
      } else {
        self->close("read error: " + ec.message());
      }
      return;
    }
    const uint32_t length = wire::decode_frame_length(self->header_.data());
    if (length > wire::kMaxFrameBytes) {
      // Refused before reading the body: the cap is what protects the server's memory.
      self->fail(wire::Error::FRAME_TOO_LARGE, "frame of " + std::to_string(length) + " bytes exceeds the limit of " +
                                                   std::to_string(wire::kMaxFrameBytes));
      return;
    }
    self->read_body(length);
  });
}

void Session::read_body(uint32_t length) {
  body_.resize(length);
  reading_body_ = true;
  body_started_ = Clock::now();
  asio::async_read(socket_, asio::buffer(body_), [self = shared_from_this()](error_code ec, size_t) {
    self->reading_body_ = false;
    if (self->closed_ || self->closing_) return;
    if (ec) {
      self->close(ec == asio::error::eof ? "client closed inside a frame" : "read error: " + ec.message());
      return;
    }
    self->last_activity_ = Clock::now();
    wire::ClientMessage message;
    if (!message.ParseFromArray(self->body_.data(), int(self->body_.size())) ||
        message.body_case() == wire::ClientMessage::BODY_NOT_SET) {
      self->fail(wire::Error::MALFORMED, "frame of " + std::to_string(self->body_.size()) +
                                             " bytes is not a ClientMessage");
      return;
    }
    self->on_message(message);
    self->read_header();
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
  if (run_active_) {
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
  item_ = item;
  skip_ = FrameSkip{std::max(1u, s.k1()), std::max(1u, s.k2())};
  kg_after_ = item->kg_table(skip_);
  target_kg_ = s.target_kg();
  byte_budget_ = s.byte_budget();
  set_bandwidth(s.bandwidth_bps());
  next_chunk_ = s.resume_from_chunk();
  bytes_sent_ = 0;
  chunks_sent_ = 0;
  stop_requested_ = false;
  quality_armed_ = true;  // a resumed client may already hold a chunk that meets the target
  payload_active_ = false;
  run_active_ = true;
  run_started_ = Clock::now();
  std::ostringstream line;
  line << "subscribe name=" << item->name() << " k1=" << skip_.k1 << " k2=" << skip_.k2 << " target_kg=" << target_kg_
       << " budget=" << byte_budget_ << " bandwidth_bps=" << bandwidth_bps_ << " resume_from=" << next_chunk_;
  log(line.str());
  pump();
}

void Session::on_stop() {
  // Takes effect at the next chunk boundary so the client only ever holds whole chunks. A Stop
  // with nothing running is a no-op (the client may race an EndOfStream).
  if (run_active_) {
    stop_requested_ = true;
    pump();
  }
}

void Session::on_continue() {
  if (!item_) {
    send_error(wire::Error::BAD_STATE, "Continue before Subscribe");
    return;
  }
  if (run_active_) {
    stop_requested_ = false;  // a Stop not yet in effect is cancelled
    return;
  }
  run_active_ = true;
  // The client asked for more: at least one chunk goes before the quality rule applies again.
  quality_armed_ = false;
  run_started_ = Clock::now();
  log("continue from chunk " + std::to_string(next_chunk_));
  pump();
}

void Session::on_update(const wire::UpdateSettings& u) {
  if (u.has_target_kg()) {
    if (!std::isfinite(u.target_kg()) || u.target_kg() < 0) {
      send_error(wire::Error::INVALID_ARGUMENT, "target_kg must be a finite number >= 0");
      return;
    }
    target_kg_ = u.target_kg();
  }
  if (u.has_byte_budget()) byte_budget_ = u.byte_budget();
  if (u.has_bandwidth_bps()) set_bandwidth(u.bandwidth_bps());
  std::ostringstream line;
  line << "settings target_kg=" << target_kg_ << " budget=" << byte_budget_ << " bandwidth_bps=" << bandwidth_bps_;
  log(line.str());
  pump();
}

// ------------------------------------------------------------------------------- writing

void Session::set_bandwidth(uint64_t bps) {
  bandwidth_bps_ = bps;
  const double rate = double(bps) / 8.0;
  size_t slice = bps ? slice_for_rate(rate) : 0;
  const double global_rate = double(shared_.options.server_bandwidth_bps) / 8.0;
  if (global_rate > 0) slice = slice ? std::min(slice, slice_for_rate(global_rate)) : slice_for_rate(global_rate);
  slice_bytes_ = slice;
  bucket_.set_rate(rate, double(slice ? slice : 1));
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
  if (slice_bytes_ > 0) {
    n = std::min(n, slice_bytes_);
    const double wait = std::max(bucket_.wait_for(double(n), now), shared_.global_bucket.wait_for(double(n), now));
    if (wait > 0) {
      pacing_ = true;
      pace_timer_.expires_after(std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(wait)));
      pace_timer_.async_wait([self = shared_from_this()](error_code) {
        self->pacing_ = false;
        self->write_next();
      });
      return;
    }
    bucket_.take(double(n), now);
    shared_.global_bucket.take(double(n), now);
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
  const size_t watermark = slice_bytes_ > 0 ? std::min(shared_.options.stream_queue_bytes, 2 * slice_bytes_)
                                            : shared_.options.stream_queue_bytes;
  while (run_active_ && !closing_ && !closed_ && queued_bytes_ < watermark) {
    if (!payload_active_ && !start_next_payload()) break;
    const size_t offset = size_t(part_) * wire::kMaxPartBytes;
    const size_t length = std::min(wire::kMaxPartBytes, payload_size_ - offset);
    wire::ServerMessage message;
    if (next_chunk_ == 0) {
      wire::BasePacket* base = message.mutable_base();
      base->set_total_bytes(payload_size_);
      base->set_part(part_);
      base->set_part_count(part_count_);
      base->set_data(payload_data_ + offset, length);
      base->set_kg_after((*kg_after_)[0]);
    } else {
      wire::Chunk* chunk = message.mutable_chunk();
      chunk->set_index(next_chunk_);
      chunk->set_total_bytes(payload_size_);
      chunk->set_part(part_);
      chunk->set_part_count(part_count_);
      chunk->set_data(payload_data_ + offset, length);
      chunk->set_kg_after((*kg_after_)[next_chunk_]);
      chunk->set_significant_fraction(item_->rd_table()[next_chunk_].significant_fraction);
    }
    enqueue(message);
    if (++part_ == part_count_) {
      bytes_sent_ += payload_size_;
      ++chunks_sent_;
      ++next_chunk_;
      payload_active_ = false;
      payload_hold_.reset();
      quality_armed_ = true;
    }
  }
  write_next();
}

bool Session::start_next_payload() {
  // Checked at every chunk boundary, in this order.
  if (stop_requested_) {
    end_run(wire::EndOfStream::STOPPED_BY_CLIENT);
    return false;
  }
  if (next_chunk_ >= item_->chunk_count()) {
    end_run(wire::EndOfStream::COMPLETE);
    return false;
  }
  if (quality_armed_ && target_kg_ > 0 && next_chunk_ > 0 && (*kg_after_)[next_chunk_ - 1] <= target_kg_) {
    end_run(wire::EndOfStream::QUALITY_REACHED);
    return false;
  }
  const uint64_t size = next_chunk_ == 0 ? item_->base_bytes() : item_->chunk_payload_size(next_chunk_, skip_);
  if (byte_budget_ > 0 && bytes_sent_ + size > byte_budget_) {
    // Never exceeded: a chunk (or the base) that does not fit entirely is not started.
    end_run(wire::EndOfStream::BUDGET_REACHED);
    return false;
  }
  if (next_chunk_ == 0) {
    payload_hold_.reset();
    payload_data_ = item_->file().data();
  } else {
    payload_hold_ = item_->chunk_payload(next_chunk_, skip_);
    payload_data_ = payload_hold_->data();
  }
  payload_size_ = size_t(size);
  part_ = 0;
  part_count_ = wire::part_count(size);
  payload_active_ = true;
  return true;
}

void Session::end_run(wire::EndOfStream::Reason reason) {
  run_active_ = false;
  stop_requested_ = false;
  wire::ServerMessage message;
  wire::EndOfStream* end = message.mutable_end();
  end->set_reason(reason);
  end->set_bytes_sent(bytes_sent_);
  end->set_chunks_sent(chunks_sent_);
  end->set_next_chunk(next_chunk_);
  enqueue(message);
  last_activity_ = Clock::now();
  std::ostringstream line;
  line << "end reason=" << reason_name(reason) << " name=" << item_->name() << " bytes=" << bytes_sent_
       << " chunks=" << chunks_sent_ << " next_chunk=" << next_chunk_ << " duration=" << seconds(Clock::now() - run_started_)
       << "s";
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
  run_active_ = false;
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
  std::ostringstream line;
  line << "close reason=\"" << reason << "\" bytes_written=" << bytes_written_
       << " duration=" << seconds(Clock::now() - connected_at_) << "s";
  log(line.str());
  shared_.session_closed(id_, reason, bytes_written_);
}

void Session::arm_watchdog() {
  watchdog_.expires_after(kWatchdogPeriod);
  watchdog_.async_wait([self = shared_from_this()](error_code ec) {
    if (ec || self->closed_) return;
    self->on_watchdog();
  });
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
    } else if (reading_body_ && now - body_started_ > o.frame_timeout) {
      fail(wire::Error::TIMEOUT, "frame body not received within the frame timeout");
    } else if (!run_active_ && queue_.empty() && now - last_activity_ > o.idle_timeout) {
      fail(wire::Error::TIMEOUT, "idle for longer than the idle timeout");
    }
  }
  if (!closed_) arm_watchdog();
}

}  // namespace mocast::server
