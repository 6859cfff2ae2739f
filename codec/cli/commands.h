// The subcommands of `mocast`, one file each (cmd_<name>.cpp).
#pragma once

#include "codec/cli/cli_util.h"

namespace mocast::cli {

void add_info_command(CLI::App& parent, CommandRunner& run);
void add_convert_command(CLI::App& parent, CommandRunner& run);
void add_eval_command(CLI::App& parent, CommandRunner& run);
void add_analyze_command(CLI::App& parent, CommandRunner& run);
void add_similar_command(CLI::App& parent, CommandRunner& run);
void add_encode_command(CLI::App& parent, CommandRunner& run);
void add_decode_command(CLI::App& parent, CommandRunner& run);

}  // namespace mocast::cli
