// bench_speed: how fast mocast encodes and decodes (issue 16), beside Draco's per-frame encode
// and decode of the same frames, in one run. A program that prints figures, not a test.
//
//   bench_speed [--inputs cow,sample:detail=3] [--kg 0.5] [--runs 5] [--threads T]
//               [--draco-bits 9] [--draco-speed 0] [--no-scaling] [--scaling-frames 64,128,264]
//               [--scaling-detail 3] [--data DIR] [--json]
//
// Every measurement runs in a fresh process (this program started again with a hidden
// --child-* mode), so that each one's peak RSS (getrusage ru_maxrss) is its own and the first
// decode of a process is a cold one:
//   - encode: load the input, encode_animation at --kg (every other option at its default),
//     write nothing; wall time of the encode alone and the process's peak RSS (input included).
//   - decode: --runs fresh processes each read the file and run decode_file --runs + 1 times:
//     the first decode of each process is "cold" (first-touch page faults, fresh allocations,
//     the decoder's pool started), the best of the others "warm"; the basis rebuild is the
//     wall time DecoderTimes::basis_s reports (open() starts it, the first reconstruct() ends
//     it), best over all decodes. scripts/cold_decode.py measures cold and warm the same way
//     through bench_decode.
//   - Draco: every frame a draco::Mesh (edgebreaker, --draco-bits position bits, speed
//     --draco-speed for encoder and decoder: 0 is its best compression and slowest), encoded one
//     by one and each buffer decoded; wall time of all frames, best of --runs.
// Then the scaling curve: encode time against N x F over the built-in sample at detail 1, 2
// and 3 (all 264 frames), and over the first --scaling-frames frames of the sample at
// --scaling-detail.
// Inputs: a name of the bench sequences (chicken, cow, dance, samba, horse, looked up in --data,
// default the build tree's test-data, as bench_codec does), or any input `mocast` takes
// (an OBJ folder, a file, sample:detail=N). Timings are wall clock on whatever else shares the
// machine: the load average is printed at the start and at the end. Exit code 0, 1 for a usage
// error, 2 when an input cannot be read or a measurement fails.
#include <draco/compression/decode.h>
#include <draco/compression/encode.h>
#include <draco/mesh/mesh.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "codec/decoder.h"
#include "codec/encoder.h"
#include "codec/input.h"
#include "common/io.h"
#include "common/sample.h"
#include "common/metrics.h"
#include "common/timer.h"

namespace {

using mocast::Animation;

long peak_rss_kib() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_maxrss;
}

std::string load_average() {
  std::ifstream in("/proc/loadavg");
  std::string a, b, c;
  in >> a >> b >> c;
  return a + " " + b + " " + c;
}

std::string resolve_input(const std::string& name, const std::string& data) {
  static const std::map<std::string, std::string> aliases = {
      {"chicken", "chickenCrossing"}, {"cow", "pcow"}, {"dance", "pdance"}, {"horse", "horse-gallop"}, {"samba", "samba"}};
  const auto it = aliases.find(name);
  return it == aliases.end() ? name : data + "/" + it->second;
}

// The input, cut to its first `frames` frames when that is non-zero and smaller.
mocast::StatusOr<Animation> load(const std::string& path, uint32_t frames) {
  MOCAST_ASSIGN_OR_RETURN(Animation anim, mocast::load_animation(path));
  if (frames > 0 && frames < anim.num_frames) {
    anim.num_frames = frames;
    anim.positions.resize(size_t(frames) * anim.num_vertices * 3);
  }
  return anim;
}

int fail(const std::string& what) {
  std::fprintf(stderr, "bench_speed: %s\n", what.c_str());
  return 2;
}

// --- child modes: each prints one line of "key=value" pairs on stdout ---

int child_encode(const std::string& input, uint32_t frames, double kg, int threads, const std::string& out) {
  auto anim = load(input, frames);
  if (!anim.ok()) return fail(input + ": " + anim.status().to_string());
  mocast::EncodeOptions options;
  options.target_kg = kg;
  options.threads = threads;
  mocast::EncodeReport report;
  const mocast::Stopwatch clock;
  auto file = mocast::encode_animation(*anim, options, &report);
  const double seconds = clock.seconds();
  if (!file.ok()) return fail("encode " + input + ": " + file.status().to_string());
  if (!out.empty()) {
    std::ofstream o(out, std::ios::binary);
    o.write(reinterpret_cast<const char*>(file->data()), std::streamsize(file->size()));
    if (!o) return fail("cannot write " + out);
  }
  std::printf("encode_s=%.6f bytes=%zu kg=%.6f rss_kib=%ld n=%u f=%u analysis_s=%.6f basis_s=%.6f search_s=%.6f rd_s=%.6f\n",
              seconds, file->size(), report.kg_error, peak_rss_kib(), anim->num_vertices, anim->num_frames,
              report.analysis_s, report.basis_s, report.search_s, report.rd_s);
  return 0;
}

int child_decode(const std::string& path, int repeat, int threads) {
  auto file = mocast::read_file_bytes(path);
  if (!file.ok()) return fail(path + ": " + file.status().to_string());
  double cold = 0, warm = 1e30, basis = 1e30;
  for (int r = 0; r <= repeat; ++r) {
    mocast::DecodeLimits limits;
    limits.options.threads = threads;
    mocast::DecodeSummary summary;
    const mocast::Stopwatch clock;
    auto decoded = mocast::decode_file(*file, limits, &summary);
    const double seconds = clock.seconds();
    if (!decoded.ok()) return fail("decode " + path + ": " + decoded.status().to_string());
    if (r == 0) {
      cold = seconds;
    } else {
      warm = std::min(warm, seconds);
    }
    basis = std::min(basis, summary.times.basis_s);
  }
  std::printf("cold_s=%.6f warm_s=%.6f basis_s=%.6f rss_kib=%ld\n", cold, warm, basis, peak_rss_kib());
  return 0;
}

int child_draco(const std::string& input, uint32_t frames, int bits, int speed, int repeat) {
  auto anim = load(input, frames);
  if (!anim.ok()) return fail(input + ": " + anim.status().to_string());
  draco::Mesh mesh;
  mesh.set_num_points(anim->num_vertices);
  for (size_t t = 0; t < anim->num_triangles(); ++t) {
    draco::Mesh::Face face;
    for (int k = 0; k < 3; ++k) face[k] = draco::PointIndex(anim->triangles[t * 3 + k]);
    mesh.AddFace(face);
  }
  draco::GeometryAttribute pos;
  pos.Init(draco::GeometryAttribute::POSITION, nullptr, 3, draco::DT_FLOAT32, false, 12, 0);
  const int att = mesh.AddAttribute(pos, true, anim->num_vertices);
  double encode_best = 1e30, decode_best = 1e30;
  size_t bytes = 0;
  for (int r = 0; r < repeat; ++r) {
    std::vector<draco::EncoderBuffer> buffers(anim->num_frames);
    const mocast::Stopwatch encode_clock;
    for (uint32_t f = 0; f < anim->num_frames; ++f) {
      for (uint32_t v = 0; v < anim->num_vertices; ++v) {
        mesh.attribute(att)->SetAttributeValue(draco::AttributeValueIndex(v), anim->vertex(f, v));
      }
      draco::Encoder enc;
      enc.SetSpeedOptions(speed, speed);
      enc.SetAttributeQuantization(draco::GeometryAttribute::POSITION, bits);
      enc.SetEncodingMethod(draco::MESH_EDGEBREAKER_ENCODING);
      const draco::Status st = enc.EncodeMeshToBuffer(mesh, &buffers[f]);
      if (!st.ok()) return fail("draco encode: " + st.error_msg_string());
    }
    encode_best = std::min(encode_best, encode_clock.seconds());
    bytes = 0;
    const mocast::Stopwatch decode_clock;
    for (uint32_t f = 0; f < anim->num_frames; ++f) {
      draco::DecoderBuffer in;
      in.Init(buffers[f].data(), buffers[f].size());
      draco::Decoder dec;
      auto decoded = dec.DecodeMeshFromBuffer(&in);
      if (!decoded.ok()) return fail("draco decode: " + decoded.status().error_msg_string());
      bytes += buffers[f].size();
    }
    decode_best = std::min(decode_best, decode_clock.seconds());
  }
  std::printf("encode_s=%.6f decode_s=%.6f bytes=%zu rss_kib=%ld\n", encode_best, decode_best, bytes, peak_rss_kib());
  return 0;
}

// --- parent ---

std::string quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

// Runs this program with `args`; the key=value pairs of its stdout, or an empty map on failure.
std::map<std::string, double> run_child(const std::string& args) {
  // The shell popen starts would be /proc/self/exe: name this program by its path.
  static const std::string self = [] {
    char path[4096];
    const ssize_t n = readlink("/proc/self/exe", path, sizeof path - 1);
    return std::string(path, n > 0 ? size_t(n) : 0);
  }();
  const std::string command = quote(self) + " " + args;
  FILE* pipe = popen(command.c_str(), "r");
  std::map<std::string, double> values;
  if (!pipe) return values;
  std::string text;
  char buffer[4096];
  while (size_t got = fread(buffer, 1, sizeof buffer, pipe)) text.append(buffer, got);
  if (pclose(pipe) != 0) return {};
  std::istringstream in(text);
  std::string pair;
  while (in >> pair) {
    const size_t eq = pair.find('=');
    if (eq != std::string::npos) values[pair.substr(0, eq)] = std::atof(pair.c_str() + eq + 1);
  }
  return values;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  std::string item;
  while (std::getline(in, item, ',')) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

struct Config {
  std::vector<std::string> inputs = {"cow", "sample:detail=3"};
  double kg = 0.5;
  int runs = 5;
  int threads = 0;
  int draco_bits = 9;
  int draco_speed = 0;
  bool scaling = true;
  std::vector<uint32_t> scaling_frames = {64, 128, 264};
  int scaling_detail = 3;
  std::string data = MOCAST_TEST_DATA_DIR;
  bool json = false;
};

// Encodes (input, frames) in a child process once per run of the program: the scaling curve
// reuses an input's row.
std::map<std::string, double> encode_once(const std::string& input, uint32_t frames, const std::string& args,
                                          const std::string& out) {
  static std::map<std::pair<std::string, uint32_t>, std::map<std::string, double>> done;
  const auto key = std::make_pair(input, frames);
  const auto it = done.find(key);
  if (it != done.end()) return it->second;
  auto values = run_child("--child-encode " + quote(input) + " --frames " + std::to_string(frames) + " " + args +
                          " --out " + quote(out));
  if (!values.empty()) done[key] = values;
  return values;
}

std::string common_args(const Config& cfg) {
  return "--kg " + std::to_string(cfg.kg) + " --threads " + std::to_string(cfg.threads);
}

}  // namespace

int main(int argc, char** argv) {
  Config cfg;
  std::string child, child_input, child_out;
  uint32_t child_frames = 0;
  auto usage = [] {
    std::fprintf(stderr,
                 "usage: bench_speed [--inputs cow,sample:detail=3] [--kg 0.5] [--runs 5] [--threads T]\n"
                 "                   [--draco-bits 9] [--draco-speed 0] [--no-scaling]\n"
                 "                   [--scaling-frames 64,128,264] [--scaling-detail 3] [--data DIR] [--json]\n");
    return 1;
  };
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    const bool has_value = i + 1 < argc;
    if (arg == "--help" || arg == "-h") {
      usage();
      return 0;
    } else if (arg == "--inputs" && has_value) {
      cfg.inputs = split(argv[++i]);
    } else if (arg == "--kg" && has_value) {
      cfg.kg = std::atof(argv[++i]);
    } else if (arg == "--runs" && has_value) {
      cfg.runs = std::atoi(argv[++i]);
    } else if (arg == "--threads" && has_value) {
      cfg.threads = std::atoi(argv[++i]);
    } else if (arg == "--draco-bits" && has_value) {
      cfg.draco_bits = std::atoi(argv[++i]);
    } else if (arg == "--draco-speed" && has_value) {
      cfg.draco_speed = std::atoi(argv[++i]);
    } else if (arg == "--no-scaling") {
      cfg.scaling = false;
    } else if (arg == "--scaling-frames" && has_value) {
      cfg.scaling_frames.clear();
      for (const std::string& f : split(argv[++i])) cfg.scaling_frames.push_back(uint32_t(std::atoi(f.c_str())));
    } else if (arg == "--scaling-detail" && has_value) {
      cfg.scaling_detail = std::atoi(argv[++i]);
    } else if (arg == "--data" && has_value) {
      cfg.data = argv[++i];
    } else if (arg == "--json") {
      cfg.json = true;
    } else if ((arg == "--child-encode" || arg == "--child-decode" || arg == "--child-draco") && has_value) {
      child = arg;
      child_input = argv[++i];
    } else if (arg == "--frames" && has_value) {
      child_frames = uint32_t(std::atoi(argv[++i]));
    } else if (arg == "--out" && has_value) {
      child_out = argv[++i];
    } else {
      return usage();
    }
  }
  if (cfg.inputs.empty() || !(cfg.kg > 0) || cfg.runs < 1 || cfg.draco_bits < 1 || cfg.draco_bits > 30 ||
      cfg.draco_speed < 0 || cfg.draco_speed > 10 || cfg.scaling_detail < 1) {
    return usage();
  }
  if (child == "--child-encode") return child_encode(child_input, child_frames, cfg.kg, cfg.threads, child_out);
  if (child == "--child-decode") return child_decode(child_input, cfg.runs, cfg.threads);
  if (child == "--child-draco") return child_draco(child_input, child_frames, cfg.draco_bits, cfg.draco_speed, cfg.runs);

  char tmpl[] = "/tmp/bench_speed-XXXXXX";
  if (!mkdtemp(tmpl)) return fail("cannot make a temporary folder");
  const std::string tmp = tmpl;
  std::fprintf(stderr, "load average at start: %s\n", load_average().c_str());
  bool ok = true;
  if (!cfg.json) {
    std::printf("mocast at KG %.3g %% beside Draco per frame (%d bits, speed %d); times of %d runs, wall clock\n\n",
                cfg.kg, cfg.draco_bits, cfg.draco_speed, cfg.runs);
    std::printf("| input | N x F | mocast bytes | KG %% | encode s | encode peak RSS MB | decode warm ms | decode cold ms best / median | basis rebuild ms | decode peak RSS MB | Draco bytes | Draco encode s | Draco decode ms |\n");
    std::printf("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  }
  int index = 0;
  for (const std::string& name : cfg.inputs) {
    const std::string input = resolve_input(name, cfg.data);
    const std::string file = tmp + "/" + std::to_string(index++) + ".mocast";
    std::fprintf(stderr, "%s: encode\n", name.c_str());
    auto enc = encode_once(input, 0, common_args(cfg), file);
    if (enc.empty()) {
      ok = false;
      std::fprintf(stderr, "bench_speed: %s: the encode failed\n", name.c_str());
      continue;
    }
    std::vector<double> colds;
    double warm = 1e30, basis = 1e30, decode_rss = 0;
    for (int r = 0; r < cfg.runs && ok; ++r) {
      std::fprintf(stderr, "%s: decode process %d of %d\n", name.c_str(), r + 1, cfg.runs);
      auto dec = run_child("--child-decode " + quote(file) + " --runs 3 --threads " + std::to_string(cfg.threads));
      if (dec.empty()) {
        ok = false;
        std::fprintf(stderr, "bench_speed: %s: the decode failed\n", name.c_str());
        break;
      }
      colds.push_back(dec["cold_s"]);
      warm = std::min(warm, dec["warm_s"]);
      basis = std::min(basis, dec["basis_s"]);
      decode_rss = std::max(decode_rss, dec["rss_kib"]);
    }
    std::fprintf(stderr, "%s: Draco\n", name.c_str());
    auto draco = run_child("--child-draco " + quote(input) + " --runs " + std::to_string(cfg.runs) + " --draco-bits " +
                           std::to_string(cfg.draco_bits) + " --draco-speed " + std::to_string(cfg.draco_speed));
    if (draco.empty()) {
      ok = false;
      std::fprintf(stderr, "bench_speed: %s: Draco failed\n", name.c_str());
    }
    if (colds.empty()) continue;
    const double cold_best = *std::min_element(colds.begin(), colds.end());
    if (cfg.json) {
      std::printf("{\"input\": \"%s\", \"vertices\": %.0f, \"frames\": %.0f, \"bytes\": %.0f, \"kg\": %.5f, "
                  "\"encode_s\": %.4f, \"encode_rss_mb\": %.1f, \"decode_warm_ms\": %.2f, \"decode_cold_best_ms\": %.2f, "
                  "\"decode_cold_median_ms\": %.2f, \"basis_ms\": %.2f, \"decode_rss_mb\": %.1f, \"draco_bytes\": %.0f, "
                  "\"draco_encode_s\": %.4f, \"draco_decode_ms\": %.2f}\n",
                  name.c_str(), enc["n"], enc["f"], enc["bytes"], enc["kg"], enc["encode_s"], enc["rss_kib"] / 1024,
                  warm * 1e3, cold_best * 1e3, median(colds) * 1e3, basis * 1e3, decode_rss / 1024, draco["bytes"],
                  draco["encode_s"], draco["decode_s"] * 1e3);
    } else {
      std::printf("| %s | %.0f x %.0f | %.0f | %.3f | %.2f | %.0f | %.1f | %.1f / %.1f | %.1f | %.0f | %.0f | %.2f | %.1f |\n",
                  name.c_str(), enc["n"], enc["f"], enc["bytes"], enc["kg"], enc["encode_s"], enc["rss_kib"] / 1024,
                  warm * 1e3, cold_best * 1e3, median(colds) * 1e3, basis * 1e3, decode_rss / 1024, draco["bytes"],
                  draco["encode_s"], draco["decode_s"] * 1e3);
    }
    std::fflush(stdout);
  }
  if (cfg.scaling) {
    // (input, frames): the sample at each detail, then the first frames of one detail.
    std::vector<std::pair<std::string, uint32_t>> points;
    for (int d = 1; d <= 3; ++d) points.emplace_back("sample:detail=" + std::to_string(d), 0);
    // All of the sample's frames is the detail's row above (encoded once).
    const mocast::SampleOptions sample;
    const uint32_t sample_frames = sample.walk_frames + sample.idle_frames + sample.walk_again_frames;
    for (uint32_t f : cfg.scaling_frames) {
      points.emplace_back("sample:detail=" + std::to_string(cfg.scaling_detail), f >= sample_frames ? 0 : f);
    }
    if (!cfg.json) {
      std::printf("\nEncode time against N x F (KG %.3g %%)\n\n| input | frames | N x F | encode s | us per vertex-frame | peak RSS MB |\n|---|---:|---:|---:|---:|---:|\n",
                  cfg.kg);
    }
    for (const auto& [input, frames] : points) {
      std::fprintf(stderr, "scaling: %s, %u frames\n", input.c_str(), frames);
      auto enc = encode_once(input, frames, common_args(cfg), tmp + "/scaling.mocast");
      if (enc.empty()) {
        ok = false;
        std::fprintf(stderr, "bench_speed: %s: the encode failed\n", input.c_str());
        continue;
      }
      const double nf = enc["n"] * enc["f"];
      if (cfg.json) {
        std::printf("{\"scaling\": \"%s\", \"vertices\": %.0f, \"frames\": %.0f, \"encode_s\": %.4f, \"rss_mb\": %.1f}\n",
                    input.c_str(), enc["n"], enc["f"], enc["encode_s"], enc["rss_kib"] / 1024);
      } else {
        std::printf("| %s | %.0f | %.0f x %.0f | %.2f | %.3f | %.0f |\n", input.c_str(), enc["f"], enc["n"], enc["f"],
                    enc["encode_s"], 1e6 * enc["encode_s"] / nf, enc["rss_kib"] / 1024);
      }
      std::fflush(stdout);
    }
  }
  std::fprintf(stderr, "load average at the end: %s\n", load_average().c_str());
  for (int i = 0; i < index; ++i) std::remove((tmp + "/" + std::to_string(i) + ".mocast").c_str());
  std::remove((tmp + "/scaling.mocast").c_str());
  rmdir(tmp.c_str());
  return ok ? 0 : 2;
}
