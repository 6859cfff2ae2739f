// Screenshot output: PNG (stb_image_write from Debian's libstb), or binary PPM when the path
// ends in .ppm (trivial to read from a test script without an image library).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/status.h"

namespace mocast::viewer {

// Writes `rgb` (width * height * 3 bytes, top row first) as PNG or PPM (by the extension).
// kIo when it cannot.
Status write_image(const std::string& path, int width, int height, const std::vector<uint8_t>& rgb);

}  // namespace mocast::viewer
