// The USDA writer (layout in common/formats/usda.h).
#include "common/formats/usda.h"

#include <cctype>
#include <cstdio>
#include <string>

#include "common/atomic_file.h"
#include "common/formats/format_util.h"

namespace mocast::formats {

std::string usd_prim_name(const std::string& name) {
  std::string out;
  for (char c : name) out += std::isalnum(static_cast<unsigned char>(c)) || c == '_' ? c : '_';
  if (out.empty()) return "mesh";
  if (std::isdigit(static_cast<unsigned char>(out[0]))) out.insert(out.begin(), '_');
  return out;
}

}  // namespace mocast::formats

namespace mocast {

namespace {

void append(std::string& out, const char* format, double a, double b, double c) {
  char buffer[96];
  const int n = std::snprintf(buffer, sizeof(buffer), format, a, b, c);
  out.append(buffer, size_t(n));
}

}  // namespace

Status write_usda(const Animation& anim, const std::string& path, const WriteOptions& options) {
  MOCAST_RETURN_IF_ERROR(validate_status(anim).with_context("cannot write " + path));
  if (!(anim.frame_rate > 0)) {
    return make_error(ErrorCode::kInvalid, path + ": the frame rate must be positive to time the frames");
  }
  MOCAST_RETURN_IF_ERROR(formats::check_output_file(path, options.overwrite));
  const std::string prim = formats::usd_prim_name(anim.name);
  std::string text;
  text.reserve(anim.positions.size() * 14 + anim.triangles.size() * 8 + 512);
  text += "#usda 1.0\n(\n    defaultPrim = \"" + prim + "\"\n";
  text += "    doc = \"written by mocast\"\n";
  text += "    startTimeCode = 0\n    endTimeCode = " + std::to_string(anim.num_frames - 1) + "\n";
  char rate[32];
  std::snprintf(rate, sizeof(rate), "%.9g", double(anim.frame_rate));
  text += std::string("    timeCodesPerSecond = ") + rate + "\n)\n\n";
  text += "def Mesh \"" + prim + "\"\n{\n";
  text += "    uniform token subdivisionScheme = \"none\"\n";
  text += "    int[] faceVertexCounts = [";
  for (size_t t = 0; t < anim.num_triangles(); ++t) text += t == 0 ? "3" : ", 3";
  text += "]\n    int[] faceVertexIndices = [";
  for (size_t i = 0; i < anim.triangles.size(); ++i) {
    if (i != 0) text += ", ";
    text += std::to_string(anim.triangles[i]);
  }
  text += "]\n    point3f[] points.timeSamples = {\n";
  for (uint32_t f = 0; f < anim.num_frames; ++f) {
    text += "        " + std::to_string(f) + ": [";
    const float* p = anim.frame(f);
    for (uint32_t v = 0; v < anim.num_vertices; ++v) {
      append(text, v == 0 ? "(%.9g, %.9g, %.9g)" : ", (%.9g, %.9g, %.9g)", p[3 * v], p[3 * v + 1], p[3 * v + 2]);
    }
    text += "],\n";
  }
  text += "    }\n}\n";
  return write_file_atomically(path, text.data(), text.size(), options.overwrite);
}

}  // namespace mocast
