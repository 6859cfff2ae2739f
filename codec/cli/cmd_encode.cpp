// mocast encode <input> -o <file>: compress an animation into a progressive .mocast stream.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "codec/cli/commands.h"
#include "codec/input.h"
#include "codec/encoder.h"
#include "common/atomic_file.h"

namespace mocast::cli {
namespace {

struct EncodeCliOptions {
  std::string input;
  std::string output;
  ReadOptions read;
  EncodeOptions encode;
  double base_percent = 2;
  double chunk_percent = 20;
  bool force = false;
  bool json = false;
  bool no_vertex_order = false;
};

// A one-line progress display on a terminal; silent when stderr is not a terminal.
void show_progress(const std::string& stage, double fraction) {
  static const bool tty = isatty(2);
  if (!tty) return;
  const int width = 30, filled = int(fraction * width + 0.5);
  std::fprintf(stderr, "\r%-16s [%s%s] %3d%%", stage.c_str(), std::string(size_t(filled), '#').c_str(),
               std::string(size_t(width - filled), ' ').c_str(), int(fraction * 100 + 0.5));
  std::fflush(stderr);
}

int run_encode(EncodeCliOptions opts) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::exists(opts.output, ec) && !opts.force) {
    return report_error("encode", make_error(ErrorCode::kExists, opts.output + " exists (use --force to overwrite)"));
  }
  auto anim = load_animation(opts.input, opts.read);
  if (!anim.ok()) return report_error("encode", anim.status());
  opts.encode.base_fraction = opts.base_percent / 100.0;
  opts.encode.chunk_fraction = opts.chunk_percent / 100.0;
  opts.encode.store_vertex_order = !opts.no_vertex_order;
  opts.encode.progress = show_progress;
  EncodeReport report;
  auto encoded = encode_animation(*anim, opts.encode, &report);
  if (isatty(2)) std::fprintf(stderr, "\r%60s\r", "");
  if (!encoded.ok()) return report_error("encode", encoded.status());
  // A failed write leaves no fragment and whatever was at the output before (common/atomic_file.h).
  if (Status s = write_file_atomically(opts.output, encoded->data(), encoded->size(), opts.force); !s.ok()) {
    return report_error("encode", s);
  }
  if (opts.json) {
    nlohmann::json j;
    j["output"] = opts.output;
    j["bytes"] = report.bytes;
    j["bpvf"] = report.bpvf;
    j["kg_error_percent"] = report.kg_error;
    j["seconds"] = report.total_s;
    j["step"] = report.step;
    j["clusters"] = report.clusters;
    j["segments"] = report.segments;
    j["kmeans_segments"] = report.kmeans_segments;
    nlohmann::json candidates = nlohmann::json::array();
    for (const EncodeReport::Candidate& c : report.candidates) {
      candidates.push_back({{"clusters", c.clusters}, {"kmeans_segments", c.kmeans_segments},
                            {"segments", c.segments}, {"step", c.step}, {"draft_bytes", c.draft_bytes},
                            {"kg_error_percent", c.kg_error}, {"seconds", c.seconds}});
    }
    j["candidates"] = candidates;
    j["chosen_candidate"] = report.chosen_candidate;
    j["chunks"] = report.chunks;
    j["base_bytes"] = report.base_bytes;
    j["connectivity_bytes"] = report.connectivity_bytes;
    j["connectivity_bits_per_triangle"] = report.connectivity_bits_per_triangle;
    j["maps_bytes"] = report.maps_bytes;
    j["vertex_order_bytes"] = report.vertex_order_bytes;
    j["analysis_seconds"] = report.analysis_s;
    j["basis_seconds"] = report.basis_s;
    j["coding_seconds"] = report.coding_s;
    j["search_seconds"] = report.search_s;
    j["rd_seconds"] = report.rd_s;
    std::printf("%s\n", j.dump(2).c_str());
  } else {
    std::printf("%s: %llu bytes, %.4f bpvf, KG %.4f %%, %.2f s (%u clusters, S %u: %u segments, best of %zu, "
                "%u chunks, base %llu bytes)\n",
                opts.output.c_str(), static_cast<unsigned long long>(report.bytes), report.bpvf, report.kg_error,
                report.total_s, report.clusters, report.kmeans_segments, report.segments, report.candidates.size(),
                report.chunks, static_cast<unsigned long long>(report.base_bytes));
  }
  return kExitOk;
}

}  // namespace

void add_encode_command(CLI::App& parent, CommandRunner& run) {
  auto opts = std::make_shared<EncodeCliOptions>();
  CLI::App* sub = parent.add_subcommand("encode", "Compress an animation into a progressive .mocast stream");
  sub->add_option("input", opts->input, "Input animation (any format of `mocast info`, or sample:)")->required();
  sub->add_option("-o,--output", opts->output, "Output .mocast file")->required();
  sub->add_option("--clusters", opts->encode.analysis.clusters, "Temporal clusters K (0 = automatic)")->check(CLI::NonNegativeNumber);
  sub->add_option("--segments", opts->encode.analysis.segments, "Segments S per cluster (0 = automatic)")->check(CLI::NonNegativeNumber);
  sub->add_option("--alpha", opts->encode.analysis.alpha, "Geometry weight of the segmentation")->check(CLI::Range(0.0, 1.0));
  sub->add_option("--max-segment", opts->encode.analysis.max_segment_size, "Largest coded segment (vertices)");
  // "2" and "2%" both mean two percent.
  const auto strip_percent = [](std::string value) {
    if (!value.empty() && value.back() == '%') value.pop_back();
    return value;
  };
  sub->add_option("--base", opts->base_percent, "Percent of the coefficients in the base packet (e.g. 2%)")
      ->transform(strip_percent)
      ->check(CLI::Range(0.001, 100.0));
  sub->add_option("--chunk", opts->chunk_percent, "Percent of the coefficients per refinement chunk (e.g. 20%)")
      ->transform(strip_percent)
      ->check(CLI::Range(0.001, 100.0));
  sub->add_option("--chunk-bytes", opts->encode.chunk_bytes, "Cut refinement chunks by size instead");
  auto* kg = sub->add_option("--target-kg", opts->encode.target_kg, "KG error (percent) of the complete stream")->check(CLI::PositiveNumber);
  sub->add_option("--target-bpvf", opts->encode.target_bpvf, "Bits per vertex per frame of the file")->check(CLI::PositiveNumber)->excludes(kg);
  sub->add_option("--step", opts->encode.step, "Absolute quantisation step (overrides the default)")->check(CLI::PositiveNumber);
  sub->add_option("--threads", opts->encode.threads, "Threads (0 = all cores)");
  sub->add_flag("--no-vertex-order", opts->no_vertex_order, "Do not store the input vertex order");
  add_read_options(sub, opts->read);
  sub->add_flag("-f,--force", opts->force, "Overwrite the output");
  sub->add_flag("--json", opts->json, "Machine-readable summary");
  sub->callback([&run, opts] { run = [opts] { return run_encode(*opts); }; });
}

}  // namespace mocast::cli
