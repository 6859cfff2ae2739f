// Helpers shared by the subcommands of the `mocast` program.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>

#include "common/io.h"
#include "common/status.h"

namespace mocast::cli {

// Exit codes of every mocast program: 0 ok, 1 usage, 2 bad input or failure.
constexpr int kExitOk = 0;
constexpr int kExitUsage = 1;
constexpr int kExitData = 2;

// Prints "mocast <command>: <error>" on stderr and returns the exit code for it.
inline int report_error(const std::string& command, const Status& status) {
  std::cerr << "mocast " << command << ": " << status.to_string() << "\n";
  return status.code() == ErrorCode::kUsage ? kExitUsage : kExitData;
}

// --max-frames and --max-memory: raise (or lower) what an input may ask for (common/limits.h).
inline void add_limit_options(CLI::App* command, InputLimits& limits) {
  command->add_option("--max-frames", limits.max_frames, "Refuse inputs of more frames than this")
      ->capture_default_str()->check(CLI::PositiveNumber);
  command
      ->add_option("--max-memory", limits.max_position_bytes,
                   "Refuse inputs whose positions (N x F x 12 bytes) need more than this (suffixes KiB, MiB, GiB)")
      ->capture_default_str()->transform(CLI::AsSizeValue(false));
}

// The input options every reading subcommand takes: --fps (glTF bake rate, and the rate given
// to OBJ and PC2 input, which carry none), --md3-surface, --connectivity (faces of a .pc2).
inline void add_read_options(CLI::App* command, ReadOptions& read) {
  command
      ->add_option_function<float>(
          "--fps", [&read](float fps) { read.gltf_frame_rate = read.default_frame_rate = fps; },
          "Frames per second: glTF bake rate, and the rate given to OBJ/PC2 input")
      ->check(CLI::Range(0.001, 10000.0));
  command->add_option("--md3-surface", read.md3_surface, "MD3 surface to take (-1 merges all)");
  command->add_option("--connectivity", read.connectivity_obj, "OBJ giving the faces of a .pc2");
  add_limit_options(command, read.limits);
}

// A subcommand registers its options on `app` and sets `run`, called after parsing.
using CommandRunner = std::function<int()>;
using CommandFactory = void (*)(CLI::App& parent, CommandRunner& run);

}  // namespace mocast::cli
