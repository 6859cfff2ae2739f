// bench_analysis: per-stage times of the motion-aware analysis on the real sequences.
//
//   bench_analysis [--clusters K] [--segments S] [--max-segment n] [--threads T] [--repeat R]
//                  [--data DIR] [--shared DIR] [paths...]
//
// Without paths it runs the unpacked OBJ sequences under DIR (default: the build tree's
// test-data, unpacked by ctest's fixture) and the MD2/MD3/glTF files of the shared data.
// Prints one row per input: sizes, the best-of-R wall time of each stage, the CPU time of the
// whole analysis summed over threads (robust when other jobs share the cores: with --threads 1
// it is the analysis' own cost), K and segment counts. --max-segment is the segment bound
// (AnalysisOptions::max_segment_size, default the codec's; 0 = none).
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <string>
#include <vector>

#include "codec/analysis.h"
#include "common/io.h"

namespace {

int usage() {
  std::fprintf(stderr,
               "usage: bench_analysis [--clusters K] [--segments S] [--max-segment n] [--threads T]\n"
               "                      [--repeat R] [--data DIR] [--shared DIR] [paths...]\n");
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  mocast::AnalysisOptions options;
  int repeat = 3;
  std::string data_dir = MOCAST_TEST_DATA_DIR;
  std::string shared_dir = MOCAST_DATA_DIR;
  std::vector<std::string> paths;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&]() -> const char* { return i + 1 < argc ? argv[++i] : nullptr; };
    const char* v = nullptr;
    if (arg == "--clusters" && (v = value()))
      options.clusters = std::atoi(v);
    else if (arg == "--segments" && (v = value()))
      options.segments = std::atoi(v);
    else if (arg == "--max-segment" && (v = value()))
      options.max_segment_size = uint32_t(std::strtoul(v, nullptr, 10));
    else if (arg == "--threads" && (v = value()))
      options.threads = std::atoi(v);
    else if (arg == "--repeat" && (v = value()))
      repeat = std::max(1, std::atoi(v));
    else if (arg == "--data" && (v = value()))
      data_dir = v;
    else if (arg == "--shared" && (v = value()))
      shared_dir = v;
    else if (!arg.empty() && arg[0] == '-')
      return usage();
    else
      paths.push_back(arg);
  }
  if (paths.empty()) {
    for (const char* name : {"chickenCrossing", "pcow", "pdance", "horse-gallop", "samba"})
      paths.push_back(data_dir + "/" + name);
    for (const char* file : {"md2/faerie.md2", "md2/sydney.md2", "md3/sergei_upper.md3",
                             "md3/sergei_lower.md3", "md3/sergei_head.md3", "gltf-morph/Horse.glb",
                             "gltf-morph/Flamingo.glb", "gltf-morph/Parrot.glb"})
      paths.push_back(shared_dir + "/" + file);
  }

  std::printf("%-22s %6s %5s | %9s %9s %9s %9s %9s | %3s %3s %5s %7s\n", "input", "N", "F",
              "feat_ms", "temp_ms", "spat_ms", "total_ms", "cpu_ms", "K", "S", "segs", "maxseg");
  int failures = 0;
  for (const std::string& path : paths) {
    const std::string name = std::filesystem::path(path).filename().string();
    auto anim = mocast::read_animation(path);
    if (!anim.ok()) {
      std::printf("%-22s skipped: %s\n", name.c_str(), anim.status().to_string().c_str());
      continue;
    }
    mocast::StageTimes best;
    best.features_s = best.temporal_s = best.spatial_s = best.total_s = 1e30;
    mocast::AnalysisResult last;
    bool ok = true;
    double best_cpu = 1e30;
    for (int r = 0; r < repeat; ++r) {
      const std::clock_t c0 = std::clock();
      auto res = mocast::analyze(*anim, options);
      best_cpu = std::min(best_cpu, double(std::clock() - c0) / CLOCKS_PER_SEC);
      if (!res.ok()) {
        std::printf("%-22s failed: %s\n", name.c_str(), res.status().to_string().c_str());
        ok = false;
        break;
      }
      best.features_s = std::min(best.features_s, res->times.features_s);
      best.temporal_s = std::min(best.temporal_s, res->times.temporal_s);
      best.spatial_s = std::min(best.spatial_s, res->times.spatial_s);
      best.total_s = std::min(best.total_s, res->times.total_s);
      last = std::move(*res);
    }
    if (!ok) {
      ++failures;
      continue;
    }
    const mocast::Status valid = mocast::validate_analysis(*anim, last, options);
    size_t segments = 0, max_segment = 0;
    for (const auto& c : last.clusters) {
      segments += c.segments.size();
      for (const auto& s : c.segments) max_segment = std::max(max_segment, s.vertices.size());
    }
    std::printf("%-22s %6u %5u | %9.1f %9.1f %9.1f %9.1f %9.1f | %3d %3d %5zu %7zu%s\n",
                name.c_str(), anim->num_vertices, anim->num_frames, best.features_s * 1e3,
                best.temporal_s * 1e3, best.spatial_s * 1e3, best.total_s * 1e3, best_cpu * 1e3,
                last.chosen_clusters, last.chosen_segments, segments, max_segment,
                valid.ok() ? "" : ("  INVALID: " + valid.to_string()).c_str());
    if (!valid.ok()) ++failures;
  }
  return failures == 0 ? 0 : 2;
}
