// The OpenGL 3.3 core entry points the viewer uses, loaded at run time through the window
// system (glfwGetProcAddress) so the program needs no loader library. Only what the renderer
// calls is listed; ImGui's OpenGL3 backend brings its own loader.
//
// The functions live in namespace mocast::viewer::gl without their "gl" prefix (gl::Clear),
// so they never clash with the system's GL headers.
#pragma once

#include <GL/glcorearb.h>

#include <string>

namespace mocast::viewer::gl {

#define MOCAST_GL_FUNCTIONS(X)                                        \
  X(PFNGLCLEARPROC, Clear)                                            \
  X(PFNGLCLEARCOLORPROC, ClearColor)                                  \
  X(PFNGLVIEWPORTPROC, Viewport)                                      \
  X(PFNGLENABLEPROC, Enable)                                          \
  X(PFNGLDISABLEPROC, Disable)                                        \
  X(PFNGLGETERRORPROC, GetError)                                      \
  X(PFNGLGETSTRINGPROC, GetString)                                    \
  X(PFNGLDRAWELEMENTSPROC, DrawElements)                              \
  X(PFNGLREADPIXELSPROC, ReadPixels)                                  \
  X(PFNGLREADBUFFERPROC, ReadBuffer)                                  \
  X(PFNGLPIXELSTOREIPROC, PixelStorei)                                \
  X(PFNGLFINISHPROC, Finish)                                          \
  X(PFNGLCREATESHADERPROC, CreateShader)                              \
  X(PFNGLSHADERSOURCEPROC, ShaderSource)                              \
  X(PFNGLCOMPILESHADERPROC, CompileShader)                            \
  X(PFNGLGETSHADERIVPROC, GetShaderiv)                                \
  X(PFNGLGETSHADERINFOLOGPROC, GetShaderInfoLog)                      \
  X(PFNGLDELETESHADERPROC, DeleteShader)                              \
  X(PFNGLCREATEPROGRAMPROC, CreateProgram)                            \
  X(PFNGLATTACHSHADERPROC, AttachShader)                              \
  X(PFNGLBINDATTRIBLOCATIONPROC, BindAttribLocation)                  \
  X(PFNGLLINKPROGRAMPROC, LinkProgram)                                \
  X(PFNGLGETPROGRAMIVPROC, GetProgramiv)                              \
  X(PFNGLGETPROGRAMINFOLOGPROC, GetProgramInfoLog)                    \
  X(PFNGLDELETEPROGRAMPROC, DeleteProgram)                            \
  X(PFNGLUSEPROGRAMPROC, UseProgram)                                  \
  X(PFNGLGETUNIFORMLOCATIONPROC, GetUniformLocation)                  \
  X(PFNGLUNIFORMMATRIX4FVPROC, UniformMatrix4fv)                      \
  X(PFNGLUNIFORM3FPROC, Uniform3f)                                    \
  X(PFNGLGENVERTEXARRAYSPROC, GenVertexArrays)                        \
  X(PFNGLBINDVERTEXARRAYPROC, BindVertexArray)                        \
  X(PFNGLDELETEVERTEXARRAYSPROC, DeleteVertexArrays)                  \
  X(PFNGLGENBUFFERSPROC, GenBuffers)                                  \
  X(PFNGLBINDBUFFERPROC, BindBuffer)                                  \
  X(PFNGLBUFFERDATAPROC, BufferData)                                  \
  X(PFNGLBUFFERSUBDATAPROC, BufferSubData)                            \
  X(PFNGLDELETEBUFFERSPROC, DeleteBuffers)                            \
  X(PFNGLVERTEXATTRIBPOINTERPROC, VertexAttribPointer)                \
  X(PFNGLENABLEVERTEXATTRIBARRAYPROC, EnableVertexAttribArray)        \
  X(PFNGLDISABLEVERTEXATTRIBARRAYPROC, DisableVertexAttribArray)      \
  X(PFNGLVERTEXATTRIB3FPROC, VertexAttrib3f)

#define MOCAST_GL_DECLARE(type, name) extern type name;
MOCAST_GL_FUNCTIONS(MOCAST_GL_DECLARE)
#undef MOCAST_GL_DECLARE

using ProcLoader = void (*(*)(const char*))();

// Loads every function above with `loader` (glfwGetProcAddress) for the current context.
// Returns the name of the first missing one, or an empty string when all were found.
std::string load(ProcLoader loader);

}  // namespace mocast::viewer::gl
