// What an input file may make a program do: the bounds every reader applies before it
// allocates or bakes, the same in `mocast`, mocast-server (inputs loaded at start) and
// mocast-view.
//
// A file of a few hundred bytes can declare an animation of gigabytes (a glTF key time of 1e6 s
// baked at 30 fps, a PC2 or MD3 header's counts) or nest JSON deep enough to overflow the
// parser's stack. Counts are also checked against the bytes present by each reader; these
// limits bound what a consistent but enormous file asks for. The defaults admit every real
// sequence we know by orders of magnitude; a user with a bigger one raises them
// (`--max-frames`, `--max-memory` in the CLI), and every refusal names the number and the
// option.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "common/status.h"

namespace mocast {

struct InputLimits {
  // Frames of one animation (after baking, for glTF).
  uint64_t max_frames = 1'000'000;
  // Bytes of decoded positions, N x F x 3 floats.
  uint64_t max_position_bytes = uint64_t(4) << 30;  // 4 GiB
  // Nesting of JSON arrays and objects in a .gltf/.glb; real files nest about 10 deep.
  uint32_t max_json_depth = 64;
};

// kLimit naming the counts, the limit and the option that raises it when `vertices` x
// `frames` is beyond `limits`; ok otherwise. `what` prefixes the message (usually the path).
Status check_animation_size(uint64_t vertices, uint64_t frames, const InputLimits& limits,
                            const std::string& what);

// The deepest nesting of '[' and '{' in `json` outside string literals (escapes honoured).
// Linear, no recursion, never fails: malformed JSON is the parser's business.
uint32_t json_nesting_depth(std::string_view json);

// kLimit when json_nesting_depth(json) > limits.max_json_depth, before any parser recurses.
Status check_json_depth(std::string_view json, const InputLimits& limits, const std::string& what);

}  // namespace mocast
