// The viewer's refinement logic without a window: sources, the decode worker and ViewerApp
// driven against MockRenderer. (The real program in a real window is the ctest
// viewer_screenshots, tests/viewer_screenshot_test.sh.)
//
// Built only with the viewer (MOCAST_BUILD_VIEWER): client/viewer/CMakeLists.txt links the
// viewer core into this test and defines MOCAST_HAVE_VIEWER.
#ifdef MOCAST_HAVE_VIEWER

#include <catch2/catch.hpp>

#include <chrono>
#include <cmath>
#include <cstring>
#include <thread>

#include "client/viewer/camera.h"
#include "client/viewer/decode_worker.h"
#include "client/viewer/file_source.h"
#include "client/viewer/mock_renderer.h"
#include "client/viewer/network_source.h"
#include "client/viewer/viewer_app.h"
#include "codec/decoder.h"
#include "codec/encoder.h"
#include "common/io.h"
#include "common/sample.h"

#ifdef MOCAST_HAVE_SERVER
#include "tests/nginx_fixture.h"
#include "server/catalog.h"
#include "server/server.h"
#endif

using namespace mocast;
using namespace mocast::viewer;

namespace {

// A short sample (60 frames) encoded with small chunks so the stream has several of them.
const std::vector<uint8_t>& sample_file() {
  static const std::vector<uint8_t> file = [] {
    SampleOptions so;
    so.walk_frames = 36;
    so.idle_frames = 12;
    so.walk_again_frames = 12;
    const Animation anim = make_sample_animation(so);
    EncodeOptions eo;
    eo.chunk_fraction = 0.15;
    StatusOr<std::vector<uint8_t>> f = encode_animation(anim, eo);
    REQUIRE(f.ok());
    return std::move(f).value();
  }();
  return file;
}

// The full decode in the viewer's numbering (coded order), with frame skipping `skip`.
Animation full_decode(const FrameSkip& skip = {}, uint32_t max_chunks = 0) {
  DecodeLimits limits;
  limits.options.restore_vertex_order = false;
  limits.options.skip = skip;
  limits.max_chunks = max_chunks;
  StatusOr<Animation> a = decode_file(sample_file(), limits);
  REQUIRE(a.ok());
  return std::move(a).value();
}

struct FakeClock {
  double now = 0;
  FileSource::Clock fn() {
    return [this] { return now; };
  }
};

std::unique_ptr<FileSource> open_source(const SourceSettings& settings, FakeClock* clock = nullptr) {
  auto s = FileSource::open(sample_file(), "sample.mocast", settings, clock ? clock->fn() : FileSource::Clock{});
  REQUIRE(s.ok());
  return std::move(s).value();
}

// Polls until a poll returns nothing (an unlimited source hands out one payload per poll).
std::vector<SourceEvent> drain(StreamSource& src) {
  std::vector<SourceEvent> all;
  for (std::vector<SourceEvent> ev = src.poll(); !ev.empty(); ev = src.poll()) {
    for (SourceEvent& e : ev) all.push_back(std::move(e));
  }
  return all;
}

// Runs updates (16 ms apart in app time) until `done` or a wall-clock timeout.
template <class Done>
bool run_until(ViewerApp& app, MockRenderer& r, Done done, double timeout_s = 120) {
  const auto start = std::chrono::steady_clock::now();
  while (!done()) {
    if (std::chrono::steady_clock::now() - start > std::chrono::duration<double>(timeout_s)) return false;
    app.update(0.016, r);
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return true;
}

// Max |a - b| over the positions of the mock's slots against an animation.
double max_diff(const MockRenderer& r, const Animation& a) {
  double m = 0;
  for (uint32_t f = 0; f < a.num_frames; ++f) {
    for (size_t i = 0; i < size_t(a.num_vertices) * 3; ++i) {
      m = std::max(m, double(std::fabs(r.positions[f][i] - a.frame(f)[i])));
    }
  }
  return m;
}

}  // namespace

TEST_CASE("file source: payloads arrive at the simulated bandwidth, in order") {
  FakeClock clock;
  SourceSettings settings;
  settings.bandwidth_bps = 800000;  // 100 kB/s
  auto src = open_source(settings, &clock);
  const uint32_t chunks = src->header().chunk_count;
  REQUIRE(chunks >= 3);
  const auto index = read_container_index(sample_file().data(), sample_file().size());
  REQUIRE(index.ok());

  CHECK(src->poll().empty());  // no time has passed: nothing carried yet
  // Just short of the base packet's bytes: still nothing, but the bytes in flight count.
  clock.now = double(index->base_end - 10) / 100000.0 + 1e-9;  // a hair past, against rounding down
  CHECK(src->poll().empty());
  CHECK(src->bytes_received() == index->base_end - 10);
  clock.now = double(index->base_end) / 100000.0 + 1e-6;
  std::vector<SourceEvent> ev = src->poll();
  REQUIRE(ev.size() == 1);
  CHECK(ev[0].kind == SourceEvent::Kind::kBase);
  CHECK(ev[0].payload.size() == index->base_end);
  CHECK(ev[0].kg_after == src->rd_table()[0].kg_error);

  // The whole file's time: every chunk in order, then the end.
  clock.now = double(sample_file().size()) / 100000.0 + 1;
  ev = src->poll();
  REQUIRE(ev.size() == chunks);  // chunks 1..n-1 and kEnd
  for (uint32_t i = 1; i < chunks; ++i) {
    CHECK(ev[i - 1].kind == SourceEvent::Kind::kChunk);
    CHECK(ev[i - 1].chunk_index == i);
    CHECK(ev[i - 1].kg_after == src->rd_table()[i].kg_error);
  }
  CHECK(ev.back().kind == SourceEvent::Kind::kEnd);
  CHECK(ev.back().complete);
  CHECK(src->bytes_received() == index->file_bytes);
}

TEST_CASE("file source: quality target, stop here, continue and a new bandwidth") {
  FakeClock clock;
  SourceSettings settings;
  settings.bandwidth_bps = 0;  // instant
  auto probe = open_source(settings);
  const std::vector<RdEntry> rd = probe->rd_table();
  REQUIRE(rd.size() >= 4);
  // A target met after chunk 2.
  settings.target_kg = (rd[2].kg_error + rd[1].kg_error) / 2;
  REQUIRE(rd[2].kg_error <= settings.target_kg);
  auto src = open_source(settings, &clock);
  std::vector<SourceEvent> ev = src->poll();
  CHECK(ev.size() == 1);  // unlimited: one payload per poll
  for (SourceEvent& e : drain(*src)) ev.push_back(std::move(e));
  REQUIRE(ev.size() == 4);  // base, 1, 2, end
  CHECK(ev[3].kind == SourceEvent::Kind::kEnd);
  CHECK(ev[3].message == "quality reached");
  CHECK_FALSE(ev[3].complete);
  CHECK(src->poll().empty());
  src->update_settings(0.0, 8000);  // no target; 1 kB/s
  src->resume();
  clock.now += 0.001;
  CHECK(src->poll().empty());  // chunk 3 needs far more than a byte
  src->stop();                 // chunk 3 is in flight: it finishes first
  clock.now += 1e6;
  ev = src->poll();
  REQUIRE(ev.size() == 2);
  CHECK(ev[0].chunk_index == 3);
  CHECK(ev[1].message == "stopped by the viewer");
  clock.now += 1e6;
  CHECK(src->poll().empty());  // stopped: the link carries nothing
}

TEST_CASE("file source: bad files are errors, not crashes") {
  std::vector<uint8_t> garbage(1000, 0x5a);
  CHECK_FALSE(FileSource::open(garbage, "g", {}).ok());
  std::vector<uint8_t> cut(sample_file().begin(), sample_file().begin() + 60);
  CHECK_FALSE(FileSource::open(cut, "c", {}).ok());
  const auto index = read_container_index(sample_file().data(), sample_file().size());
  REQUIRE(index.ok());
  std::vector<uint8_t> no_base(sample_file().begin(), sample_file().begin() + ptrdiff_t(index->base_end - 1));
  auto s = FileSource::open(no_base, "b", {});
  REQUIRE_FALSE(s.ok());
  CHECK(s.status().code() == ErrorCode::kTruncated);
  // Cut inside a refinement chunk: a valid, coarser stream.
  const SectionEntry& last = index->sections[index->chunk_sections.back()];
  std::vector<uint8_t> partial(sample_file().begin(), sample_file().begin() + ptrdiff_t(last.offset + last.length / 2));
  auto p = FileSource::open(partial, "p", {});
  REQUIRE(p.ok());
  const std::vector<SourceEvent> ev = drain(**p);
  REQUIRE(ev.size() == index->chunk_sections.size() + 1);
  CHECK(ev.back().kind == SourceEvent::Kind::kEnd);
}

TEST_CASE("app: the base shows first, refinements keep the frame and upload only changed frames") {
  FakeClock clock;
  SourceSettings settings;
  settings.bandwidth_bps = 400000;
  auto src = open_source(settings, &clock);
  FakeClock* c = &clock;
  AppOptions options;
  options.start_frame = 7;
  options.paused = true;
  ViewerApp app(std::move(src), settings, options);
  MockRenderer r;

  // Nothing before the base packet has arrived.
  app.update(0.016, r);
  CHECK_FALSE(app.has_picture());
  CHECK(app.stats().state == "waiting for the base packet");

  // The base only: the link time of the base packet.
  const auto index = read_container_index(sample_file().data(), sample_file().size());
  c->now = double(index->base_end) * 8 / 400000.0 + 1e-6;
  REQUIRE(run_until(app, r, [&] { return app.has_picture() && app.stats().frames_to_upload == 0; }));
  CHECK(r.mesh_sets == 1);
  CHECK(app.frame() == 7);
  CHECK(app.stats().chunks_received == 1);
  CHECK(app.stats().chunks_decoded == 1);
  CHECK(app.stats().bpvf > 0);
  const Animation base = full_decode({}, 1);
  CHECK(max_diff(r, base) == 0);
  BoundingBox box;
  CHECK(app.take_new_framing(&box, true));
  CHECK_FALSE(app.take_new_framing(&box));  // once per stream
  // Following: a box of one frame's size around the current frame's centre.
  const glm::vec3 centre = app.follow_point();
  CHECK(float(box.min[2] + box.max[2]) * 0.5f == Approx(centre.z));
  CHECK(box.diagonal() == Approx(app.snapshot()->frame_extent));
  CHECK(box.diagonal() < app.snapshot()->box.diagonal());
  const uint64_t uploads_after_base = r.uploads;
  CHECK(uploads_after_base == base.num_frames);

  // Everything else arrives; the frame index stays, the mesh is not rebuilt.
  c->now = 1e6;
  REQUIRE(run_until(app, r, [&] { return app.settled(); }));
  CHECK(app.frame() == 7);
  CHECK(r.mesh_sets == 1);
  CHECK(r.bad_draws == 0);
  CHECK(app.stats().chunks_decoded == app.stats().chunk_count);
  const Animation full = full_decode();
  CHECK(max_diff(r, full) == 0);
  // Uploads beyond the base's are exactly the frames that changed in some snapshot: never
  // more than one upload per frame per decoded snapshot.
  CHECK(r.uploads > uploads_after_base);
  for (uint32_t f = 0; f < full.num_frames; ++f) CHECK(r.uploads_per_frame[f] <= app.stats().chunk_count);
  CHECK(app.stats().ended);
  CHECK(app.stats().state == "ended: complete");

  // Normals agree with the positions of the slot.
  std::vector<float> n(size_t(full.num_vertices) * 3);
  compute_normals(full.frame(3), full.num_vertices, full.triangles, n.data());
  CHECK(r.normals[3] == n);

  // Playback: unpaused, one second of updates at 30 fps moves ~30 frames.
  app.set_paused(false);
  for (int i = 0; i < 60; ++i) app.update(1.0 / 60, r);
  const uint32_t expected = (7 + uint32_t(std::lround(full.frame_rate))) % full.num_frames;
  CHECK(std::abs(int(app.frame()) - int(expected)) <= 1);
  app.set_paused(true);
  const uint32_t at = app.frame();
  app.step(-1);
  app.update(0.016, r);
  CHECK(app.frame() == (at + full.num_frames - 1) % full.num_frames);
  app.step(+2);
  app.update(0.016, r);
  CHECK(app.frame() == (at + 1) % full.num_frames);
  app.draw(r, OrbitCamera{}, 640, 480);
  CHECK(r.drawn_frames.back() == app.frame());
}

TEST_CASE("app: a tiny upload budget spreads a refinement over updates, the shown frame first") {
  SourceSettings settings;  // instant
  AppOptions options;
  options.paused = true;
  options.start_frame = 20;
  options.upload_budget_bytes = 1;  // one frame per update: only the current one is forced
  ViewerApp app(open_source(settings), settings, options);
  MockRenderer r;
  REQUIRE(run_until(app, r, [&] { return app.has_picture(); }));
  // The first frame ever uploaded is the one on screen.
  CHECK(r.uploads_per_frame[20] >= 1);
  const uint64_t after_first = r.uploads;
  CHECK(after_first <= 2);  // at most the base's and a refinement's version of frame 20
  REQUIRE(run_until(app, r, [&] { return app.settled(); }));
  CHECK(r.bad_draws == 0);
  CHECK(max_diff(r, full_decode()) == 0);
}

TEST_CASE("app: decoding runs off the calling thread: no update waits for the basis rebuild") {
  // A bigger sample so open() (the GFT basis rebuild) takes far longer than one update.
  SampleOptions so;
  so.walk_frames = 36;
  so.idle_frames = 0;
  so.walk_again_frames = 0;
  so.detail = 2;
  EncodeOptions eo;
  StatusOr<std::vector<uint8_t>> file = encode_animation(make_sample_animation(so), eo);
  REQUIRE(file.ok());
  SourceSettings settings;
  auto src = FileSource::open(std::move(file).value(), "big", settings);
  REQUIRE(src.ok());
  AppOptions options;
  options.decoder_threads = 1;
  ViewerApp app(std::move(src).value(), settings, options);
  MockRenderer r;
  double longest = 0;
  int updates_without_picture = 0;
  const auto start = std::chrono::steady_clock::now();
  while (!app.settled() && std::chrono::steady_clock::now() - start < std::chrono::seconds(120)) {
    const auto t0 = std::chrono::steady_clock::now();
    app.update(0.016, r);
    longest = std::max(longest, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    if (!app.has_picture()) ++updates_without_picture;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  REQUIRE(app.settled());
  INFO("longest update " << longest << " s, basis " << app.stats().basis_s << " s");
  // The loop kept turning while the base was decoded ...
  CHECK(updates_without_picture > 3);
  // ... and no update took anywhere near the basis rebuild (uploads of a 36-frame mesh to the
  // mock are the slowest part of an update).
  CHECK(longest < 0.5 * std::max(app.stats().basis_s, 0.2));
}

TEST_CASE("app: a chunk limit settles after the base plus n chunks (screenshots)") {
  for (uint32_t n : {0u, 2u}) {
    SourceSettings settings;
    AppOptions options;
    options.chunk_limit = n;
    ViewerApp app(open_source(settings), settings, options);
    MockRenderer r;
    REQUIRE(run_until(app, r, [&] { return app.settled(); }));
    CHECK(app.stats().chunks_decoded == n + 1);
    CHECK(max_diff(r, full_decode({}, n + 1)) == 0);
  }
}

TEST_CASE("app: new k1/k2 restart the stream from its base, playback keeps its frame") {
  SourceSettings settings;
  AppOptions options;
  options.paused = true;
  options.start_frame = 11;
  ViewerApp app(open_source(settings), settings, options);
  MockRenderer r;
  REQUIRE(run_until(app, r, [&] { return app.settled(); }));
  const uint64_t bytes_full = app.stats().stream_bytes;
  BoundingBox box;
  CHECK(app.take_new_framing(&box));
  app.set_frame_skip(2, 4);
  const bool ok = run_until(
      app, r, [&] { return app.settled() && app.stats().chunks_decoded == app.stats().chunk_count; }, 30);
  INFO(app.stats().state << " " << app.stats().error << " " << app.stats().chunks_decoded << "/"
                          << app.stats().chunk_count << " received " << app.stats().chunks_received);
  REQUIRE(ok);
  CHECK(app.frame() == 11);
  CHECK(r.mesh_sets == 2);
  CHECK_FALSE(app.take_new_framing(&box));  // same animation: the camera stays where it was
  CHECK(max_diff(r, full_decode(FrameSkip{2, 4})) == 0);
  // The sample has gentle and steady parts: skipping their frames sends fewer bytes.
  CHECK(app.stats().stream_bytes < bytes_full);
}

TEST_CASE("app: colouring by segment and by motion class") {
  SourceSettings settings;
  AppOptions options;
  options.chunk_limit = 0;
  ViewerApp app(open_source(settings), settings, options);
  MockRenderer r;
  REQUIRE(run_until(app, r, [&] { return app.settled(); }));
  CHECK(r.color_updates == 0);  // shaded: no colour sets
  app.set_color_mode(ColorMode::kSegment);
  app.update(0.016, r);
  const LayoutInfo& info = *app.snapshot()->layout;
  REQUIRE(r.color_sets == info.segment_of_vertex.size());
  const uint32_t cluster = info.cluster_of_frame[app.frame()];
  const uint32_t seg = info.segment_of_vertex[cluster][5];
  const glm::vec3 expect = segment_color(seg);
  const float* got = r.colors.data() + (size_t(cluster) * r.vertices + 5) * 3;
  CHECK(got[0] == expect.r);
  CHECK(got[2] == expect.b);
  app.draw(r, OrbitCamera{}, 100, 100);
  CHECK(r.last_params.color_set == int(cluster));
  app.set_color_mode(ColorMode::kMotionClass);
  app.update(0.016, r);
  CHECK(r.color_updates == 2);
  const glm::vec3 mc = motion_class_color(info.class_of_vertex[cluster][5]);
  got = r.colors.data() + (size_t(cluster) * r.vertices + 5) * 3;
  CHECK(got[1] == mc.g);
  app.set_color_mode(ColorMode::kShaded);
  app.draw(r, OrbitCamera{}, 100, 100);
  CHECK(r.last_params.color_set == -1);
}

TEST_CASE("app: a corrupt chunk is a decode error shown, not a crash") {
  std::vector<uint8_t> file = sample_file();
  const auto index = read_container_index(file.data(), file.size());
  REQUIRE(index.ok());
  const SectionEntry& c1 = index->sections[index->chunk_sections[1]];
  file[c1.offset + c1.length / 2] ^= 0xff;  // CRC mismatch
  SourceSettings settings;
  auto src = FileSource::open(file, "bad", settings);
  REQUIRE(src.ok());
  ViewerApp app(std::move(src).value(), settings);
  MockRenderer r;
  REQUIRE(run_until(app, r, [&] { return app.settled(); }));
  // settled() reads the worker's state as it is now, stats() is the snapshot of the last
  // update(): the decode error can land between the two, so take one more snapshot.
  app.update(0.0, r);
  CHECK(app.failed());
  CHECK_FALSE(app.stats().error.empty());
  CHECK(app.has_picture());  // the base still plays
  CHECK(app.stats().chunks_decoded == 1);
}

TEST_CASE("camera: framing, orbit and zoom") {
  BoundingBox box;
  box.min = {-1, 0, 2};
  box.max = {1, 2, 4};
  OrbitCamera cam;
  cam.frame_box(box);
  CHECK(cam.target().x == Approx(0));
  CHECK(cam.target().y == Approx(1));
  CHECK(cam.target().z == Approx(3));
  const float d = glm::length(cam.eye() - cam.target());
  CHECK(d == Approx(cam.distance));
  cam.orbit(100, 50);
  CHECK(glm::length(cam.eye() - cam.target()) == Approx(d));
  cam.orbit(0, 1e6);
  CHECK(cam.pitch < 1.571f);  // clamped short of the pole
  cam.zoom(1);
  CHECK(cam.distance < d);
  const glm::vec3 unpanned = cam.target();
  cam.pan(10, 0, 480);
  CHECK(glm::length(cam.target() - unpanned) > 0);
  const glm::vec3 before = cam.target();
  // A followed anchor moves the view with it; the pan stays on top.
  cam.anchor += glm::vec3(0, 0, 5);
  CHECK(cam.target().z == Approx(before.z + 5).margin(1e-3));
  // The target projects to the centre of the view.
  const glm::vec4 clip = cam.projection(1.5) * cam.view() * glm::vec4(cam.target(), 1);
  CHECK(clip.x / clip.w == Approx(0).margin(1e-5));
  CHECK(clip.y / clip.w == Approx(0).margin(1e-5));
}

TEST_CASE("camera: the up axis comes from the data, so standard sequences stand upright", "[data]") {
  // Y-up: the OBJ sequences (first frame: cow stands on its legs there, its later frames tumble),
  // the glTF files and the built-in sample; Z-up: Quake's MD2 and MD3 models, except the MD3
  // torso, which is not mirror-symmetric in its first frame and falls back to Y.
  struct Case {
    std::string path;
    int up;
  };
  const std::string obj = MOCAST_TEST_DATA_DIR, shared = MOCAST_DATA_DIR;
  const Case cases[] = {
      {obj + "/pcow/1.obj", 1},
      {obj + "/chickenCrossing/1.obj", 1},
      {obj + "/pdance/1.obj", 1},
      {obj + "/horse-gallop/0001.obj", 1},
      {obj + "/samba/mesh_0000.obj", 1},
      {shared + "/gltf-morph/Horse.glb", 1},
      {shared + "/gltf-morph/Flamingo.glb", 1},
      {shared + "/gltf-morph/Parrot.glb", 1},
      {shared + "/md2/faerie.md2", 2},
      {shared + "/md2/sydney.md2", 2},
      {shared + "/md3/sergei_upper.md3", 1},  // the torso alone, posed: no mirror plane, the convention
      {shared + "/md3/sergei_lower.md3", 2},
      {shared + "/md3/sergei_head.md3", 2},
  };
  for (const Case& c : cases) {
    const StatusOr<Animation> anim = read_animation(c.path);
    INFO(c.path << ": " << (anim.ok() ? std::string("read") : anim.status().to_string()));
    REQUIRE(anim.ok());
    CHECK(up_axis_of_mesh(anim->frame(0), anim->num_vertices) == c.up);
  }
  const Animation sample = make_sample_animation();
  CHECK(up_axis_of_mesh(sample.frame(0), sample.num_vertices) == 1);
  CHECK(up_axis_of_mesh(nullptr, 0) == 1);
}

TEST_CASE("camera: the chosen up axis points up on screen") {
  BoundingBox box;
  box.min = {-1, -1, -1};
  box.max = {1, 1, 1};
  for (int up = 0; up < 3; ++up) {
    OrbitCamera cam;
    cam.up_axis = up;
    cam.frame_box(box);
    glm::vec3 axis(0.0f);
    axis[up] = 0.5f;
    const glm::mat4 m = cam.projection(1.0) * cam.view();
    const glm::vec4 centre = m * glm::vec4(cam.target(), 1), above = m * glm::vec4(cam.target() + axis, 1);
    INFO("up axis " << up);
    // Straight up on screen: higher, and not sideways.
    CHECK(above.y / above.w > centre.y / centre.w + 0.1f);
    CHECK(above.x / above.w == Approx(centre.x / centre.w).margin(1e-4));
    // The eye stays above the horizon of that axis (the default pitch), at the framing distance.
    CHECK(cam.eye()[up] > cam.target()[up]);
    CHECK(glm::length(cam.eye() - cam.target()) == Approx(cam.distance));
  }
}

TEST_CASE("network source: an unreachable server is a clear kIo error") {
  // Port 1 on loopback: nothing listens there, the connection is refused at once.
  auto s = NetworkSource::connect("127.0.0.1", 1, "x", {}, std::chrono::milliseconds(2000));
  REQUIRE_FALSE(s.ok());
  CHECK(s.status().code() == ErrorCode::kIo);
  CHECK(s.status().message().find("cannot reach the server 127.0.0.1:1") != std::string::npos);
}

#ifdef MOCAST_HAVE_SERVER
// Plays a network source to the end, then again with k1/k2 = 2/2 (a new stream: filtered by
// the server over TCP, only the received lanes fetched over HTTP), against local decodes.
void check_network_refinement(std::unique_ptr<NetworkSource> src) {
  SourceSettings settings;
  AppOptions options;
  options.paused = true;
  options.start_frame = 5;
  ViewerApp app(std::move(src), settings, options);
  MockRenderer r;
  REQUIRE(run_until(app, r, [&] { return app.settled(); }));
  CHECK(app.stats().state == "ended: complete");
  CHECK(max_diff(r, full_decode()) == 0);
  CHECK(app.stats().bytes_received == app.stats().stream_bytes);

  app.set_frame_skip(2, 2);
  REQUIRE(run_until(app, r, [&] { return r.mesh_sets == 2 && app.settled(); }));
  INFO(app.stats().state << " " << app.stats().error << " " << app.stats().chunks_decoded << "/"
                          << app.stats().chunk_count << " received " << app.stats().chunks_received);
  CHECK(app.frame() == 5);
  CHECK(max_diff(r, full_decode(FrameSkip{2, 2})) == 0);
}

TEST_CASE("network source: the viewer refines from an in-process server") {
  server::Catalog catalog;
  auto item = server::CatalogItem::make("walker", sample_file());
  REQUIRE(item.ok());
  catalog.add(std::move(item).value());
  server::ServerOptions so;
  so.log = nullptr;
  server::Server srv(catalog, so);
  REQUIRE(srv.start().ok());

  auto unknown = NetworkSource::connect("127.0.0.1", srv.port(), "nope", {});
  REQUIRE_FALSE(unknown.ok());
  CHECK(unknown.status().code() == ErrorCode::kInvalid);
  CHECK(unknown.status().message().find("walker") != std::string::npos);

  auto src = NetworkSource::connect("127.0.0.1", srv.port(), "walker", {});
  REQUIRE(src.ok());
  check_network_refinement(std::move(src).value());
  srv.stop();
}

TEST_CASE("network source: the viewer refines from a file on nginx, by range requests") {
  test::Nginx ng({{"walker.mocast", &sample_file()}});
  const std::string base = "http://127.0.0.1:" + std::to_string(ng.port());
  auto missing = NetworkSource::open_url(base + "/nope.mocast", {});
  REQUIRE_FALSE(missing.ok());
  CHECK(missing.status().message().find("HTTP 404") != std::string::npos);

  auto src = NetworkSource::open_url(base + "/walker.mocast", {});
  INFO((src.ok() ? "" : src.status().to_string()));
  REQUIRE(src.ok());
  check_network_refinement(std::move(src).value());
}
#endif

#endif  // MOCAST_HAVE_VIEWER
