// The .mocast container (codec/FORMAT.md): magic, format version, an index of sections with
// offsets, lengths and CRC32, then the sections. The base packet (header, index, META, CONN,
// MAPS, RDTB, the first CHNK) is the byte range [0, base_end); every refinement chunk is its
// own contiguous CHNK section after it, so a plain HTTP server can serve them by range.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/status.h"

namespace mocast {

constexpr uint32_t fourcc(const char (&s)[5]) {
  return uint32_t(uint8_t(s[0])) | uint32_t(uint8_t(s[1])) << 8 | uint32_t(uint8_t(s[2])) << 16 |
         uint32_t(uint8_t(s[3])) << 24;
}
inline constexpr uint32_t kSectionMeta = fourcc("META");
inline constexpr uint32_t kSectionConnectivity = fourcc("CONN");
inline constexpr uint32_t kSectionMaps = fourcc("MAPS");
inline constexpr uint32_t kSectionRdTable = fourcc("RDTB");
inline constexpr uint32_t kSectionChunk = fourcc("CHNK");
inline constexpr uint32_t kSectionVertexOrder = fourcc("VORD");
std::string section_name(uint32_t type);

// Hard limits of a decoder: anything beyond is refused before allocation (kLimit).
inline constexpr uint32_t kMaxSections = 4096;
inline constexpr uint32_t kMaxVertices = 1u << 24;
inline constexpr uint32_t kMaxFrames = 1u << 20;
inline constexpr uint32_t kMaxTriangles = 1u << 25;
inline constexpr uint64_t kMaxVertexFrames = uint64_t(1) << 31;  // N * F

struct SectionEntry {
  uint32_t type = 0;
  uint64_t offset = 0;  // from the start of the file
  uint64_t length = 0;
  uint32_t crc = 0;     // CRC32 of the section bytes
};

struct ContainerIndex {
  uint16_t major = 0, minor = 0;
  std::vector<SectionEntry> sections;  // in file order
  uint64_t header_bytes = 0;           // magic + version + index
  uint64_t base_end = 0;               // end of the first CHNK section
  uint64_t file_bytes = 0;             // end of the last section
  std::vector<uint32_t> chunk_sections;  // indices into sections of the CHNK entries, in order
  const SectionEntry* find(uint32_t type) const;
};

// Size of the fixed header before the index entries.
inline constexpr size_t kContainerFixedHeader = 20;
inline constexpr size_t kContainerIndexEntry = 24;

// Parses and checks the header and index of a container held in `data` (at least the header
// and index must be present). Checks: magic, major version, index CRC, section bounds inside
// the declared file, order and the presence of the required sections. Does not read sections.
StatusOr<ContainerIndex> read_container_index(const uint8_t* data, size_t size);

// Bytes needed to parse the index (the fixed header tells how many entries follow), or an
// error when `size` is too short to tell or the magic is wrong.
StatusOr<size_t> container_header_size(const uint8_t* data, size_t size);

// Verifies the CRC of section `entry` present in `data`.
Status check_section(const uint8_t* data, size_t size, const SectionEntry& entry);

// Lays out a container from (type, payload) pairs in the given order.
std::vector<uint8_t> write_container(const std::vector<std::pair<uint32_t, std::vector<uint8_t>>>& sections);

}  // namespace mocast
