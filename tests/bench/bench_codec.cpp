// bench_codec: mocast side by side with two baselines on the real sequences (issue 4,
// "Measured side by side"; issue 7 targets). A program that prints figures, not a test.
//
//   bench_codec [--quick] [--json] [--threads T] [--data DIR] [--no-table3] [--draco-speed S]
//               [--zstd-raw-all] [paths...]
//
// Without paths it runs chickenCrossing, pcow, pdance, samba and horse-gallop under DIR
// (default: the build tree's test-data, unpacked by ctest's fixture or by hand with
// `tar -xJf ../shared/data/obj-sequences/<name>.tar.xz -C <build>/test-data`).
//
// For every sequence it measures, with all side information counted in the rate
// (bpvf = total bits / (N * F), ALGORITHM.md §8) and the KG error in its consensus form
// (percent, common/metrics.h):
//   1. mocast: encode_animation with target_kg in {2, 1, 0.5, 0.25} (quick: {1, 0.5}), every
//      other option at its default; the KG of an actual full decode; encode, full decode and
//      client basis-rebuild times; and the embedded rate-distortion curve of the 0.5 % encode
//      (the RDTB table the encoder recorded, beside the KG of a decode of each prefix).
//   2. "quantised positions + zstd" (what a glTF pipeline with KHR_mesh_quantization and a
//      general-purpose compressor does): every coordinate quantised uniformly to b bits over the
//      per-axis bounding box of the whole sequence, stored interleaved (x y z per vertex, frame
//      after frame) in 1 byte (b <= 8) or 2 bytes little-endian, either as is ("raw") or as the
//      zigzagged difference modulo 2^b to the same coordinate of the previous frame ("delta");
//      the whole sequence is one zstd frame at level 19; triangle indices (uint32 LE) are a
//      second zstd frame at level 19, sent once; plus a 38-byte header (N, F, T, b, mode, box).
//      Delta is measured at every depth and raw at 8, 12 and 16 (every depth with
//      --zstd-raw-all: zstd -19 over the whole sequence costs seconds per depth, and raw comes
//      out 1.2 to 3.5 times larger than delta on these sequences); the smaller is reported and
//      named.
//   3. "Draco per frame" (libdraco from Debian): each frame a draco::Mesh (positions and the
//      shared triangles), edgebreaker, position quantisation b bits (Draco quantises in the
//      frame's own bounding cube), speed options enc = dec = S (default 0: Draco's best
//      compression, the strictest baseline for us); the rate is the sum of the per-frame
//      buffers (connectivity re-sent per frame, as Draco per frame does).
//      Edgebreaker renumbers the points. To compare with the original we need the permutation.
//      The traversal depends on connectivity and coder options, not on positions, so a probe
//      encode of the same mesh with vertex v moved to (v, 0, 0) at 24 bits decodes to
//      point -> original vertex. The map is checked on every frame (each decoded position must
//      lie within half a quantisation step of the original vertex it is mapped to, else the run
//      fails), and the probe is never counted in the rate. Vertices Draco drops (unreferenced
//      ones) are filled with their original position (in Draco's favour) and counted.
//   4. The bpvf each method needs for KG = 0.5 %: bpvf interpolated linearly in log(KG) between
//      the two measured points around 0.5 % (log-linear, because each quantisation bit halves
//      the error at a roughly constant cost in bits), or extrapolated from the nearest two
//      (marked "e"). Baseline bit depths below 8 are added only when 8 bits is already below
//      0.5 %, to bracket it. Then the ratios mocast/Draco and mocast/zstd against the targets
//      of issue 4 (<= 1/2 of Draco, < zstd) and issue 7 (<= 1/10 of Draco, <= 1/4 of zstd).
//   5. The paper's Table 3 settings (analysis.segments = S, clusters automatic, target_bpvf =
//      the paper's rate r) beside the paper's printed KG values, also read as fractions
//      (x 100 = percent; ALGORITHM.md §8 says they most likely are); issue 7 asks for our KG
//      below a quarter of those at cow S = 6 / 0.56, chicken S = 4 / 0.61, dance S = 10 / 0.42.
//
// Progress goes to stderr, tables to stdout; --json prints one JSON object per row instead.
// Timings are wall clock on whatever else shares the machine; decode and basis times are the
// best of 3 runs.
#include <draco/compression/decode.h>
#include <draco/compression/encode.h>
#include <draco/core/draco_version.h>
#include <draco/mesh/mesh.h>
#include <zstd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdarg>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "codec/decoder.h"
#include "codec/encoder.h"
#include "common/animation.h"
#include "common/io.h"
#include "common/metrics.h"

namespace {

using mocast::Animation;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

struct Config {
  bool quick = false;
  bool json = false;
  bool table3 = true;
  int threads = 0;
  int draco_speed = 0;
  bool zstd_raw_all = false;  // raw mode at every depth, not only at 8, 12, 16
  std::string data_dir = MOCAST_TEST_DATA_DIR;
};

// Output: either aligned text or one JSON object per row (for scripts and README tables).
struct Out {
  bool json = false;
  void text(const char* fmt, ...) __attribute__((format(printf, 2, 3)));
  void row(const nlohmann::json& j) const {
    if (json) std::printf("%s\n", j.dump().c_str());
    std::fflush(stdout);
  }
};

void Out::text(const char* fmt, ...) {
  if (json) return;
  va_list args;
  va_start(args, fmt);
  std::vprintf(fmt, args);
  va_end(args);
  std::fflush(stdout);
}

void progress(const char* fmt, ...) __attribute__((format(printf, 1, 2)));
void progress(const char* fmt, ...) {
  va_list args;
  va_start(args, fmt);
  std::vfprintf(stderr, fmt, args);
  va_end(args);
  std::fputc('\n', stderr);
}

// One measured operating point of a method.
struct RatePoint {
  double bpvf = 0;
  double kg = 0;
};

// bpvf at KG = target, linear in log(KG) between the bracketing points (ALGORITHM.md §8
// measures); extrapolated from the two nearest points when nothing brackets the target.
// NaN with fewer than two usable points.
double bpvf_at_kg(std::vector<RatePoint> points, double target, bool* extrapolated) {
  std::erase_if(points, [](const RatePoint& p) { return !(p.kg > 0) || !(p.bpvf > 0); });
  std::sort(points.begin(), points.end(),
            [](const RatePoint& a, const RatePoint& b) { return a.bpvf < b.bpvf; });
  *extrapolated = false;
  if (points.size() < 2) return std::numeric_limits<double>::quiet_NaN();
  auto interp = [&](const RatePoint& a, const RatePoint& b) {
    const double la = std::log(a.kg), lb = std::log(b.kg);
    if (la == lb) return 0.5 * (a.bpvf + b.bpvf);
    const double t = (la - std::log(target)) / (la - lb);
    return a.bpvf + t * (b.bpvf - a.bpvf);
  };
  for (size_t i = 0; i + 1 < points.size(); ++i)
    if (points[i].kg >= target && points[i + 1].kg <= target) return interp(points[i], points[i + 1]);
  *extrapolated = true;
  // Target below every KG: the two highest rates; above every KG: the two lowest.
  if (target < points.back().kg) return interp(points[points.size() - 2], points.back());
  return interp(points[0], points[1]);
}

// ---------------------------------------------------------------------------------------------
// mocast

struct MocastRun {
  double target_kg = 0, target_bpvf = 0;
  int segments = 0;
  bool ok = false;
  std::string error;
  mocast::EncodeReport report;
  uint64_t bytes = 0;
  double bpvf = 0, kg = 0;  // kg of an actual full decode
  double encode_s = 0, decode_s = 0, basis_s = 0, parse_s = 0;
  std::vector<uint8_t> file;
};

MocastRun run_mocast(const Animation& anim, const Config& cfg, double target_kg, double target_bpvf,
                     int segments) {
  MocastRun run;
  run.target_kg = target_kg;
  run.target_bpvf = target_bpvf;
  run.segments = segments;
  mocast::EncodeOptions options;
  options.target_kg = target_kg;
  options.target_bpvf = target_bpvf;
  options.threads = cfg.threads;
  options.analysis.threads = cfg.threads;
  options.analysis.segments = segments;
  const auto t0 = Clock::now();
  auto encoded = mocast::encode_animation(anim, options, &run.report);
  run.encode_s = seconds_since(t0);
  if (!encoded.ok()) {
    run.error = encoded.status().to_string();
    return run;
  }
  run.file = std::move(*encoded);
  run.bytes = run.file.size();
  run.bpvf = mocast::bits_per_vertex_frame(run.bytes, anim.num_vertices, anim.num_frames);

  mocast::DecodeLimits limits;
  limits.options.threads = cfg.threads;
  run.decode_s = 1e30;
  for (int r = 0; r < 3; ++r) {
    const auto t1 = Clock::now();
    auto decoded = mocast::decode_file(run.file, limits);
    run.decode_s = std::min(run.decode_s, seconds_since(t1));
    if (!decoded.ok()) {
      run.error = "decode: " + decoded.status().to_string();
      return run;
    }
    if (r == 0) {
      if (decoded->num_vertices != anim.num_vertices || decoded->num_frames != anim.num_frames) {
        run.error = "decoded shape differs from the original";
        return run;
      }
      run.kg = mocast::kg_error(anim, *decoded);
    }
  }
  // Client basis rebuild: the wall time of rebuilding the GFT bases from connectivity and maps
  // (the paper's weak point), which open() starts and the first reconstruct() finishes; best
  // of 3.
  run.basis_s = run.parse_s = 1e30;
  for (int r = 0; r < 3; ++r) {
    mocast::ProgressiveDecoder decoder;
    mocast::DecoderOptions dopt;
    dopt.threads = cfg.threads;
    const mocast::Status st = decoder.open(run.file.data(), run.file.size(), dopt);
    if (!st.ok()) {
      run.error = "open: " + st.to_string();
      return run;
    }
    Animation coarse;
    decoder.reconstruct(coarse);  // the bases are finished (and timed) by the first reconstruct
    run.basis_s = std::min(run.basis_s, decoder.times().basis_s);
    run.parse_s = std::min(run.parse_s, decoder.times().parse_s);
  }
  run.ok = true;
  return run;
}

// The embedded R-D curve: the RDTB rows the encoder recorded, and the KG of a decode of the
// prefix ending at each chunk (a check that the table tells a receiver the truth).
void print_rd_curve(Out& out, const std::string& name, const Animation& anim, const MocastRun& run,
                    const Config& cfg) {
  mocast::ProgressiveDecoder decoder;
  mocast::DecoderOptions dopt;
  dopt.threads = cfg.threads;
  if (!decoder.open(run.file.data(), run.file.size(), dopt).ok()) return;
  const auto table = decoder.rd_table();
  out.text("  embedded R-D curve of the target_kg = %g encode (RDTB rows; 'decoded' = KG of a decode"
           " of that prefix):\n", run.target_kg);
  out.text("    %5s %10s %8s %7s %11s %11s\n", "chunk", "bytes", "bpvf", "coef%", "KG%(table)",
           "KG%(decoded)");
  for (size_t i = 0; i < table.size(); ++i) {
    mocast::DecodeLimits limits;
    limits.max_chunks = uint32_t(i + 1);
    limits.options.threads = cfg.threads;
    auto decoded = mocast::decode_file(run.file, limits);
    const double kg = decoded.ok() ? mocast::kg_error(anim, *decoded) : -1;
    const double bpvf = mocast::bits_per_vertex_frame(table[i].end_byte, anim.num_vertices, anim.num_frames);
    out.text("    %5zu %10llu %8.4f %6.1f%% %11.4f %11.4f\n", i, (unsigned long long)table[i].end_byte,
             bpvf, 100.0 * table[i].significant_fraction, double(table[i].kg_error), kg);
    out.row({{"table", "mocast_rd"}, {"sequence", name}, {"target_kg", run.target_kg}, {"chunk", i},
             {"bytes", table[i].end_byte}, {"bpvf", bpvf},
             {"significant_fraction", table[i].significant_fraction},
             {"kg_table", table[i].kg_error}, {"kg_decoded", kg}});
  }
}

// ---------------------------------------------------------------------------------------------
// Baseline 1: quantised positions + zstd

struct ZstdPoint {
  int bits = 0;
  uint64_t bytes_raw = 0, bytes_delta = 0;
  double bpvf_raw = 0, bpvf_delta = 0, kg = 0;
  bool raw_measured = false;
  double best_bpvf() const { return raw_measured ? std::min(bpvf_raw, bpvf_delta) : bpvf_delta; }
  const char* best_mode() const { return !raw_measured || bpvf_delta <= bpvf_raw ? "delta" : "raw"; }
};

uint64_t zstd_size(const std::vector<uint8_t>& data, int level) {
  std::vector<uint8_t> dst(ZSTD_compressBound(data.size()));
  const size_t n = ZSTD_compress(dst.data(), dst.size(), data.data(), data.size(), level);
  if (ZSTD_isError(n)) {
    progress("zstd: %s", ZSTD_getErrorName(n));
    std::exit(2);
  }
  return n;
}

constexpr int kZstdLevel = 19;
constexpr uint64_t kZstdHeaderBytes = 4 + 4 + 4 + 1 + 1 + 24;  // N, F, T, b, mode, box (6 floats)

uint64_t zstd_connectivity_bytes(const Animation& anim) {
  std::vector<uint8_t> tri(anim.triangles.size() * 4);
  for (size_t i = 0; i < anim.triangles.size(); ++i)
    for (int k = 0; k < 4; ++k) tri[i * 4 + k] = uint8_t(anim.triangles[i] >> (8 * k));
  return zstd_size(tri, kZstdLevel);
}

ZstdPoint run_zstd(const Animation& anim, int bits, uint64_t connectivity_bytes, bool measure_raw) {
  ZstdPoint p;
  p.bits = bits;
  const uint32_t N = anim.num_vertices, F = anim.num_frames;
  const size_t count = size_t(N) * F * 3;
  double lo[3], ext[3];
  for (int a = 0; a < 3; ++a) {
    lo[a] = 1e300;
    double hi = -1e300;
    for (size_t i = a; i < count; i += 3) {
      lo[a] = std::min(lo[a], double(anim.positions[i]));
      hi = std::max(hi, double(anim.positions[i]));
    }
    ext[a] = hi > lo[a] ? hi - lo[a] : 1.0;
  }
  const uint32_t levels = (1u << bits) - 1;
  const uint32_t mask = (1u << bits) - 1;
  std::vector<uint32_t> q(count);
  std::vector<float> dequant(count);
  for (size_t i = 0; i < count; ++i) {
    const int a = int(i % 3);
    const double t = (double(anim.positions[i]) - lo[a]) / ext[a];
    q[i] = uint32_t(std::clamp(std::lround(t * levels), 0L, long(levels)));
    dequant[i] = float(lo[a] + double(q[i]) * ext[a] / levels);
  }
  p.kg = mocast::kg_error(anim.positions.data(), dequant.data(), N, F);
  const int width = bits <= 8 ? 1 : 2;
  std::vector<uint8_t> buf(count * width);
  auto put = [&](size_t i, uint32_t v) {
    buf[i * width] = uint8_t(v);
    if (width == 2) buf[i * width + 1] = uint8_t(v >> 8);
  };
  if (measure_raw) {
    for (size_t i = 0; i < count; ++i) put(i, q[i]);
    p.bytes_raw = zstd_size(buf, kZstdLevel) + connectivity_bytes + kZstdHeaderBytes;
    p.bpvf_raw = mocast::bits_per_vertex_frame(p.bytes_raw, N, F);
    p.raw_measured = true;
  } else {
    for (size_t i = 0; i < size_t(N) * 3; ++i) put(i, q[i]);  // frame 0 is stored as is in delta mode
  }
  // Delta to the previous frame modulo 2^b, as a signed value in [-2^(b-1), 2^(b-1)) zigzagged
  // into b bits: lossless, same width, and small motions become small numbers.
  const size_t frame = size_t(N) * 3;
  for (size_t i = frame; i < count; ++i) {
    uint32_t d = (q[i] - q[i - frame]) & mask;
    const int32_t s = d >= (1u << (bits - 1)) ? int32_t(d) - int32_t(1u << bits) : int32_t(d);
    put(i, s >= 0 ? uint32_t(s) << 1 : (uint32_t(-s) << 1) - 1);
  }
  p.bytes_delta = zstd_size(buf, kZstdLevel) + connectivity_bytes + kZstdHeaderBytes;
  p.bpvf_delta = mocast::bits_per_vertex_frame(p.bytes_delta, N, F);
  return p;
}

// ---------------------------------------------------------------------------------------------
// Baseline 2: Draco per frame

struct DracoPoint {
  int bits = 0;
  bool ok = false;
  std::string error;
  uint64_t bytes = 0;
  double bpvf = 0, kg = 0;
  double encode_s = 0, decode_s = 0;
  uint32_t dropped = 0;      // original vertices absent from Draco's output (per frame, max)
};

// A draco::Mesh with the animation's triangles and one position per vertex: identity
// point-to-value mapping, no deduplication, so exactly the input vertices.
struct DracoMeshBuilder {
  draco::Mesh mesh;
  int position_att = -1;

  explicit DracoMeshBuilder(const Animation& anim) {
    mesh.set_num_points(anim.num_vertices);
    for (size_t t = 0; t < anim.num_triangles(); ++t) {
      draco::Mesh::Face face;
      for (int k = 0; k < 3; ++k) face[k] = draco::PointIndex(anim.triangles[t * 3 + k]);
      mesh.AddFace(face);
    }
    draco::GeometryAttribute pos;
    pos.Init(draco::GeometryAttribute::POSITION, nullptr, 3, draco::DT_FLOAT32, false, 12, 0);
    position_att = mesh.AddAttribute(pos, true, anim.num_vertices);
  }
  void set_frame(const Animation& anim, uint32_t f) {
    for (uint32_t v = 0; v < anim.num_vertices; ++v)
      mesh.attribute(position_att)->SetAttributeValue(draco::AttributeValueIndex(v), anim.vertex(f, v));
  }
  // Vertex v at (v, 0, 0): a probe whose decoded x coordinate names the original vertex.
  void set_probe(const Animation& anim) {
    for (uint32_t v = 0; v < anim.num_vertices; ++v) {
      const float xyz[3] = {float(v), 0.0f, 0.0f};
      mesh.attribute(position_att)->SetAttributeValue(draco::AttributeValueIndex(v), xyz);
    }
  }
};

void configure_draco(draco::Encoder& enc, int bits, int speed) {
  enc.SetSpeedOptions(speed, speed);
  enc.SetAttributeQuantization(draco::GeometryAttribute::POSITION, bits);
  enc.SetEncodingMethod(draco::MESH_EDGEBREAKER_ENCODING);
}

constexpr int kProbeBits = 24;

// Decoded point -> original vertex. Edgebreaker numbers points in its traversal order, which
// depends on connectivity and the coder options but not on the positions; so the same mesh with
// each vertex moved to (index, 0, 0) and quantised finely enough (24 bits: a step far below 1
// for any N < 2^20) decodes to the permutation. (A second GENERIC attribute carrying the ids
// was tried first: it changes the traversal, so its map does not fit the position-only stream.)
// run_draco checks the map against every frame's positions.
bool draco_point_map(const Animation& anim, int speed, std::vector<uint32_t>& map, std::string* error) {
  DracoMeshBuilder builder(anim);
  builder.set_probe(anim);
  draco::Encoder enc;
  configure_draco(enc, kProbeBits, speed);
  draco::EncoderBuffer buffer;
  const draco::Status st = enc.EncodeMeshToBuffer(builder.mesh, &buffer);
  if (!st.ok()) {
    *error = "draco encode (probe): " + st.error_msg_string();
    return false;
  }
  draco::DecoderBuffer in;
  in.Init(buffer.data(), buffer.size());
  draco::Decoder dec;
  auto decoded_or = dec.DecodeMeshFromBuffer(&in);
  if (!decoded_or.ok()) {
    *error = "draco decode (probe): " + decoded_or.status().error_msg_string();
    return false;
  }
  const std::unique_ptr<draco::Mesh> decoded = std::move(decoded_or).value();
  const draco::PointAttribute* pos = decoded->GetNamedAttribute(draco::GeometryAttribute::POSITION);
  map.resize(decoded->num_points());
  for (uint32_t p = 0; p < map.size(); ++p) {
    float xyz[3];
    pos->ConvertValue<float, 3>(pos->mapped_index(draco::PointIndex(p)), xyz);
    const long id = std::lround(xyz[0]);
    if (id < 0 || id >= long(anim.num_vertices) || std::abs(xyz[0] - float(id)) > 0.25f) {
      *error = "draco probe decoded to a non-index position";
      return false;
    }
    map[p] = uint32_t(id);
  }
  return true;
}

DracoPoint run_draco(const Animation& anim, int bits, int speed) {
  DracoPoint p;
  p.bits = bits;
  const uint32_t N = anim.num_vertices, F = anim.num_frames;
  std::vector<uint32_t> map;
  if (!draco_point_map(anim, speed, map, &p.error)) return p;
  DracoMeshBuilder builder(anim);
  std::vector<float> decoded_positions(anim.positions.size());
  std::vector<uint8_t> covered(N);
  draco::Encoder enc;
  configure_draco(enc, bits, speed);
  for (uint32_t f = 0; f < F; ++f) {
    builder.set_frame(anim, f);
    draco::EncoderBuffer buffer;
    auto t0 = Clock::now();
    const draco::Status st = enc.EncodeMeshToBuffer(builder.mesh, &buffer);
    p.encode_s += seconds_since(t0);
    if (!st.ok()) {
      p.error = "draco encode: " + st.error_msg_string();
      return p;
    }
    p.bytes += buffer.size();
    t0 = Clock::now();
    draco::DecoderBuffer in;
    in.Init(buffer.data(), buffer.size());
    draco::Decoder dec;
    auto decoded_or = dec.DecodeMeshFromBuffer(&in);
    p.decode_s += seconds_since(t0);
    if (!decoded_or.ok()) {
      p.error = "draco decode: " + decoded_or.status().error_msg_string();
      return p;
    }
    const std::unique_ptr<draco::Mesh> decoded = std::move(decoded_or).value();
    const draco::PointAttribute* pos = decoded->GetNamedAttribute(draco::GeometryAttribute::POSITION);
    // Draco quantises in the frame's bounding cube: step = largest extent / (2^b - 1), so every
    // decoded coordinate is within half a step of its original (plus float rounding).
    double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
    for (uint32_t v = 0; v < N; ++v)
      for (int a = 0; a < 3; ++a) {
        lo[a] = std::min(lo[a], double(anim.vertex(f, v)[a]));
        hi[a] = std::max(hi[a], double(anim.vertex(f, v)[a]));
      }
    const double range = std::max({hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]});
    const double tolerance = 0.5 * range / double((1u << bits) - 1) * 1.01 + 1e-6 * range + 1e-12;
    auto place = [&](const std::vector<uint32_t>& m) {
      if (m.size() != decoded->num_points()) return false;
      std::fill(covered.begin(), covered.end(), 0);
      for (uint32_t pt = 0; pt < m.size(); ++pt) {
        float xyz[3];
        pos->ConvertValue<float, 3>(pos->mapped_index(draco::PointIndex(pt)), xyz);
        const float* orig = anim.vertex(f, m[pt]);
        for (int a = 0; a < 3; ++a)
          if (std::abs(double(xyz[a]) - double(orig[a])) > tolerance) return false;
        std::copy(xyz, xyz + 3, decoded_positions.data() + (size_t(f) * N + m[pt]) * 3);
        covered[m[pt]] = 1;
      }
      return true;
    };
    if (!place(map)) {
      p.error = "draco output does not match the input within its quantisation step (frame " +
                std::to_string(f) + "): the point map is wrong";
      return p;
    }
    uint32_t dropped = 0;
    for (uint32_t v = 0; v < N; ++v)
      if (!covered[v]) {
        ++dropped;
        std::copy(anim.vertex(f, v), anim.vertex(f, v) + 3, decoded_positions.data() + (size_t(f) * N + v) * 3);
      }
    p.dropped = std::max(p.dropped, dropped);
  }
  p.bpvf = mocast::bits_per_vertex_frame(p.bytes, N, F);
  p.kg = mocast::kg_error(anim.positions.data(), decoded_positions.data(), N, F);
  p.ok = true;
  return p;
}

// ---------------------------------------------------------------------------------------------

struct SequenceResult {
  std::string name;
  uint32_t N = 0, F = 0;
  std::vector<RatePoint> mocast, zstd, draco;
  double mocast_at = NAN, zstd_at = NAN, draco_at = NAN;
  bool mocast_ext = false, zstd_ext = false, draco_ext = false;
  const MocastRun* timing = nullptr;  // the target_kg = 0.5 encode
  double encode_s = NAN, decode_s = NAN, basis_s = NAN;
};

// Paper Table 3 (Yang et al. 2018): sequence, S, rate r (bpvf), KG as printed.
struct PaperRow {
  const char* sequence;
  int segments;
  double rate;
  double kg_printed;
  bool issue7;  // the row issue 7 sets a target on
};
constexpr PaperRow kPaperTable3[] = {
    {"pcow", 3, 0.48, 0.0957, false},           {"pcow", 6, 0.56, 0.0783, true},
    {"pcow", 9, 0.65, 0.0752, false},           {"pdance", 4, 0.33, 0.0782, false},
    {"pdance", 10, 0.42, 0.0574, true},         {"pdance", 12, 0.44, 0.0752, false},
    {"chickenCrossing", 2, 0.53, 0.0621, false}, {"chickenCrossing", 4, 0.61, 0.0489, true},
    {"chickenCrossing", 6, 0.69, 0.0494, false},
};

int usage() {
  std::fprintf(stderr,
               "usage: bench_codec [--quick] [--json] [--threads T] [--data DIR] [--no-table3]\n"
               "                   [--draco-speed S] [--zstd-raw-all] [paths...]\n");
  return 1;
}

std::string fmt_num(double v, const char* f = "%.3f") {
  if (!std::isfinite(v)) return "n/a";
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

}  // namespace

int main(int argc, char** argv) {
  Config cfg;
  std::vector<std::string> paths;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&]() -> const char* { return i + 1 < argc ? argv[++i] : nullptr; };
    const char* v = nullptr;
    if (arg == "--quick")
      cfg.quick = true;
    else if (arg == "--json")
      cfg.json = true;
    else if (arg == "--zstd-raw-all")
      cfg.zstd_raw_all = true;
    else if (arg == "--no-table3")
      cfg.table3 = false;
    else if (arg == "--threads" && (v = value()))
      cfg.threads = std::atoi(v);
    else if (arg == "--draco-speed" && (v = value()))
      cfg.draco_speed = std::clamp(std::atoi(v), 0, 10);
    else if (arg == "--data" && (v = value()))
      cfg.data_dir = v;
    else if (!arg.empty() && arg[0] == '-')
      return usage();
    else
      paths.push_back(arg);
  }
  if (paths.empty())
    for (const char* name : {"chickenCrossing", "pcow", "pdance", "samba", "horse-gallop"})
      paths.push_back(cfg.data_dir + "/" + name);

  const std::vector<double> mocast_targets =
      cfg.quick ? std::vector<double>{1, 0.5} : std::vector<double>{2, 1, 0.5, 0.25};
  const std::vector<int> zstd_bits =
      cfg.quick ? std::vector<int>{8, 10, 12} : std::vector<int>{8, 9, 10, 11, 12, 13, 14, 15, 16};
  const std::vector<int> draco_bits =
      cfg.quick ? std::vector<int>{8, 10, 12} : std::vector<int>{8, 9, 10, 11, 12, 13, 14};
  constexpr double kTargetKg = 0.5;

  Out out{cfg.json};
  const auto bench_t0 = Clock::now();
  out.text("bench_codec: mocast vs quantised positions + zstd vs Draco per frame\n");
  out.text("parameters: mocast target_kg {");
  for (double t : mocast_targets) out.text(" %g", t);
  const mocast::EncodeOptions defaults;
  out.text(" }, otherwise EncodeOptions defaults: clusters %d segments %d (0 = automatic), alpha %g,\n"
           "  max_segment_size %u, base %g, chunk %g of the coefficients, vertex order stored;\n"
           "  encode and decode threads %d (0 = all cores)\n",
           defaults.analysis.clusters, defaults.analysis.segments, defaults.analysis.alpha,
           defaults.analysis.max_segment_size, defaults.base_fraction, defaults.chunk_fraction, cfg.threads);
  out.text("  zstd: level %d, b in {", kZstdLevel);
  for (int b : zstd_bits) out.text(" %d", b);
  out.text(" } over the sequence's per-axis box, previous-frame delta at every depth, raw at %s\n"
           "        (the better is reported), triangles zstd'd once, %llu-byte header;\n",
           cfg.zstd_raw_all ? "every depth" : "depths 8, 12, 16 (--zstd-raw-all: every depth)",
           (unsigned long long)kZstdHeaderBytes);
  out.text("  draco %s per frame: edgebreaker, speed enc=dec=%d, position bits {", draco::kDracoVersion,
           cfg.draco_speed);
  for (int b : draco_bits) out.text(" %d", b);
  out.text(" } (lower added only to bracket KG %.2f %%); point order mapped back by a probe encode;\n",
           kTargetKg);
  out.text("  KG: consensus form, percent; bpvf: all bytes * 8 / (N * F); bpvf at KG %.2f %% is\n"
           "  interpolated linearly in log(KG) ('ext' = extrapolated).\n\n", kTargetKg);
  out.row({{"table", "parameters"}, {"mocast_target_kg", mocast_targets}, {"threads", cfg.threads},
           {"mocast_alpha", defaults.analysis.alpha}, {"mocast_max_segment_size", defaults.analysis.max_segment_size},
           {"mocast_base_fraction", defaults.base_fraction}, {"mocast_chunk_fraction", defaults.chunk_fraction},
           {"zstd_level", kZstdLevel}, {"zstd_bits", zstd_bits}, {"zstd_raw_all", cfg.zstd_raw_all}, {"zstd_header_bytes", kZstdHeaderBytes},
           {"draco_speed", cfg.draco_speed}, {"draco_bits", draco_bits}, {"target_kg", kTargetKg}});

  std::vector<SequenceResult> results;
  std::vector<std::unique_ptr<MocastRun>> keep;  // timing rows referenced by results
  std::vector<std::pair<std::string, Animation>> loaded;
  int failures = 0;
  for (const std::string& path : paths) {
    const std::string name = std::filesystem::path(path).filename().string();
    progress("[%6.1f s] %s: reading %s", seconds_since(bench_t0), name.c_str(), path.c_str());
    auto read = mocast::read_animation(path);
    if (!read.ok()) {
      out.text("%s: skipped: %s\n\n", name.c_str(), read.status().to_string().c_str());
      out.row({{"table", "skipped"}, {"sequence", name}, {"error", read.status().to_string()}});
      ++failures;
      continue;
    }
    const Animation& anim = *read;
    SequenceResult res;
    res.name = name;
    res.N = anim.num_vertices;
    res.F = anim.num_frames;
    const mocast::ValidationReport vr = mocast::validate(anim);
    out.text("== %s: %u vertices, %u frames, %zu triangles (%zu unreferenced vertices)\n", name.c_str(),
             anim.num_vertices, anim.num_frames, anim.num_triangles(), vr.unreferenced_vertices);
    out.row({{"table", "sequence"}, {"sequence", name}, {"vertices", anim.num_vertices},
             {"frames", anim.num_frames}, {"triangles", anim.num_triangles()},
             {"unreferenced_vertices", vr.unreferenced_vertices}});

    // --- mocast
    out.text("  mocast:\n    %9s %10s %8s %8s | %8s %9s %9s %8s | %3s %4s %3s\n", "target_kg", "bytes",
             "bpvf", "KG%", "enc_s", "dec_ms", "basis_ms", "parse_ms", "K", "segs", "chk");
    MocastRun* at_target = nullptr;
    for (double target : mocast_targets) {
      progress("[%6.1f s] %s: mocast encode target_kg %g", seconds_since(bench_t0), name.c_str(), target);
      auto run = std::make_unique<MocastRun>(run_mocast(anim, cfg, target, 0, 0));
      if (!run->ok) {
        out.text("    %9g failed: %s\n", target, run->error.c_str());
        out.row({{"table", "mocast"}, {"sequence", name}, {"target_kg", target}, {"error", run->error}});
        ++failures;
        continue;
      }
      res.mocast.push_back({run->bpvf, run->kg});
      out.text("    %9g %10llu %8.4f %8.4f | %8.2f %9.1f %9.1f %8.1f | %3u %4u %3u\n", target,
               (unsigned long long)run->bytes, run->bpvf, run->kg, run->encode_s, run->decode_s * 1e3,
               run->basis_s * 1e3, run->parse_s * 1e3, run->report.clusters, run->report.segments,
               run->report.chunks);
      out.row({{"table", "mocast"}, {"sequence", name}, {"target_kg", target}, {"bytes", run->bytes},
               {"bpvf", run->bpvf}, {"kg", run->kg}, {"kg_encoder", run->report.kg_error},
               {"encode_s", run->encode_s}, {"decode_s", run->decode_s}, {"basis_s", run->basis_s},
               {"parse_s", run->parse_s}, {"clusters", run->report.clusters},
               {"segments", run->report.segments}, {"chunks", run->report.chunks},
               {"step", run->report.step}, {"base_bytes", run->report.base_bytes},
               {"connectivity_bytes", run->report.connectivity_bytes},
               {"connectivity_bits_per_triangle", run->report.connectivity_bits_per_triangle}});
      if (target == kTargetKg) at_target = run.get();
      keep.push_back(std::move(run));
    }
    if (!at_target && !keep.empty() && !res.mocast.empty()) at_target = keep.back().get();
    if (at_target) {
      res.encode_s = at_target->encode_s;
      res.decode_s = at_target->decode_s;
      res.basis_s = at_target->basis_s;
      print_rd_curve(out, name, anim, *at_target, cfg);
      at_target->file.clear();
      at_target->file.shrink_to_fit();
    }

    // --- quantised positions + zstd
    progress("[%6.1f s] %s: quantised positions + zstd", seconds_since(bench_t0), name.c_str());
    const uint64_t conn_bytes = zstd_connectivity_bytes(anim);
    out.text("  quantised positions + zstd -%d (connectivity %llu bytes):\n    %4s %10s %10s %8s %8s %6s %8s\n",
             kZstdLevel, (unsigned long long)conn_bytes, "bits", "raw_B", "delta_B", "raw_bpvf",
             "dlt_bpvf", "best", "KG%");
    // The listed depths, then coarser ones while even the coarsest is below KG 0.5 % (so that
    // the interpolation brackets it); never below 4 bits.
    auto with_coarser = [&](const std::vector<int>& listed, auto&& run_one) {
      int coarsest = listed.front();
      double coarsest_kg = 0;
      for (int b : listed) {
        const double kg = run_one(b);
        if (b == coarsest) coarsest_kg = kg;
      }
      while (coarsest_kg >= 0 && coarsest_kg < kTargetKg && coarsest > 4) {
        out.text("    (%d bits added: %d bits is already below KG %.2f %%)\n", coarsest - 1, coarsest, kTargetKg);
        coarsest_kg = run_one(--coarsest);
      }
    };
    with_coarser(zstd_bits, [&](int bits) {
      const bool raw = cfg.zstd_raw_all || bits % 4 == 0;
      const ZstdPoint z = run_zstd(anim, bits, conn_bytes, raw);
      res.zstd.push_back({z.best_bpvf(), z.kg});
      out.text("    %4d %10s %10llu %8s %8.4f %6s %8.4f\n", z.bits,
               raw ? std::to_string(z.bytes_raw).c_str() : "-", (unsigned long long)z.bytes_delta,
               raw ? fmt_num(z.bpvf_raw, "%.4f").c_str() : "-", z.bpvf_delta, z.best_mode(), z.kg);
      nlohmann::json row = {{"table", "zstd"}, {"sequence", name}, {"bits", z.bits},
                            {"bytes_delta", z.bytes_delta}, {"bpvf_delta", z.bpvf_delta},
                            {"best", z.best_mode()}, {"best_bpvf", z.best_bpvf()}, {"kg", z.kg},
                            {"connectivity_bytes", conn_bytes}};
      if (raw) {
        row["bytes_raw"] = z.bytes_raw;
        row["bpvf_raw"] = z.bpvf_raw;
      }
      out.row(row);
      return z.kg;
    });

    // --- Draco per frame
    out.text("  Draco per frame (edgebreaker, speed %d/%d):\n    %4s %10s %8s %8s %8s %8s %7s\n",
             cfg.draco_speed, cfg.draco_speed, "bits", "bytes", "bpvf", "KG%", "enc_s", "dec_s", "dropped");
    with_coarser(draco_bits, [&](int bits) {
      progress("[%6.1f s] %s: draco %d bits", seconds_since(bench_t0), name.c_str(), bits);
      const DracoPoint d = run_draco(anim, bits, cfg.draco_speed);
      if (!d.ok) {
        out.text("    %4d failed: %s\n", d.bits, d.error.c_str());
        out.row({{"table", "draco"}, {"sequence", name}, {"bits", d.bits}, {"error", d.error}});
        ++failures;
        return -1.0;
      }
      res.draco.push_back({d.bpvf, d.kg});
      out.text("    %4d %10llu %8.4f %8.4f %8.2f %8.2f %7u\n", d.bits, (unsigned long long)d.bytes, d.bpvf,
               d.kg, d.encode_s, d.decode_s, d.dropped);
      out.row({{"table", "draco"}, {"sequence", name}, {"bits", d.bits}, {"speed", cfg.draco_speed},
               {"bytes", d.bytes}, {"bpvf", d.bpvf}, {"kg", d.kg}, {"encode_s", d.encode_s},
               {"decode_s", d.decode_s}, {"dropped_vertices", d.dropped}});
      return d.kg;
    });
    res.mocast_at = bpvf_at_kg(res.mocast, kTargetKg, &res.mocast_ext);
    res.zstd_at = bpvf_at_kg(res.zstd, kTargetKg, &res.zstd_ext);
    res.draco_at = bpvf_at_kg(res.draco, kTargetKg, &res.draco_ext);
    out.text("\n");
    results.push_back(res);
    if (cfg.table3) loaded.emplace_back(name, std::move(*read));
  }

  // --- Summary at KG 0.5 %
  out.text("== bpvf needed for KG = %.2f %% and the targets (issue 4: mocast <= 1/2 Draco and < zstd;\n"
           "   issue 7: <= 1/10 Draco and <= 1/4 zstd). 'x' = ratio / allowed ratio (<= 1 passes).\n",
           kTargetKg);
  out.text("%-16s %9s %9s %9s | %8s %8s | %-15s %-15s | %-15s %-15s\n", "sequence", "mocast", "zstd", "draco",
           "m/draco", "m/zstd", "i4 draco<=.5", "i4 zstd<1", "i7 draco<=.1", "i7 zstd<=.25");
  auto verdict = [](double ratio, double allowed, bool strict) {
    if (!std::isfinite(ratio)) return std::string("n/a");
    const bool pass = strict ? ratio < allowed : ratio <= allowed;
    char buf[48];
    std::snprintf(buf, sizeof buf, "%s x%.2f", pass ? "PASS" : "FAIL", ratio / allowed);
    return std::string(buf);
  };
  for (const SequenceResult& r : results) {
    const double rd = r.mocast_at / r.draco_at, rz = r.mocast_at / r.zstd_at;
    auto cell = [](double v, bool ext) { return fmt_num(v, "%.3f") + (ext ? "e" : " "); };
    out.text("%-16s %9s %9s %9s | %8s %8s | %-15s %-15s | %-15s %-15s\n", r.name.c_str(),
             cell(r.mocast_at, r.mocast_ext).c_str(), cell(r.zstd_at, r.zstd_ext).c_str(),
             cell(r.draco_at, r.draco_ext).c_str(), fmt_num(rd).c_str(), fmt_num(rz).c_str(),
             verdict(rd, 0.5, false).c_str(), verdict(rz, 1.0, true).c_str(), verdict(rd, 0.1, false).c_str(),
             verdict(rz, 0.25, false).c_str());
    out.row({{"table", "summary"}, {"sequence", r.name}, {"target_kg", kTargetKg},
             {"mocast_bpvf", r.mocast_at}, {"zstd_bpvf", r.zstd_at}, {"draco_bpvf", r.draco_at},
             {"mocast_extrapolated", r.mocast_ext}, {"zstd_extrapolated", r.zstd_ext},
             {"draco_extrapolated", r.draco_ext}, {"mocast_over_draco", rd}, {"mocast_over_zstd", rz},
             {"issue4_draco", verdict(rd, 0.5, false)}, {"issue4_zstd", verdict(rz, 1.0, true)},
             {"issue7_draco", verdict(rd, 0.1, false)}, {"issue7_zstd", verdict(rz, 0.25, false)}});
  }
  out.text("('e' after a bpvf: extrapolated, the measured points do not bracket KG %.2f %%)\n\n", kTargetKg);

  // --- Times at the KG 0.5 % encode
  out.text("== times of the target_kg = %.2f encode (targets: cow encode < 2 s, full decode < 100 ms;\n"
           "   issue 7: basis rebuild < 50 ms)\n", kTargetKg);
  out.text("%-16s %9s %10s %10s   %s\n", "sequence", "encode_s", "decode_ms", "basis_ms", "cow targets");
  for (const SequenceResult& r : results) {
    std::string verdicts;
    if (r.name == "pcow") {
      verdicts = std::string("encode ") + (r.encode_s < 2 ? "PASS" : "FAIL") + ", decode " +
                 (r.decode_s < 0.1 ? "PASS" : "FAIL") + ", basis " + (r.basis_s < 0.05 ? "PASS" : "FAIL");
    }
    out.text("%-16s %9s %10s %10s   %s\n", r.name.c_str(), fmt_num(r.encode_s, "%.2f").c_str(),
             fmt_num(r.decode_s * 1e3, "%.1f").c_str(), fmt_num(r.basis_s * 1e3, "%.1f").c_str(),
             verdicts.c_str());
    out.row({{"table", "times"}, {"sequence", r.name}, {"target_kg", kTargetKg}, {"encode_s", r.encode_s},
             {"decode_s", r.decode_s}, {"basis_s", r.basis_s}, {"verdicts", verdicts}});
  }
  out.text("\n");

  // --- Paper Table 3
  if (cfg.table3) {
    out.text("== paper Table 3 settings (analysis.segments = S, clusters automatic, target_bpvf = r)\n"
             "   paper KG as printed, and read as a fraction (x100 = %%); issue 7: ours < 1/4 of that\n");
    out.text("%-16s %3s %6s %8s %8s | %8s %9s | %8s %s\n", "sequence", "S", "r", "bpvf", "KG%", "paper",
             "paper%", "enc_s", "issue 7");
    for (const PaperRow& row : kPaperTable3) {
      const Animation* anim = nullptr;
      for (const auto& [n, a] : loaded)
        if (n == row.sequence) anim = &a;
      if (!anim) continue;
      if (cfg.quick && !row.issue7) continue;
      progress("[%6.1f s] %s: Table 3 S = %d, r = %g", seconds_since(bench_t0), row.sequence, row.segments,
               row.rate);
      const MocastRun run = run_mocast(*anim, cfg, 0, row.rate, row.segments);
      if (!run.ok) {
        out.text("%-16s %3d %6.2f failed: %s\n", row.sequence, row.segments, row.rate, run.error.c_str());
        out.row({{"table", "table3"}, {"sequence", row.sequence}, {"segments", row.segments},
                 {"rate", row.rate}, {"error", run.error}});
        ++failures;
        continue;
      }
      std::string verdict7;
      if (row.issue7) {
        const double allowed = row.kg_printed * 100 / 4;
        char buf[64];
        std::snprintf(buf, sizeof buf, "%s (< %.3f %%, x%.2f)", run.kg < allowed ? "PASS" : "FAIL", allowed,
                      run.kg / allowed);
        verdict7 = buf;
      }
      out.text("%-16s %3d %6.2f %8.4f %8.4f | %8.4f %8.2f%% | %8.2f %s\n", row.sequence, row.segments, row.rate,
               run.bpvf, run.kg, row.kg_printed, row.kg_printed * 100, run.encode_s, verdict7.c_str());
      out.row({{"table", "table3"}, {"sequence", row.sequence}, {"segments", row.segments},
               {"rate", row.rate}, {"bpvf", run.bpvf}, {"kg", run.kg}, {"paper_kg_printed", row.kg_printed},
               {"paper_kg_as_percent", row.kg_printed * 100}, {"encode_s", run.encode_s},
               {"coded_segments", run.report.segments}, {"clusters", run.report.clusters},
               {"issue7", verdict7}});
    }
    out.text("\n");
  }
  out.text("total %.1f s\n", seconds_since(bench_t0));
  progress("[%6.1f s] done", seconds_since(bench_t0));
  return failures == 0 ? 0 : 2;
}
