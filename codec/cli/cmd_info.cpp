// mocast info <input>: what an input is (format, counts, bounding box, bytes, validation).
#include <cstdio>
#include <memory>

#include "codec/cli/commands.h"
#include "codec/input.h"
#include "codec/decoder.h"
#include "codec/format_version.h"
#include "common/metrics.h"

namespace mocast::cli {
namespace {

struct InfoOptions {
  std::string input;
  bool json = false;
  ReadOptions read;
};

// An encoded file: header, sections, the rate-distortion table.
int run_info_encoded(const InfoOptions& opts) {
  auto file = read_file_bytes(opts.input);
  if (!file.ok()) return report_error("info", file.status());
  if (Status s = check_stream_header_size(file->data(), file->size(), opts.read.limits, opts.input); !s.ok()) {
    return report_error("info", s);
  }
  // Only the base packet's description: the GFT bases are not needed to print it.
  StatusOr<StreamDescription> description = describe_stream(file->data(), file->size());
  if (!description.ok()) return report_error("info", description.status().with_context(opts.input));
  const StreamHeader& h = description->header;
  const ContainerIndex& index = description->index;
  const auto& rd = description->rd_table;
  if (opts.json) {
    nlohmann::json j;
    j["input"] = opts.input;
    j["format"] = "mocast";
    j["format_version"] = std::to_string(index.major) + "." + std::to_string(index.minor);
    j["name"] = h.name;
    j["vertices"] = h.num_vertices;
    j["frames"] = h.num_frames;
    j["triangles"] = h.num_triangles;
    j["frame_rate"] = h.frame_rate;
    j["clusters"] = h.clusters;
    j["segments"] = description->layout.segments.size();
    j["step"] = h.step;
    j["bytes"] = file->size();
    j["base_bytes"] = index.base_end;
    j["bpvf"] = bits_per_vertex_frame(file->size(), h.num_vertices, h.num_frames);
    for (const SectionEntry& e : index.sections) {
      j["sections"].push_back({{"type", section_name(e.type)}, {"offset", e.offset}, {"length", e.length}});
    }
    for (const RdEntry& e : rd) {
      j["rd_table"].push_back({{"end_byte", e.end_byte},
                               {"bpvf", bits_per_vertex_frame(e.end_byte, h.num_vertices, h.num_frames)},
                               {"significant_fraction", e.significant_fraction},
                               {"kg_error_percent", e.kg_error}});
    }
    std::printf("%s\n", j.dump(2).c_str());
    return kExitOk;
  }
  std::printf("%s: mocast format %u.%u, '%s', %u vertices, %u frames, %u triangles, %.3g fps\n", opts.input.c_str(),
              index.major, index.minor, h.name.c_str(), h.num_vertices, h.num_frames, h.num_triangles,
              double(h.frame_rate));
  std::printf("%u clusters, %zu segments, step %.4g, %zu bytes (%.4f bpvf), base packet %llu bytes\n", h.clusters,
              description->layout.segments.size(), h.step, file->size(),
              bits_per_vertex_frame(file->size(), h.num_vertices, h.num_frames),
              static_cast<unsigned long long>(index.base_end));
  std::printf("sections:\n");
  for (const SectionEntry& e : index.sections) {
    std::printf("  %s  offset %10llu  length %9llu\n", section_name(e.type).c_str(),
                static_cast<unsigned long long>(e.offset), static_cast<unsigned long long>(e.length));
  }
  std::printf("rate-distortion table (what a receiver has after each chunk):\n");
  std::printf("  chunk      bytes     bpvf  coefficients   KG %%\n");
  for (size_t c = 0; c < rd.size(); ++c) {
    std::printf("  %5zu %10llu %8.4f %12.1f%% %7.4f\n", c, static_cast<unsigned long long>(rd[c].end_byte),
                bits_per_vertex_frame(rd[c].end_byte, h.num_vertices, h.num_frames),
                100.0 * rd[c].significant_fraction, double(rd[c].kg_error));
  }
  return kExitOk;
}

int run_info(const InfoOptions& opts) {
  if (!is_sample_path(opts.input) && is_mocast_file(opts.input)) return run_info_encoded(opts);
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
  add_read_options(sub, opts->read);
  sub->add_flag("--json", opts->json, "Machine-readable output");
  sub->callback([&run, opts] { run = [opts] { return run_info(*opts); }; });
}

}  // namespace mocast::cli
