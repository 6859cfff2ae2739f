#include "codec/format_version.h"

namespace mocast {

std::string format_version_string() {
  return std::to_string(kFormatMajor) + "." + std::to_string(kFormatMinor);
}

}  // namespace mocast
