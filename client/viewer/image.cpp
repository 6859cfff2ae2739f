#include "client/viewer/image.h"

#include <string>

#include <stb_image_write.h>

#include "common/atomic_file.h"

namespace mocast::viewer {

Status write_image(const std::string& path, int width, int height, const std::vector<uint8_t>& rgb) {
  if (rgb.size() != size_t(width) * size_t(height) * 3) {
    return make_error(ErrorCode::kInvalid, "image of " + std::to_string(rgb.size()) + " bytes is not " +
                                               std::to_string(width) + "x" + std::to_string(height) + " RGB");
  }
  // Encoded in memory and written atomically (common/atomic_file.h): a failed write leaves the
  // old image, not a fragment. A screenshot replaces an older one of the same name (scripts
  // re-run into their folder).
  std::vector<uint8_t> encoded;
  if (path.size() > 4 && path.compare(path.size() - 4, 4, ".ppm") == 0) {
    const std::string header = "P6\n" + std::to_string(width) + " " + std::to_string(height) + "\n255\n";
    encoded.assign(header.begin(), header.end());
    encoded.insert(encoded.end(), rgb.begin(), rgb.end());
  } else {
    auto append = [](void* out, void* data, int size) {
      auto* bytes = static_cast<std::vector<uint8_t>*>(out);
      bytes->insert(bytes->end(), static_cast<uint8_t*>(data), static_cast<uint8_t*>(data) + size);
    };
    if (!stbi_write_png_to_func(append, &encoded, width, height, 3, rgb.data(), width * 3)) {
      return make_error(ErrorCode::kIo, "cannot encode " + path + " as PNG");
    }
  }
  return write_file_atomically(path, encoded.data(), encoded.size(), true);
}

}  // namespace mocast::viewer
