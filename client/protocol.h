// The client side of the mocast protocol (proto/mocast.proto) without any I/O: the messages a
// client sends, and ServerReader, which turns the bytes a server sent into whole messages and
// whole payloads (StreamEvents). StreamClient (blocking, polled by one thread) and AsyncSession
// (Boost.Asio callbacks, many sessions per thread) are two I/O drivers of this one
// implementation, so framing limits, part reassembly and error mapping live here only.
#pragma once

#include <cstdint>
#include <cstring>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "common/status.h"
#include "proto/mocast.pb.h"

namespace mocast::client {

// A session's settings (Subscribe). 0 disables a limit; k <= 1 disables frame skipping.
struct StreamSettings {
  double target_kg = 0;
  uint64_t byte_budget = 0;
  uint32_t k1 = 1, k2 = 1;
  uint64_t bandwidth_bps = 0;
};

struct StreamEvent {
  enum class Kind {
    kNone,   // nothing complete yet (more bytes needed, or a timeout passed)
    kBase,   // payload = the whole base packet
    kChunk,  // payload = the whole chunk `chunk_index`
    kEnd,    // end of a run of the stream
    kError,  // a non-fatal server error (fatal ones come back as a Status)
  };
  Kind kind = Kind::kNone;
  uint32_t chunk_index = 0;  // 0 for the base
  std::vector<uint8_t> payload;  // empty when the reader does not keep payloads
  uint64_t payload_bytes = 0;    // size of the whole payload (kept or not)
  float kg_after = 0;        // recorded KG error after this payload (server's RD table)
  float significant_fraction = 0;
  wire::EndOfStream end;
  wire::Error error;
};

// The messages a client sends.
wire::ClientMessage hello_message(const std::string& software);
wire::ClientMessage subscribe_message(const std::string& name, const StreamSettings& settings,
                                      uint32_t resume_from_chunk);
wire::ClientMessage stop_message();
wire::ClientMessage continue_message();
// Unset optionals keep their value on the server.
wire::ClientMessage update_settings_message(std::optional<double> target_kg, std::optional<uint64_t> byte_budget,
                                            std::optional<uint64_t> bandwidth_bps);

// The Status a fatal server Error maps to (kVersion, kParse, kIo for retryable ones such as
// OVERLOADED or SHUTTING_DOWN, kInvalid otherwise).
Status server_error_status(const wire::Error& error);

// ok when `reply` is a Welcome of our protocol version; otherwise kVersion, kParse (not a
// mocast server) or the mapped server error. `where` names the server in messages.
Status check_welcome(const wire::ServerMessage& reply, const std::string& where);

// Incremental reader of one connection's server-to-client byte stream. Bytes go in with
// prepare()/commit() (the socket reads straight into the reader's buffer); whole messages come
// out of take_message(), and to_event() reassembles payload parts into StreamEvents. Any
// protocol violation is a Status (kParse) after which the reader must be reset(). Not
// thread-safe; one reader per connection.
class ServerReader {
 public:
  // keep_payloads = false: events carry only payload sizes (a load generator that counts
  // bytes); the parts are not copied together.
  explicit ServerReader(bool keep_payloads = true) : keep_payloads_(keep_payloads) {}

  // Room for at least `min_bytes` at the end of the buffer; write into it, then commit() what
  // was written. Grows to whole frames only (the length header says how much is coming).
  uint8_t* prepare(size_t min_bytes, size_t* room);
  void commit(size_t n) { end_ += n; }

  // One whole message, if buffered: true and *out set; false when more bytes are needed.
  // kParse for a frame over kMaxFrameBytes or one that is not a ServerMessage.
  StatusOr<bool> take_message(wire::ServerMessage* out);

  // Feeds one message into the payload reassembly. Returns an event of kind kNone while a
  // payload is incomplete (and for a late Catalog); kBase/kChunk once all parts are in; kEnd
  // and non-fatal kError as they come. A fatal server Error comes back as its mapped Status;
  // parts out of order or of inconsistent sizes as kParse.
  StatusOr<StreamEvent> to_event(wire::ServerMessage& message);

  // A new subscription: drops any half-assembled payload (bytes buffered stay).
  void restart_payload() { assembling_ = false; }
  // A new connection: drops the buffered bytes and any half-assembled payload.
  void reset();
  // Payload bytes of complete payloads since construction.
  uint64_t payload_bytes() const { return payload_bytes_; }
  // Bytes allocated for buffering (the load generator reports its memory per session).
  size_t buffer_capacity() const { return capacity_; }

 private:
  StatusOr<bool> add_part(bool base, uint32_t index, uint64_t total, uint32_t part, uint32_t count,
                          const std::string& data);

  bool keep_payloads_;
  // Received, not yet parsed: [begin_, end_) of buf_ (default-initialised bytes: no zeroing).
  std::unique_ptr<uint8_t[]> buf_;
  size_t capacity_ = 0, begin_ = 0, end_ = 0;
  uint64_t payload_bytes_ = 0;

  // Reassembly of the payload in progress.
  bool assembling_ = false;
  bool assembling_base_ = false;
  uint32_t assembling_index_ = 0;
  uint64_t assembling_total_ = 0, assembled_ = 0;
  uint32_t next_part_ = 0, part_count_ = 0;
  std::vector<uint8_t> payload_;
};

}  // namespace mocast::client
