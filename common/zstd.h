// The one zstd wrapper: whole buffers in, whole buffers out, with one error policy. Compression
// fails only when zstd cannot allocate, which is reported as std::bad_alloc like any other
// allocation failure. Decompression takes untrusted bytes: a payload that is not zstd, or that
// inflates to more than the caller allows (or, for the exact form, to any other size), is
// kCorrupt naming `what`; the output is never larger than the caller's bound.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "common/status.h"

namespace mocast {

// One zstd frame of `data` at `level` (1..19), appended to `out`.
void zstd_compress_append(const uint8_t* data, size_t size, int level, std::vector<uint8_t>& out);
std::vector<uint8_t> zstd_compress(const uint8_t* data, size_t size, int level);

// The payload, which must inflate to exactly `expected_size` bytes.
StatusOr<std::vector<uint8_t>> zstd_decompress_exact(const uint8_t* data, size_t size, size_t expected_size,
                                                     const char* what);
// The payload, which must inflate to at most `max_size` bytes.
StatusOr<std::vector<uint8_t>> zstd_decompress_at_most(const uint8_t* data, size_t size, size_t max_size,
                                                       const char* what);

}  // namespace mocast
