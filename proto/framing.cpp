#include "proto/framing.h"

#include <cassert>

namespace mocast::wire {

std::string encode_frame(const google::protobuf::MessageLite& message) {
  const size_t body = message.ByteSizeLong();
  assert(body <= kMaxFrameBytes);
  std::string frame(kFrameHeaderBytes + body, '\0');
  frame[0] = char((body >> 24) & 0xFF);
  frame[1] = char((body >> 16) & 0xFF);
  frame[2] = char((body >> 8) & 0xFF);
  frame[3] = char(body & 0xFF);
  message.SerializeWithCachedSizesToArray(reinterpret_cast<uint8_t*>(frame.data() + kFrameHeaderBytes));
  return frame;
}

}  // namespace mocast::wire
