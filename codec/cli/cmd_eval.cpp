// mocast eval <original> <decoded>: distortion measures of a decoded animation.
#include <cstdio>
#include <memory>

#include "codec/cli/commands.h"
#include "codec/input.h"
#include "common/metrics.h"

namespace mocast::cli {
namespace {

struct EvalOptions {
  std::string original;
  std::string decoded;
  bool json = false;
  ReadOptions read;
  StedParams sted;
};

int run_eval(const EvalOptions& opts) {
  auto original = load_animation(opts.original, opts.read);
  if (!original.ok()) return report_error("eval", original.status());
  auto decoded = load_animation(opts.decoded, opts.read);
  if (!decoded.ok()) return report_error("eval", decoded.status());
  auto measures = compare_animations(*original, *decoded, opts.sted);
  if (!measures.ok()) return report_error("eval", measures.status());
  const ErrorMeasures& m = *measures;
  if (opts.json) {
    nlohmann::json j;
    j["kg_error_percent"] = m.kg_error;
    j["rms_error"] = m.rms_error;
    j["max_error"] = m.max_error;
    j["sted"] = m.sted;
    j["sted_spatial"] = m.sted_spatial;
    j["sted_temporal"] = m.sted_temporal;
    j["vertices"] = original->num_vertices;
    j["frames"] = original->num_frames;
    std::printf("%s\n", j.dump(2).c_str());
    return kExitOk;
  }
  std::printf("KG %.4f %%  RMS %.3e  max %.3e (of bbox diagonal)  STED %.4e (spatial %.4e, temporal %.4e)\n",
              m.kg_error, m.rms_error, m.max_error, m.sted, m.sted_spatial, m.sted_temporal);
  return kExitOk;
}

}  // namespace

void add_eval_command(CLI::App& parent, CommandRunner& run) {
  auto opts = std::make_shared<EvalOptions>();
  CLI::App* sub = parent.add_subcommand("eval", "Compare a decoded animation with its original (KG, RMS, max, STED)");
  sub->add_option("original", opts->original, "The original animation (any input format, or sample:)")->required();
  sub->add_option("decoded", opts->decoded, "The decoded animation (any input format or a .mocast file)")->required();
  add_read_options(sub, opts->read);
  sub->add_option("--sted-dt", opts->sted.time_step_fraction, "STED time step as a fraction of the bbox diagonal");
  sub->add_option("--sted-c", opts->sted.temporal_weight, "STED weight of the temporal part");
  sub->add_flag("--json", opts->json, "Machine-readable output");
  sub->callback([&run, opts] { run = [opts] { return run_eval(*opts); }; });
}

}  // namespace mocast::cli
