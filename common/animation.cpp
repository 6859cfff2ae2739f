#include "common/animation.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

namespace mocast {

double BoundingBox::diagonal() const {
  double s = 0;
  for (int a = 0; a < 3; ++a) s += (max[a] - min[a]) * (max[a] - min[a]);
  return std::sqrt(s);
}

BoundingBox bounding_box(const Animation& anim) {
  BoundingBox box;
  if (anim.positions.empty()) return box;
  for (int a = 0; a < 3; ++a) {
    box.min[a] = std::numeric_limits<double>::infinity();
    box.max[a] = -std::numeric_limits<double>::infinity();
  }
  for (size_t i = 0; i + 2 < anim.positions.size(); i += 3) {
    for (int a = 0; a < 3; ++a) {
      box.min[a] = std::min(box.min[a], double(anim.positions[i + a]));
      box.max[a] = std::max(box.max[a], double(anim.positions[i + a]));
    }
  }
  return box;
}

ValidationReport validate(const Animation& anim) {
  ValidationReport report;
  if (anim.num_vertices == 0) report.errors.push_back("animation has no vertices");
  if (anim.num_frames == 0) report.errors.push_back("animation has no frames");
  const size_t expected = size_t(anim.num_frames) * anim.num_vertices * 3;
  if (anim.positions.size() != expected) {
    report.errors.push_back("positions hold " + std::to_string(anim.positions.size()) +
                            " floats, expected " + std::to_string(expected) + " (" +
                            std::to_string(anim.num_frames) + " frames x " +
                            std::to_string(anim.num_vertices) + " vertices x 3)");
  }
  if (anim.triangles.size() % 3 != 0) {
    report.errors.push_back("triangle index count " + std::to_string(anim.triangles.size()) +
                            " is not a multiple of 3");
  }
  if (!(anim.frame_rate > 0) || !std::isfinite(anim.frame_rate)) {
    report.errors.push_back("frame rate must be positive and finite");
  }
  if (!report.errors.empty()) return report;

  for (size_t i = 0; i < anim.positions.size(); ++i) {
    if (!std::isfinite(anim.positions[i])) {
      const size_t vertex_index = i / 3;
      report.errors.push_back("non-finite coordinate at frame " +
                              std::to_string(vertex_index / anim.num_vertices) + " vertex " +
                              std::to_string(vertex_index % anim.num_vertices));
      break;
    }
  }

  std::vector<bool> referenced(anim.num_vertices, false);
  std::set<std::array<uint32_t, 3>> seen;
  for (size_t t = 0; t < anim.num_triangles(); ++t) {
    std::array<uint32_t, 3> tri{anim.triangles[3 * t], anim.triangles[3 * t + 1],
                                anim.triangles[3 * t + 2]};
    bool in_range = true;
    for (uint32_t index : tri) {
      if (index >= anim.num_vertices) {
        if (report.errors.size() < 8) {
          report.errors.push_back("triangle " + std::to_string(t) + " uses vertex " +
                                  std::to_string(index) + " but there are only " +
                                  std::to_string(anim.num_vertices) + " vertices");
        }
        in_range = false;
      }
    }
    if (!in_range) continue;
    for (uint32_t index : tri) referenced[index] = true;
    if (tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2]) {
      ++report.degenerate_triangles;
      continue;
    }
    std::sort(tri.begin(), tri.end());
    if (!seen.insert(tri).second) ++report.duplicate_triangles;
  }
  report.unreferenced_vertices = size_t(std::count(referenced.begin(), referenced.end(), false));
  if (report.degenerate_triangles) {
    report.warnings.push_back(std::to_string(report.degenerate_triangles) + " degenerate triangles");
  }
  if (report.duplicate_triangles) {
    report.warnings.push_back(std::to_string(report.duplicate_triangles) + " duplicate triangles");
  }
  if (report.unreferenced_vertices) {
    report.warnings.push_back(std::to_string(report.unreferenced_vertices) +
                              " vertices used by no triangle");
  }
  return report;
}

Status validate_status(const Animation& anim) {
  const ValidationReport report = validate(anim);
  if (report.ok()) return {};
  std::string message = report.errors.front();
  if (report.errors.size() > 1) {
    message += " (and " + std::to_string(report.errors.size() - 1) + " more)";
  }
  return make_error(ErrorCode::kInvalid, message);
}

}  // namespace mocast
