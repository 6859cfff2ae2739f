#include "common/limits.h"

#include <algorithm>

namespace mocast {

Status check_animation_size(uint64_t vertices, uint64_t frames, const InputLimits& limits,
                            const std::string& what) {
  const std::string prefix = what.empty() ? "" : what + ": ";
  if (frames > limits.max_frames) {
    return make_error(ErrorCode::kLimit, prefix + std::to_string(frames) + " frames, more than the limit of " +
                                             std::to_string(limits.max_frames) +
                                             " (raise it with --max-frames)");
  }
  // frames <= max_frames and vertices < 2^32 here in practice; guard the product anyway.
  const uint64_t per_frame = vertices * 12;
  const bool overflow = vertices != 0 && (per_frame / 12 != vertices || frames > UINT64_MAX / per_frame);
  const uint64_t bytes = overflow ? UINT64_MAX : per_frame * frames;
  if (bytes > limits.max_position_bytes) {
    return make_error(ErrorCode::kLimit,
                      prefix + std::to_string(vertices) + " vertices x " + std::to_string(frames) +
                          " frames need " + (overflow ? std::string("more than 2^64") : std::to_string(bytes)) +
                          " bytes of positions, more than the limit of " +
                          std::to_string(limits.max_position_bytes) + " (raise it with --max-memory)");
  }
  return {};
}

uint32_t json_nesting_depth(std::string_view json) {
  uint32_t depth = 0, deepest = 0;
  bool in_string = false, escaped = false;
  for (const char c : json) {
    if (in_string) {
      if (escaped) {
        escaped = false;
      } else if (c == '\\') {
        escaped = true;
      } else if (c == '"') {
        in_string = false;
      }
      continue;
    }
    switch (c) {
      case '"': in_string = true; break;
      case '[':
      case '{':
        deepest = std::max(deepest, ++depth);
        break;
      case ']':
      case '}':
        if (depth > 0) --depth;
        break;
      default: break;
    }
  }
  return deepest;
}

Status check_json_depth(std::string_view json, const InputLimits& limits, const std::string& what) {
  const uint32_t depth = json_nesting_depth(json);
  if (depth <= limits.max_json_depth) return {};
  return make_error(ErrorCode::kLimit, (what.empty() ? "" : what + ": ") + "JSON nests " + std::to_string(depth) +
                                           " levels deep, more than the limit of " +
                                           std::to_string(limits.max_json_depth));
}

}  // namespace mocast
