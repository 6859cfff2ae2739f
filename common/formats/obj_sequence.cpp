#include "common/formats/obj_sequence.h"

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <set>
#include <system_error>
#include <thread>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include "common/atomic_file.h"
#include "common/formats/format_util.h"
#include "common/thread_pool.h"

namespace mocast::formats {

namespace fs = std::filesystem;

// ---------------------------------------------------------------------------------------------
// Parsing one file
// ---------------------------------------------------------------------------------------------

namespace {

inline bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; }

inline const char* skip_spaces(const char* p, const char* end) {
  while (p < end && is_space(*p)) ++p;
  return p;
}

Status line_error(ErrorCode code, const std::string& label, uint32_t line, const std::string& what) {
  return make_error(code, label + " line " + std::to_string(line) + ": " + what);
}

// Parses one coordinate starting at `p` (after optional spaces). Returns the end of the number,
// or nullptr when there is no finite float there followed by a space or the end of the line.
const char* parse_coordinate(const char* p, const char* end, float& out) {
  p = skip_spaces(p, end);
  if (p < end && *p == '+') ++p;  // from_chars does not take a leading '+'; OBJ writers may
  auto [next, ec] = std::from_chars(p, end, out);
  if (ec == std::errc::result_out_of_range) {
    // libstdc++ reports values that round to a subnormal or zero as out of range; strtof gives
    // the nearest float for those, and infinity for real overflow (rejected below).
    const size_t length = size_t(next - p);
    char buffer[128];
    if (length >= sizeof(buffer)) return nullptr;
    std::memcpy(buffer, p, length);
    buffer[length] = '\0';
    out = std::strtof(buffer, nullptr);
  } else if (ec != std::errc()) {
    return nullptr;
  }
  if (!std::isfinite(out)) return nullptr;
  if (next < end && !is_space(*next)) return nullptr;
  return next;
}

// A positive index beyond the vertices defined so far: legal OBJ if a later "v" line defines
// it, so it is checked once the whole file is read.
struct ForwardReference {
  int64_t index;  // 1-based as written
  uint32_t line;
};

class ObjParser {
 public:
  ObjParser(const std::string& label, ObjMesh& out) : label_(label), out_(out) {}

  Status parse(std::string_view text) {
    const char* p = text.data();
    const char* const end = p + text.size();
    while (p < end) {
      ++line_;
      const char* eol = static_cast<const char*>(std::memchr(p, '\n', size_t(end - p)));
      if (eol == nullptr) eol = end;
      MOCAST_RETURN_IF_ERROR(parse_line(p, eol));
      p = eol + 1;
    }
    out_.line_count = line_;
    return check_forward_references();
  }

 private:
  Status parse_line(const char* p, const char* eol) {
    p = skip_spaces(p, eol);
    if (p + 1 >= eol || !is_space(p[1])) return {};  // not "v " or "f ": ignored line kinds
    if (p[0] == 'v') return parse_vertex(p + 1, eol);
    if (p[0] == 'f') return parse_face(p + 1, eol);
    return {};
  }

  Status parse_vertex(const char* p, const char* eol) {
    float xyz[3];
    for (int axis = 0; axis < 3; ++axis) {
      p = parse_coordinate(p, eol, xyz[axis]);
      if (p == nullptr) {
        return line_error(ErrorCode::kParse, label_, line_,
                          "expected 3 finite coordinates after 'v' (coordinate " +
                              std::to_string(axis + 1) + " is missing or malformed)");
      }
    }
    out_.positions.insert(out_.positions.end(), xyz, xyz + 3);
    return {};
  }

  Status parse_face(const char* p, const char* eol) {
    corners_.clear();
    const int64_t defined = int64_t(out_.positions.size() / 3);
    p = skip_spaces(p, eol);
    while (p < eol) {
      if (*p == '+') ++p;
      int64_t index = 0;
      auto [next, ec] = std::from_chars(p, eol, index);
      if (ec == std::errc::result_out_of_range) {
        return line_error(ErrorCode::kInvalid, label_, line_, "vertex index out of range");
      }
      if (ec != std::errc()) {
        return line_error(ErrorCode::kParse, label_, line_, "expected a vertex index in 'f' line");
      }
      if (next < eol && *next == '/') {
        while (next < eol && !is_space(*next)) ++next;  // texture and normal indices: unused
      } else if (next < eol && !is_space(*next)) {
        return line_error(ErrorCode::kParse, label_, line_, "malformed vertex index in 'f' line");
      }
      MOCAST_RETURN_IF_ERROR(add_corner(index, defined));
      p = skip_spaces(next, eol);
    }
    if (corners_.size() < 3) {
      return line_error(ErrorCode::kParse, label_, line_,
                        "face has " + std::to_string(corners_.size()) +
                            " corners, at least 3 are needed");
    }
    // Fan triangulation, documented in the header.
    for (size_t i = 1; i + 1 < corners_.size(); ++i) {
      out_.triangles.insert(out_.triangles.end(), {corners_[0], corners_[i], corners_[i + 1]});
      out_.triangle_lines.push_back(line_);
    }
    return {};
  }

  Status add_corner(int64_t index, int64_t defined) {
    if (index == 0) {
      return line_error(ErrorCode::kInvalid, label_, line_,
                        "vertex index 0 is not valid (OBJ indices start at 1)");
    }
    if (index < 0) {
      const int64_t resolved = defined + index;
      if (resolved < 0) {
        return line_error(ErrorCode::kInvalid, label_, line_,
                          "relative vertex index " + std::to_string(index) + " is out of range (" +
                              std::to_string(defined) + " vertices defined so far)");
      }
      corners_.push_back(uint32_t(resolved));
      return {};
    }
    if (index > int64_t(UINT32_MAX)) {
      return line_error(ErrorCode::kInvalid, label_, line_,
                        "vertex index " + std::to_string(index) + " is out of range");
    }
    if (index > defined) forward_.push_back({index, line_});
    corners_.push_back(uint32_t(index - 1));
    return {};
  }

  Status check_forward_references() const {
    const int64_t count = int64_t(out_.positions.size() / 3);
    for (const ForwardReference& ref : forward_) {
      if (ref.index > count) {
        return line_error(ErrorCode::kInvalid, label_, ref.line,
                          "vertex index " + std::to_string(ref.index) + " is out of range (" +
                              std::to_string(count) + " vertices in the file)");
      }
    }
    return {};
  }

  const std::string& label_;
  ObjMesh& out_;
  uint32_t line_ = 0;
  std::vector<uint32_t> corners_;
  std::vector<ForwardReference> forward_;
};

}  // namespace

Status parse_obj_text(std::string_view text, const std::string& label, ObjMesh& out) {
  out.positions.clear();
  out.triangles.clear();
  out.triangle_lines.clear();
  out.line_count = 0;
  ObjParser parser(label, out);
  return parser.parse(text);
}

StatusOr<ObjMesh> read_obj_file(const std::string& path) {
  std::string text;
  MOCAST_RETURN_IF_ERROR(read_file_text(path, text));
  ObjMesh mesh;
  MOCAST_RETURN_IF_ERROR(parse_obj_text(text, path, mesh));
  return mesh;
}

// ---------------------------------------------------------------------------------------------
// Finding and ordering the frames
// ---------------------------------------------------------------------------------------------

bool natural_less(const std::string& a, const std::string& b) {
  size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    const bool da = std::isdigit(static_cast<unsigned char>(a[i])) != 0;
    const bool db = std::isdigit(static_cast<unsigned char>(b[j])) != 0;
    if (da && db) {
      // Compare digit runs by value without converting (runs may exceed 64 bits): skip leading
      // zeros, then the longer run is larger, then the first differing digit decides.
      size_t ia = i, jb = j;
      while (ia < a.size() && a[ia] == '0') ++ia;
      while (jb < b.size() && b[jb] == '0') ++jb;
      size_t ea = ia, eb = jb;
      while (ea < a.size() && std::isdigit(static_cast<unsigned char>(a[ea]))) ++ea;
      while (eb < b.size() && std::isdigit(static_cast<unsigned char>(b[eb]))) ++eb;
      if (ea - ia != eb - jb) return ea - ia < eb - jb;
      const int cmp = a.compare(ia, ea - ia, b, jb, eb - jb);
      if (cmp != 0) return cmp < 0;
      i = ea;
      j = eb;
    } else {
      if (a[i] != b[j]) return static_cast<unsigned char>(a[i]) < static_cast<unsigned char>(b[j]);
      ++i;
      ++j;
    }
  }
  if ((i < a.size()) != (j < b.size())) return i >= a.size();  // a prefix sorts first
  return a < b;  // equal by value ("01" vs "1"): keep a strict, deterministic order
}

namespace {

bool has_wildcard(const std::string& s) { return s.find_first_of("*?") != std::string::npos; }

// Shell-style match of '*' (any run) and '?' (one character), no character classes.
bool wildcard_match(const std::string& pattern, const std::string& name) {
  size_t p = 0, n = 0, star = std::string::npos, resume = 0;
  while (n < name.size()) {
    if (p < pattern.size() && (pattern[p] == '?' || pattern[p] == name[n])) {
      ++p;
      ++n;
    } else if (p < pattern.size() && pattern[p] == '*') {
      star = p++;
      resume = n;
    } else if (star != std::string::npos) {
      p = star + 1;
      n = ++resume;
    } else {
      return false;
    }
  }
  while (p < pattern.size() && pattern[p] == '*') ++p;
  return p == pattern.size();
}

// Regular files of `folder` accepted by `keep`, or kIo when the folder cannot be listed.
template <class Keep>
StatusOr<std::vector<std::string>> list_folder(const fs::path& folder, Keep keep) {
  std::error_code ec;
  std::vector<std::string> names;
  fs::directory_iterator it(folder, ec);
  if (ec) return make_error(ErrorCode::kIo, "cannot list folder " + folder.string() + ": " + ec.message());
  for (; it != fs::directory_iterator(); it.increment(ec)) {
    if (ec) break;
    std::error_code type_ec;
    if (!it->is_regular_file(type_ec)) continue;
    const std::string name = it->path().filename().string();
    if (keep(name)) names.push_back(name);
  }
  if (ec) return make_error(ErrorCode::kIo, "cannot list folder " + folder.string() + ": " + ec.message());
  std::sort(names.begin(), names.end(), natural_less);
  std::vector<std::string> paths;
  paths.reserve(names.size());
  for (const std::string& name : names) paths.push_back((folder / name).string());
  return paths;
}

}  // namespace

StatusOr<std::vector<std::string>> list_obj_frames(const std::string& path) {
  const fs::path p(path);
  std::error_code ec;
  if (has_wildcard(p.filename().string())) {
    const fs::path folder = p.parent_path().empty() ? fs::path(".") : p.parent_path();
    if (has_wildcard(folder.string())) {
      return make_error(ErrorCode::kUnsupported,
                        "pattern " + path + ": wildcards are allowed only in the file name");
    }
    if (!fs::is_directory(folder, ec)) {
      return make_error(ErrorCode::kIo, "pattern " + path + ": no such folder " + folder.string());
    }
    const std::string pattern = p.filename().string();
    MOCAST_ASSIGN_OR_RETURN(std::vector<std::string> files,
                            list_folder(folder, [&](const std::string& name) {
                              return wildcard_match(pattern, name);
                            }));
    if (files.empty()) return make_error(ErrorCode::kIo, "no files match the pattern " + path);
    return files;
  }
  if (fs::is_directory(p, ec)) {
    MOCAST_ASSIGN_OR_RETURN(std::vector<std::string> files,
                            list_folder(p, [](const std::string& name) {
                              return lower_extension(name) == ".obj";
                            }));
    if (files.empty()) return make_error(ErrorCode::kIo, "folder " + path + " holds no .obj files");
    return files;
  }
  if (!fs::exists(p, ec)) return make_error(ErrorCode::kIo, "no such file or folder " + path);
  if (lower_extension(path) != ".obj") {
    return make_error(ErrorCode::kUnsupported, path + " is neither a folder nor an .obj file");
  }
  return std::vector<std::string>{path};
}

// ---------------------------------------------------------------------------------------------
// Reading a sequence
// ---------------------------------------------------------------------------------------------

namespace {

// 1-based line of the vertex with 0-based index `k` (the end of the text if there is none);
// used only to point an error message at the right line.
uint32_t line_of_vertex(std::string_view text, uint32_t k) {
  uint32_t line = 0, seen = 0;
  size_t pos = 0;
  while (pos < text.size()) {
    ++line;
    size_t eol = text.find('\n', pos);
    if (eol == std::string_view::npos) eol = text.size();
    size_t start = pos;
    while (start < eol && is_space(text[start])) ++start;
    if (start + 1 < eol && text[start] == 'v' && is_space(text[start + 1]) && seen++ == k) {
      return line;
    }
    pos = eol + 1;
  }
  return line;
}

struct FirstFrame {
  const std::string& path;
  const ObjMesh& mesh;
};

Status check_same_connectivity(const FirstFrame& first, const std::string& path,
                               std::string_view text, const ObjMesh& mesh) {
  const uint32_t expected = first.mesh.num_vertices();
  if (mesh.num_vertices() != expected) {
    const uint32_t line = mesh.num_vertices() > expected ? line_of_vertex(text, expected)
                                                          : mesh.line_count;
    return line_error(ErrorCode::kInvalid, path, line,
                      "frame has " + std::to_string(mesh.num_vertices()) +
                          " vertices but the first frame " + first.path + " has " +
                          std::to_string(expected));
  }
  const std::vector<uint32_t>& a = first.mesh.triangles;
  const std::vector<uint32_t>& b = mesh.triangles;
  if (a == b) return {};
  const size_t common = std::min(a.size(), b.size()) / 3;
  size_t t = 0;
  while (t < common && std::equal(a.begin() + 3 * t, a.begin() + 3 * t + 3, b.begin() + 3 * t)) ++t;
  const uint32_t line = t < mesh.triangle_lines.size() ? mesh.triangle_lines[t] : mesh.line_count;
  return line_error(ErrorCode::kInvalid, path, line,
                    "faces differ from the first frame " + first.path + " (triangle " +
                        std::to_string(t) + "; " + std::to_string(b.size() / 3) + " vs " +
                        std::to_string(a.size() / 3) + " triangles)");
}

// Parses frames [1, files.size()) into anim.frame(i) on a few threads. Frames are claimed in
// increasing order and those after a failed one are skipped, so every frame before the first
// failing one is parsed and the reported error is the same as a sequential read would give.
Status read_later_frames(const std::vector<std::string>& files, const FirstFrame& first,
                         Animation& anim) {
  const size_t count = files.size();
  if (count <= 1) return {};
  std::vector<Status> results(count);
  std::atomic<size_t> first_failure{count};
  ThreadPool pool(int(std::min<size_t>({std::max(1u, std::thread::hardware_concurrency()), 8, count - 1})));
  struct Scratch {
    std::string text;
    ObjMesh mesh;
  };
  std::vector<Scratch> scratch(size_t(pool.size()));
  pool.parallel_for(count - 1, 1, [&](size_t begin, size_t end, int slot) {
    Scratch& own = scratch[size_t(slot)];
    for (size_t i = begin + 1; i < end + 1; ++i) {
      if (i > first_failure.load()) return;
      Status status = read_file_text(files[i], own.text);
      if (status.ok()) status = parse_obj_text(own.text, files[i], own.mesh);
      if (status.ok()) status = check_same_connectivity(first, files[i], own.text, own.mesh);
      if (status.ok()) {
        std::copy(own.mesh.positions.begin(), own.mesh.positions.end(), anim.frame(uint32_t(i)));
      } else {
        results[i] = status;
        size_t seen = first_failure.load();
        while (i < seen && !first_failure.compare_exchange_weak(seen, i)) {
        }
      }
    }
  });
  for (const Status& status : results) MOCAST_RETURN_IF_ERROR(status);
  return {};
}

std::string sequence_name(const std::string& path) {
  fs::path p(path);
  if (!p.has_filename()) p = p.parent_path();
  std::error_code ec;
  if (has_wildcard(p.filename().string())) return p.parent_path().filename().string();
  if (fs::is_directory(p, ec)) return p.filename().string();
  return p.stem().string();
}

}  // namespace

StatusOr<Animation> read_obj_sequence(const std::string& path, const ReadOptions& options) {
  if (!(options.default_frame_rate > 0) || !std::isfinite(options.default_frame_rate)) {
    return make_error(ErrorCode::kUsage, "frame rate must be positive and finite");
  }
  MOCAST_ASSIGN_OR_RETURN(std::vector<std::string> files, list_obj_frames(path));
  if (files.size() > UINT32_MAX) return make_error(ErrorCode::kLimit, "too many frames in " + path);

  MOCAST_ASSIGN_OR_RETURN(ObjMesh first, read_obj_file(files[0]));
  if (first.num_vertices() == 0) {
    return make_error(ErrorCode::kInvalid, files[0] + ": the first frame has no vertices");
  }
  MOCAST_RETURN_IF_ERROR(check_animation_size(first.num_vertices(), files.size(), options.limits, path));
  // Every frame must be able to hold the first frame's vertices ("v 0 0 0" is 7 bytes at the
  // least) before positions for all of them are allocated.
  for (size_t i = 1; i < files.size(); ++i) {
    std::error_code ec;
    const uintmax_t bytes = fs::file_size(files[i], ec);
    if (!ec && bytes < uintmax_t(first.num_vertices()) * 7) {
      return make_error(ErrorCode::kInvalid, files[i] + ": " + std::to_string(bytes) + " bytes cannot hold the " +
                                                 std::to_string(first.num_vertices()) +
                                                 " vertices of the first frame");
    }
  }
  Animation anim;
  anim.name = sequence_name(path);
  anim.source_format = "obj-sequence";
  anim.frame_rate = options.default_frame_rate;
  anim.num_vertices = first.num_vertices();
  anim.num_frames = uint32_t(files.size());
  anim.allocate_positions();
  std::copy(first.positions.begin(), first.positions.end(), anim.frame(0));
  MOCAST_RETURN_IF_ERROR(read_later_frames(files, FirstFrame{files[0], first}, anim));
  anim.triangles = std::move(first.triangles);
  MOCAST_RETURN_IF_ERROR(validate_status(anim).with_context(path));
  return anim;
}

// ---------------------------------------------------------------------------------------------
// Writing
// ---------------------------------------------------------------------------------------------

namespace {

void append_float(std::string& out, float value) {
  char buffer[32];
  // Shortest representation that parses back to the same float: exact OBJ round trips.
  auto [end, ec] = std::to_chars(buffer, buffer + sizeof(buffer), value);
  (void)ec;  // 32 bytes always suffice for a float
  out.append(buffer, end);
}

void append_uint(std::string& out, uint64_t value) {
  char buffer[24];
  auto [end, ec] = std::to_chars(buffer, buffer + sizeof(buffer), value);
  (void)ec;
  out.append(buffer, end);
}

// "frame_0001.obj": at least 4 digits, more when the sequence needs them, so that plain
// string order and natural order agree.
std::string frame_file_name(uint32_t number, uint32_t total) {
  const size_t digits = std::max<size_t>(4, std::to_string(total).size());
  std::string n = std::to_string(number);
  return "frame_" + std::string(digits - n.size(), '0') + n + ".obj";
}

bool is_frame_file_name(const std::string& name) {
  if (name.size() <= 10 || name.rfind("frame_", 0) != 0) return false;
  if (name.compare(name.size() - 4, 4, ".obj") != 0) return false;
  return std::all_of(name.begin() + 6, name.end() - 4,
                     [](char c) { return std::isdigit(static_cast<unsigned char>(c)) != 0; });
}

// Applies the overwrite rule to an output folder: kExists when it is a file, or a folder that
// is not empty, without overwrite.
Status check_output_folder(const std::string& folder, bool overwrite) {
  std::error_code ec;
  const fs::file_status status = fs::status(folder, ec);
  if (fs::exists(status) && !fs::is_directory(status)) {
    return make_error(overwrite ? ErrorCode::kIo : ErrorCode::kExists, folder + " exists and is not a folder");
  }
  if (fs::is_directory(status)) {
    const bool empty = fs::is_empty(folder, ec);
    if (ec) return make_error(ErrorCode::kIo, "cannot list folder " + folder + ": " + ec.message());
    if (!empty && !overwrite) {
      return make_error(ErrorCode::kExists,
                        "folder " + folder + " is not empty (replacing its frames needs overwrite, --force in the CLI)");
    }
  }
  return {};
}

mode_t current_umask() {
  const mode_t mask = ::umask(0);
  ::umask(mask);
  return mask;
}

// The frame files of `folder` that are not among `keep` (the frames of an older, longer
// sequence, which would otherwise read back as part of the new one).
std::vector<fs::path> stale_frames(const std::string& folder, const std::set<std::string>& keep) {
  std::vector<fs::path> out;
  std::error_code ec;
  for (const fs::directory_entry& entry : fs::directory_iterator(folder, ec)) {
    const std::string name = entry.path().filename().string();
    if (entry.is_regular_file(ec) && is_frame_file_name(name) && !keep.count(name)) out.push_back(entry.path());
  }
  return out;
}

}  // namespace

std::string obj_text(const float* positions, uint32_t num_vertices, const std::vector<uint32_t>& triangles,
                     const std::string& comment) {
  std::string text;
  text.reserve(size_t(num_vertices) * 40 + triangles.size() * 8 + comment.size() + 8);
  if (!comment.empty()) text += "# " + comment + "\n";
  for (uint32_t v = 0; v < num_vertices; ++v) {
    text += "v ";
    append_float(text, positions[3 * size_t(v)]);
    text += ' ';
    append_float(text, positions[3 * size_t(v) + 1]);
    text += ' ';
    append_float(text, positions[3 * size_t(v) + 2]);
    text += '\n';
  }
  for (size_t i = 0; i + 2 < triangles.size(); i += 3) {
    text += "f ";
    append_uint(text, uint64_t(triangles[i]) + 1);
    text += ' ';
    append_uint(text, uint64_t(triangles[i + 1]) + 1);
    text += ' ';
    append_uint(text, uint64_t(triangles[i + 2]) + 1);
    text += '\n';
  }
  return text;
}

}  // namespace mocast::formats

namespace mocast {

Status write_obj_sequence(const Animation& anim, const std::string& folder,
                          const WriteOptions& options) {
  namespace fs = std::filesystem;
  MOCAST_RETURN_IF_ERROR(validate_status(anim).with_context("cannot write " + folder));
  MOCAST_RETURN_IF_ERROR(formats::check_output_folder(folder, options.overwrite));
  std::error_code ec;
  fs::path target(folder);
  if (!target.has_filename()) target = target.parent_path();  // "out/" names the folder "out"
  const bool existed = fs::is_directory(target, ec);
  // A new folder is written under a temporary name beside it and renamed into place when every
  // frame is in; an existing one (overwrite) gets its frames as temporary files renamed over the
  // old frames only when all are written, then the old sequence's extra frames are removed.
  // Either way a failure leaves what was there before, and no fragment.
  std::string temporary_folder;
  struct RemoveFolder {
    std::string* path;
    ~RemoveFolder() {
      std::error_code ignored;
      if (!path->empty()) fs::remove_all(*path, ignored);
    }
  } remove_on_failure{&temporary_folder};
  fs::path write_into = target;
  if (!existed) {
    const fs::path parent = target.parent_path().empty() ? fs::path(".") : target.parent_path();
    fs::create_directories(parent, ec);
    if (ec) return make_error(ErrorCode::kIo, "cannot create folder " + parent.string() + ": " + ec.message());
    std::string pattern = (parent / temporary_name(target.filename().string())).string();
    if (::mkdtemp(pattern.data()) == nullptr) {
      return make_error(ErrorCode::kIo, "cannot create a folder in " + parent.string() + ": " + std::strerror(errno));
    }
    temporary_folder = pattern;
    ::chmod(temporary_folder.c_str(), 0777 & ~formats::current_umask());
    write_into = temporary_folder;
  }
  std::vector<AtomicFile> frames;
  std::set<std::string> names;
  for (uint32_t f = 0; f < anim.num_frames; ++f) {
    const std::string name = formats::frame_file_name(f + 1, anim.num_frames);
    names.insert(name);
    const std::string comment = anim.name + " frame " + std::to_string(f + 1) + " of " +
                                std::to_string(anim.num_frames) + ", written by mocast";
    MOCAST_ASSIGN_OR_RETURN(AtomicFile file, AtomicFile::create((write_into / name).string(), true));
    MOCAST_RETURN_IF_ERROR(file.write(formats::obj_text(anim.frame(f), anim.num_vertices, anim.triangles, comment)));
    MOCAST_RETURN_IF_ERROR(file.finish(false));  // one sync for all frames below
    frames.push_back(std::move(file));
  }
  // One flush to disk for all frames (their file system), before any replaces an old one.
  if (const int dir = ::open(write_into.c_str(), O_RDONLY | O_DIRECTORY); dir >= 0) {
    ::syncfs(dir);
    ::close(dir);
  }
  for (AtomicFile& file : frames) MOCAST_RETURN_IF_ERROR(file.publish());
  if (!existed) {
    if (::rename(temporary_folder.c_str(), target.c_str()) != 0) {
      return make_error(ErrorCode::kIo, "cannot rename the finished folder onto " + target.string() + ": " +
                                            std::strerror(errno));
    }
    temporary_folder.clear();
    return {};
  }
  for (const fs::path& stale : formats::stale_frames(target.string(), names)) {
    fs::remove(stale, ec);
    if (ec) return make_error(ErrorCode::kIo, "cannot remove the old frame " + stale.string() + ": " + ec.message());
  }
  return {};
}

}  // namespace mocast
