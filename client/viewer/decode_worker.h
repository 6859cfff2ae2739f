// DecodeWorker: the progressive decoder on its own thread, so that the GFT basis rebuild of
// open() and every add_chunk + reconstruct never stall the render loop.
//
// The render thread submits payloads and picks up the newest Snapshot whenever it likes;
// snapshots are immutable and share every frame that did not change, so handing one over is
// a pointer swap and "which frames need uploading" is a pointer comparison per frame.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <glm/glm.hpp>

#include "codec/decoder.h"
#include "common/animation.h"
#include "common/status.h"

namespace mocast::viewer {

// One frame of the reconstruction with its vertex normals (N * 3 floats each).
struct FrameData {
  std::vector<float> positions;
  std::vector<float> normals;
};

// The parts of the stream layout the panel's colouring needs, per cluster and vertex (in the
// decoder's coded vertex numbering, which is also the numbering of the snapshot).
struct LayoutInfo {
  std::vector<uint32_t> cluster_of_frame;                 // F entries
  std::vector<std::vector<uint32_t>> segment_of_vertex;   // [cluster][vertex] -> segment index
  std::vector<std::vector<MotionClass>> class_of_vertex;  // [cluster][vertex]
  uint32_t num_segments = 0;
};

// What the decoder holds at one moment. Immutable once published.
struct Snapshot {
  uint64_t generation = 0;  // increases with every snapshot
  uint32_t stream = 0;      // increases with every base packet: the mesh may be a new one
  std::string name;
  float frame_rate = 30;
  uint32_t num_vertices = 0;
  uint32_t num_frames = 0;
  std::shared_ptr<const std::vector<uint32_t>> triangles;
  std::vector<std::shared_ptr<const FrameData>> frames;  // F entries, shared when unchanged
  std::shared_ptr<const LayoutInfo> layout;
  uint32_t chunks_decoded = 0;  // chunks the decoder holds, the base chunk included
  uint32_t chunk_count = 0;     // of the whole stream
  bool stream_ended = false;    // all chunks, or a truncated one
  uint64_t payload_bytes = 0;   // bytes fed to the decoder for this stream
  float kg_reported = 0;        // the stream's reported KG error after the last payload
  // Framing, from the base reconstruction so refinements never move the camera: the box over
  // all frames, the largest box diagonal of a single frame, and each frame's box centre (a
  // walking character's path is much longer than the character: the camera can follow it).
  BoundingBox box;
  double frame_extent = 0;
  std::shared_ptr<const std::vector<glm::vec3>> frame_centers;
  int up_axis = 1;  // the axis the mesh stands along in the first frame (up_axis_of_mesh)
  DecoderTimes times;
};

// Area-weighted vertex normals of one frame (unit length; zero for isolated vertices).
void compute_normals(const float* positions, uint32_t num_vertices, const std::vector<uint32_t>& triangles,
                     float* normals);

class DecodeWorker {
 public:
  // `threads` as DecoderOptions::threads (the basis rebuild).
  explicit DecodeWorker(int threads = 0);
  ~DecodeWorker();  // finishes the payload being decoded, drops the rest, joins
  DecodeWorker(const DecodeWorker&) = delete;
  DecodeWorker& operator=(const DecodeWorker&) = delete;

  // A base packet starts a new stream decoded with frame skipping `skip`; chunks queued before
  // it are dropped (they belong to the old stream).
  void submit_base(std::vector<uint8_t> payload, const FrameSkip& skip, float kg_after);
  // The next refinement chunk of the current stream.
  void submit_chunk(std::vector<uint8_t> payload, float kg_after);

  // The newest snapshot, or null before the first base packet is decoded. Thread safe.
  std::shared_ptr<const Snapshot> latest() const;
  // The first decode error of the current stream (ok when none). Chunks after an error are
  // ignored until the next base packet.
  Status error() const;
  // True while payloads wait or one is being decoded.
  bool busy() const;

 private:
  struct Job {
    bool base = false;
    std::vector<uint8_t> payload;
    FrameSkip skip;
    float kg_after = 0;
  };
  void run();
  // Reconstructs into anim_ and publishes a snapshot sharing unchanged frames with the last.
  void publish(float kg_reported);

  const int threads_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<Job> queue_;
  bool quit_ = false;
  bool working_ = false;
  std::shared_ptr<const Snapshot> latest_;
  Status error_;

  // Worker-thread state.
  ProgressiveDecoder decoder_;
  Animation anim_;
  uint64_t stream_bytes_ = 0;
  uint32_t stream_ = 0;
  uint64_t generation_ = 0;
  std::shared_ptr<const Snapshot> last_;  // the worker's own reference to what it published
  bool failed_ = false;

  std::thread thread_;  // last: started once everything above exists
};

}  // namespace mocast::viewer
