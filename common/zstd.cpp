#include "common/zstd.h"

#include <zstd.h>

#include <new>
#include <string>

namespace mocast {

void zstd_compress_append(const uint8_t* data, size_t size, int level, std::vector<uint8_t>& out) {
  const size_t start = out.size();
  out.resize(start + ZSTD_compressBound(size));
  const size_t written = ZSTD_compress(out.data() + start, out.size() - start, data, size, level);
  // With a ZSTD_compressBound destination the only failure left is memory.
  if (ZSTD_isError(written)) throw std::bad_alloc();
  out.resize(start + written);
}

std::vector<uint8_t> zstd_compress(const uint8_t* data, size_t size, int level) {
  std::vector<uint8_t> out;
  zstd_compress_append(data, size, level, out);
  return out;
}

namespace {

StatusOr<std::vector<uint8_t>> inflate(const uint8_t* data, size_t size, size_t capacity, const char* what,
                                       const std::string& bound) {
  std::vector<uint8_t> out(capacity);
  const size_t got = ZSTD_decompress(out.data(), out.size(), data, size);
  if (ZSTD_isError(got)) {
    return make_error(ErrorCode::kCorrupt, std::string(what) + ": zstd payload does not inflate to " + bound + " (" +
                                               ZSTD_getErrorName(got) + ")");
  }
  out.resize(got);
  return out;
}

}  // namespace

StatusOr<std::vector<uint8_t>> zstd_decompress_exact(const uint8_t* data, size_t size, size_t expected_size,
                                                     const char* what) {
  const std::string bound = "its declared " + std::to_string(expected_size) + " bytes";
  MOCAST_ASSIGN_OR_RETURN(std::vector<uint8_t> out, inflate(data, size, expected_size, what, bound));
  if (out.size() != expected_size) {
    return make_error(ErrorCode::kCorrupt, std::string(what) + ": zstd payload does not inflate to " + bound + " (" +
                                               std::to_string(out.size()) + ")");
  }
  return out;
}

StatusOr<std::vector<uint8_t>> zstd_decompress_at_most(const uint8_t* data, size_t size, size_t max_size,
                                                       const char* what) {
  return inflate(data, size, max_size, what, "at most " + std::to_string(max_size) + " bytes");
}

}  // namespace mocast
