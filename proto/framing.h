// Framing of the mocast wire protocol (proto/mocast.proto): a 4-byte big-endian length, then
// one serialized message. Shared by the server, the client library and the load benchmark so
// that both ends agree on the constants.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include <google/protobuf/message_lite.h>

namespace mocast::wire {

// Version of the protocol, independent of the codec's format version. Bumped on any change an
// older peer would misread; peers refuse a mismatch in the handshake.
inline constexpr uint32_t kProtocolVersion = 1;
inline constexpr size_t kFrameHeaderBytes = 4;
// Largest frame body either side accepts; checked before the body is read.
inline constexpr uint32_t kMaxFrameBytes = 1u << 20;
// Largest payload slice (base packet or chunk bytes) in one BasePacket/Chunk message.
inline constexpr size_t kMaxPartBytes = 256 * 1024;

// The frame of `message`: header and body. The body must fit kMaxFrameBytes (asserted: senders
// control their message sizes).
std::string encode_frame(const google::protobuf::MessageLite& message);

// Reads the body length from a 4-byte header.
inline uint32_t decode_frame_length(const uint8_t* header) {
  return uint32_t(header[0]) << 24 | uint32_t(header[1]) << 16 | uint32_t(header[2]) << 8 | uint32_t(header[3]);
}

// Number of parts a payload of `bytes` goes in (at least one, so an empty payload still arrives).
inline uint32_t part_count(uint64_t bytes) {
  return bytes == 0 ? 1u : uint32_t((bytes + kMaxPartBytes - 1) / kMaxPartBytes);
}

}  // namespace mocast::wire
