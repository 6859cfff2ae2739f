#include "client/viewer/image.h"

#include <cstdio>

#include <stb_image_write.h>

namespace mocast::viewer {

Status write_image(const std::string& path, int width, int height, const std::vector<uint8_t>& rgb) {
  if (rgb.size() != size_t(width) * size_t(height) * 3) {
    return make_error(ErrorCode::kInvalid, "image of " + std::to_string(rgb.size()) + " bytes is not " +
                                               std::to_string(width) + "x" + std::to_string(height) + " RGB");
  }
  if (path.size() > 4 && path.compare(path.size() - 4, 4, ".ppm") == 0) {
    std::FILE* f = std::fopen(path.c_str(), "wb");
    if (f == nullptr) return make_error(ErrorCode::kIo, "cannot write " + path);
    std::fprintf(f, "P6\n%d %d\n255\n", width, height);
    const bool ok = std::fwrite(rgb.data(), 1, rgb.size(), f) == rgb.size();
    if (std::fclose(f) != 0 || !ok) return make_error(ErrorCode::kIo, "cannot write " + path);
    return {};
  }
  if (!stbi_write_png(path.c_str(), width, height, 3, rgb.data(), width * 3)) {
    return make_error(ErrorCode::kIo, "cannot write " + path);
  }
  return {};
}

}  // namespace mocast::viewer
