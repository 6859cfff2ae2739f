// Writing an output so that nothing a user had is lost and no fragment is left: the bytes go to
// a temporary file in the same folder (".<name>.tmp-XXXXXX", created exclusively, so it never
// is a user's file), which is flushed to disk and renamed over the output only when complete.
// A failure at any point (a full disk, a size limit, a crash) leaves the old output as it was
// and removes the temporary file (a crash may leave it, never the output half-written).
//
// The overwrite rule of every writer lives here too: without `overwrite` an existing output is
// kExists, also when it appears while the file is written (the rename does not replace then).
//
// Every writer of mocast uses it: OBJ frames and folders, PC2, `mocast encode`, mocast-fetch
// --log, mocast-server --save.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "common/status.h"

namespace mocast {

class AtomicFile {
 public:
  // Applies the overwrite rule to `path` (kExists; kIo when it is a folder) and creates the
  // temporary file beside it (kIo naming the folder when that fails).
  static StatusOr<AtomicFile> create(const std::string& path, bool overwrite);

  AtomicFile(AtomicFile&& other) noexcept;
  AtomicFile& operator=(AtomicFile&& other) noexcept;
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;
  // Not committed: the temporary file is removed.
  ~AtomicFile();

  // Appends `size` bytes. kIo naming the output (with the system's reason) on failure.
  Status write(const void* data, size_t size);
  Status write(const std::string& text) { return write(text.data(), text.size()); }
  // Flushes the data to disk, closes and renames the temporary file onto the output. After an
  // error the output is untouched and the temporary file gone.
  Status commit();
  // commit() in two steps, for outputs that must all be complete before any replaces its old
  // version (commit_all). finish(false) skips the flush to disk, for a caller that syncs the
  // whole file system once (many OBJ frames).
  Status finish(bool sync = true);
  Status publish();
  // The temporary file's path (for tests).
  const std::string& temporary_path() const { return temporary_; }

 private:
  AtomicFile() = default;
  void discard();

  std::string path_, temporary_;
  int fd_ = -1;
  bool overwrite_ = false;
  bool finished_ = false;
};

// ".<name>.tmp-XXXXXX": the mkstemp/mkdtemp pattern of a temporary beside `name`.
std::string temporary_name(const std::string& name);

// create(), one write() and commit().
Status write_file_atomically(const std::string& path, const void* data, size_t size, bool overwrite);

// Commits several prepared files together (a .pc2 and its .obj, the frames of an OBJ folder):
// each is renamed only after every one was written and flushed, so a failure while writing
// leaves all the old outputs untouched.
Status commit_all(std::vector<AtomicFile>& files);

}  // namespace mocast
