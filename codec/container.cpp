#include "codec/container.h"

#include <cstring>

#include "codec/format_version.h"
#include "common/bytes.h"

namespace mocast {

std::string section_name(uint32_t type) {
  std::string s(4, ' ');
  for (int i = 0; i < 4; ++i) {
    const char c = char((type >> (8 * i)) & 0xFF);
    s[size_t(i)] = (c >= 32 && c < 127) ? c : '?';
  }
  return s;
}

const SectionEntry* ContainerIndex::find(uint32_t type) const {
  for (const SectionEntry& e : sections) {
    if (e.type == type) return &e;
  }
  return nullptr;
}

StatusOr<size_t> container_header_size(const uint8_t* data, size_t size) {
  if (size < kContainerFixedHeader) {
    return make_error(ErrorCode::kTruncated, "container header needs " + std::to_string(kContainerFixedHeader) +
                                                 " bytes, have " + std::to_string(size));
  }
  if (std::memcmp(data, kContainerMagic, sizeof(kContainerMagic)) != 0) {
    return make_error(ErrorCode::kParse, "not a mocast file (bad magic)");
  }
  ByteReader r(data + 12, 4);
  uint32_t count = 0;
  MOCAST_RETURN_IF_ERROR(r.u32(count, "section count"));
  if (count > kMaxSections) {
    return make_error(ErrorCode::kLimit, "section count " + std::to_string(count) + " exceeds " +
                                             std::to_string(kMaxSections));
  }
  return kContainerFixedHeader + size_t(count) * kContainerIndexEntry;
}

StatusOr<ContainerIndex> read_container_index(const uint8_t* data, size_t size) {
  MOCAST_ASSIGN_OR_RETURN(const size_t header_size, container_header_size(data, size));
  ByteReader r(data, size);
  const uint8_t* magic = nullptr;
  MOCAST_RETURN_IF_ERROR(r.bytes(magic, 8, "magic"));
  ContainerIndex index;
  MOCAST_RETURN_IF_ERROR(r.u16(index.major, "format major"));
  MOCAST_RETURN_IF_ERROR(r.u16(index.minor, "format minor"));
  if (index.major != kFormatMajor) {
    return make_error(ErrorCode::kVersion, "format version " + std::to_string(index.major) + "." +
                                               std::to_string(index.minor) + " is not readable by this build (reads " +
                                               format_version_string() + ")");
  }
  uint32_t count = 0, index_crc = 0;
  MOCAST_RETURN_IF_ERROR(r.u32(count, "section count"));
  MOCAST_RETURN_IF_ERROR(r.u32(index_crc, "index crc"));
  if (size < header_size) {
    return make_error(ErrorCode::kTruncated, "container index needs " + std::to_string(header_size) +
                                                 " bytes, have " + std::to_string(size));
  }
  if (crc32(data + kContainerFixedHeader, header_size - kContainerFixedHeader) != index_crc) {
    return make_error(ErrorCode::kCorrupt, "index CRC mismatch");
  }
  index.header_bytes = header_size;
  uint64_t expected_offset = header_size;
  for (uint32_t i = 0; i < count; ++i) {
    SectionEntry e;
    MOCAST_RETURN_IF_ERROR(r.u32(e.type, "section type"));
    MOCAST_RETURN_IF_ERROR(r.u64(e.offset, "section offset"));
    MOCAST_RETURN_IF_ERROR(r.u64(e.length, "section length"));
    MOCAST_RETURN_IF_ERROR(r.u32(e.crc, "section crc"));
    // Sections are contiguous and in order: no gaps, no overlaps, no overflow.
    if (e.offset != expected_offset || e.length > (uint64_t(1) << 40)) {
      return make_error(ErrorCode::kCorrupt, "section " + std::to_string(i) + " (" + section_name(e.type) +
                                                 ") has offset " + std::to_string(e.offset) + ", expected " +
                                                 std::to_string(expected_offset));
    }
    expected_offset = e.offset + e.length;
    if (e.type == kSectionChunk) {
      index.chunk_sections.push_back(i);
      if (index.chunk_sections.size() == 1) index.base_end = expected_offset;
    }
    index.sections.push_back(e);
  }
  index.file_bytes = expected_offset;
  for (uint32_t required : {kSectionMeta, kSectionConnectivity, kSectionMaps, kSectionRdTable}) {
    const SectionEntry* e = index.find(required);
    if (!e) return make_error(ErrorCode::kCorrupt, "missing section " + section_name(required));
    if (index.chunk_sections.empty() || e->offset >= index.base_end) {
      return make_error(ErrorCode::kCorrupt, "section " + section_name(required) + " is not in the base packet");
    }
  }
  return index;
}

Status check_section(const uint8_t* data, size_t size, const SectionEntry& entry) {
  if (entry.offset + entry.length > size) {
    return make_error(ErrorCode::kTruncated, "section " + section_name(entry.type) + " ends at byte " +
                                                 std::to_string(entry.offset + entry.length) + ", have " +
                                                 std::to_string(size));
  }
  if (crc32(data + entry.offset, size_t(entry.length)) != entry.crc) {
    return make_error(ErrorCode::kCorrupt, "section " + section_name(entry.type) + " CRC mismatch");
  }
  return {};
}

std::vector<uint8_t> write_container(const std::vector<std::pair<uint32_t, std::vector<uint8_t>>>& sections) {
  const size_t header_size = kContainerFixedHeader + sections.size() * kContainerIndexEntry;
  ByteWriter index;
  uint64_t offset = header_size;
  for (const auto& [type, payload] : sections) {
    index.u32(type);
    index.u64(offset);
    index.u64(payload.size());
    index.u32(crc32(payload.data(), payload.size()));
    offset += payload.size();
  }
  ByteWriter out;
  out.bytes(kContainerMagic, sizeof(kContainerMagic));
  out.u16(kFormatMajor);
  out.u16(kFormatMinor);
  out.u32(uint32_t(sections.size()));
  out.u32(crc32(index.data().data(), index.size()));
  out.bytes(index.data());
  for (const auto& section : sections) out.bytes(section.second);
  return out.take();
}

}  // namespace mocast
