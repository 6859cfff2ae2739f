// mocast similar <a> <b>: how alike two animations move, by their motion strength curves
// (paper §7.4.3). Shape and vertex count do not matter; see compare_motion_curves in
// codec/analysis.h for the score.
#include <cstdio>
#include <memory>
#include <string>

#include "codec/analysis.h"
#include "codec/cli/commands.h"
#include "codec/input.h"

namespace mocast::cli {
namespace {

struct SimilarOptions {
  std::string a, b;
  ReadOptions read;
  double lambda = 0.5;
  int threads = 0;
  bool json = false;
};

int run_similar(const SimilarOptions& opts) {
  const char* cmd = "similar";
  if (!(opts.lambda >= 0 && opts.lambda <= 1))
    return report_error(cmd, make_error(ErrorCode::kUsage, "lambda must be in [0, 1]"));
  if (opts.threads < 0)
    return report_error(cmd, make_error(ErrorCode::kUsage, "threads must be >= 0"));
  auto a = load_animation(opts.a, opts.read);
  if (!a.ok()) return report_error(cmd, a.status());
  auto b = load_animation(opts.b, opts.read);
  if (!b.ok()) return report_error(cmd, b.status());
  const MotionFeatures fa = compute_motion_features(*a, opts.lambda, opts.threads);
  const MotionFeatures fb = compute_motion_features(*b, opts.lambda, opts.threads);
  const CurveComparison c = compare_motion_curves(fa.curve, fb.curve);
  auto sample_json = [](const CurveComparison::Sample& s) {
    return nlohmann::json{{"sample", s.index},
                          {"frame_a", s.frame_a},
                          {"frame_b", s.frame_b},
                          {"difference", s.difference}};
  };
  if (opts.json) {
    nlohmann::json j;
    j["a"] = {{"input", opts.a}, {"vertices", a->num_vertices}, {"frames", a->num_frames}};
    j["b"] = {{"input", opts.b}, {"vertices", b->num_vertices}, {"frames", b->num_frames}};
    j["score"] = c.score;
    j["correlation"] = c.correlation;
    j["samples"] = c.samples;
    j["largest_difference"] = sample_json(c.largest);
    j["average_difference"] = sample_json(c.average);
    j["smallest_difference"] = sample_json(c.smallest);
    j["curve_a"] = c.a;
    j["curve_b"] = c.b;
    std::printf("%s\n", j.dump(2).c_str());
    return kExitOk;
  }
  std::printf("similarity %.4f (1 = same motion), correlation %.4f, over %u resampled frames\n",
              c.score, c.correlation, c.samples);
  auto line = [](const char* what, const CurveComparison::Sample& s) {
    std::printf("  %-8s difference %.4f at frame %u of a, frame %u of b\n", what, s.difference,
                s.frame_a, s.frame_b);
  };
  line("largest", c.largest);
  line("average", c.average);
  line("smallest", c.smallest);
  return kExitOk;
}

}  // namespace

void add_similar_command(CLI::App& parent, CommandRunner& run) {
  auto opts = std::make_shared<SimilarOptions>();
  CLI::App* sub =
      parent.add_subcommand("similar", "Compare the motion of two animations (retrieval)");
  sub->add_option("a", opts->a, "First animation")->required();
  sub->add_option("b", opts->b, "Second animation")->required();
  sub->add_option("--lambda", opts->lambda, "Curvature weight in motion strength, [0, 1]");
  sub->add_option("--threads", opts->threads, "Worker threads (0 = all cores)");
  add_read_options(sub, opts->read);
  sub->add_flag("--json", opts->json, "Machine-readable output");
  sub->callback([&run, opts] { run = [opts] { return run_similar(*opts); }; });
}

}  // namespace mocast::cli
