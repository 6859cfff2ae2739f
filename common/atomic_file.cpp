#include "common/atomic_file.h"

#include <fcntl.h>
#include <stdio.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <system_error>

namespace mocast {

namespace fs = std::filesystem;

namespace {

Status system_error(const std::string& what, int err) {
  return make_error(ErrorCode::kIo, what + ": " + std::strerror(err));
}

}  // namespace

std::string temporary_name(const std::string& name) {
  std::string out(1, '.');  // appended, not "." + name: GCC 12 warns falsely (-Wrestrict) on that
  out += name;
  out += ".tmp-XXXXXX";
  return out;
}

StatusOr<AtomicFile> AtomicFile::create(const std::string& path, bool overwrite) {
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  if (fs::is_directory(status)) return make_error(ErrorCode::kIo, path + " is a folder, expected a file name");
  if (fs::exists(status) && !overwrite) {
    return make_error(ErrorCode::kExists, path + " exists (replacing it needs overwrite, --force in the CLI)");
  }
  if (fs::exists(status) && !fs::is_regular_file(status)) {
    return make_error(ErrorCode::kIo, path + " exists and is not a regular file");
  }
  const fs::path target(path);
  const fs::path folder = target.parent_path().empty() ? fs::path(".") : target.parent_path();
  std::string pattern = (folder / temporary_name(target.filename().string())).string();
  AtomicFile file;
  file.fd_ = ::mkstemp(pattern.data());
  if (file.fd_ < 0) return system_error("cannot create a file in " + folder.string() + " for " + path, errno);
  // mkstemp makes it 0600; an output gets the usual mode (0666 minus the umask).
  const mode_t mask = ::umask(0);
  ::umask(mask);
  ::fchmod(file.fd_, 0666 & ~mask);
  file.path_ = path;
  file.temporary_ = pattern;
  file.overwrite_ = overwrite;
  return file;
}

AtomicFile::AtomicFile(AtomicFile&& other) noexcept { *this = std::move(other); }

AtomicFile& AtomicFile::operator=(AtomicFile&& other) noexcept {
  if (this != &other) {
    discard();
    path_ = std::move(other.path_);
    temporary_ = std::move(other.temporary_);
    fd_ = other.fd_;
    overwrite_ = other.overwrite_;
    finished_ = other.finished_;
    other.fd_ = -1;
    other.temporary_.clear();
  }
  return *this;
}

AtomicFile::~AtomicFile() { discard(); }

void AtomicFile::discard() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  if (!temporary_.empty()) ::unlink(temporary_.c_str());
  temporary_.clear();
}

Status AtomicFile::write(const void* data, size_t size) {
  if (fd_ < 0) return make_error(ErrorCode::kIo, "cannot write " + path_ + ": already finished");
  const char* p = static_cast<const char*>(data);
  while (size > 0) {
    const ssize_t n = ::write(fd_, p, size);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const Status s = system_error("cannot write " + path_, n < 0 ? errno : ENOSPC);
      discard();
      return s;
    }
    p += n;
    size -= size_t(n);
  }
  return {};
}

Status AtomicFile::finish(bool sync) {
  if (finished_) return {};
  if (fd_ < 0) return make_error(ErrorCode::kIo, "cannot write " + path_ + ": already given up");
  // Data on disk before the rename: a crash then leaves the old file or the new, never a
  // renamed empty one.
  if (sync && ::fsync(fd_) != 0) {
    const Status s = system_error("cannot write " + path_, errno);
    discard();
    return s;
  }
  const int fd = fd_;
  fd_ = -1;
  if (::close(fd) != 0) {
    const Status s = system_error("cannot write " + path_, errno);
    discard();
    return s;
  }
  finished_ = true;
  return {};
}

Status AtomicFile::publish() {
  if (!finished_ || temporary_.empty()) {
    return make_error(ErrorCode::kIo, "cannot rename onto " + path_ + ": not finished");
  }
  int result = 0;
  if (overwrite_) {
    result = ::rename(temporary_.c_str(), path_.c_str());
  } else {
    // Not over a file that appeared meanwhile (another program, a second mocast).
    result = ::renameat2(AT_FDCWD, temporary_.c_str(), AT_FDCWD, path_.c_str(), RENAME_NOREPLACE);
    if (result != 0 && errno == EEXIST) {
      discard();
      return make_error(ErrorCode::kExists, path_ + " appeared while it was being written; left as it is");
    }
  }
  if (result != 0) {
    const Status s = system_error("cannot rename the finished file onto " + path_, errno);
    discard();
    return s;
  }
  temporary_.clear();
  return {};
}

Status AtomicFile::commit() {
  MOCAST_RETURN_IF_ERROR(finish());
  return publish();
}

Status write_file_atomically(const std::string& path, const void* data, size_t size, bool overwrite) {
  MOCAST_ASSIGN_OR_RETURN(AtomicFile file, AtomicFile::create(path, overwrite));
  MOCAST_RETURN_IF_ERROR(file.write(data, size));
  return file.commit();
}

Status commit_all(std::vector<AtomicFile>& files) {
  for (AtomicFile& f : files) MOCAST_RETURN_IF_ERROR(f.finish());
  for (AtomicFile& f : files) MOCAST_RETURN_IF_ERROR(f.publish());
  return {};
}

}  // namespace mocast
