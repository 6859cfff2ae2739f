#include "client/protocol.h"

#include <algorithm>

#include "proto/framing.h"

namespace mocast::client {

namespace {

// Largest payload a client assembles: beyond this a server is misbehaving (the codec's own
// limits put real files far below).
constexpr uint64_t kMaxPayloadBytes = uint64_t(1) << 31;
// A buffer that grew past this for one large frame is given back once it is drained, so an
// idle connection holds little.
constexpr size_t kKeepCapacity = 64 * 1024;

}  // namespace

wire::ClientMessage hello_message(const std::string& software) {
  wire::ClientMessage m;
  m.mutable_hello()->set_protocol_version(wire::kProtocolVersion);
  m.mutable_hello()->set_software(software);
  return m;
}

wire::ClientMessage subscribe_message(const std::string& name, const StreamSettings& settings,
                                      uint32_t resume_from_chunk) {
  wire::ClientMessage m;
  wire::Subscribe* s = m.mutable_subscribe();
  s->set_name(name);
  s->set_target_kg(settings.target_kg);
  s->set_byte_budget(settings.byte_budget);
  s->set_k1(settings.k1);
  s->set_k2(settings.k2);
  s->set_bandwidth_bps(settings.bandwidth_bps);
  s->set_resume_from_chunk(resume_from_chunk);
  return m;
}

wire::ClientMessage stop_message() {
  wire::ClientMessage m;
  m.mutable_stop();
  return m;
}

wire::ClientMessage continue_message() {
  wire::ClientMessage m;
  m.mutable_continue_stream();
  return m;
}

wire::ClientMessage update_settings_message(std::optional<double> target_kg, std::optional<uint64_t> byte_budget,
                                            std::optional<uint64_t> bandwidth_bps) {
  wire::ClientMessage m;
  wire::UpdateSettings* u = m.mutable_update_settings();
  if (target_kg) u->set_target_kg(*target_kg);
  if (byte_budget) u->set_byte_budget(*byte_budget);
  if (bandwidth_bps) u->set_bandwidth_bps(*bandwidth_bps);
  return m;
}

Status server_error_status(const wire::Error& error) {
  ErrorCode code = ErrorCode::kInvalid;
  switch (error.code()) {
    case wire::Error::VERSION_MISMATCH: code = ErrorCode::kVersion; break;
    case wire::Error::MALFORMED:
    case wire::Error::FRAME_TOO_LARGE: code = ErrorCode::kParse; break;
    case wire::Error::TIMEOUT:
    case wire::Error::OVERLOADED:
    case wire::Error::SHUTTING_DOWN: code = ErrorCode::kIo; break;  // worth a retry
    default: break;
  }
  return make_error(code, "server: " + error.message());
}

Status check_welcome(const wire::ServerMessage& reply, const std::string& where) {
  if (reply.has_error()) return server_error_status(reply.error());
  if (!reply.has_welcome()) return make_error(ErrorCode::kParse, where + " did not answer the handshake with Welcome");
  if (reply.welcome().protocol_version() != wire::kProtocolVersion) {
    return make_error(ErrorCode::kVersion, "server speaks protocol " +
                                               std::to_string(reply.welcome().protocol_version()) + ", we speak " +
                                               std::to_string(wire::kProtocolVersion));
  }
  return {};
}

uint8_t* ServerReader::prepare(size_t min_bytes, size_t* room) {
  const size_t have = end_ - begin_;
  size_t want = have + min_bytes;
  if (have >= wire::kFrameHeaderBytes) {
    // The frame's length is known: make room for all of it, so it arrives without regrowing.
    const uint32_t length = wire::decode_frame_length(buf_.get() + begin_);
    if (length <= wire::kMaxFrameBytes) want = std::max(want, wire::kFrameHeaderBytes + size_t(length));
  }
  if (capacity_ - end_ < min_bytes || capacity_ - begin_ < want) {
    if (capacity_ >= want) {
      std::memmove(buf_.get(), buf_.get() + begin_, have);
    } else {
      const size_t capacity = std::max(want, std::min(2 * capacity_, want + kKeepCapacity));
      std::unique_ptr<uint8_t[]> grown(new uint8_t[capacity]);  // not zeroed: only read where written
      if (have) std::memcpy(grown.get(), buf_.get() + begin_, have);
      buf_ = std::move(grown);
      capacity_ = capacity;
    }
    begin_ = 0;
    end_ = have;
  }
  *room = capacity_ - end_;
  return buf_.get() + end_;
}

StatusOr<bool> ServerReader::take_message(wire::ServerMessage* out) {
  const size_t have = end_ - begin_;
  if (have < wire::kFrameHeaderBytes) return false;
  const uint32_t length = wire::decode_frame_length(buf_.get() + begin_);
  if (length > wire::kMaxFrameBytes) {
    return make_error(ErrorCode::kParse, "the server sent a frame of " + std::to_string(length) + " bytes");
  }
  if (have < wire::kFrameHeaderBytes + length) return false;
  const bool parsed = out->ParseFromArray(buf_.get() + begin_ + wire::kFrameHeaderBytes, int(length));
  begin_ += wire::kFrameHeaderBytes + length;
  if (begin_ == end_) {
    begin_ = end_ = 0;
    if (capacity_ > kKeepCapacity) {
      buf_.reset();
      capacity_ = 0;
    }
  }
  if (!parsed || out->body_case() == wire::ServerMessage::BODY_NOT_SET) {
    return make_error(ErrorCode::kParse, "the server sent a frame that is not a ServerMessage");
  }
  return true;
}

void ServerReader::reset() {
  buf_.reset();
  capacity_ = begin_ = end_ = 0;
  assembling_ = false;
  payload_.clear();
  payload_.shrink_to_fit();
}

StatusOr<bool> ServerReader::add_part(bool base, uint32_t index, uint64_t total, uint32_t part, uint32_t count,
                                      const std::string& data) {
  if (part == 0) {
    if (total > kMaxPayloadBytes || count != wire::part_count(total)) {
      return make_error(ErrorCode::kParse, "inconsistent payload size from the server");
    }
    assembling_ = true;
    assembling_base_ = base;
    assembling_index_ = index;
    assembling_total_ = total;
    assembled_ = 0;
    next_part_ = 0;
    part_count_ = count;
    payload_.clear();
    if (keep_payloads_) payload_.reserve(size_t(total));
  }
  if (!assembling_ || base != assembling_base_ || index != assembling_index_ || part != next_part_ ||
      total != assembling_total_ || count != part_count_ || assembled_ + data.size() > total) {
    return make_error(ErrorCode::kParse, "payload parts out of order from the server");
  }
  if (keep_payloads_) payload_.insert(payload_.end(), data.begin(), data.end());
  assembled_ += data.size();
  if (++next_part_ < part_count_) return false;
  if (assembled_ != total) return make_error(ErrorCode::kParse, "payload parts do not add up to the announced size");
  assembling_ = false;
  payload_bytes_ += total;
  return true;
}

StatusOr<StreamEvent> ServerReader::to_event(wire::ServerMessage& message) {
  StreamEvent event;
  switch (message.body_case()) {
    case wire::ServerMessage::kBase: {
      const wire::BasePacket& b = message.base();
      MOCAST_ASSIGN_OR_RETURN(const bool complete,
                              add_part(true, 0, b.total_bytes(), b.part(), b.part_count(), b.data()));
      if (!complete) return event;
      event.kind = StreamEvent::Kind::kBase;
      event.kg_after = b.kg_after();
      break;
    }
    case wire::ServerMessage::kChunk: {
      const wire::Chunk& c = message.chunk();
      MOCAST_ASSIGN_OR_RETURN(const bool complete,
                              add_part(false, c.index(), c.total_bytes(), c.part(), c.part_count(), c.data()));
      if (!complete) return event;
      event.kind = StreamEvent::Kind::kChunk;
      event.chunk_index = c.index();
      event.kg_after = c.kg_after();
      event.significant_fraction = c.significant_fraction();
      break;
    }
    case wire::ServerMessage::kEnd:
      assembling_ = false;
      event.kind = StreamEvent::Kind::kEnd;
      event.end = message.end();
      return event;
    case wire::ServerMessage::kError:
      if (message.error().fatal()) return server_error_status(message.error());
      event.kind = StreamEvent::Kind::kError;
      event.error = message.error();
      return event;
    case wire::ServerMessage::kCatalog:
      return event;  // a late answer to a catalog request: nothing to deliver
    default:
      return make_error(ErrorCode::kParse, "unexpected message from the server");
  }
  event.payload_bytes = assembling_total_;
  event.payload = std::move(payload_);
  payload_ = {};
  return event;
}

}  // namespace mocast::client
