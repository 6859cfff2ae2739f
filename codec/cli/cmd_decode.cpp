// mocast decode <file> -o <out>: decode a .mocast stream, or a prefix of it, to frames.
#include <cstdio>
#include <memory>

#include "codec/cli/commands.h"
#include "codec/input.h"
#include "codec/decoder.h"
#include "common/metrics.h"
#include "common/timer.h"

namespace mocast::cli {
namespace {

struct DecodeCliOptions {
  std::string input;
  std::string output;
  int chunks = -1;         // refinement chunks after the base; -1 = all
  uint64_t bytes = 0;      // file prefix; 0 = all
  uint32_t k1 = 1, k2 = 1;
  bool force = false;
  bool json = false;
  InputLimits limits;
};

int run_decode(const DecodeCliOptions& opts) {
  auto file = read_file_bytes(opts.input);
  if (!file.ok()) return report_error("decode", file.status());
  if (Status s = check_stream_size(file->data(), file->size(), opts.limits, opts.input); !s.ok()) {
    return report_error("decode", s);
  }
  DecodeLimits limits;
  limits.max_chunks = opts.chunks < 0 ? 0 : uint32_t(opts.chunks) + 1;
  limits.max_bytes = opts.bytes;
  limits.options.skip = {opts.k1, opts.k2};
  const Stopwatch clock;
  DecodeSummary summary;
  auto anim = decode_file(*file, limits, &summary);
  const double seconds = clock.seconds();
  if (!anim.ok()) return report_error("decode", anim.status());
  WriteOptions write;
  write.overwrite = opts.force;
  if (Status s = write_animation(*anim, opts.output, write); !s.ok()) return report_error("decode", s);
  const uint64_t used = summary.bytes_used;
  const double bpvf = bits_per_vertex_frame(used, anim->num_vertices, anim->num_frames);
  if (opts.json) {
    nlohmann::json j;
    j["output"] = opts.output;
    j["vertices"] = anim->num_vertices;
    j["frames"] = anim->num_frames;
    j["bytes_used"] = used;
    j["bpvf"] = bpvf;
    j["seconds"] = seconds;
    j["chunks"] = summary.chunks;
    j["parse_seconds"] = summary.times.parse_s;
    j["basis_seconds"] = summary.times.basis_s;
    j["spiht_seconds"] = summary.times.spiht_s;
    j["reconstruct_seconds"] = summary.times.reconstruct_s;
    std::printf("%s\n", j.dump(2).c_str());
  } else {
    std::printf("%s: %u vertices, %u frames from %llu bytes (%u chunks, %.4f bpvf), %.3f s (bases %.3f s)\n",
                opts.output.c_str(), anim->num_vertices, anim->num_frames, static_cast<unsigned long long>(used),
                summary.chunks, bpvf, seconds, summary.times.basis_s);
  }
  return kExitOk;
}

}  // namespace

void add_decode_command(CLI::App& parent, CommandRunner& run) {
  auto opts = std::make_shared<DecodeCliOptions>();
  CLI::App* sub = parent.add_subcommand("decode", "Decode a .mocast stream (or a prefix) to OBJ frames, .pc2, .glb/.gltf, .mdd or .usda");
  sub->add_option("input", opts->input, "Encoded .mocast file")->required();
  sub->add_option("-o,--output", opts->output, "Output: a folder of OBJ frames, .pc2, .glb/.gltf, .mdd or .usda")->required();
  auto* chunks = sub->add_option("--chunks", opts->chunks, "Refinement chunks to use after the base (default all)")
                     ->check(CLI::NonNegativeNumber);
  sub->add_option("--bytes", opts->bytes, "Use only this many bytes of the file (a truncated transfer)")->excludes(chunks);
  sub->add_option("--k1", opts->k1, "Keep every k1-th frame of gentle segments")->check(CLI::Range(1, 65535));
  sub->add_option("--k2", opts->k2, "Keep every k2-th frame of steady segments")->check(CLI::Range(1, 65535));
  sub->add_flag("-f,--force", opts->force, "Overwrite the output");
  add_limit_options(sub, opts->limits);
  sub->add_flag("--json", opts->json, "Machine-readable summary");
  sub->callback([&run, opts] { run = [opts] { return run_decode(*opts); }; });
}

}  // namespace mocast::cli
