// ViewerWindow: the GLFW window with an OpenGL 3.3 core context, the GL renderer, Dear ImGui
// and the program's loop (STYLE.md: the program owns its loop). Each iteration: poll window
// events, ViewerApp::update (drain the source, adopt the newest decode, upload changed
// frames), draw the mesh and the panel, swap.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "client/viewer/camera.h"
#include "client/viewer/gl_renderer.h"
#include "client/viewer/panel.h"
#include "client/viewer/viewer_app.h"
#include "common/status.h"

struct GLFWwindow;

namespace mocast::viewer {

struct WindowOptions {
  int width = 1280, height = 720;
  std::string title = "mocast-view";
  bool panel = true;
  bool follow = true;  // the camera follows the mesh's centre frame by frame (F toggles)
  int up = -1;         // the world axis drawn upwards (0 x, 1 y, 2 z); -1: from the data
};

struct RunOptions {
  uint64_t max_frames = 0;        // 0: until the window is closed
  std::string screenshot_path;    // non-empty: once the app has settled, write a PNG and return
  double screenshot_timeout_s = 600;
};

class ViewerWindow {
 public:
  // Creates the window and context. kUnsupported with GLFW's own words when there is no
  // display, no GL 3.3 core, or the shaders do not build. One window per process.
  static StatusOr<std::unique_ptr<ViewerWindow>> open(const WindowOptions& options);
  ~ViewerWindow();
  ViewerWindow(const ViewerWindow&) = delete;
  ViewerWindow& operator=(const ViewerWindow&) = delete;

  // Runs the loop until the window closes, `max_frames` frames ran, or the screenshot was
  // written. Errors: kIo for a screenshot that cannot be written, the app's error when it
  // failed before a screenshot could show the requested state, kLimit on the timeout.
  Status run(ViewerApp& app, const RunOptions& run);

 private:
  ViewerWindow() = default;
  // Mouse: drags orbit or pan the camera, the wheel zooms (keys come through on_key).
  void handle_input();
  static void on_key(GLFWwindow* w, int key, int scancode, int action, int mods);
  static void on_scroll(GLFWwindow* w, double dx, double dy);

  GLFWwindow* window_ = nullptr;
  std::unique_ptr<GlRenderer> renderer_;
  WindowOptions options_;
  OrbitCamera camera_;
  BoundingBox framed_box_;
  bool have_box_ = false;
  bool follow_ = true;
  glm::vec3 framed_center_{0.0f};  // the anchor when not following
  PanelState panel_;
  bool imgui_ = false;
  // Input gathered by the callbacks, applied in handle_input().
  ViewerApp* app_ = nullptr;
  double scroll_ = 0;
  double last_x_ = 0, last_y_ = 0;
  bool dragging_ = false;
};

}  // namespace mocast::viewer
