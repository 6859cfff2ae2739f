// Where the viewer's bytes come from: a base packet, then refinement chunks in order, each with
// the KG error the stream reports after it. Two implementations: FileSource (an encoded file
// played as if it arrived at a chosen bandwidth) and NetworkSource (the streaming protocol).
// Both feed the same progressive path (DecodeWorker), so the file source is a faithful stand-in
// for the network in tests and demos.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace mocast::viewer {

// A session's settings as the viewer offers them. 0 disables a limit; k <= 1 disables frame
// skipping (codec/stream_layout.h FrameSkip).
struct SourceSettings {
  double target_kg = 0;        // > 0: the stream stops after the first chunk reporting <= this
  uint64_t bandwidth_bps = 0;  // > 0: bits per second of payload
  uint32_t k1 = 1, k2 = 1;
};

struct SourceEvent {
  enum class Kind {
    kBase,   // payload = the whole base packet; a new stream starts (after restart() too)
    kChunk,  // payload = refinement chunk `chunk_index` (1-based, in order)
    kEnd,    // a run of the stream ended; `message` says why; resume() may continue it
    kError,  // `message`; `fatal` = the source delivers nothing more
  };
  Kind kind = Kind::kChunk;
  uint32_t chunk_index = 0;
  std::vector<uint8_t> payload;
  float kg_after = 0;  // the stream's reported KG error (percent) after this payload
  std::string message;
  bool fatal = false;
  bool complete = false;  // kEnd: every chunk was sent (a resume has nothing to add)
};

// Called from one thread (the viewer's render thread); implementations never block it for
// long: poll() returns at once, commands are queued.
class StreamSource {
 public:
  virtual ~StreamSource() = default;
  // Everything that arrived since the last call, in order. Never blocks.
  virtual std::vector<SourceEvent> poll() = 0;
  // Payload bytes received so far over the whole session (restarts included), counting parts
  // of a payload still in flight where the source can tell: the measured-bandwidth input.
  virtual uint64_t bytes_received() const = 0;
  // "Stop here": the current chunk finishes, then a kEnd follows.
  virtual void stop() = 0;
  // "Continue": a stopped or quality-ended stream goes on after its last chunk.
  virtual void resume() = 0;
  // New settings for the running stream; unset values are kept. Frame skipping cannot change
  // mid-stream (the decoder is opened for it): use restart().
  virtual void update_settings(std::optional<double> target_kg, std::optional<uint64_t> bandwidth_bps) = 0;
  // Starts over from the base packet with frame skipping k1/k2 (a kBase event follows).
  virtual void restart(uint32_t k1, uint32_t k2) = 0;
  // One line for the panel and logs, e.g. "file pcow.mocast" or "127.0.0.1:5000 / pcow".
  virtual std::string description() const = 0;
};

}  // namespace mocast::viewer
