// mocast-view: watch a mesh animation refine as its bits arrive.
//
//   mocast-view <file.mocast> [--bandwidth 4.49M]   an encoded file, as if arriving at that rate
//   mocast-view <host:port> <name>                  a sequence from mocast-server
//   mocast-view http://host[:port]/path/name.mocast a file on any web server, by range requests
//
// Exit codes: 0 done, 1 usage, 2 data or runtime error (bad file, unreachable server, unknown
// name, no window, a screenshot that could not be taken).
#include <cstdio>
#include <iostream>
#include <memory>
#include <string>

#include <CLI/CLI.hpp>

#include "client/http_stream.h"
#include "client/stream_client.h"
#include "client/viewer/file_source.h"
#include "client/viewer/network_source.h"
#include "client/viewer/viewer_app.h"
#include "client/viewer/window.h"
#include "codec/input.h"
#include "common/rate.h"
#include "common/main_guard.h"

namespace {

int fail(const std::string& message, int code) {
  std::cerr << "mocast-view: " << message << "\n";
  return code;
}

}  // namespace

static int main_body(int argc, char** argv) {
  using namespace mocast;
  using namespace mocast::viewer;
  CLI::App cli{"mocast-view: watch a mesh animation refine as bits arrive.\n"
               "  mocast-view <file.mocast> [--bandwidth 4.49M]\n"
               "  mocast-view <host:port> <name>\n"
               "  mocast-view http://host[:port]/path/name.mocast\n"
               "Keys: space pause, left/right step (shift: 10), C colouring, F follow the mesh, R reset view, Esc quit.\n"
               "Mouse: left drag orbit, right/middle or shift+left drag pan, wheel zoom."};
  std::string target, name, bandwidth, screenshot, size = "1280x720", color = "shaded";
  double target_kg = 0;
  uint32_t k1 = 1, k2 = 1;
  int64_t after_chunks = -1, frame = -1;
  uint64_t frames = 0;
  int threads = 0;
  bool no_panel = false;
  cli.add_option("source", target, "An encoded .mocast file, host:port of a mocast-server, or the http(s):// URL of a .mocast file")
      ->required();
  cli.add_option("name", name, "Catalog name of the sequence (with host:port)");
  cli.add_option("--bandwidth", bandwidth, "Bandwidth cap in bits/s (k/M/G suffixes, e.g. 4.49M); 0 = none");
  cli.add_option("--target-kg", target_kg, "Quality target: stop once the stream reports this KG error (percent)")
      ->check(CLI::NonNegativeNumber);
  cli.add_option("--k1", k1, "Frame skipping of gentle segments (1 = none)")->check(CLI::Range(1, 64));
  cli.add_option("--k2", k2, "Frame skipping of steady segments (1 = none)")->check(CLI::Range(1, 64));
  cli.add_option("--screenshot", screenshot, "Once the stream settled, write the window as PNG (or PPM by extension) and exit");
  cli.add_option("--after-chunks", after_chunks, "Accept only this many refinement chunks (0 = the base only)")
      ->check(CLI::NonNegativeNumber);
  cli.add_option("--frame", frame, "Start paused at this frame (0-based)")->check(CLI::NonNegativeNumber);
  cli.add_option("--frames", frames, "Run this many frames, then exit");
  cli.add_option("--size", size, "Window size WxH")->capture_default_str();
  cli.add_option("--color", color, "Colouring: shaded, segment or class")
      ->check(CLI::IsMember({"shaded", "segment", "class"}))->capture_default_str();
  cli.add_flag("--no-panel", no_panel, "Hide the panel (image comparisons)");
  bool no_follow = false;
  cli.add_flag("--no-follow", no_follow, "Keep the camera still instead of following the mesh's centre");
  std::string up = "auto";
  cli.add_option("--up", up, "The axis drawn upwards: x, y, z, or auto (y unless the mesh's left-right axis is y)")
      ->check(CLI::IsMember({"auto", "x", "y", "z"}))
      ->capture_default_str();
  cli.add_option("--threads", threads, "Decoder threads for the basis rebuild (0 = all cores)");
  cli.set_version_flag("--version", std::string("mocast-view ") + MOCAST_VERSION);
  try {
    cli.parse(argc, argv);
  } catch (const CLI::Success& e) {
    return cli.exit(e);
  } catch (const CLI::ParseError& e) {
    cli.exit(e);
    return 1;
  }

  WindowOptions window;
  if (std::sscanf(size.c_str(), "%dx%d", &window.width, &window.height) != 2 || window.width < 64 ||
      window.height < 64 || window.width > 8192 || window.height > 8192) {
    return fail("bad --size '" + size + "' (e.g. 1280x720)", 1);
  }
  window.panel = !no_panel;
  window.follow = !no_follow;
  window.up = up == "x" ? 0 : up == "y" ? 1 : up == "z" ? 2 : -1;

  SourceSettings settings;
  settings.target_kg = target_kg;
  settings.k1 = k1;
  settings.k2 = k2;
  if (!bandwidth.empty()) {
    const auto rate = parse_rate(bandwidth);
    if (!rate) return fail("bad --bandwidth '" + bandwidth + "' (e.g. 4.49M)", 1);
    settings.bandwidth_bps = *rate;
  }

  // The source first: a bad file, an unreachable server or an unknown name is reported
  // before any window opens.
  std::unique_ptr<StreamSource> source;
  if (client::is_http_url(target)) {
    if (!name.empty()) return fail("a URL names one file: no sequence name with " + target, 1);
    StatusOr<std::unique_ptr<NetworkSource>> net = NetworkSource::open_url(target, settings);
    if (!net.ok()) return fail(net.status().message(), 2);
    source = std::move(net).value();
    window.title = "mocast-view " + target;
  } else if (!name.empty()) {
    StatusOr<std::pair<std::string, uint16_t>> hp = client::parse_host_port(target);
    if (!hp.ok()) return fail("'" + target + "' is not host:port (" + hp.status().message() + ")", 1);
    StatusOr<std::unique_ptr<NetworkSource>> net = NetworkSource::connect(hp->first, hp->second, name, settings);
    if (!net.ok()) return fail(net.status().message(), 2);
    source = std::move(net).value();
    window.title = "mocast-view " + target + " " + name;
  } else {
    StatusOr<std::vector<uint8_t>> bytes = read_file_bytes(target);
    if (!bytes.ok()) {
      if (client::parse_host_port(target).ok()) {
        return fail("'" + target + "' looks like host:port: give the sequence name too (mocast-view " + target +
                        " <name>)",
                    1);
      }
      return fail(bytes.status().to_string(), 2);
    }
    StatusOr<std::unique_ptr<FileSource>> file = FileSource::open(std::move(bytes).value(), target, settings);
    if (!file.ok()) return fail(target + ": not a playable .mocast file: " + file.status().to_string(), 2);
    source = std::move(file).value();
    window.title = "mocast-view " + target;
  }

  AppOptions options;
  options.decoder_threads = threads;
  if (after_chunks >= 0) options.chunk_limit = uint32_t(after_chunks);
  if (frame >= 0) {
    options.start_frame = uint32_t(frame);
    options.paused = true;
  }
  if (!screenshot.empty()) options.paused = true;  // a screenshot shows one chosen frame
  options.color_mode = color == "segment" ? ColorMode::kSegment
                       : color == "class" ? ColorMode::kMotionClass
                                          : ColorMode::kShaded;
  ViewerApp app(std::move(source), settings, options);

  StatusOr<std::unique_ptr<ViewerWindow>> win = ViewerWindow::open(window);
  if (!win.ok()) return fail(win.status().message(), 2);
  RunOptions run;
  run.max_frames = frames;
  run.screenshot_path = screenshot;
  Status s = (*win)->run(app, run);
  if (!s.ok()) return fail(s.message(), 2);
  if (!screenshot.empty()) {
    const AppStats& st = app.stats();
    std::printf("%s: frame %u, %u of %u chunks, %llu bytes, %.3f bpvf, KG %.4f %%\n", screenshot.c_str(), st.frame,
                st.chunks_decoded, st.chunk_count, (unsigned long long)st.stream_bytes, st.bpvf, st.kg_reported);
  }
  return 0;
}

int main(int argc, char** argv) {
  return mocast::run_guarded("mocast-view", [&] { return main_body(argc, argv); });
}
