// mocast info <input>: what an input is (format, counts, bounding box, bytes, validation).
#include <cstdio>
#include <memory>

#include "codec/cli/commands.h"
#include "codec/cli/input.h"

namespace mocast::cli {
namespace {

struct InfoOptions {
  std::string input;
  bool json = false;
  ReadOptions read;
};

int run_info(const InfoOptions& opts) {
  auto anim = load_animation(opts.input, opts.read);
  if (!anim.ok()) return report_error("info", anim.status());
  const BoundingBox box = bounding_box(*anim);
  const ValidationReport report = validate(*anim);
  const uint64_t bytes = input_bytes(opts.input);
  if (opts.json) {
    nlohmann::json j;
    j["input"] = opts.input;
    j["format"] = anim->source_format;
    j["name"] = anim->name;
    j["vertices"] = anim->num_vertices;
    j["frames"] = anim->num_frames;
    j["triangles"] = anim->num_triangles();
    j["frame_rate"] = anim->frame_rate;
    j["bbox_min"] = box.min;
    j["bbox_max"] = box.max;
    j["bbox_diagonal"] = box.diagonal();
    j["bytes"] = bytes;
    j["warnings"] = report.warnings;
    std::printf("%s\n", j.dump(2).c_str());
    return kExitOk;
  }
  std::printf("%s: %s '%s', %u vertices, %u frames, %zu triangles, %.3g fps, %llu bytes\n",
              opts.input.c_str(), anim->source_format.c_str(), anim->name.c_str(), anim->num_vertices,
              anim->num_frames, anim->num_triangles(), double(anim->frame_rate),
              static_cast<unsigned long long>(bytes));
  std::printf("bounding box: [%.6g %.6g %.6g] .. [%.6g %.6g %.6g], diagonal %.6g\n", box.min[0],
              box.min[1], box.min[2], box.max[0], box.max[1], box.max[2], box.diagonal());
  for (const std::string& w : report.warnings) std::printf("warning: %s\n", w.c_str());
  return kExitOk;
}

}  // namespace

void add_info_command(CLI::App& parent, CommandRunner& run) {
  auto opts = std::make_shared<InfoOptions>();
  CLI::App* sub = parent.add_subcommand("info", "Describe an animation or an encoded .mocast file");
  sub->add_option("input", opts->input, "Input: OBJ folder/pattern, .md2, .md3, .gltf/.glb, .pc2, .mocast, or sample:")
      ->required();
  sub->add_option("--fps", opts->read.gltf_frame_rate, "glTF bake rate (frames per second)");
  sub->add_option("--md3-surface", opts->read.md3_surface, "MD3 surface to take (-1 merges all)");
  sub->add_option("--connectivity", opts->read.connectivity_obj, "OBJ giving the faces of a .pc2");
  sub->add_flag("--json", opts->json, "Machine-readable output");
  sub->callback([&run, opts] { run = [opts] { return run_info(*opts); }; });
}

}  // namespace mocast::cli
