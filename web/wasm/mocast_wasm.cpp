// The C API of the WebAssembly decoder (web/page/mocast.js wraps it): one Session per stream a
// page watches, holding the container index, the progressive decoder, the stream policy
// (StreamRun, TokenBucket: the same decisions as client/http_stream.cpp) and the current
// reconstruction. Byte buffers are passed as (pointer, size) into the module's memory, which
// the caller allocates with malloc and frees. Every function that can fail returns 0 on success
// or the ErrorCode (common/status.h) and leaves the message in mc_error(). Safe on untrusted
// bytes: everything goes through the decoder's checked parsers.
//
// Single-threaded (no COOP/COEP needed): the decoder runs on a pool of one thread.
#include <emscripten/emscripten.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "codec/chunk_filter.h"
#include "codec/container.h"
#include "codec/decoder.h"
#include "codec/stream_policy.h"
#include "common/animation.h"
#include "common/metrics.h"
#include "common/status.h"

using namespace mocast;

namespace {

struct Session {
  std::string error;
  ContainerIndex index;
  bool indexed = false;
  ProgressiveDecoder decoder;
  FrameSkip skip;
  Animation anim;
  std::vector<float> frame;          // the last mc_reconstruct_frame() result
  std::vector<float> colors;         // clusters * N * 3, the last mc_colors() result
  // The chunk being fetched with frame skipping: its header and the ranges to fetch.
  ChunkHeader chunk_header;
  std::vector<ByteRange> ranges;
  StreamRun run;
  TokenBucket bucket;
};

int fail(Session* s, const Status& status) {
  s->error = status.to_string();
  return int(status.code());
}

// The viewer's colours (client/viewer/viewer_app.cpp): golden-angle hues per segment, fixed
// colours per motion class.
void segment_color(uint32_t segment, float* rgb) {
  const float h = std::fmod(float(segment) * 0.618034f, 1.0f) * 6.0f;
  const float sat = segment % 2 ? 0.55f : 0.75f;
  const float v = segment % 3 == 0 ? 0.95f : 0.8f;
  const float c = v * sat, x = c * (1 - std::fabs(std::fmod(h, 2.0f) - 1)), m = v - c;
  float r = 0, g = 0, b = 0;
  if (h < 1) r = c, g = x;
  else if (h < 2) r = x, g = c;
  else if (h < 3) g = c, b = x;
  else if (h < 4) g = x, b = c;
  else if (h < 5) r = x, b = c;
  else r = c, b = x;
  rgb[0] = r + m, rgb[1] = g + m, rgb[2] = b + m;
}

void class_color(MotionClass c, float* rgb) {
  switch (c) {
    case MotionClass::kDrastic: rgb[0] = 0.90f, rgb[1] = 0.30f, rgb[2] = 0.25f; return;
    case MotionClass::kGentle: rgb[0] = 0.95f, rgb[1] = 0.75f, rgb[2] = 0.30f; return;
    case MotionClass::kSteady: rgb[0] = 0.35f, rgb[1] = 0.55f, rgb[2] = 0.85f; return;
  }
  rgb[0] = rgb[1] = rgb[2] = 0.7f;
}

}  // namespace

extern "C" {

EMSCRIPTEN_KEEPALIVE Session* mc_new() { return new Session(); }
EMSCRIPTEN_KEEPALIVE void mc_free(Session* s) { delete s; }
EMSCRIPTEN_KEEPALIVE const char* mc_error(Session* s) { return s->error.c_str(); }

// --- Container index ------------------------------------------------------------------------

// Bytes of header and index, from the first bytes of a file: > 0, or -ErrorCode ("not a
// mocast stream" when the magic is wrong).
EMSCRIPTEN_KEEPALIVE int mc_header_size(Session* s, const uint8_t* data, int size) {
  StatusOr<size_t> need = container_header_size(data, size_t(size));
  if (!need.ok()) return -fail(s, need.status());
  return int(*need);
}

EMSCRIPTEN_KEEPALIVE int mc_read_index(Session* s, const uint8_t* data, int size) {
  StatusOr<ContainerIndex> index = read_container_index(data, size_t(size));
  if (!index.ok()) return fail(s, index.status());
  s->index = std::move(index).value();
  s->indexed = true;
  return 0;
}

EMSCRIPTEN_KEEPALIVE double mc_file_bytes(Session* s) { return double(s->index.file_bytes); }
EMSCRIPTEN_KEEPALIVE double mc_base_end(Session* s) { return double(s->index.base_end); }
// Payloads of the stream: the base packet (0) and every refinement chunk.
EMSCRIPTEN_KEEPALIVE int mc_chunk_count(Session* s) { return int(s->index.chunk_sections.size()); }
EMSCRIPTEN_KEEPALIVE double mc_chunk_offset(Session* s, int c) {
  return double(s->index.sections[s->index.chunk_sections[size_t(c)]].offset);
}
EMSCRIPTEN_KEEPALIVE double mc_chunk_length(Session* s, int c) {
  return double(s->index.sections[s->index.chunk_sections[size_t(c)]].length);
}

// --- Decoding -------------------------------------------------------------------------------

// Opens the decoder on the base packet (the file prefix [0, base_end)) for a session with
// frame skipping k1/k2.
EMSCRIPTEN_KEEPALIVE int mc_open(Session* s, const uint8_t* data, int size, int k1, int k2) {
  s->skip = {uint32_t(k1), uint32_t(k2)};
  DecoderOptions options;
  options.threads = 1;
  options.skip = s->skip;
  s->decoder = ProgressiveDecoder();
  if (Status st = s->decoder.open(data, size_t(size), options); !st.ok()) return fail(s, st);
  s->run = StreamRun(uint32_t(s->index.chunk_sections.size()), s->run.limits());
  std::vector<float> kg;
  for (const RdEntry& r : s->decoder.rd_table()) kg.push_back(r.kg_error);
  s->run.set_kg_after(std::move(kg));
  s->run.sent(uint64_t(size));  // the base packet is in
  return 0;
}

// With frame skipping, a chunk is fetched as its header (the first mc_chunk_probe_bytes()),
// then the ranges this returns: their count (read with mc_range_begin/end, offsets within the
// section), or -ErrorCode. Without skipping it is the whole section.
EMSCRIPTEN_KEEPALIVE int mc_chunk_probe_bytes() { return 256; }
EMSCRIPTEN_KEEPALIVE int mc_chunk_ranges(Session* s, int c, const uint8_t* head, int size) {
  const double length = mc_chunk_length(s, c);
  StatusOr<ChunkHeader> h = read_chunk_header(head, size_t(size), s->decoder.is_open() ? s->decoder.layout().units().size() : 0);
  if (!h.ok()) return -fail(s, h.status().with_context("chunk " + std::to_string(c)));
  uint64_t lanes = 0;
  for (uint64_t n : h->lane_bytes) lanes += n;
  if (h->flags != 0 || h->data_offset + lanes != uint64_t(length)) {
    return -fail(s, make_error(ErrorCode::kCorrupt, "chunk " + std::to_string(c) + ": lane table does not match its length"));
  }
  s->chunk_header = *h;
  s->ranges = sent_chunk_ranges(*h, uint64_t(length), s->skip);
  return int(s->ranges.size());
}
EMSCRIPTEN_KEEPALIVE double mc_range_begin(Session* s, int i) { return double(s->ranges[size_t(i)].begin); }
EMSCRIPTEN_KEEPALIVE double mc_range_end(Session* s, int i) { return double(s->ranges[size_t(i)].end); }
// Bytes the session receives of the chunk whose ranges were asked last (the payload's size).
EMSCRIPTEN_KEEPALIVE double mc_sent_size(Session* s, int c) {
  return double(sent_chunk_size(s->chunk_header, uint64_t(mc_chunk_length(s, c)), s->skip));
}

// Decodes the next refinement chunk. `data` is its whole CHNK section; with frame skipping,
// only the ranges of mc_chunk_ranges() need hold the file's bytes (the payload the server's
// ChunkFilter would send is rebuilt from them).
EMSCRIPTEN_KEEPALIVE int mc_add_chunk(Session* s, const uint8_t* data, int size) {
  Status st;
  if (s->skip.active()) {
    const std::vector<uint8_t> payload = sent_chunk(data, uint64_t(size), s->chunk_header, s->skip);
    st = s->decoder.add_chunk(payload.data(), payload.size());
  } else {
    st = s->decoder.add_chunk(data, size_t(size));
  }
  if (!st.ok()) return fail(s, st);
  return 0;
}

EMSCRIPTEN_KEEPALIVE int mc_chunks_received(Session* s) { return int(s->decoder.chunks_received()); }

// Rebuilds the reconstruction (only changed segments). Then mc_positions() points at
// num_frames * num_vertices * 3 floats, frame-major, valid until the next call.
EMSCRIPTEN_KEEPALIVE int mc_reconstruct(Session* s) {
  s->decoder.reconstruct(s->anim);
  return 0;
}
EMSCRIPTEN_KEEPALIVE const float* mc_positions(Session* s) { return s->anim.positions.data(); }
// Frame f alone, as mc_reconstruct() would give it (the viewer's first picture, drawn before the
// whole animation is synthesised); then mc_frame_positions() points at num_vertices * 3 floats,
// valid until the next call.
EMSCRIPTEN_KEEPALIVE int mc_reconstruct_frame(Session* s, int f) {
  if (!s->decoder.is_open() || f < 0 || uint32_t(f) >= s->decoder.header().num_frames) {
    return fail(s, make_error(ErrorCode::kInvalid, "no frame " + std::to_string(f)));
  }
  s->decoder.reconstruct_frame(uint32_t(f), s->frame);
  return 0;
}
EMSCRIPTEN_KEEPALIVE const float* mc_frame_positions(Session* s) { return s->frame.data(); }
// The box of the whole animation that META declares (axis 0-2: min, 3-5: max).
EMSCRIPTEN_KEEPALIVE double mc_box(Session* s, int i) {
  const StreamHeader& h = s->decoder.header();
  return i < 3 ? h.box_min[size_t(i)] : h.box_max[size_t(i - 3)];
}
// The stream's triangles, counts and frame rate (valid once mc_open() succeeded).
EMSCRIPTEN_KEEPALIVE const uint32_t* mc_triangles(Session* s) { return s->decoder.triangles().data(); }
EMSCRIPTEN_KEEPALIVE int mc_num_vertices(Session* s) { return int(s->decoder.header().num_vertices); }
EMSCRIPTEN_KEEPALIVE int mc_num_frames(Session* s) { return int(s->decoder.header().num_frames); }
EMSCRIPTEN_KEEPALIVE int mc_num_triangles(Session* s) { return int(s->decoder.triangles().size() / 3); }
EMSCRIPTEN_KEEPALIVE double mc_frame_rate(Session* s) { return s->decoder.header().frame_rate; }
EMSCRIPTEN_KEEPALIVE double mc_spiht_seconds(Session* s) { return s->decoder.times().spiht_s; }
EMSCRIPTEN_KEEPALIVE double mc_basis_seconds(Session* s) { return s->decoder.times().basis_s; }

// The KG error (percent) the stream records after payload c (RDTB), or -1.
EMSCRIPTEN_KEEPALIVE double mc_kg_reported(Session* s, int c) {
  if (!s->decoder.is_open()) return -1.0;
  const auto& rd = s->decoder.rd_table();
  return c >= 0 && size_t(c) < rd.size() ? double(rd[size_t(c)].kg_error) : -1.0;
}
// The true KG error of the current reconstruction against `original` (same shape, frame-major).
EMSCRIPTEN_KEEPALIVE double mc_kg_against(Session* s, const float* original, int floats) {
  if (size_t(floats) != s->anim.positions.size()) return -1.0;
  return kg_error(original, s->anim.positions.data(), s->anim.num_vertices, s->anim.num_frames);
}

// Per-vertex colours of every frame cluster (mode 0: by segment, 1: by motion class):
// clusters * num_vertices * 3 floats in the output vertex numbering; mc_cluster_of_frame()
// tells which set a frame uses.
EMSCRIPTEN_KEEPALIVE int mc_num_clusters(Session* s) { return int(s->decoder.layout().cluster_frames.size()); }
EMSCRIPTEN_KEEPALIVE int mc_cluster_of_frame(Session* s, int f) {
  const auto& c = s->decoder.layout().cluster_of_frame;
  return f >= 0 && size_t(f) < c.size() ? int(c[size_t(f)]) : 0;
}
EMSCRIPTEN_KEEPALIVE const float* mc_colors(Session* s, int mode) {
  const StreamLayout& layout = s->decoder.layout();
  const std::vector<uint32_t>& new_to_old = s->decoder.vertex_order();  // coded -> output (empty: the same)
  const size_t n = layout.num_vertices, clusters = layout.cluster_frames.size();
  s->colors.assign(clusters * n * 3, 0.7f);
  for (uint32_t seg = 0; seg < layout.segments.size(); ++seg) {
    const CodedSegment& cs = layout.segments[seg];
    if (cs.cluster >= clusters) continue;
    for (uint32_t v : cs.vertices) {
      if (v >= n) continue;
      const size_t out = new_to_old.empty() ? v : new_to_old[v];
      float* rgb = s->colors.data() + (cs.cluster * n + out) * 3;
      if (mode == 0) segment_color(seg, rgb);
      else class_color(cs.motion_class, rgb);
    }
  }
  return s->colors.data();
}

// --- Stream policy (codec/stream_policy.h) --------------------------------------------------

EMSCRIPTEN_KEEPALIVE void mc_set_limits(Session* s, double target_kg, double byte_budget) {
  s->run.limits().target_kg = target_kg;
  s->run.limits().byte_budget = uint64_t(byte_budget);
}
// The decision before payload mc_next_chunk() of `next_size` bytes: 0 go on, else StreamEnd.
EMSCRIPTEN_KEEPALIVE int mc_run_next(Session* s, double next_size) {
  return int(s->run.next([&](uint32_t) { return uint64_t(next_size); }));
}
EMSCRIPTEN_KEEPALIVE void mc_run_sent(Session* s, double bytes) { s->run.sent(uint64_t(bytes)); }
EMSCRIPTEN_KEEPALIVE int mc_next_chunk(Session* s) { return int(s->run.next_chunk()); }
EMSCRIPTEN_KEEPALIVE void mc_request_stop(Session* s) { s->run.request_stop(); }
EMSCRIPTEN_KEEPALIVE void mc_continue(Session* s) { s->run.continue_run(); }
EMSCRIPTEN_KEEPALIVE int mc_run_active(Session* s) { return s->run.active() ? 1 : 0; }
EMSCRIPTEN_KEEPALIVE const char* mc_end_name(int end) { return stream_end_name(StreamEnd(end)); }

// The bandwidth cap, on the page's clock (seconds): rate <= 0 unlimited. The page takes what
// each read brought and waits mc_wait_for(0) (the debt), as client/http_stream.cpp does.
EMSCRIPTEN_KEEPALIVE void mc_set_rate(Session* s, double bytes_per_s, double now) {
  s->bucket.set_rate(bytes_per_s, pacing_slice_bytes(bytes_per_s), now);
}
EMSCRIPTEN_KEEPALIVE double mc_wait_for(Session* s, double bytes, double now) { return s->bucket.wait_for(bytes, now); }
EMSCRIPTEN_KEEPALIVE void mc_take(Session* s, double bytes, double now) { s->bucket.take(bytes, now); }

}  // extern "C"
