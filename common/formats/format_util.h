// Helpers shared by the format readers and writers of common/io.h: whole-file reads, path
// naming, error context and the "refuse to overwrite" rule of the writers. Binary formats read
// and write their fields with common/bytes.h.
//
// Internal to common/: callers use common/io.h.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "common/bytes.h"
#include "common/io.h"  // read_file_bytes
#include "common/status.h"

namespace mocast::formats {

// Reads the whole file into `out` (reusing its capacity). kIo naming the path on failure.
Status read_file_text(const std::string& path, std::string& out);

// "pcow" for "a/b/pcow.pc2"; "pcow" for "a/pcow/" (a trailing slash names the folder).
std::string path_stem(const std::string& path);

// Lower-case extension with its dot (".glb"), or "" when there is none.
std::string lower_extension(const std::string& path);

// The writers' overwrite rule for a single output file: kExists when `path` exists and
// `overwrite` is false; kIo when it exists and is a folder.
Status check_output_file(const std::string& path, bool overwrite);

// "field num_frames at offset 40"-style context for binary error messages.
std::string field_at(const char* field, uint64_t offset);

}  // namespace mocast::formats
