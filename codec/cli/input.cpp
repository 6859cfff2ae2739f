#include "codec/cli/input.h"

#include <filesystem>
#include <system_error>

#include "common/sample.h"

namespace mocast::cli {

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
  return read_animation(path, options);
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

}  // namespace mocast::cli
