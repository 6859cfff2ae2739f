// Dispatch of common/io.h to the per-format readers and writers in common/formats/.
#include "common/io.h"

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <system_error>

#include "common/formats/format_util.h"
#include "common/formats/gltf.h"
#include "common/formats/md2.h"
#include "common/formats/md3.h"
#include "common/formats/obj_sequence.h"
#include "common/formats/pc2.h"

namespace mocast {

namespace fs = std::filesystem;

const char* format_name(AnimationFormat format) {
  switch (format) {
    case AnimationFormat::kUnknown: return "unknown";
    case AnimationFormat::kObjSequence: return "obj-sequence";
    case AnimationFormat::kMd2: return "md2";
    case AnimationFormat::kMd3: return "md3";
    case AnimationFormat::kGltf: return "gltf";
    case AnimationFormat::kPc2: return "pc2";
    case AnimationFormat::kMocast: return "mocast";
  }
  return "unknown";
}

namespace {

AnimationFormat format_by_extension(const std::string& ext) {
  if (ext == ".obj") return AnimationFormat::kObjSequence;
  if (ext == ".md2") return AnimationFormat::kMd2;
  if (ext == ".md3") return AnimationFormat::kMd3;
  if (ext == ".gltf" || ext == ".glb") return AnimationFormat::kGltf;
  if (ext == ".pc2") return AnimationFormat::kPc2;
  if (ext == ".mocast") return AnimationFormat::kMocast;
  return AnimationFormat::kUnknown;
}

// The format named by the first bytes of a file, for files whose extension says nothing.
AnimationFormat format_by_magic(const std::string& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return AnimationFormat::kUnknown;  // a FIFO would block fopen
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> file(std::fopen(path.c_str(), "rb"), &std::fclose);
  if (!file) return AnimationFormat::kUnknown;
  char magic[12] = {};
  const size_t got = std::fread(magic, 1, sizeof(magic), file.get());
  if (got >= 4 && std::memcmp(magic, "IDP2", 4) == 0) return AnimationFormat::kMd2;
  if (got >= 4 && std::memcmp(magic, "IDP3", 4) == 0) return AnimationFormat::kMd3;
  if (got >= 4 && std::memcmp(magic, "glTF", 4) == 0) return AnimationFormat::kGltf;
  if (got == 12 && std::memcmp(magic, "POINTCACHE2", 12) == 0) return AnimationFormat::kPc2;
  return AnimationFormat::kUnknown;
}

}  // namespace

AnimationFormat detect_format(const std::string& path) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) return AnimationFormat::kObjSequence;
  if (fs::path(path).filename().string().find_first_of("*?") != std::string::npos) {
    return AnimationFormat::kObjSequence;
  }
  const AnimationFormat by_extension = format_by_extension(formats::lower_extension(path));
  if (by_extension != AnimationFormat::kUnknown) return by_extension;
  return format_by_magic(path);
}

StatusOr<Animation> read_animation(const std::string& path, const ReadOptions& options) {
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  const bool pattern = fs::path(path).filename().string().find_first_of("*?") != std::string::npos;
  if (!pattern && !fs::exists(status)) return make_error(ErrorCode::kIo, "no such file or folder " + path);
  if (!pattern && !fs::is_directory(status) && !fs::is_regular_file(status)) {
    return make_error(ErrorCode::kIo, path + " is not a regular file (a FIFO, socket or device)");
  }
  switch (detect_format(path)) {
    case AnimationFormat::kObjSequence: return formats::read_obj_sequence(path, options);
    case AnimationFormat::kMd2: return formats::read_md2(path, options);
    case AnimationFormat::kMd3: return formats::read_md3(path, options);
    case AnimationFormat::kGltf: return formats::read_gltf(path, options);
    case AnimationFormat::kPc2: return formats::read_pc2(path, options);
    case AnimationFormat::kMocast:
      return make_error(ErrorCode::kUnsupported,
                        path + " is an encoded mocast file: decode it with the codec");
    case AnimationFormat::kUnknown: break;
  }
  return make_error(ErrorCode::kUnsupported,
                    path + ": unknown format (expected a folder of .obj frames, .md2, .md3, "
                           ".gltf, .glb or .pc2)");
}

Status write_animation(const Animation& anim, const std::string& path,
                       const WriteOptions& options) {
  const AnimationFormat format = format_by_extension(formats::lower_extension(path));
  if (format == AnimationFormat::kPc2) return write_pc2(anim, path, options);
  if (format == AnimationFormat::kGltf) return write_gltf(anim, path, options);
  const std::string ext = formats::lower_extension(path);
  if (ext == ".mdd") return write_mdd(anim, path, options);
  if (ext == ".usda") return write_usda(anim, path, options);
  if (format != AnimationFormat::kUnknown && format != AnimationFormat::kObjSequence) {
    // A folder called "out.md2" would be a surprise: say that the format is not writable.
    return make_error(ErrorCode::kUnsupported,
                      path + ": cannot write " + format_name(format) +
                          " (writable: a folder of OBJ frames, .pc2, .glb, .gltf, .mdd, .usda)");
  }
  return write_obj_sequence(anim, path, options);
}

}  // namespace mocast
