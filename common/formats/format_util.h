// Helpers shared by the format readers and writers of common/io.h: whole-file reads,
// bounds-checked little-endian field access for binary formats, path naming and the
// "refuse to overwrite" rule of the writers.
//
// Internal to common/: callers use common/io.h.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "common/io.h"  // read_file_bytes
#include "common/status.h"

namespace mocast::formats {

// Reads the whole file into `out` (reusing its capacity). kIo naming the path on failure.
Status read_file_text(const std::string& path, std::string& out);

// Writes `size` bytes to a new file at `path` (truncating). kIo naming the path on failure.
Status write_file_bytes(const std::string& path, const void* data, size_t size);

// "pcow" for "a/b/pcow.pc2"; "pcow" for "a/pcow/" (a trailing slash names the folder).
std::string path_stem(const std::string& path);

// Lower-case extension with its dot (".glb"), or "" when there is none.
std::string lower_extension(const std::string& path);

// The writers' overwrite rule for a single output file: kExists when `path` exists and
// `overwrite` is false; kIo when it exists and is a folder.
Status check_output_file(const std::string& path, bool overwrite);

// A read-only view of a binary file with bounds-checked little-endian reads. Every accessor
// returns false instead of reading past the end, so readers can turn any short read into a
// kTruncated error naming the field and offset.
class ByteView {
 public:
  ByteView(const uint8_t* data, size_t size) : data_(data), size_(size) {}

  size_t size() const { return size_; }
  const uint8_t* data() const { return data_; }
  // True when [offset, offset + length) lies inside the view; no overflow for any inputs.
  bool contains(uint64_t offset, uint64_t length) const {
    return offset <= size_ && length <= size_ - offset;
  }
  bool i32(uint64_t offset, int32_t& out) const { return read_le(offset, out); }
  bool u32(uint64_t offset, uint32_t& out) const { return read_le(offset, out); }
  bool i16(uint64_t offset, int16_t& out) const { return read_le(offset, out); }
  bool f32(uint64_t offset, float& out) const { return read_le(offset, out); }

  // Unchecked versions for regions already validated with contains().
  int16_t i16_at(uint64_t offset) const { int16_t v; load_le(offset, v); return v; }
  int32_t i32_at(uint64_t offset) const { int32_t v; load_le(offset, v); return v; }
  float f32_at(uint64_t offset) const { float v; load_le(offset, v); return v; }

 private:
  template <class T>
  bool read_le(uint64_t offset, T& out) const {
    if (!contains(offset, sizeof(T))) return false;
    load_le(offset, out);
    return true;
  }
  // The formats are little-endian; assemble bytes explicitly so a big-endian host works too.
  template <class T>
  void load_le(uint64_t offset, T& out) const {
    static_assert(sizeof(T) <= 8);
    uint64_t bits = 0;
    for (size_t i = 0; i < sizeof(T); ++i) bits |= uint64_t(data_[offset + i]) << (8 * i);
    if constexpr (sizeof(T) == 2) {
      uint16_t narrow = uint16_t(bits);
      std::memcpy(&out, &narrow, sizeof(T));
    } else {
      uint32_t narrow = uint32_t(bits);
      std::memcpy(&out, &narrow, sizeof(T));
    }
  }

  const uint8_t* data_;
  size_t size_;
};

// Appends the little-endian bytes of `value` (int32, uint32 or float) to `out`.
template <class T>
void append_le(std::vector<uint8_t>& out, T value) {
  static_assert(sizeof(T) == 4);
  uint32_t bits;
  std::memcpy(&bits, &value, 4);
  for (int i = 0; i < 4; ++i) out.push_back(uint8_t(bits >> (8 * i)));
}

// "field num_frames at offset 40"-style context for binary error messages.
std::string field_at(const char* field, uint64_t offset);

}  // namespace mocast::formats
