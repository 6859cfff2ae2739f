#include "client/viewer/gl_loader.h"

namespace mocast::viewer::gl {

#define MOCAST_GL_DEFINE(type, name) type name = nullptr;
MOCAST_GL_FUNCTIONS(MOCAST_GL_DEFINE)
#undef MOCAST_GL_DEFINE

std::string load(ProcLoader loader) {
#define MOCAST_GL_LOAD(type, name)                                  \
  name = reinterpret_cast<type>(loader("gl" #name));                \
  if (name == nullptr) return "gl" #name;
  MOCAST_GL_FUNCTIONS(MOCAST_GL_LOAD)
#undef MOCAST_GL_LOAD
  return {};
}

}  // namespace mocast::viewer::gl
