#include "common/formats/format_util.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <system_error>

namespace mocast::formats {

namespace fs = std::filesystem;

namespace {

struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};
using FilePtr = std::unique_ptr<std::FILE, FileCloser>;

Status io_error(const std::string& what, const std::string& path) {
  const int err = errno;
  std::string message = what + " " + path;
  if (err != 0) message += ": " + std::string(std::strerror(err));
  return make_error(ErrorCode::kIo, message);
}

// Opens `path` for reading and reports its size; folders are refused explicitly because
// fopen succeeds on them on Linux and the read fails later with a confusing message.
StatusOr<FilePtr> open_for_reading(const std::string& path, size_t& size) {
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  if (ec || !fs::exists(status)) {
    return make_error(ErrorCode::kIo, "no such file " + path);
  }
  if (fs::is_directory(status)) {
    return make_error(ErrorCode::kIo, path + " is a folder, expected a file");
  }
  // A FIFO would block the open or the read forever, a device could never end.
  if (!fs::is_regular_file(status)) {
    return make_error(ErrorCode::kIo, path + " is not a regular file (a FIFO, socket or device)");
  }
  errno = 0;
  FilePtr file(std::fopen(path.c_str(), "rb"));
  if (!file) return io_error("cannot open", path);
  if (std::fseek(file.get(), 0, SEEK_END) != 0) return io_error("cannot seek in", path);
  const long end = std::ftell(file.get());
  if (end < 0) return io_error("cannot tell the size of", path);
  std::rewind(file.get());
  size = size_t(end);
  return file;
}

Status read_exactly(std::FILE* file, void* out, size_t size, const std::string& path) {
  errno = 0;
  if (size != 0 && std::fread(out, 1, size, file) != size) return io_error("cannot read", path);
  return {};
}

}  // namespace

Status read_file_text(const std::string& path, std::string& out) {
  size_t size = 0;
  MOCAST_ASSIGN_OR_RETURN(FilePtr file, open_for_reading(path, size));
  out.resize(size);
  return read_exactly(file.get(), out.data(), size, path);
}

std::string path_stem(const std::string& path) {
  fs::path p(path);
  if (!p.has_filename()) p = p.parent_path();  // "a/pcow/" names the folder "pcow"
  if (fs::is_directory(p)) return p.filename().string();
  return p.stem().string();
}

std::string lower_extension(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return char(std::tolower(c)); });
  return ext;
}

Status check_output_file(const std::string& path, bool overwrite) {
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  if (!fs::exists(status)) return {};
  if (fs::is_directory(status)) {
    return make_error(ErrorCode::kIo, path + " is a folder, expected a file name");
  }
  if (!overwrite) {
    return make_error(ErrorCode::kExists,
                      path + " exists (replacing it needs overwrite, --force in the CLI)");
  }
  return {};
}

std::string field_at(const char* field, uint64_t offset) {
  return std::string("field ") + field + " at offset " + std::to_string(offset);
}

}  // namespace mocast::formats

namespace mocast {

StatusOr<std::vector<uint8_t>> read_file_bytes(const std::string& path) {
  size_t size = 0;
  MOCAST_ASSIGN_OR_RETURN(formats::FilePtr file, formats::open_for_reading(path, size));
  std::vector<uint8_t> bytes(size);
  MOCAST_RETURN_IF_ERROR(formats::read_exactly(file.get(), bytes.data(), size, path));
  return bytes;
}

}  // namespace mocast
