// Motion strength class of a (cluster, segment): the analysis assigns it (codec/analysis.h), the
// stream carries it (MAPS) and a session's frame skipping reads it (k1 for gentle, k2 for steady
// segments; codec/stream_layout.h). A format value: the numbers are written to the file.
#pragma once

#include <cstdint>

namespace mocast {

enum class MotionClass : uint8_t { kDrastic = 0, kGentle = 1, kSteady = 2 };

// "drastic", "gentle", "steady" ("unknown" for any other value).
inline const char* motion_class_name(MotionClass c) {
  switch (c) {
    case MotionClass::kDrastic: return "drastic";
    case MotionClass::kGentle: return "gentle";
    case MotionClass::kSteady: return "steady";
  }
  return "unknown";
}

}  // namespace mocast
