#include "client/viewer/window.h"

#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>
#include <imgui.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>

#include <chrono>
#include <string>

#include "client/viewer/gl_loader.h"
#include "client/viewer/image.h"

namespace mocast::viewer {

namespace {

std::string g_glfw_error;  // GLFW reports errors through a callback; keep the last words

void on_glfw_error(int code, const char* text) { g_glfw_error = text ? text : ("GLFW error " + std::to_string(code)); }

Status window_error(const std::string& what) {
  std::string m = what;
  if (!g_glfw_error.empty()) m += ": " + g_glfw_error;
  return make_error(ErrorCode::kUnsupported, m);
}

}  // namespace

StatusOr<std::unique_ptr<ViewerWindow>> ViewerWindow::open(const WindowOptions& options) {
  std::unique_ptr<ViewerWindow> w(new ViewerWindow());
  w->options_ = options;
  w->follow_ = options.follow;
  glfwSetErrorCallback(on_glfw_error);
  if (!glfwInit()) return window_error("cannot open a window (no display? run under xvfb-run for screenshots)");
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
  glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
  glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);  // Mesa gives 3.3 core only when asked like this
  glfwWindowHint(GLFW_SAMPLES, 4);
  w->window_ = glfwCreateWindow(options.width, options.height, options.title.c_str(), nullptr, nullptr);
  if (w->window_ == nullptr) {
    // Multisampling is a nicety: some drivers refuse it, so try once more without.
    glfwWindowHint(GLFW_SAMPLES, 0);
    w->window_ = glfwCreateWindow(options.width, options.height, options.title.c_str(), nullptr, nullptr);
  }
  if (w->window_ == nullptr) return window_error("cannot create an OpenGL 3.3 core window");
  glfwMakeContextCurrent(w->window_);
  glfwSwapInterval(1);
  if (const std::string missing = gl::load(glfwGetProcAddress); !missing.empty()) {
    return make_error(ErrorCode::kUnsupported, "the OpenGL driver lacks " + missing);
  }
  MOCAST_ASSIGN_OR_RETURN(w->renderer_, GlRenderer::create());

  glfwSetWindowUserPointer(w->window_, w.get());
  // Ours first: ImGui's backend chains to callbacks installed before it.
  glfwSetKeyCallback(w->window_, on_key);
  glfwSetScrollCallback(w->window_, on_scroll);
  IMGUI_CHECKVERSION();
  ImGui::CreateContext();
  ImGui::GetIO().IniFilename = nullptr;  // no imgui.ini littering the working directory
  ImGui::StyleColorsDark();
  ImGui_ImplGlfw_InitForOpenGL(w->window_, true);
  ImGui_ImplOpenGL3_Init("#version 330 core");
  w->imgui_ = true;
  return w;
}

ViewerWindow::~ViewerWindow() {
  if (imgui_) {
    ImGui_ImplOpenGL3_Shutdown();
    ImGui_ImplGlfw_Shutdown();
    ImGui::DestroyContext();
  }
  renderer_.reset();  // GL objects go while the context exists
  if (window_) glfwDestroyWindow(window_);
  glfwTerminate();
}

void ViewerWindow::on_key(GLFWwindow* win, int key, int, int action, int mods) {
  auto* self = static_cast<ViewerWindow*>(glfwGetWindowUserPointer(win));
  if (!self || !self->app_ || (action != GLFW_PRESS && action != GLFW_REPEAT)) return;
  if (self->imgui_ && ImGui::GetIO().WantCaptureKeyboard) return;  // typing into the panel
  ViewerApp& app = *self->app_;
  switch (key) {
    case GLFW_KEY_SPACE: if (action == GLFW_PRESS) app.toggle_pause(); break;
    case GLFW_KEY_RIGHT: app.set_paused(true); app.step(mods & GLFW_MOD_SHIFT ? 10 : 1); break;
    case GLFW_KEY_LEFT: app.set_paused(true); app.step(mods & GLFW_MOD_SHIFT ? -10 : -1); break;
    case GLFW_KEY_C:
      if (action == GLFW_PRESS) app.set_color_mode(ColorMode((int(app.color_mode()) + 1) % 3));
      break;
    case GLFW_KEY_R:
      if (self->have_box_) {
        self->camera_.frame_box(self->framed_box_);
        if (!self->follow_) self->camera_.anchor = self->framed_center_;
      }
      break;
    case GLFW_KEY_F:
      // Switching keeps the view where it is: the pan absorbs the jump of the anchor.
      if (action == GLFW_PRESS) {
        self->follow_ = !self->follow_;
        const glm::vec3 before = self->camera_.target();
        self->camera_.anchor = self->follow_ ? app.follow_point() : self->framed_center_;
        self->camera_.offset = before - self->camera_.anchor;
      }
      break;
    case GLFW_KEY_ESCAPE:
    case GLFW_KEY_Q:
      glfwSetWindowShouldClose(win, GLFW_TRUE);
      break;
    default: break;
  }
}

void ViewerWindow::on_scroll(GLFWwindow* win, double, double dy) {
  auto* self = static_cast<ViewerWindow*>(glfwGetWindowUserPointer(win));
  if (!self || (self->imgui_ && ImGui::GetIO().WantCaptureMouse)) return;
  self->scroll_ += dy;
}

void ViewerWindow::handle_input() {
  double x = 0, y = 0;
  glfwGetCursorPos(window_, &x, &y);
  const bool left = glfwGetMouseButton(window_, GLFW_MOUSE_BUTTON_LEFT) == GLFW_PRESS;
  const bool right = glfwGetMouseButton(window_, GLFW_MOUSE_BUTTON_RIGHT) == GLFW_PRESS;
  const bool middle = glfwGetMouseButton(window_, GLFW_MOUSE_BUTTON_MIDDLE) == GLFW_PRESS;
  const bool shift = glfwGetKey(window_, GLFW_KEY_LEFT_SHIFT) == GLFW_PRESS ||
                     glfwGetKey(window_, GLFW_KEY_RIGHT_SHIFT) == GLFW_PRESS;
  const bool any = left || right || middle;
  // A drag belongs to whoever it started on: the panel or the scene.
  if (any && !dragging_ && !ImGui::GetIO().WantCaptureMouse) dragging_ = true;
  if (!any) dragging_ = false;
  if (dragging_) {
    const double dx = x - last_x_, dy = y - last_y_;
    int h = 1;
    glfwGetWindowSize(window_, nullptr, &h);
    if (right || middle || (left && shift)) camera_.pan(dx, dy, h);
    else if (left) camera_.orbit(dx, dy);
  }
  last_x_ = x;
  last_y_ = y;
  if (scroll_ != 0) {
    camera_.zoom(scroll_);
    scroll_ = 0;
  }
}

Status ViewerWindow::run(ViewerApp& app, const RunOptions& run) {
  app_ = &app;
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  auto last = start;
  uint64_t frames = 0;
  int settled_frames = 0;
  bool shot = false;
  Status result;
  while (!glfwWindowShouldClose(window_)) {
    if (run.max_frames > 0 && frames >= run.max_frames) break;
    glfwPollEvents();
    const auto now = Clock::now();
    const double dt = std::chrono::duration<double>(now - last).count();
    last = now;

    handle_input();
    app.update(dt, *renderer_);
    BoundingBox box;
    if (app.take_new_framing(&box, follow_)) {
      framed_box_ = box;
      have_box_ = true;
      camera_.up_axis = options_.up >= 0 ? options_.up : app.snapshot()->up_axis;
      camera_.frame_box(box);
      const BoundingBox& all = app.snapshot()->box;
      framed_center_ = glm::vec3(float(all.min[0] + all.max[0]) * 0.5f, float(all.min[1] + all.max[1]) * 0.5f,
                                 float(all.min[2] + all.max[2]) * 0.5f);
    }
    if (follow_ && have_box_) camera_.anchor = app.follow_point();

    int fw = 1, fh = 1;
    glfwGetFramebufferSize(window_, &fw, &fh);
    renderer_->clear(fw, fh);
    app.draw(*renderer_, camera_, fw, fh);
    if (options_.panel) {
      ImGui_ImplOpenGL3_NewFrame();
      ImGui_ImplGlfw_NewFrame();
      ImGui::NewFrame();
      draw_panel(app, panel_);
      ImGui::Render();
      ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
    }
    ++frames;

    if (!run.screenshot_path.empty()) {
      // The settled state is drawn at least twice before capture: the first frames of the panel
      // lay it out, and the picture must show what was waited for.
      settled_frames = app.settled() ? settled_frames + 1 : 0;
      if (settled_frames > 0 && app.failed()) {
        app_ = nullptr;
        const std::string err = app.stats().error.empty() ? "the stream failed" : app.stats().error;
        return make_error(ErrorCode::kCorrupt, "no screenshot: " + err);
      }
      if (settled_frames >= 3 && app.has_picture()) {
        result = write_image(run.screenshot_path, fw, fh, renderer_->read_pixels(fw, fh));
        shot = true;
        break;
      }
      if (std::chrono::duration<double>(now - start).count() > run.screenshot_timeout_s) {
        result = make_error(ErrorCode::kLimit, "no screenshot: the stream did not settle in time");
        break;
      }
    }
    glfwSwapBuffers(window_);
  }
  if (result.ok() && !run.screenshot_path.empty() && !shot) {
    result = make_error(ErrorCode::kLimit, "no screenshot: the window closed or the frame limit came first");
  }
  app_ = nullptr;
  return result;
}

}  // namespace mocast::viewer
