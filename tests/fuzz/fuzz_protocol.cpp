// libFuzzer target for the protocol's message parsers: bytes from a hostile server through the
// client's ServerReader (framing, the 1 MiB frame cap, protobuf parsing, payload-part
// reassembly), cut into reads of the sizes the first bytes choose, as a socket delivers them;
// and the same bytes parsed as the server parses a client's frame (ClientMessage). Beyond "no
// crash, no sanitizer report": a payload event carries exactly the bytes it announces.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "client/protocol.h"
#include "proto/framing.h"

namespace {

[[noreturn]] void fail(const char* what) {
  std::fprintf(stderr, "fuzz_protocol: %s\n", what);
  std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  {
    mocast::wire::ClientMessage message;
    (void)message.ParseFromArray(data, int(size));
  }
  if (size < 1) return 0;
  const size_t step = size_t(data[0] % 64) + 1;  // bytes per read
  ++data;
  --size;
  mocast::client::ServerReader reader(true);
  size_t offset = 0;
  while (offset < size) {
    size_t room = 0;
    uint8_t* into = reader.prepare(1, &room);
    const size_t n = std::min({room, step, size - offset});
    std::memcpy(into, data + offset, n);
    reader.commit(n);
    offset += n;
    for (;;) {
      mocast::wire::ServerMessage message;
      mocast::StatusOr<bool> got = reader.take_message(&message);
      if (!got.ok()) return 0;  // a protocol violation: the connection would be dropped
      if (!*got) break;
      mocast::StatusOr<mocast::client::StreamEvent> event = reader.to_event(message);
      if (!event.ok()) return 0;
      if ((event->kind == mocast::client::StreamEvent::Kind::kBase ||
           event->kind == mocast::client::StreamEvent::Kind::kChunk) &&
          event->payload.size() != event->payload_bytes) {
        fail("a payload event's bytes differ from its announced size");
      }
    }
  }
  return 0;
}
