#include "client/viewer/decode_worker.h"

#include <cmath>
#include <cstring>
#include <limits>

#include "client/viewer/camera.h"
#include "common/limits.h"

namespace mocast::viewer {

void compute_normals(const float* p, uint32_t num_vertices, const std::vector<uint32_t>& triangles, float* n) {
  std::memset(n, 0, sizeof(float) * size_t(num_vertices) * 3);
  for (size_t t = 0; t + 2 < triangles.size(); t += 3) {
    const uint32_t a = triangles[t], b = triangles[t + 1], c = triangles[t + 2];
    if (a >= num_vertices || b >= num_vertices || c >= num_vertices) continue;
    const float* pa = p + size_t(a) * 3;
    const float* pb = p + size_t(b) * 3;
    const float* pc = p + size_t(c) * 3;
    const float u[3] = {pb[0] - pa[0], pb[1] - pa[1], pb[2] - pa[2]};
    const float v[3] = {pc[0] - pa[0], pc[1] - pa[1], pc[2] - pa[2]};
    // The unnormalised cross product weighs each face by its area: big faces dominate, which
    // keeps the shading of coarse reconstructions (many sliver faces) calm.
    const float f[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
    for (const uint32_t i : {a, b, c}) {
      for (int k = 0; k < 3; ++k) n[size_t(i) * 3 + k] += f[k];
    }
  }
  for (size_t i = 0; i < num_vertices; ++i) {
    float* q = n + i * 3;
    const float len = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2]);
    if (len > 0) {
      q[0] /= len;
      q[1] /= len;
      q[2] /= len;
    }
  }
}

DecodeWorker::DecodeWorker(int threads) : threads_(threads), thread_([this] { run(); }) {}

DecodeWorker::~DecodeWorker() {
  {
    std::lock_guard lock(mutex_);
    quit_ = true;
    queue_.clear();
  }
  wake_.notify_all();
  thread_.join();
}

void DecodeWorker::submit_base(std::vector<uint8_t> payload, const FrameSkip& skip, float kg_after) {
  {
    std::lock_guard lock(mutex_);
    queue_.clear();  // chunks of the previous stream are useless now
    queue_.push_back(Job{true, std::move(payload), skip, kg_after});
  }
  wake_.notify_all();
}

void DecodeWorker::submit_chunk(std::vector<uint8_t> payload, float kg_after) {
  {
    std::lock_guard lock(mutex_);
    queue_.push_back(Job{false, std::move(payload), {}, kg_after});
  }
  wake_.notify_all();
}

std::shared_ptr<const Snapshot> DecodeWorker::latest() const {
  std::lock_guard lock(mutex_);
  return latest_;
}

Status DecodeWorker::error() const {
  std::lock_guard lock(mutex_);
  return error_;
}

bool DecodeWorker::busy() const {
  std::lock_guard lock(mutex_);
  return working_ || !queue_.empty();
}

void DecodeWorker::run() {
  while (true) {
    std::deque<Job> batch;
    {
      std::unique_lock lock(mutex_);
      wake_.wait(lock, [this] { return quit_ || !queue_.empty(); });
      if (quit_) return;
      batch.swap(queue_);
      working_ = true;
    }
    // Chunks that arrived together are decoded together and reconstructed once: the inverse
    // GFT is the expensive part, and the viewer only shows the newest state anyway.
    bool pending = false;
    float kg = 0;
    for (Job& job : batch) {
      {
        std::lock_guard lock(mutex_);
        if (quit_) return;
      }
      if (job.base) {
        DecoderOptions options;
        options.skip = job.skip;
        options.threads = threads_;
        // The layout's segments are in the coded vertex numbering; decoding in that numbering
        // keeps colouring by segment a direct lookup (the viewer never needs the input order).
        options.restore_vertex_order = false;
        ProgressiveDecoder fresh;
        Status s = fresh.open(job.payload.data(), job.payload.size(), options);
        // The limits of every reader (common/limits.h), before reconstruct() allocates positions.
        if (s.ok()) {
          s = check_animation_size(fresh.header().num_vertices, fresh.header().num_frames, InputLimits{}, "stream");
        }
        ++stream_;
        if (!s.ok()) {
          failed_ = true;
          std::lock_guard lock(mutex_);
          error_ = s.with_context("base packet");
          continue;
        }
        decoder_ = std::move(fresh);
        failed_ = false;
        stream_bytes_ = job.payload.size();
        {
          std::lock_guard lock(mutex_);
          error_ = Status();
        }
        // The coarse animation goes on screen before any chunk queued behind it is decoded.
        publish(job.kg_after);
        pending = false;
        continue;
      }
      if (failed_ || !decoder_.is_open() || decoder_.stream_ended()) continue;
      Status s = decoder_.add_chunk(job.payload.data(), job.payload.size());
      if (!s.ok()) {
        failed_ = true;
        std::lock_guard lock(mutex_);
        error_ = s.with_context("chunk " + std::to_string(decoder_.chunks_received()));
        continue;
      }
      stream_bytes_ += job.payload.size();
      pending = true;
      kg = job.kg_after;
    }
    if (pending) publish(kg);
    std::lock_guard lock(mutex_);
    working_ = false;
  }
}

void DecodeWorker::publish(float kg_reported) {
  decoder_.reconstruct(anim_);
  auto snap = std::make_shared<Snapshot>();
  snap->generation = ++generation_;
  snap->stream = stream_;
  snap->name = decoder_.header().name;
  snap->frame_rate = anim_.frame_rate > 0 ? anim_.frame_rate : 30.0f;
  snap->num_vertices = anim_.num_vertices;
  snap->num_frames = anim_.num_frames;
  snap->chunks_decoded = decoder_.chunks_received();
  snap->chunk_count = decoder_.chunk_count();
  snap->stream_ended = decoder_.stream_ended();
  snap->payload_bytes = stream_bytes_;
  snap->kg_reported = kg_reported;
  snap->times = decoder_.times();

  const bool same_stream = last_ && last_->stream == stream_;
  if (same_stream) {
    snap->triangles = last_->triangles;
    snap->layout = last_->layout;
    snap->box = last_->box;
    snap->frame_extent = last_->frame_extent;
    snap->frame_centers = last_->frame_centers;
    snap->up_axis = last_->up_axis;
  } else {
    snap->triangles = std::make_shared<const std::vector<uint32_t>>(anim_.triangles);
    snap->box = bounding_box(anim_);
    auto centers = std::make_shared<std::vector<glm::vec3>>(anim_.num_frames);
    for (uint32_t f = 0; f < anim_.num_frames; ++f) {
      glm::vec3 lo(std::numeric_limits<float>::max()), hi(-std::numeric_limits<float>::max());
      for (uint32_t v = 0; v < anim_.num_vertices; ++v) {
        const glm::vec3 p(anim_.vertex(f, v)[0], anim_.vertex(f, v)[1], anim_.vertex(f, v)[2]);
        lo = glm::min(lo, p);
        hi = glm::max(hi, p);
      }
      if (anim_.num_vertices == 0) lo = hi = glm::vec3(0.0f);
      (*centers)[f] = 0.5f * (lo + hi);
      snap->frame_extent = std::max(snap->frame_extent, double(glm::length(hi - lo)));
    }
    snap->frame_centers = std::move(centers);
    if (anim_.num_frames > 0) snap->up_axis = up_axis_of_mesh(anim_.frame(0), anim_.num_vertices);
    auto info = std::make_shared<LayoutInfo>();
    const StreamLayout& layout = decoder_.layout();
    info->cluster_of_frame = layout.cluster_of_frame;
    info->num_segments = uint32_t(layout.segments.size());
    const size_t clusters = layout.cluster_frames.size();
    info->segment_of_vertex.assign(clusters, std::vector<uint32_t>(anim_.num_vertices, 0));
    info->class_of_vertex.assign(clusters, std::vector<MotionClass>(anim_.num_vertices, MotionClass::kDrastic));
    for (uint32_t s = 0; s < layout.segments.size(); ++s) {
      const CodedSegment& seg = layout.segments[s];
      if (seg.cluster >= clusters) continue;
      for (const uint32_t v : seg.vertices) {
        if (v >= anim_.num_vertices) continue;
        info->segment_of_vertex[seg.cluster][v] = s;
        info->class_of_vertex[seg.cluster][v] = seg.motion_class;
      }
    }
    snap->layout = std::move(info);
  }

  const size_t floats = size_t(anim_.num_vertices) * 3;
  snap->frames.resize(anim_.num_frames);
  for (uint32_t f = 0; f < anim_.num_frames; ++f) {
    const float* p = anim_.frame(f);
    if (same_stream && f < last_->frames.size() &&
        std::memcmp(last_->frames[f]->positions.data(), p, floats * sizeof(float)) == 0) {
      snap->frames[f] = last_->frames[f];  // unchanged: no copy, no normals, no upload
      continue;
    }
    auto frame = std::make_shared<FrameData>();
    frame->positions.assign(p, p + floats);
    frame->normals.resize(floats);
    compute_normals(p, anim_.num_vertices, *snap->triangles, frame->normals.data());
    snap->frames[f] = std::move(frame);
  }
  last_ = snap;
  std::lock_guard lock(mutex_);
  latest_ = std::move(snap);
}

}  // namespace mocast::viewer
