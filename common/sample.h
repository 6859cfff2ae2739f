// The built-in sample animation: a deterministic procedural four-legged creature.
//
// Made by the project's own code so the demo and the tests never depend on outside data. It is
// chosen to give the analysis something real to find: repeated motion (a walk cycle repeated
// several times, then an idle pose with head and tail motion, then walking again) and parts
// that move differently (legs swing in diagonal pairs, the body bobs, the tail wags, the head
// nods), each part a closed surface.
#pragma once

#include <cstdint>

#include "common/animation.h"

namespace mocast {

struct SampleOptions {
  // Walk frames before the idle section, idle frames, walk frames after it.
  uint32_t walk_frames = 144;
  uint32_t idle_frames = 48;
  uint32_t walk_again_frames = 72;
  uint32_t gait_period = 36;  // frames per walk cycle
  float frame_rate = 30.0f;
  // Tessellation scale: 1 gives about 2900 vertices; 2 about four times as many.
  int detail = 1;
};

// Deterministic: the same options give bit-identical positions on a given platform.
Animation make_sample_animation(const SampleOptions& options = {});

}  // namespace mocast
