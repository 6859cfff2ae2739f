// Loading the input of a subcommand: any animation format of common/io.h, an encoded .mocast
// file (decoded in full), or "sample:" for the built-in procedural animation.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/animation.h"
#include "common/io.h"

namespace mocast::cli {

// The input options every reading subcommand takes: --fps (glTF bake rate, and the rate given
// to OBJ and PC2 input, which carry none), --md3-surface, --connectivity (faces of a .pc2).
void add_read_options(CLI::App* command, ReadOptions& read);

// True for the built-in sample's pseudo path "sample:" (optionally "sample:detail=N").
bool is_sample_path(const std::string& path);

// Reads `path` as described above.
StatusOr<Animation> load_animation(const std::string& path, const ReadOptions& options = {});

// The whole content of a file (kIo when it cannot be read).
StatusOr<std::vector<uint8_t>> read_file_bytes(const std::string& path);

// True when the file starts with the .mocast magic.
bool is_mocast_file(const std::string& path);

// Bytes of a file, or the summed bytes of the files in a folder; 0 for "sample:".
uint64_t input_bytes(const std::string& path);

}  // namespace mocast::cli
