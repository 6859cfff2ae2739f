// Loading an animation input the way every program takes one (the `mocast` subcommands, the
// server, mocast-fetch, the viewer): any animation format of common/io.h, an encoded .mocast
// file (decoded in full), or "sample:" for the built-in procedural animation.
#pragma once

#include <cstdint>
#include <string>

#include "common/animation.h"
#include "common/io.h"

namespace mocast {

// True for the built-in sample's pseudo path "sample:" (optionally "sample:detail=N").
bool is_sample_path(const std::string& path);

// Reads `path` as described above.
StatusOr<Animation> load_animation(const std::string& path, const ReadOptions& options = {});

// True when the file is a regular file and starts with the .mocast magic (a FIFO is never
// opened: that would block).
bool is_mocast_file(const std::string& path);

// kLimit when the stream in `data` declares more frames or positions than `limits` allow
// (from its header, before anything of that size is decoded); errors of describe_stream
// otherwise. `label` prefixes the message. The header is checked before MAPS is read (its
// labels, clusters x vertices, are what a hostile header makes large).
Status check_stream_size(const uint8_t* data, size_t size, const InputLimits& limits, const std::string& label);
// The same check from the index and META alone, without describe_stream (`mocast info`).
Status check_stream_header_size(const uint8_t* data, size_t size, const InputLimits& limits, const std::string& label);

// Bytes of a file, or the summed bytes of the files in a folder; 0 for "sample:".
uint64_t input_bytes(const std::string& path);

}  // namespace mocast
