#include "codec/input.h"

#include <filesystem>
#include <system_error>

#include <cstring>
#include <fstream>

#include "codec/decoder.h"
#include "codec/format_version.h"
#include "codec/stream_description.h"
#include "common/sample.h"

namespace mocast {

bool is_sample_path(const std::string& path) { return path.rfind("sample:", 0) == 0; }

StatusOr<Animation> load_animation(const std::string& path, const ReadOptions& options) {
  if (is_sample_path(path)) {
    SampleOptions sample;
    const std::string rest = path.substr(7);
    if (rest.rfind("detail=", 0) == 0) {
      try {
        sample.detail = std::stoi(rest.substr(7));
      } catch (...) {
        return make_error(ErrorCode::kUsage, "bad sample detail in '" + path + "'");
      }
      if (sample.detail < 1 || sample.detail > 8) {
        return make_error(ErrorCode::kUsage, "sample detail must be 1..8");
      }
    } else if (!rest.empty()) {
      return make_error(ErrorCode::kUsage, "unknown sample option '" + rest + "' (try sample: or sample:detail=2)");
    }
    return make_sample_animation(sample);
  }
  if (is_mocast_file(path)) {
    MOCAST_ASSIGN_OR_RETURN(const std::vector<uint8_t> bytes, read_file_bytes(path));
    MOCAST_RETURN_IF_ERROR(check_stream_size(bytes.data(), bytes.size(), options.limits, path));
    StatusOr<Animation> decoded = decode_file(bytes);
    if (!decoded.ok()) return decoded.status().with_context(path);
    return decoded;
  }
  return read_animation(path, options);
}

Status check_stream_header_size(const uint8_t* data, size_t size, const InputLimits& limits, const std::string& label) {
  // META alone: the MAPS section inflates to per-cluster labels (clusters x vertices),
  // which a few KB of zstd can make gigabytes of; the size limits must refuse such a header
  // before describe_stream reads MAPS.
  StatusOr<ContainerIndex> index = read_container_index(data, size);
  if (!index.ok()) return index.status().with_context(label);
  const SectionEntry& meta = *index->find(kSectionMeta);
  if (Status s = check_section(data, size, meta); !s.ok()) return s.with_context(label);
  StatusOr<StreamHeader> header = read_meta(data + meta.offset, size_t(meta.length));
  if (!header.ok()) return header.status().with_context(label);
  return check_animation_size(header->num_vertices, header->num_frames, limits, label);
}

Status check_stream_size(const uint8_t* data, size_t size, const InputLimits& limits, const std::string& label) {
  MOCAST_RETURN_IF_ERROR(check_stream_header_size(data, size, limits, label));
  StatusOr<StreamDescription> description = describe_stream(data, size);
  if (!description.ok()) return description.status().with_context(label);
  return check_animation_size(description->header.num_vertices, description->header.num_frames, limits, label);
}

bool is_mocast_file(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return false;
  std::ifstream in(path, std::ios::binary);
  char magic[sizeof(kContainerMagic)] = {};
  in.read(magic, sizeof(magic));
  return in.gcount() == sizeof(magic) && std::memcmp(magic, kContainerMagic, sizeof(magic)) == 0;
}

uint64_t input_bytes(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (is_sample_path(path)) return 0;
  if (fs::is_directory(path, ec)) {
    uint64_t total = 0;
    for (const auto& entry : fs::directory_iterator(path, ec)) {
      if (entry.is_regular_file(ec)) total += entry.file_size(ec);
    }
    return total;
  }
  const auto size = fs::file_size(path, ec);
  return ec ? 0 : uint64_t(size);
}

}  // namespace mocast
