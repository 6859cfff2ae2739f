#include "client/viewer/gl_renderer.h"

#include <algorithm>

#include <glm/gtc/type_ptr.hpp>

#include "client/viewer/gl_loader.h"

namespace mocast::viewer {

namespace {

const char* kVertexShader = R"(#version 330 core
layout(location = 0) in vec3 position;
layout(location = 1) in vec3 normal;
layout(location = 2) in vec3 color;
uniform mat4 view;
uniform mat4 projection;
out vec3 v_normal;
out vec3 v_color;
out vec3 v_view_pos;
void main() {
  vec4 p = view * vec4(position, 1.0);
  v_view_pos = p.xyz;
  v_normal = mat3(view) * normal;  // the view has no scaling: its rotation part maps normals
  v_color = color;
  gl_Position = projection * p;
}
)";

// Two-sided Lambert with a head light plus a fill light and a little specular: coarse
// reconstructions have folded triangles, which a one-sided model would paint black.
const char* kFragmentShader = R"(#version 330 core
in vec3 v_normal;
in vec3 v_color;
in vec3 v_view_pos;
uniform vec3 light_dir;
out vec4 frag;
void main() {
  vec3 n = normalize(v_normal);
  vec3 to_eye = normalize(-v_view_pos);
  if (dot(n, to_eye) < 0.0) n = -n;
  float key = max(dot(n, normalize(light_dir)), 0.0);
  float fill = max(dot(n, normalize(vec3(-0.6, 0.2, 0.5))), 0.0);
  vec3 h = normalize(normalize(light_dir) + to_eye);
  float spec = pow(max(dot(n, h), 0.0), 32.0);
  vec3 c = v_color * (0.18 + 0.72 * key + 0.22 * fill) + vec3(0.18 * spec);
  frag = vec4(pow(c, vec3(1.0 / 1.2)), 1.0);
}
)";

StatusOr<unsigned> compile(GLenum kind, const char* source) {
  const GLuint s = gl::CreateShader(kind);
  gl::ShaderSource(s, 1, &source, nullptr);
  gl::CompileShader(s);
  GLint ok = 0;
  gl::GetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[2048] = {};
    gl::GetShaderInfoLog(s, sizeof log, nullptr, log);
    gl::DeleteShader(s);
    return make_error(ErrorCode::kUnsupported, std::string("shader does not compile: ") + log);
  }
  return unsigned(s);
}

}  // namespace

StatusOr<std::unique_ptr<GlRenderer>> GlRenderer::create() {
  std::unique_ptr<GlRenderer> r(new GlRenderer());
  MOCAST_ASSIGN_OR_RETURN(const unsigned vs, compile(GL_VERTEX_SHADER, kVertexShader));
  StatusOr<unsigned> fs = compile(GL_FRAGMENT_SHADER, kFragmentShader);
  if (!fs.ok()) {
    gl::DeleteShader(vs);
    return fs.status();
  }
  r->program_ = gl::CreateProgram();
  gl::AttachShader(r->program_, vs);
  gl::AttachShader(r->program_, *fs);
  gl::LinkProgram(r->program_);
  gl::DeleteShader(vs);
  gl::DeleteShader(*fs);
  GLint ok = 0;
  gl::GetProgramiv(r->program_, GL_LINK_STATUS, &ok);
  if (!ok) {
    char log[2048] = {};
    gl::GetProgramInfoLog(r->program_, sizeof log, nullptr, log);
    return make_error(ErrorCode::kUnsupported, std::string("shader program does not link: ") + log);
  }
  r->u_view_ = gl::GetUniformLocation(r->program_, "view");
  r->u_projection_ = gl::GetUniformLocation(r->program_, "projection");
  r->u_light_ = gl::GetUniformLocation(r->program_, "light_dir");
  gl::GenVertexArrays(1, &r->vao_);
  GLuint buffers[4];
  gl::GenBuffers(4, buffers);
  r->positions_ = buffers[0];
  r->normals_ = buffers[1];
  r->colors_ = buffers[2];
  r->indices_ = buffers[3];
  return r;
}

GlRenderer::~GlRenderer() {
  const GLuint buffers[4] = {positions_, normals_, colors_, indices_};
  gl::DeleteBuffers(4, buffers);
  gl::DeleteVertexArrays(1, &vao_);
  gl::DeleteProgram(program_);
}

void GlRenderer::set_mesh(uint32_t num_vertices, uint32_t num_frames, const std::vector<uint32_t>& triangles) {
  vertices_ = num_vertices;
  frames_ = num_frames;
  color_sets_ = 0;
  index_count_ = triangles.size();
  const GLsizeiptr frame_set = GLsizeiptr(size_t(num_vertices) * num_frames * 3 * sizeof(float));
  gl::BindVertexArray(vao_);
  // Storage for every frame at once: refinements then only overwrite the changed slots.
  gl::BindBuffer(GL_ARRAY_BUFFER, positions_);
  gl::BufferData(GL_ARRAY_BUFFER, frame_set, nullptr, GL_DYNAMIC_DRAW);
  gl::BindBuffer(GL_ARRAY_BUFFER, normals_);
  gl::BufferData(GL_ARRAY_BUFFER, frame_set, nullptr, GL_DYNAMIC_DRAW);
  gl::BindBuffer(GL_ELEMENT_ARRAY_BUFFER, indices_);  // recorded in the VAO
  gl::BufferData(GL_ELEMENT_ARRAY_BUFFER, GLsizeiptr(triangles.size() * sizeof(uint32_t)), triangles.data(),
                 GL_STATIC_DRAW);
  gl::BindVertexArray(0);
}

void GlRenderer::upload_frame(uint32_t frame, const float* positions, const float* normals) {
  if (frame >= frames_) return;
  const GLsizeiptr bytes = GLsizeiptr(size_t(vertices_) * 3 * sizeof(float));
  const GLintptr offset = GLintptr(frame) * bytes;
  gl::BindBuffer(GL_ARRAY_BUFFER, positions_);
  gl::BufferSubData(GL_ARRAY_BUFFER, offset, bytes, positions);
  gl::BindBuffer(GL_ARRAY_BUFFER, normals_);
  gl::BufferSubData(GL_ARRAY_BUFFER, offset, bytes, normals);
}

void GlRenderer::set_color_sets(uint32_t count, const std::vector<float>& rgb) {
  color_sets_ = count;
  gl::BindBuffer(GL_ARRAY_BUFFER, colors_);
  gl::BufferData(GL_ARRAY_BUFFER, GLsizeiptr(rgb.size() * sizeof(float)), rgb.data(), GL_STATIC_DRAW);
}

void GlRenderer::clear(int width, int height) {
  gl::Viewport(0, 0, width, height);
  gl::ClearColor(0.16f, 0.17f, 0.19f, 1.0f);
  gl::Clear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
}

void GlRenderer::draw(const DrawParams& p) {
  if (p.frame >= frames_ || index_count_ == 0) return;
  gl::Viewport(0, 0, p.viewport_width, p.viewport_height);
  gl::Enable(GL_DEPTH_TEST);
  gl::UseProgram(program_);
  gl::UniformMatrix4fv(u_view_, 1, GL_FALSE, glm::value_ptr(p.view));
  gl::UniformMatrix4fv(u_projection_, 1, GL_FALSE, glm::value_ptr(p.projection));
  gl::Uniform3f(u_light_, 0.3f, 0.5f, 1.0f);
  gl::BindVertexArray(vao_);
  const size_t slot = size_t(p.frame) * vertices_ * 3 * sizeof(float);
  gl::BindBuffer(GL_ARRAY_BUFFER, positions_);
  gl::VertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 0, reinterpret_cast<const void*>(slot));
  gl::EnableVertexAttribArray(0);
  gl::BindBuffer(GL_ARRAY_BUFFER, normals_);
  gl::VertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, 0, reinterpret_cast<const void*>(slot));
  gl::EnableVertexAttribArray(1);
  if (p.color_set >= 0 && uint32_t(p.color_set) < color_sets_) {
    const size_t set = size_t(p.color_set) * vertices_ * 3 * sizeof(float);
    gl::BindBuffer(GL_ARRAY_BUFFER, colors_);
    gl::VertexAttribPointer(2, 3, GL_FLOAT, GL_FALSE, 0, reinterpret_cast<const void*>(set));
    gl::EnableVertexAttribArray(2);
  } else {
    gl::DisableVertexAttribArray(2);
    gl::VertexAttrib3f(2, 0.78f, 0.74f, 0.68f);  // a warm clay grey
  }
  gl::DrawElements(GL_TRIANGLES, GLsizei(index_count_), GL_UNSIGNED_INT, nullptr);
  gl::BindVertexArray(0);
  gl::UseProgram(0);
  gl::Disable(GL_DEPTH_TEST);
}

std::vector<uint8_t> GlRenderer::read_pixels(int width, int height) const {
  std::vector<uint8_t> bottom_up(size_t(width) * height * 3), out(bottom_up.size());
  gl::Finish();
  gl::ReadBuffer(GL_BACK);
  gl::PixelStorei(GL_PACK_ALIGNMENT, 1);
  gl::ReadPixels(0, 0, width, height, GL_RGB, GL_UNSIGNED_BYTE, bottom_up.data());
  const size_t row = size_t(width) * 3;
  for (int y = 0; y < height; ++y) {
    std::copy_n(bottom_up.data() + size_t(height - 1 - y) * row, row, out.data() + size_t(y) * row);
  }
  return out;
}

}  // namespace mocast::viewer
