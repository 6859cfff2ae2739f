// ViewerApp: the viewer's refinement logic, independent of any window or GPU.
//
// One update() per frame of the program's loop (STYLE.md, polyscope): drain the source, hand
// its payloads to the decode worker, adopt the newest reconstruction, advance playback, and
// upload the frames that changed. Playback never restarts on a refinement: the frame index and
// the clock carry over, and only frames whose positions changed are uploaded again, within a
// per-update byte budget so a large refinement never stalls the frame rate (the frame on
// screen always goes first).
#pragma once

#include <cstdint>
#include <deque>
#include <limits>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "client/viewer/camera.h"
#include "client/viewer/decode_worker.h"
#include "client/viewer/renderer.h"
#include "client/viewer/source.h"

namespace mocast::viewer {

enum class ColorMode { kShaded, kSegment, kMotionClass };
const char* color_mode_name(ColorMode mode);

struct AppOptions {
  // Refinement chunks (after the base) to accept per stream; then the app says "stop here"
  // and drops anything more (the --after-chunks of screenshots).
  uint32_t chunk_limit = std::numeric_limits<uint32_t>::max();
  int decoder_threads = 0;
  uint64_t upload_budget_bytes = 24u << 20;  // per update; the current frame is always uploaded
  bool paused = false;
  uint32_t start_frame = 0;
  ColorMode color_mode = ColorMode::kShaded;
};

// What the panel shows. Bytes are payload bytes (what a server sends).
struct AppStats {
  std::string source;
  std::string state;                 // "waiting for the base packet", "streaming", "stopped", ...
  std::string error;                 // a decode or source error, empty when none
  uint64_t bytes_received = 0;       // over the session
  uint64_t stream_bytes = 0;         // of the current stream (since its base packet)
  double bpvf = 0;                   // stream_bytes in bits per vertex per frame
  float kg_reported = 0;             // the stream's KG error after the last payload received
  bool have_kg = false;
  uint32_t chunks_received = 0;      // payloads of this stream, the base counting as one
  uint32_t chunks_decoded = 0;       // of those, in the picture on screen
  uint32_t chunk_count = 0;          // 0 until the base is decoded
  double bandwidth_bps = 0;          // measured over the last two seconds
  uint32_t frame = 0, num_frames = 0, num_vertices = 0, num_triangles = 0;
  float frame_rate = 0;
  bool paused = false, decoding = false, ended = false;
  uint32_t frames_to_upload = 0;     // changed frames not yet on the renderer
  double basis_s = 0, spiht_s = 0, reconstruct_s = 0;
};

class ViewerApp {
 public:
  // `settings` are the ones the source was created with (the panel starts from them).
  ViewerApp(std::unique_ptr<StreamSource> source, const SourceSettings& settings, const AppOptions& options = {});

  // One tick, `dt` seconds after the previous one (clamped to a quarter second so a stall
  // never skips a run of frames).
  void update(double dt, Renderer& renderer);
  // Draws the current frame; nothing before the first reconstruction is uploaded.
  void draw(Renderer& renderer, const OrbitCamera& camera, int width, int height) const;

  // Playback. Steps apply at the next update() (the frame shown must be uploaded first).
  void toggle_pause() { paused_ = !paused_; }
  void set_paused(bool paused) { paused_ = paused; }
  void step(int delta) { pending_step_ += delta; }
  // Stream control, forwarded to the source.
  void stop_stream();
  void continue_stream();
  void set_target_kg(double kg);
  void set_bandwidth(uint64_t bps);
  // k1/k2 need a decoder opened for them: the stream starts over from its base packet, and
  // playback keeps its frame.
  void set_frame_skip(uint32_t k1, uint32_t k2);
  void set_color_mode(ColorMode mode);

  ColorMode color_mode() const { return color_mode_; }
  const SourceSettings& settings() const { return settings_; }
  const AppStats& stats() const { return stats_; }
  uint32_t frame() const { return frame_; }
  bool paused() const { return paused_; }
  // The reconstruction on screen (null before the base packet is decoded).
  const std::shared_ptr<const Snapshot>& snapshot() const { return shown_; }
  // A picture can be drawn: a reconstruction is adopted and its current frame uploaded.
  bool has_picture() const;
  // Nothing more will change without a command: the stream ended, failed or hit the chunk
  // limit; the worker is idle; its newest snapshot is adopted and fully uploaded. Screenshots
  // wait for this.
  bool settled() const;
  // True once per new stream, with the box to frame the camera on (the base reconstruction's,
  // so refinements never move the camera). With `follow`, a box of the largest single-frame
  // extent around the current frame's centre (see follow_point), else the box of all frames.
  bool take_new_framing(BoundingBox* box, bool follow = false);
  // The centre of the current frame's box in the base reconstruction (a camera that follows a
  // walking character looks here). Zero before the base is decoded.
  glm::vec3 follow_point() const;
  // A fatal source error or a decode error: the picture cannot get better.
  bool failed() const { return source_failed_ || !worker_.error().ok(); }

 private:
  void handle(SourceEvent& event);
  void adopt(std::shared_ptr<const Snapshot> snap, Renderer& renderer);
  void upload(Renderer& renderer);
  void update_colors(Renderer& renderer);
  void update_stats();

  std::unique_ptr<StreamSource> source_;
  SourceSettings settings_;
  AppOptions options_;
  DecodeWorker worker_;

  // Stream bookkeeping (since the last base packet).
  uint32_t received_ = 0;  // payloads, base included
  uint64_t stream_bytes_ = 0;
  float kg_reported_ = 0;
  bool have_kg_ = false;
  bool limit_reached_ = false;
  bool ended_ = false;
  bool source_failed_ = false;
  bool stopped_by_user_ = false;
  bool base_pending_ = false;  // a base packet was handed to the worker, its picture not yet adopted
  std::string end_message_;
  std::string source_error_;

  // What the renderer holds.
  std::shared_ptr<const Snapshot> shown_;
  uint32_t mesh_stream_ = 0;
  bool have_mesh_ = false;
  std::vector<std::shared_ptr<const FrameData>> uploaded_;  // per slot; shared_ptr pins identity
  bool colors_dirty_ = true;
  ColorMode color_mode_;
  bool framing_pending_ = false;

  // Playback.
  uint32_t frame_ = 0;
  double phase_ = 0;  // fraction of the current frame's display time already spent
  bool paused_ = false;
  int pending_step_ = 0;

  // Measured bandwidth: (time, bytes) samples of the last seconds.
  double clock_ = 0;
  std::deque<std::pair<double, uint64_t>> samples_;

  AppStats stats_;
};

// Colours of the segments (golden-angle hues, so neighbours in numbering differ) and of the
// motion classes. RGB in [0, 1].
glm::vec3 segment_color(uint32_t segment);
glm::vec3 motion_class_color(MotionClass c);

}  // namespace mocast::viewer
