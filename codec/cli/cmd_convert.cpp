// mocast convert <input> <output>: reads any input format and writes an OBJ frame folder, a
// .pc2 point cache (plus its connectivity .obj), a glTF/GLB, an MDD or a USDA, following
// common/io.h write_animation().
#include <cstdio>
#include <filesystem>
#include <memory>

#include "codec/cli/commands.h"
#include "codec/input.h"
#include "common/io.h"
#include "common/timer.h"

namespace mocast::cli {
namespace {

struct ConvertOptions {
  std::string input;
  std::string output;
  ReadOptions read;
  bool force = false;
  bool json = false;
};

const char* output_format_name(const std::string& output) {
  const std::string ext = std::filesystem::path(output).extension().string();
  if (ext == ".mdd" || ext == ".MDD") return "mdd";
  if (ext == ".usda" || ext == ".USDA") return "usda";
  switch (detect_format(output)) {
    case AnimationFormat::kPc2: return "pc2";
    case AnimationFormat::kGltf: return "gltf";
    default: return "obj-sequence";
  }
}

int run_convert(ConvertOptions opts) {
  const Stopwatch clock;
  auto anim = load_animation(opts.input, opts.read);
  if (!anim.ok()) return report_error("convert", anim.status());
  WriteOptions write;
  write.overwrite = opts.force;
  const Status written = write_animation(*anim, opts.output, write);
  if (!written.ok()) return report_error("convert", written);
  const double seconds = clock.seconds();

  if (opts.json) {
    nlohmann::json j;
    j["input"] = opts.input;
    j["output"] = opts.output;
    j["input_format"] = anim->source_format;
    j["output_format"] = output_format_name(opts.output);
    j["name"] = anim->name;
    j["vertices"] = anim->num_vertices;
    j["frames"] = anim->num_frames;
    j["triangles"] = anim->num_triangles();
    j["frame_rate"] = anim->frame_rate;
    j["seconds"] = seconds;
    std::printf("%s\n", j.dump(2).c_str());
    return kExitOk;
  }
  std::printf("%s (%s '%s', %u vertices, %u frames, %zu triangles, %.3g fps) -> %s (%s) in %.2f s\n",
              opts.input.c_str(), anim->source_format.c_str(), anim->name.c_str(),
              anim->num_vertices, anim->num_frames, anim->num_triangles(),
              double(anim->frame_rate), opts.output.c_str(), output_format_name(opts.output),
              seconds);
  return kExitOk;
}

}  // namespace

void add_convert_command(CLI::App& parent, CommandRunner& run) {
  auto opts = std::make_shared<ConvertOptions>();
  CLI::App* sub = parent.add_subcommand(
      "convert", "Convert an animation to OBJ frames, .pc2, .glb/.gltf, .mdd or .usda");
  sub->add_option("input", opts->input,
                  "Input: OBJ folder/pattern, .md2, .md3, .gltf/.glb, .pc2, .mocast, or sample:")
      ->required();
  sub->add_option("output", opts->output,
                  "Output: .pc2 (plus <stem>.obj beside it), .glb/.gltf (morph targets), .mdd, .usda, or a folder of OBJ frames")
      ->required();
  add_read_options(sub, opts->read);
  sub->add_flag("--force", opts->force, "Replace an existing output");
  sub->add_flag("--json", opts->json, "Machine-readable output");
  sub->callback([&run, opts] { run = [opts] { return run_convert(*opts); }; });
}

}  // namespace mocast::cli
