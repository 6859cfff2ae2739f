// Helpers shared by the subcommands of the `mocast` program.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>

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

// A subcommand registers its options on `app` and sets `run`, called after parsing.
using CommandRunner = std::function<int()>;
using CommandFactory = void (*)(CLI::App& parent, CommandRunner& run);

}  // namespace mocast::cli
