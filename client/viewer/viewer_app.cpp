#include "client/viewer/viewer_app.h"

#include <algorithm>
#include <cmath>

#include "common/metrics.h"

namespace mocast::viewer {

const char* color_mode_name(ColorMode mode) {
  switch (mode) {
    case ColorMode::kShaded: return "shaded";
    case ColorMode::kSegment: return "segment";
    case ColorMode::kMotionClass: return "motion class";
  }
  return "?";
}

glm::vec3 segment_color(uint32_t segment) {
  // Golden-angle hue steps keep consecutive segments (often neighbours on the mesh) apart;
  // saturation and value alternate a little for more distinct colours.
  const float h = std::fmod(float(segment) * 0.618034f, 1.0f) * 6.0f;
  const float s = segment % 2 ? 0.55f : 0.75f;
  const float v = segment % 3 == 0 ? 0.95f : 0.8f;
  const float c = v * s, x = c * (1 - std::fabs(std::fmod(h, 2.0f) - 1)), m = v - c;
  glm::vec3 rgb;
  if (h < 1) rgb = {c, x, 0};
  else if (h < 2) rgb = {x, c, 0};
  else if (h < 3) rgb = {0, c, x};
  else if (h < 4) rgb = {0, x, c};
  else if (h < 5) rgb = {x, 0, c};
  else rgb = {c, 0, x};
  return rgb + glm::vec3(m);
}

glm::vec3 motion_class_color(MotionClass c) {
  switch (c) {
    case MotionClass::kDrastic: return {0.90f, 0.30f, 0.25f};
    case MotionClass::kGentle: return {0.95f, 0.75f, 0.30f};
    case MotionClass::kSteady: return {0.35f, 0.55f, 0.85f};
  }
  return {0.7f, 0.7f, 0.7f};
}

ViewerApp::ViewerApp(std::unique_ptr<StreamSource> source, const SourceSettings& settings, const AppOptions& options)
    : source_(std::move(source)),
      settings_(settings),
      options_(options),
      worker_(options.decoder_threads),
      color_mode_(options.color_mode),
      frame_(options.start_frame),
      paused_(options.paused) {
  settings_.k1 = std::max(1u, settings_.k1);
  settings_.k2 = std::max(1u, settings_.k2);
  stats_.source = source_->description();
  update_stats();
}

void ViewerApp::handle(SourceEvent& event) {
  switch (event.kind) {
    case SourceEvent::Kind::kBase:
      received_ = 1;
      stream_bytes_ = event.payload.size();
      kg_reported_ = event.kg_after;
      have_kg_ = true;
      limit_reached_ = options_.chunk_limit == 0;
      ended_ = false;
      end_message_.clear();
      base_pending_ = true;
      worker_.submit_base(std::move(event.payload), FrameSkip{settings_.k1, settings_.k2}, event.kg_after);
      if (limit_reached_) source_->stop();
      break;
    case SourceEvent::Kind::kChunk:
      // Past the limit (a chunk already in flight when we said stop) it is not ours to show.
      if (limit_reached_ || received_ == 0) break;
      ++received_;
      stream_bytes_ += event.payload.size();
      kg_reported_ = event.kg_after;
      worker_.submit_chunk(std::move(event.payload), event.kg_after);
      if (received_ - 1 >= options_.chunk_limit) {
        limit_reached_ = true;
        source_->stop();
      }
      break;
    case SourceEvent::Kind::kEnd:
      ended_ = true;
      end_message_ = event.message;
      break;
    case SourceEvent::Kind::kError:
      source_error_ = event.message;
      if (event.fatal) source_failed_ = true;
      break;
  }
}

void ViewerApp::update(double dt, Renderer& renderer) {
  dt = std::clamp(dt, 0.0, 0.25);
  clock_ += dt;
  for (SourceEvent& e : source_->poll()) handle(e);

  std::shared_ptr<const Snapshot> newest = worker_.latest();
  if (newest && newest != shown_) adopt(std::move(newest), renderer);

  if (shown_ && shown_->num_frames > 0) {
    const uint32_t n = shown_->num_frames;
    if (pending_step_ != 0) {
      const int64_t f = (int64_t(frame_) + pending_step_) % int64_t(n);
      frame_ = uint32_t(f < 0 ? f + n : f);
      phase_ = 0;
      pending_step_ = 0;
    } else if (!paused_) {
      phase_ += dt * shown_->frame_rate;
      const uint64_t advance = uint64_t(phase_);
      phase_ -= double(advance);
      frame_ = uint32_t((frame_ + advance) % n);
    }
    upload(renderer);
    if (colors_dirty_) update_colors(renderer);
  }

  samples_.emplace_back(clock_, source_->bytes_received());
  while (samples_.size() > 2 && samples_.front().first < clock_ - 2.0) samples_.pop_front();
  update_stats();
}

void ViewerApp::adopt(std::shared_ptr<const Snapshot> snap, Renderer& renderer) {
  if (!have_mesh_ || snap->stream != mesh_stream_ || !shown_ || snap->num_vertices != shown_->num_vertices ||
      snap->num_frames != shown_->num_frames) {
    base_pending_ = false;
    const bool first = !have_mesh_;
    const bool same_shape = shown_ && snap->num_vertices == shown_->num_vertices &&
                            snap->num_frames == shown_->num_frames;
    renderer.set_mesh(snap->num_vertices, snap->num_frames, *snap->triangles);
    uploaded_.assign(snap->num_frames, nullptr);
    have_mesh_ = true;
    mesh_stream_ = snap->stream;
    colors_dirty_ = true;
    // A restart with new k1/k2 is the same animation: keep the camera where the user put it.
    if (first || !same_shape) framing_pending_ = true;
    if (snap->num_frames > 0) frame_ = std::min(frame_, snap->num_frames - 1);
  }
  shown_ = std::move(snap);
}

void ViewerApp::upload(Renderer& renderer) {
  const uint32_t n = shown_->num_frames;
  const uint64_t frame_bytes = uint64_t(shown_->num_vertices) * 6 * sizeof(float);
  uint64_t spent = 0;
  // The frame on screen first, then the ones playback reaches next: a refinement shows up
  // where the user looks, and the rest follows over the next updates.
  for (uint32_t i = 0; i < n; ++i) {
    const uint32_t f = (frame_ + i) % n;
    if (uploaded_[f] == shown_->frames[f]) continue;
    // At least one frame per update, so even a budget below a frame's size makes progress.
    if (spent > 0 && spent + frame_bytes > options_.upload_budget_bytes) break;
    renderer.upload_frame(f, shown_->frames[f]->positions.data(), shown_->frames[f]->normals.data());
    uploaded_[f] = shown_->frames[f];
    spent += frame_bytes;
  }
}

void ViewerApp::update_colors(Renderer& renderer) {
  colors_dirty_ = false;
  if (color_mode_ == ColorMode::kShaded || !shown_->layout) return;
  const LayoutInfo& info = *shown_->layout;
  const uint32_t nv = shown_->num_vertices;
  const uint32_t sets = uint32_t(info.segment_of_vertex.size());
  std::vector<float> rgb(size_t(sets) * nv * 3);
  for (uint32_t c = 0; c < sets; ++c) {
    for (uint32_t v = 0; v < nv; ++v) {
      const glm::vec3 col = color_mode_ == ColorMode::kSegment ? segment_color(info.segment_of_vertex[c][v])
                                                               : motion_class_color(info.class_of_vertex[c][v]);
      float* out = rgb.data() + (size_t(c) * nv + v) * 3;
      out[0] = col.r;
      out[1] = col.g;
      out[2] = col.b;
    }
  }
  renderer.set_color_sets(sets, rgb);
}

void ViewerApp::draw(Renderer& renderer, const OrbitCamera& camera, int width, int height) const {
  if (!has_picture()) return;
  DrawParams p;
  p.view = camera.view();
  p.projection = camera.projection(double(width) / double(std::max(1, height)));
  p.frame = frame_;
  p.viewport_width = width;
  p.viewport_height = height;
  if (color_mode_ != ColorMode::kShaded && shown_->layout && frame_ < shown_->layout->cluster_of_frame.size()) {
    p.color_set = int(shown_->layout->cluster_of_frame[frame_]);
  }
  renderer.draw(p);
}

bool ViewerApp::has_picture() const {
  return shown_ && shown_->num_frames > 0 && frame_ < uploaded_.size() && uploaded_[frame_] != nullptr;
}

bool ViewerApp::settled() const {
  if (!shown_ && !failed()) return false;
  const bool done = limit_reached_ || ended_ || failed();
  if (!done || worker_.busy() || worker_.latest() != shown_) return false;
  if (!shown_) return true;
  for (uint32_t f = 0; f < shown_->num_frames; ++f) {
    if (uploaded_[f] != shown_->frames[f]) return false;
  }
  return true;
}

bool ViewerApp::take_new_framing(BoundingBox* box, bool follow) {
  if (!framing_pending_ || !shown_) return false;
  framing_pending_ = false;
  *box = shown_->box;
  if (follow) {
    const glm::vec3 c = follow_point();
    const double h = 0.5 * shown_->frame_extent / std::sqrt(3.0);  // a cube of that diagonal
    box->min = {c.x - h, c.y - h, c.z - h};
    box->max = {c.x + h, c.y + h, c.z + h};
  }
  return true;
}

glm::vec3 ViewerApp::follow_point() const {
  if (!shown_ || !shown_->frame_centers || frame_ >= shown_->frame_centers->size()) return glm::vec3(0.0f);
  return (*shown_->frame_centers)[frame_];
}

void ViewerApp::stop_stream() {
  stopped_by_user_ = true;
  source_->stop();
}

void ViewerApp::continue_stream() {
  stopped_by_user_ = false;
  // The chunk limit belongs to screenshots; a person pressing "continue" means it.
  limit_reached_ = false;
  options_.chunk_limit = std::numeric_limits<uint32_t>::max();
  ended_ = false;
  source_->resume();
}

void ViewerApp::set_target_kg(double kg) {
  settings_.target_kg = std::max(0.0, kg);
  source_->update_settings(settings_.target_kg, std::nullopt);
}

void ViewerApp::set_bandwidth(uint64_t bps) {
  settings_.bandwidth_bps = bps;
  source_->update_settings(std::nullopt, bps);
}

void ViewerApp::set_frame_skip(uint32_t k1, uint32_t k2) {
  k1 = std::max(1u, k1);
  k2 = std::max(1u, k2);
  if (k1 == settings_.k1 && k2 == settings_.k2) return;
  settings_.k1 = k1;
  settings_.k2 = k2;
  received_ = 0;  // chunks of the old stream still arriving are dropped in handle()
  ended_ = false;
  limit_reached_ = false;
  source_->restart(k1, k2);
}

void ViewerApp::set_color_mode(ColorMode mode) {
  if (mode == color_mode_) return;
  color_mode_ = mode;
  colors_dirty_ = true;
}

void ViewerApp::update_stats() {
  AppStats& s = stats_;
  s.source = source_->description();
  s.bytes_received = source_->bytes_received();
  s.stream_bytes = stream_bytes_;
  s.kg_reported = kg_reported_;
  s.have_kg = have_kg_;
  s.chunks_received = received_;
  s.paused = paused_;
  s.frame = frame_;
  s.decoding = worker_.busy();
  s.ended = ended_;
  const Status err = worker_.error();
  s.error = !err.ok() ? err.to_string() : source_error_;
  if (samples_.size() >= 2 && samples_.back().first > samples_.front().first) {
    s.bandwidth_bps = double(samples_.back().second - samples_.front().second) * 8.0 /
                      (samples_.back().first - samples_.front().first);
  }
  if (shown_) {
    s.chunks_decoded = shown_->chunks_decoded;
    s.chunk_count = shown_->chunk_count;
    s.num_frames = shown_->num_frames;
    s.num_vertices = shown_->num_vertices;
    s.num_triangles = uint32_t(shown_->triangles->size() / 3);
    s.frame_rate = shown_->frame_rate;
    s.bpvf = bits_per_vertex_frame(stream_bytes_, shown_->num_vertices, shown_->num_frames);
    s.basis_s = shown_->times.basis_s;
    s.spiht_s = shown_->times.spiht_s;
    s.reconstruct_s = shown_->times.reconstruct_s;
    uint32_t pending = 0;
    for (uint32_t f = 0; f < shown_->num_frames && f < uploaded_.size(); ++f) pending += uploaded_[f] != shown_->frames[f];
    s.frames_to_upload = pending;
  }
  if (source_failed_) s.state = "failed";
  else if (!err.ok()) s.state = "decode error";
  else if (received_ == 0) s.state = "waiting for the base packet";
  else if (base_pending_) s.state = "rebuilding the bases";
  else if (limit_reached_ && !ended_) s.state = "chunk limit reached";
  else if (ended_) s.state = "ended: " + end_message_;
  else if (stopped_by_user_) s.state = "stopping";
  else s.state = "streaming";
}

}  // namespace mocast::viewer
