// mocast analyze <input>: the motion-aware analysis (temporal clusters, segments, motion
// classes, time per stage), optionally a segment-coloured PLY and the motion strength curve.
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "codec/analysis.h"
#include "codec/cli/commands.h"
#include "codec/input.h"
#include "common/atomic_file.h"

namespace mocast::cli {
namespace {

struct AnalyzeOptions {
  std::string input;
  AnalysisOptions analysis;
  ReadOptions read;
  bool json = false;
  bool force = false;
  std::string colors;  // PLY output path
  std::string curve;   // CSV output path
};

// "0-12,40-52,60" from ascending frame indices.
std::string compact_ranges(const std::vector<uint32_t>& frames) {
  std::string out;
  for (size_t i = 0; i < frames.size();) {
    size_t j = i;
    while (j + 1 < frames.size() && frames[j + 1] == frames[j] + 1) ++j;
    if (!out.empty()) out += ",";
    out += std::to_string(frames[i]);
    if (j > i) out += "-" + std::to_string(frames[j]);
    i = j + 1;
  }
  return out;
}

Status check_writable(const std::string& path, bool force) {
  if (!force && std::filesystem::exists(path))
    return make_error(ErrorCode::kExists, path + " exists (use --force to overwrite)");
  return {};
}

// Distinct, stable colours: hues spaced by the golden angle, so neighbouring segment ids differ.
std::array<int, 3> segment_color(uint32_t s) {
  const double h = std::fmod(double(s) * 0.618033988749895, 1.0) * 6.0;
  const double sat = 0.75, val = s % 2 ? 0.80 : 0.95;
  const int sector = int(h) % 6;
  const double f = h - std::floor(h);
  const double p = val * (1 - sat), q = val * (1 - sat * f), t = val * (1 - sat * (1 - f));
  double r = 0, g = 0, b = 0;
  switch (sector) {
    case 0: r = val, g = t, b = p; break;
    case 1: r = q, g = val, b = p; break;
    case 2: r = p, g = val, b = t; break;
    case 3: r = p, g = q, b = val; break;
    case 4: r = t, g = p, b = val; break;
    default: r = val, g = p, b = q; break;
  }
  return {int(std::lround(r * 255)), int(std::lround(g * 255)), int(std::lround(b * 255))};
}

// ASCII PLY of the first frame of cluster 0, vertices coloured by their segment in cluster 0.
Status write_segment_ply(const Animation& anim, const AnalysisResult& r, const std::string& path, bool force) {
  const Cluster& c = r.clusters.front();
  const uint32_t frame = c.frames.front();
  std::ostringstream out;
  out << "ply\nformat ascii 1.0\ncomment mocast analyze: frame " << frame
      << ", colours = segments of cluster 0\nelement vertex " << anim.num_vertices
      << "\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\n"
         "property uchar green\nproperty uchar blue\nelement face "
      << anim.num_triangles() << "\nproperty list uchar int vertex_indices\nend_header\n";
  char line[160];
  for (uint32_t v = 0; v < anim.num_vertices; ++v) {
    const float* p = anim.vertex(frame, v);
    const auto rgb = segment_color(c.segment_of_vertex[v]);
    std::snprintf(line, sizeof line, "%.9g %.9g %.9g %d %d %d\n", double(p[0]), double(p[1]),
                  double(p[2]), rgb[0], rgb[1], rgb[2]);
    out << line;
  }
  for (size_t t = 0; t < anim.num_triangles(); ++t) {
    out << "3 " << anim.triangles[3 * t] << " " << anim.triangles[3 * t + 1] << " "
        << anim.triangles[3 * t + 2] << "\n";
  }
  const std::string text = out.str();
  return write_file_atomically(path, text.data(), text.size(), force);
}

Status write_curve_csv(const AnalysisResult& r, const std::string& path, bool force) {
  std::ostringstream out;
  out << "frame,strength,cluster\n";
  char line[96];
  for (size_t j = 0; j < r.features.curve.size(); ++j) {
    std::snprintf(line, sizeof line, "%zu,%.9g,%u\n", j, r.features.curve[j],
                  r.cluster_of_frame[j]);
    out << line;
  }
  const std::string text = out.str();
  return write_file_atomically(path, text.data(), text.size(), force);
}

int run_analyze(const AnalyzeOptions& opts) {
  const char* cmd = "analyze";
  if (!opts.colors.empty()) {
    if (Status s = check_writable(opts.colors, opts.force); !s.ok()) return report_error(cmd, s);
  }
  if (!opts.curve.empty()) {
    if (Status s = check_writable(opts.curve, opts.force); !s.ok()) return report_error(cmd, s);
  }
  auto anim = load_animation(opts.input, opts.read);
  if (!anim.ok()) return report_error(cmd, anim.status());
  auto result = analyze(*anim, opts.analysis);
  if (!result.ok()) return report_error(cmd, result.status());
  const AnalysisResult& r = *result;
  if (!opts.colors.empty()) {
    if (Status s = write_segment_ply(*anim, r, opts.colors, opts.force); !s.ok()) return report_error(cmd, s);
  }
  if (!opts.curve.empty()) {
    if (Status s = write_curve_csv(r, opts.curve, opts.force); !s.ok()) return report_error(cmd, s);
  }

  size_t total_segments = 0;
  for (const Cluster& c : r.clusters) total_segments += c.segments.size();
  if (opts.json) {
    nlohmann::json j;
    j["input"] = opts.input;
    j["name"] = anim->name;
    j["vertices"] = anim->num_vertices;
    j["frames"] = anim->num_frames;
    j["clusters_chosen"] = r.chosen_clusters;
    j["segments_requested"] = r.chosen_segments;
    j["segments_total"] = total_segments;
    j["alpha"] = opts.analysis.alpha;
    j["max_segment_size"] = opts.analysis.max_segment_size;
    j["min_segment_size"] = opts.analysis.min_segment_size;
    j["thresholds"] = {{"steady", r.steady_threshold}, {"drastic", r.drastic_threshold}};
    j["cluster_of_frame"] = r.cluster_of_frame;
    j["curve"] = r.features.curve;
    nlohmann::json clusters = nlohmann::json::array();
    for (const Cluster& c : r.clusters) {
      nlohmann::json cj;
      cj["frames"] = c.frames;
      cj["ranges"] = compact_ranges(c.frames);
      nlohmann::json segs = nlohmann::json::array();
      for (const Segment& s : c.segments) {
        segs.push_back({{"size", s.vertices.size()},
                        {"first_vertex", s.vertices.front()},
                        {"mean_strength", s.mean_strength},
                        {"class", motion_class_name(s.motion_class)}});
      }
      cj["segments"] = std::move(segs);
      clusters.push_back(std::move(cj));
    }
    j["clusters"] = std::move(clusters);
    j["times_s"] = {{"features", r.times.features_s},
                    {"temporal", r.times.temporal_s},
                    {"spatial", r.times.spatial_s},
                    {"total", r.times.total_s}};
    std::printf("%s\n", j.dump(2).c_str());
    return kExitOk;
  }

  std::printf("%s: %u vertices, %u frames: %d clusters, %zu segments (k-means S = %d)\n",
              opts.input.c_str(), anim->num_vertices, anim->num_frames, r.chosen_clusters,
              total_segments, r.chosen_segments);
  for (size_t ci = 0; ci < r.clusters.size(); ++ci) {
    const Cluster& c = r.clusters[ci];
    size_t counts[3] = {0, 0, 0};
    std::string sizes;
    for (const Segment& s : c.segments) {
      ++counts[int(s.motion_class)];
      sizes += (sizes.empty() ? "" : " ") + std::to_string(s.vertices.size());
    }
    std::printf("cluster %zu: %zu frames [%s]\n", ci, c.frames.size(),
                compact_ranges(c.frames).c_str());
    std::printf("  %zu segments, sizes: %s\n", c.segments.size(), sizes.c_str());
    std::printf("  classes: %zu drastic, %zu gentle, %zu steady\n", counts[0], counts[1],
                counts[2]);
  }
  std::printf("motion classes by mean |R|: steady < %.4g <= gentle < %.4g <= drastic\n",
              r.steady_threshold, r.drastic_threshold);
  std::printf("time: features %.1f ms, temporal %.1f ms, spatial %.1f ms, total %.1f ms\n",
              r.times.features_s * 1e3, r.times.temporal_s * 1e3, r.times.spatial_s * 1e3,
              r.times.total_s * 1e3);
  if (!opts.colors.empty()) std::printf("wrote %s\n", opts.colors.c_str());
  if (!opts.curve.empty()) std::printf("wrote %s\n", opts.curve.c_str());
  return kExitOk;
}

}  // namespace

void add_analyze_command(CLI::App& parent, CommandRunner& run) {
  auto opts = std::make_shared<AnalyzeOptions>();
  CLI::App* sub = parent.add_subcommand(
      "analyze", "Motion analysis: temporal clusters, connected segments, motion classes");
  sub->add_option("input", opts->input,
                  "Input: OBJ folder/pattern, .md2, .md3, .gltf/.glb, .pc2, .mocast, or sample:")
      ->required();
  sub->add_option("--clusters,-K", opts->analysis.clusters, "Temporal clusters K (0 = automatic)");
  sub->add_option("--segments,-S", opts->analysis.segments,
                  "k-means segments per cluster (0 = automatic)");
  sub->add_option("--alpha", opts->analysis.alpha, "Geometry weight in segmentation, [0, 1]");
  sub->add_option("--max-segment", opts->analysis.max_segment_size,
                  "Largest segment in vertices (0 = no bound)");
  sub->add_option("--min-segment", opts->analysis.min_segment_size,
                  "Smaller connected pieces are merged");
  sub->add_option("--drastic", opts->analysis.drastic_threshold,
                  "Drastic class threshold (default: upper tertile)");
  sub->add_option("--steady", opts->analysis.steady_threshold,
                  "Steady class threshold (default: lower tertile)");
  sub->add_option("--seed", opts->analysis.seed, "k-means seed");
  sub->add_option("--threads", opts->analysis.threads, "Worker threads (0 = all cores)");
  sub->add_option("--colors", opts->colors,
                  "Write an ASCII PLY of frame 0 coloured by segment of cluster 0");
  sub->add_option("--curve", opts->curve,
                  "Write the motion strength curve as CSV (frame,strength,cluster)");
  sub->add_flag("--force", opts->force, "Overwrite existing --colors / --curve files");
  add_read_options(sub, opts->read);
  sub->add_flag("--json", opts->json, "Machine-readable output");
  sub->callback([&run, opts] { run = [opts] { return run_analyze(*opts); }; });
}

}  // namespace mocast::cli
