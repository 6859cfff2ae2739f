// bench_codec: mocast side by side with its anchors on the real sequences, in one run (issue 11:
// "the anchors inside bench_codec, side by side in one run, each at its strongest"). A program
// that prints figures, not a test.
//
//   bench_codec [--only mocast,pca,zstd,draco,gltf] [--kg 2,1,0.5,0.25]
//               [--sequences chicken,cow,dance,samba,horse] [--pca-layouts L1,L2,...]
//               [--quick] [--json] [--threads T] [--data DIR] [--no-table3] [--draco-speed S]
//               [--zstd-raw-all] [paths...]
//
// --only picks the methods (default all), --kg the target KG errors (default 2, 1, 0.5, 0.25;
// --quick: 1, 0.5 and coarser sweeps), --sequences filters the inputs by name (chicken, cow,
// dance, horse are aliases of chickenCrossing, pcow, pdance, horse-gallop), --pca-layouts the
// PCA layouts searched (default all eight, e.g. vertex-mean-gft alone for a quick look). Without
// paths it runs chickenCrossing, pcow, pdance, samba and horse-gallop under DIR (default: the
// build tree's test-data, unpacked by ctest's fixture or by hand with
// `tar -xJf ../shared/data/obj-sequences/<name>.tar.xz -C <build>/test-data`). Exit code 0, 1 for
// a usage error, 2 when a sequence could not be read or a method failed.
//
// For every sequence it measures, with all side information counted in the rate
// (bpvf = total bits / (N * F), ALGORITHM.md §8) and the KG error in its consensus form
// (percent, common/metrics.h), always of an actual decode:
//   1. mocast: encode_animation with target_kg at each target, every other option at its
//      default; the KG of an actual full decode; encode, full decode and client basis-rebuild
//      times; the embedded rate-distortion curve of the 0.5 % encode (the RDTB table the encoder
//      recorded, beside the KG of a decode of each prefix).
//   2. trajectory PCA (Karni-Gotsman / Coddyac): tests/bench/anchor_pca.h, coded at each target.
//   3. "quantised positions + zstd" (what a pipeline with KHR_mesh_quantization and a
//      general-purpose compressor does): every coordinate quantised uniformly to b bits over the
//      per-axis bounding box of the whole sequence, stored interleaved (x y z per vertex, frame
//      after frame) in 1 byte (b <= 8) or 2 bytes little-endian, either as is ("raw") or as the
//      zigzagged difference modulo 2^b to the same coordinate of the previous frame ("delta"),
//      and each of those with 16-bit values byte-transposed ("raw-T", "delta-T": all high bytes,
//      then all low bytes); the whole sequence is one zstd frame at level 19; triangle indices
//      (uint32 LE) are a second zstd frame at level 19, sent once; plus a 38-byte header (N, F,
//      T, b, mode, box). The delta modes are measured at every depth, the raw ones at 8 and 12
//      (every depth with --zstd-raw-all: zstd -19 over the whole sequence costs seconds per
//      depth, and raw comes out 1.2 to 3.5 times larger than delta on these sequences); the
//      smallest is reported and named.
//   4. "Draco per frame" (libdraco from Debian): each frame a draco::Mesh (positions and the
//      shared triangles), edgebreaker, position quantisation b bits (Draco quantises in the
//      frame's own bounding cube), speed options enc = dec = S (default 0: Draco's best
//      compression, the strictest baseline for us); the rate is the sum of the per-frame
//      buffers (connectivity re-sent per frame, as Draco per frame does). "Draco once": the same
//      buffers minus (F - 1) connectivity-only encodes (draco_connectivity_bytes), i.e. the
//      connectivity and Draco's header counted once.
//      Edgebreaker renumbers the points. To compare with the original we need the permutation.
//      The traversal depends on connectivity and coder options, not on positions, so a probe
//      encode of the same mesh with vertex v moved to (v, 0, 0) at 24 bits decodes to
//      point -> original vertex. The map is checked on every frame (each decoded position must
//      lie within half a quantisation step of the original vertex it is mapped to, else the run
//      fails), and the probe is never counted in the rate. Vertices Draco drops (unreferenced
//      ones) are filled with their original position (in Draco's favour) and counted.
//   5. glTF morph targets as gltfpack ships them, meshopt codecs, zstd -19 over the GLB:
//      tests/bench/anchor_gltf.h.
//   6. The bpvf each method needs at each target: mocast and PCA as coded (KG <= target); the
//      bit-depth sweeps interpolated linearly in log(KG) between the two measured points around
//      the target (log-linear, because each quantisation bit halves the error at a roughly
//      constant cost in bits), or extrapolated from the nearest two (marked "e"); depths are
//      added to a sweep until it brackets every target. The winning setting of every method at
//      every target is printed. Then issue 11's targets at KG 0.5 %: mocast <= 0.6 x PCA and
//      <= 1/10 of Draco once, and at every target mocast below every anchor.
//   7. The paper's Table 3 settings (analysis.segments = S, clusters automatic, target_bpvf =
//      the paper's rate r) beside the paper's printed KG values, also read as fractions
//      (x 100 = percent; ALGORITHM.md §8 says they most likely are); issues 7 and 11 ask for our
//      KG below a quarter of those at cow S = 6 / 0.56, chicken S = 4 / 0.61, dance S = 10 / 0.42.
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
#include <array>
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
#include "tests/bench/anchor_gltf.h"
#include "tests/bench/anchor_pca.h"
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
  std::vector<std::string> only;       // methods to run (--only); empty = all
  std::vector<double> targets;         // target KG values (--kg); empty = the default set
  std::vector<std::string> sequences;  // sequence filter (--sequences); empty = all
  std::vector<std::string> pca_layouts;  // --pca-layouts; empty = all
  bool want(const std::string& method) const {
    return only.empty() || std::find(only.begin(), only.end(), method) != only.end();
  }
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
  std::string setting;  // what produced it, e.g. "12 delta-T"
};

// bpvf at KG = target, linear in log(KG) between the bracketing points (ALGORITHM.md §8
// measures); extrapolated from the two nearest points when nothing brackets the target.
// NaN with fewer than two usable points.
// `setting` gets the settings of the two points used ("a / b").
double bpvf_at_kg(std::vector<RatePoint> points, double target, bool* extrapolated,
                  std::string* setting = nullptr) {
  std::erase_if(points, [](const RatePoint& p) { return !(p.kg > 0) || !(p.bpvf > 0); });
  std::sort(points.begin(), points.end(),
            [](const RatePoint& a, const RatePoint& b) { return a.bpvf < b.bpvf; });
  *extrapolated = false;
  if (points.size() < 2) return std::numeric_limits<double>::quiet_NaN();
  auto interp = [&](const RatePoint& a, const RatePoint& b) {
    if (setting) *setting = a.setting + " / " + b.setting;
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

// KG of a dedicated encode of `bytes`, interpolated linearly in log bytes / log KG between the
// two nearest of the dedicated encodes (bytes, KG); negative outside their range.
double dedicated_kg_at(const std::vector<std::pair<double, double>>& dedicated, double bytes) {
  std::vector<std::pair<double, double>> points = dedicated;
  std::sort(points.begin(), points.end());
  for (size_t i = 0; i + 1 < points.size(); ++i) {
    const auto [b0, k0] = points[i];
    const auto [b1, k1] = points[i + 1];
    if (bytes < b0 || bytes > b1 || b1 <= b0 || k0 <= 0 || k1 <= 0) continue;
    const double t = std::log(bytes / b0) / std::log(b1 / b0);
    return std::exp(std::log(k0) + t * std::log(k1 / k0));
  }
  return -1;
}

// The embedded R-D curve: the RDTB rows the encoder recorded, and the KG of a decode of the
// prefix ending at each chunk (a check that the table tells a receiver the truth), beside the KG
// of a dedicated encode of the prefix's size (issue 11: within 10 %).
void print_rd_curve(Out& out, const std::string& name, const Animation& anim, const MocastRun& run,
                    const std::vector<std::pair<double, double>>& dedicated, const Config& cfg) {
  mocast::ProgressiveDecoder decoder;
  mocast::DecoderOptions dopt;
  dopt.threads = cfg.threads;
  if (!decoder.open(run.file.data(), run.file.size(), dopt).ok()) return;
  const auto table = decoder.rd_table();
  out.text("  embedded R-D curve of the target_kg = %g encode (RDTB rows; 'decoded' = KG of a decode"
           " of that prefix):\n", run.target_kg);
  out.text("    %5s %10s %8s %7s %11s %11s %13s %9s\n", "chunk", "bytes", "bpvf", "coef%", "KG%(table)",
           "KG%(decoded)", "KG%(dedicated)", "prefix/ded");
  double worst = 0;
  for (size_t i = 0; i < table.size(); ++i) {
    mocast::DecodeLimits limits;
    limits.max_chunks = uint32_t(i + 1);
    limits.options.threads = cfg.threads;
    auto decoded = mocast::decode_file(run.file, limits);
    const double kg = decoded.ok() ? mocast::kg_error(anim, *decoded) : -1;
    const double bpvf = mocast::bits_per_vertex_frame(table[i].end_byte, anim.num_vertices, anim.num_frames);
    const double ded = dedicated_kg_at(dedicated, double(table[i].end_byte));
    if (ded > 0 && kg > 0) {
      worst = std::max(worst, kg / ded);
      out.text("    %5zu %10llu %8.4f %6.1f%% %11.4f %11.4f %13.4f %9.3f\n", i, (unsigned long long)table[i].end_byte,
               bpvf, 100.0 * table[i].significant_fraction, double(table[i].kg_error), kg, ded, kg / ded);
    } else {
      out.text("    %5zu %10llu %8.4f %6.1f%% %11.4f %11.4f %13s %9s\n", i, (unsigned long long)table[i].end_byte,
               bpvf, 100.0 * table[i].significant_fraction, double(table[i].kg_error), kg, "-", "-");
    }
    out.row({{"table", "mocast_rd"}, {"sequence", name}, {"target_kg", run.target_kg}, {"chunk", i},
             {"bytes", table[i].end_byte}, {"bpvf", bpvf},
             {"significant_fraction", table[i].significant_fraction},
             {"kg_table", table[i].kg_error}, {"kg_decoded", kg}, {"kg_dedicated", ded}});
  }
  out.text("    worst prefix / dedicated KG inside the dedicated encodes' range: %.3f (issue 11: <= 1.10)\n", worst);
}

// ---------------------------------------------------------------------------------------------
// Anchor: quantised positions + zstd

// The byte layouts of the quantised sequence. "-T" (byte-transposed; 16-bit values only, at 8
// bits and below the values are single bytes and the layouts coincide): the high bytes of all
// values as one plane, then the low bytes, so that zstd sees runs of alike bytes.
enum ZstdMode { kRaw, kDelta, kRawT, kDeltaT, kZstdModes };
constexpr const char* kZstdModeNames[kZstdModes] = {"raw", "delta", "raw-T", "delta-T"};

struct ZstdPoint {
  int bits = 0;
  double kg = 0;
  uint64_t bytes[kZstdModes] = {};
  bool measured[kZstdModes] = {};
  double bpvf[kZstdModes] = {};
  int best() const {
    int b = -1;
    for (int m = 0; m < kZstdModes; ++m)
      if (measured[m] && (b < 0 || bytes[m] < bytes[b])) b = m;
    return b;
  }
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
  // Delta to the previous frame modulo 2^b, as a signed value in [-2^(b-1), 2^(b-1)) zigzagged
  // into b bits: lossless, same width, and small motions become small numbers. Frame 0 as is.
  std::vector<uint32_t> delta(q);
  const size_t frame = size_t(N) * 3;
  for (size_t i = frame; i < count; ++i) {
    uint32_t d = (q[i] - q[i - frame]) & mask;
    const int32_t s = d >= (1u << (bits - 1)) ? int32_t(d) - int32_t(1u << bits) : int32_t(d);
    delta[i] = s >= 0 ? uint32_t(s) << 1 : (uint32_t(-s) << 1) - 1;
  }
  const int width = bits <= 8 ? 1 : 2;
  std::vector<uint8_t> buf(count * width);
  for (int m = 0; m < kZstdModes; ++m) {
    const bool transposed = m == kRawT || m == kDeltaT;
    const bool raw = m == kRaw || m == kRawT;
    if ((raw && !measure_raw) || (transposed && width == 1)) continue;
    const std::vector<uint32_t>& v = raw ? q : delta;
    for (size_t i = 0; i < count; ++i) {
      if (width == 1) {
        buf[i] = uint8_t(v[i]);
      } else if (transposed) {
        buf[i] = uint8_t(v[i] >> 8);
        buf[count + i] = uint8_t(v[i]);
      } else {
        buf[2 * i] = uint8_t(v[i]);
        buf[2 * i + 1] = uint8_t(v[i] >> 8);
      }
    }
    p.bytes[m] = zstd_size(buf, kZstdLevel) + connectivity_bytes + kZstdHeaderBytes;
    p.bpvf[m] = mocast::bits_per_vertex_frame(p.bytes[m], N, F);
    p.measured[m] = true;
  }
  return p;
}

// ---------------------------------------------------------------------------------------------
// Anchor: Draco per frame, and Draco with the connectivity counted once

struct DracoPoint {
  int bits = 0;
  bool ok = false;
  std::string error;
  uint64_t bytes = 0;        // sum of the per-frame buffers
  uint64_t connectivity = 0;  // the connectivity-only encode (see draco_connectivity_bytes)
  uint64_t bytes_once = 0;    // bytes - (F - 1) * connectivity
  double bpvf = 0, bpvf_once = 0, kg = 0;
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
  // Every vertex at the origin: the connectivity-only encode.
  void set_constant(const Animation& anim) {
    const float zero[3] = {0.0f, 0.0f, 0.0f};
    for (uint32_t v = 0; v < anim.num_vertices; ++v)
      mesh.attribute(position_att)->SetAttributeValue(draco::AttributeValueIndex(v), zero);
  }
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

// Encodes `mesh` with the bench's options and decodes it again; false with `error` naming `what`.
bool draco_round_trip(const draco::Mesh& mesh, int bits, int speed, const char* what, size_t* bytes,
                      std::unique_ptr<draco::Mesh>& decoded, std::string* error) {
  draco::Encoder enc;
  configure_draco(enc, bits, speed);
  draco::EncoderBuffer buffer;
  const draco::Status st = enc.EncodeMeshToBuffer(mesh, &buffer);
  if (!st.ok()) {
    *error = std::string("draco encode (") + what + "): " + st.error_msg_string();
    return false;
  }
  if (bytes) *bytes = buffer.size();
  draco::DecoderBuffer in;
  in.Init(buffer.data(), buffer.size());
  draco::Decoder dec;
  auto decoded_or = dec.DecodeMeshFromBuffer(&in);
  if (!decoded_or.ok()) {
    *error = std::string("draco decode (") + what + "): " + decoded_or.status().error_msg_string();
    return false;
  }
  decoded = std::move(decoded_or).value();
  return true;
}

// Decoded point -> original vertex. Edgebreaker numbers points in its traversal order, which
// depends on connectivity and the coder options but not on the positions; so the same mesh with
// each vertex moved to (index, 0, 0) and quantised finely enough (24 bits: a step far below 1
// for any N < 2^20) decodes to the permutation. (A second GENERIC attribute carrying the ids
// was tried first: it changes the traversal, so its map does not fit the position-only stream.)
// run_draco checks the map against every frame's positions.
bool draco_point_map(const Animation& anim, int speed, std::vector<uint32_t>& map, std::string* error) {
  DracoMeshBuilder builder(anim);
  builder.set_probe(anim);
  std::unique_ptr<draco::Mesh> decoded;
  if (!draco_round_trip(builder.mesh, kProbeBits, speed, "probe", nullptr, decoded, error)) return false;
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

// Draco's share of a frame that does not change from frame to frame: the same mesh and options
// with every position at the origin. Draco refuses a mesh without positions ("all triangles are
// degenerate"), and a constant attribute costs it only its header and all-zero residuals (a few
// dozen bytes: the encode is the same size at every bit depth), so this is the connectivity, the
// container header and a minimal attribute. Subtracting it from all frames but one slightly
// favours Draco (each frame keeps a real attribute header in a stream that sent connectivity once).
mocast::StatusOr<uint64_t> draco_connectivity_bytes(const Animation& anim, int bits, int speed) {
  DracoMeshBuilder builder(anim);
  builder.set_constant(anim);
  std::unique_ptr<draco::Mesh> decoded;
  std::string error;
  size_t bytes = 0;
  if (!draco_round_trip(builder.mesh, bits, speed, "connectivity", &bytes, decoded, &error))
    return mocast::make_error(mocast::ErrorCode::kInvalid, error);
  // It must decode to the full mesh, else it is not the same connectivity.
  if (decoded->num_faces() != anim.num_triangles())
    return mocast::make_error(mocast::ErrorCode::kInvalid, "draco connectivity-only encode lost triangles");
  return uint64_t(bytes);
}

DracoPoint run_draco(const Animation& anim, int bits, int speed) {
  DracoPoint p;
  p.bits = bits;
  const uint32_t N = anim.num_vertices, F = anim.num_frames;
  std::vector<uint32_t> map;
  if (!draco_point_map(anim, speed, map, &p.error)) return p;
  auto connectivity = draco_connectivity_bytes(anim, bits, speed);
  if (!connectivity.ok()) {
    p.error = connectivity.status().to_string();
    return p;
  }
  p.connectivity = *connectivity;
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
  p.bytes_once = p.bytes - uint64_t(F - 1) * p.connectivity;
  p.bpvf_once = mocast::bits_per_vertex_frame(p.bytes_once, N, F);
  p.kg = mocast::kg_error(anim.positions.data(), decoded_positions.data(), N, F);
  p.ok = true;
  return p;
}

// ---------------------------------------------------------------------------------------------

// The methods and their order in the summary tables. "draco" is Draco per frame (connectivity in
// every frame, as a Draco per-frame stream really carries it), "draco-once" the same streams
// with the connectivity counted once (draco_connectivity_bytes). "mocast-nv" is the same mocast
// stream without its VORD section (and index entry): the decoded vertices then come in the
// connectivity coder's order, as the PCA anchor's and Draco's do, which pay for no permutation.
constexpr const char* kMethods[] = {"mocast", "pca", "zstd", "draco", "gltf"};
constexpr const char* kColumns[] = {"mocast", "mocast-nv", "pca", "zstd", "draco", "draco-once", "gltf"};
constexpr size_t kFirstAnchorColumn = 2;

size_t column(const char* c) {
  const auto* it = std::find_if(std::begin(kColumns), std::end(kColumns), [&](const char* k) { return std::string(c) == k; });
  return size_t(it - std::begin(kColumns));
}
constexpr size_t kColumnCount = std::size(kColumns);

// bpvf of one method at one target KG and the setting that gave it.
struct Cell {
  double bpvf = NAN;
  double kg = NAN;            // measured (mocast, pca) or NaN (interpolated)
  bool extrapolated = false;
  std::string setting;
};

struct SequenceResult {
  std::string name;
  uint32_t N = 0, F = 0;
  std::vector<std::array<Cell, kColumnCount>> at;  // per target, per column
  double encode_s = NAN, decode_s = NAN, basis_s = NAN;  // the mocast encode at KG 0.5 %
};

// The PCA anchor's table: the best point of every layout at every target, then the envelope.
void print_pca(Out& out, const std::string& name, const mocast::bench::PcaResult& r) {
  out.text("  trajectory PCA (%u GFT segments; connectivity %llu B, segment map %llu B; %.1f s):\n"
           "    %-19s %6s %4s %10s %6s %5s %5s %9s %7s %9s %9s %8s %8s %8s %5s\n",
           r.segments, (unsigned long long)r.connectivity_bytes, (unsigned long long)r.map_bytes, r.seconds,
           "layout", "KG", "k", "step", "r", "bbits", "cbits", "bytes", "header", "mean+bas", "coef", "bpvf",
           "KG%", "KG%est", "tries");
  auto line = [&](const mocast::bench::PcaPoint& p, const char* table) {
    if (!p.ok) {
      out.text("    %-19s %6g failed: %s\n", p.layout.name().c_str(), p.target_kg, p.error.c_str());
      out.row({{"table", table}, {"sequence", name}, {"layout", p.layout.name()}, {"target_kg", p.target_kg},
               {"error", p.error}});
      return;
    }
    out.text("    %-19s %6g %4u %10.4g %6.3f %5d %5d %9llu %7llu %9llu %9llu %8.4f %8.4f %8.4f %5u\n",
             p.layout.name().c_str(), p.target_kg, p.k, p.step, p.basis_ratio, p.basis_bits, p.coefficient_bits,
             (unsigned long long)p.bytes, (unsigned long long)p.header_bytes,
             (unsigned long long)p.mean_basis_bytes, (unsigned long long)p.coefficient_bytes, p.bpvf, p.kg,
             p.kg_estimate, p.tries);
    out.row({{"table", table}, {"sequence", name}, {"layout", p.layout.name()}, {"target_kg", p.target_kg},
             {"k", p.k}, {"step", p.step}, {"basis_ratio", p.basis_ratio}, {"basis_bits", p.basis_bits},
             {"coefficient_bits", p.coefficient_bits}, {"bytes", p.bytes}, {"header_bytes", p.header_bytes},
             {"mean_basis_bytes", p.mean_basis_bytes}, {"coefficient_bytes", p.coefficient_bytes},
             {"map_bytes", p.map_bytes}, {"connectivity_bytes", p.connectivity_bytes}, {"bpvf", p.bpvf},
             {"kg", p.kg}, {"kg_estimate", p.kg_estimate}, {"tries", p.tries}});
  };
  for (const auto& p : r.points) line(p, "pca_layout");
  out.text("    lower envelope (the smallest layout per target):\n");
  for (const auto& p : r.best) line(p, "pca");
}

// Paper Table 3 (Yang et al. 2018): sequence, S, rate r (bpvf), KG as printed.
struct PaperRow {
  const char* sequence;
  int segments;
  double rate;
  double kg_printed;
  bool target;  // the row issues 7 and 11 set a target on
};
constexpr PaperRow kPaperTable3[] = {
    {"pcow", 3, 0.48, 0.0957, false},           {"pcow", 6, 0.56, 0.0783, true},
    {"pcow", 9, 0.65, 0.0752, false},           {"pdance", 4, 0.33, 0.0782, false},
    {"pdance", 10, 0.42, 0.0574, true},         {"pdance", 12, 0.44, 0.0752, false},
    {"chickenCrossing", 2, 0.53, 0.0621, false}, {"chickenCrossing", 4, 0.61, 0.0489, true},
    {"chickenCrossing", 6, 0.69, 0.0494, false},
};

constexpr std::pair<const char*, const char*> kSequenceAliases[] = {
    {"chicken", "chickenCrossing"}, {"cow", "pcow"}, {"dance", "pdance"}, {"horse", "horse-gallop"}};

int usage() {
  std::fprintf(stderr,
               "usage: bench_codec [--only mocast,pca,zstd,draco,gltf] [--kg 2,1,0.5,0.25]\n"
               "                   [--sequences chicken,cow,dance,samba,horse] [--pca-layouts L1,L2]\n"
               "                   [--quick] [--json] [--threads T] [--data DIR] [--no-table3]\n"
               "                   [--draco-speed S] [--zstd-raw-all] [paths...]\n");
  return 1;
}

std::vector<std::string> split_list(const std::string& list) {
  std::vector<std::string> out;
  size_t start = 0;
  while (start <= list.size()) {
    const size_t comma = std::min(list.find(',', start), list.size());
    if (comma > start) out.push_back(list.substr(start, comma - start));
    start = comma + 1;
  }
  return out;
}

std::string v_join(const std::vector<std::string>& items) {
  std::string out;
  for (const std::string& i : items) out += (out.empty() ? "" : ",") + i;
  return out;
}

std::string fmt_num(double v, const char* f = "%.3f") {
  if (!std::isfinite(v)) return "n/a";
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

// A bit-depth sweep of a baseline: the listed depths, then coarser ones while even the coarsest is
// below the largest target KG and finer ones while the finest is above the smallest, so that the
// interpolation brackets every target (within [lowest, highest]). run_one returns the smallest and
// the largest KG of the depth's layouts (negative when it failed).
template <class Run>
void sweep_bits(Out& out, std::vector<int> bits, int lowest, int highest, double kg_hi, double kg_lo, Run&& run_one) {
  std::sort(bits.begin(), bits.end());
  std::pair<double, double> coarsest{-1, -1}, finest{-1, -1};
  for (int b : bits) {
    const std::pair<double, double> kg = run_one(b);
    if (b == bits.front()) coarsest = kg;
    if (b == bits.back()) finest = kg;
  }
  for (int b = bits.front(); coarsest.first >= 0 && coarsest.first < kg_hi && b > lowest;) {
    out.text("    (%d bits added: %d bits is already below KG %g %%)\n", b - 1, b, kg_hi);
    coarsest = run_one(--b);
  }
  for (int b = bits.back(); finest.second > kg_lo && b < highest;) {
    out.text("    (%d bits added: %d bits is still above KG %g %%)\n", b + 1, b, kg_lo);
    finest = run_one(++b);
  }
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
    else if (arg == "--only" && (v = value()))
      cfg.only = split_list(v);
    else if (arg == "--sequences" && (v = value()))
      cfg.sequences = split_list(v);
    else if (arg == "--pca-layouts" && (v = value()))
      cfg.pca_layouts = split_list(v);
    else if (arg == "--kg" && (v = value())) {
      for (const std::string& t : split_list(v)) {
        char* end = nullptr;
        const double kg = std::strtod(t.c_str(), &end);
        if (end == t.c_str() || *end || !(kg > 0) || !(kg < 100)) {
          std::fprintf(stderr, "bench_codec: --kg: '%s' is not a KG error in (0, 100)\n", t.c_str());
          return 1;
        }
        cfg.targets.push_back(kg);
      }
    } else if (!arg.empty() && arg[0] == '-')
      return usage();
    else
      paths.push_back(arg);
  }
  for (const std::string& m : cfg.only)
    if (std::find_if(std::begin(kMethods), std::end(kMethods), [&](const char* k) { return m == k; }) ==
        std::end(kMethods)) {
      std::fprintf(stderr, "bench_codec: --only: unknown method '%s' (mocast, pca, zstd, draco, gltf)\n", m.c_str());
      return 1;
    }
  std::vector<mocast::bench::PcaLayout> pca_layouts;
  for (const std::string& l : cfg.pca_layouts) {
    bool found = false;
    for (bool pc : {false, true})
      for (bool mean : {true, false})
        for (bool gft : {true, false}) {
          const mocast::bench::PcaLayout layout{pc, mean, gft};
          if (layout.name() == l) {
            pca_layouts.push_back(layout);
            found = true;
          }
        }
    if (!found) {
      std::fprintf(stderr,
                   "bench_codec: --pca-layouts: unknown layout '%s' ({vertex,coord}-{mean,nomean}-{gft,plain})\n",
                   l.c_str());
      return 1;
    }
  }
  if (paths.empty())
    for (const char* name : {"chickenCrossing", "pcow", "pdance", "samba", "horse-gallop"})
      paths.push_back(cfg.data_dir + "/" + name);
  if (!cfg.sequences.empty()) {
    std::vector<std::string> kept;
    for (const std::string& want : cfg.sequences) {
      std::string name = want;
      for (const auto& [alias, full] : kSequenceAliases)
        if (want == alias) name = full;
      size_t found = 0;
      for (const std::string& p : paths)
        if (std::filesystem::path(p).filename().string() == name) {
          kept.push_back(p);
          ++found;
        }
      if (!found) {
        std::fprintf(stderr, "bench_codec: --sequences: no sequence '%s' among the inputs\n", want.c_str());
        return 1;
      }
    }
    paths = kept;
  }

  std::vector<double> targets =
      !cfg.targets.empty() ? cfg.targets
      : cfg.quick          ? std::vector<double>{1, 0.5}
                           : std::vector<double>{2, 1, 0.5, 0.25};
  std::sort(targets.begin(), targets.end(), std::greater<double>());
  targets.erase(std::unique(targets.begin(), targets.end()), targets.end());
  const double kg_hi = targets.front(), kg_lo = targets.back();
  // The sweeps start here and grow one bit at a time until they bracket every target (KG 2 % to
  // 0.25 % needs 5 to 12 bits on the five sequences), so no depth is coded that the
  // interpolation does not use.
  const std::vector<int> zstd_bits = cfg.quick ? std::vector<int>{8, 10} : std::vector<int>{8, 9, 10};
  const std::vector<int> draco_bits = zstd_bits;
  const std::vector<int> gltf_bits = zstd_bits;
  constexpr double kRatioKg = 0.5;  // issue 11's ratio targets are set at KG 0.5 %

  Out out{cfg.json};
  const auto bench_t0 = Clock::now();
  out.text("bench_codec: mocast beside its anchors (trajectory PCA, quantised positions + zstd, Draco,\n"
           "glTF morph targets through meshoptimizer + zstd), all bytes a decoder needs counted\n");
  out.text("parameters: target KG {");
  for (double t : targets) out.text(" %g", t);
  const mocast::EncodeOptions defaults;
  out.text(" } %%; methods:");
  for (const char* m : kMethods)
    if (cfg.want(m)) out.text(" %s", m);
  out.text("\n  mocast: target_kg, otherwise EncodeOptions defaults: clusters %d segments %d (0 = automatic),\n"
           "  alpha %g, max_segment_size %u, base %g, chunk %g of the coefficients, vertex order stored;\n"
           "  encode and decode threads %d (0 = all cores)\n",
           defaults.analysis.clusters, defaults.analysis.segments, defaults.analysis.alpha,
           defaults.analysis.max_segment_size, defaults.base_fraction, defaults.chunk_fraction, cfg.threads);
  out.text("  pca: tests/bench/anchor_pca.h (every layout's best point, then the envelope), layouts %s\n",
           cfg.pca_layouts.empty() ? "all eight" : v_join(cfg.pca_layouts).c_str());
  out.text("  zstd: level %d, b in {", kZstdLevel);
  for (int b : zstd_bits) out.text(" %d", b);
  out.text(" } over the sequence's per-axis box; previous-frame delta and delta-T (16-bit values\n"
           "        byte-transposed: high-byte plane then low-byte plane) at every depth, raw and raw-T\n"
           "        at %s; the smallest is reported and named;\n"
           "        triangles zstd'd once, %llu-byte header\n",
           cfg.zstd_raw_all ? "every depth" : "depths 8 and 12 (--zstd-raw-all: every depth)",
           (unsigned long long)kZstdHeaderBytes);
  out.text("  draco %s per frame: edgebreaker, speed enc=dec=%d, position bits {", draco::kDracoVersion,
           cfg.draco_speed);
  for (int b : draco_bits) out.text(" %d", b);
  out.text(" }; point order mapped back by a probe\n"
           "        encode; 'once' = per-frame bytes - (F - 1) x a connectivity-only encode (the same mesh\n"
           "        with every position at the origin)\n");
  out.text("  gltf: tests/bench/anchor_gltf.h (gltfpack layout, meshopt codecs, zstd -19 over the GLB), bits {");
  for (int b : gltf_bits) out.text(" %d", b);
  out.text(" }\n  (baseline depths are extended to bracket every target); KG: consensus form, percent;\n"
           "  bpvf: all bytes * 8 / (N * F); mocast and pca are coded at each target (KG <= target);\n"
           "  the sweeps are interpolated linearly in log(KG) ('e' = extrapolated).\n\n");
  out.row({{"table", "parameters"}, {"target_kg", targets}, {"threads", cfg.threads},
           {"mocast_alpha", defaults.analysis.alpha}, {"mocast_max_segment_size", defaults.analysis.max_segment_size},
           {"mocast_base_fraction", defaults.base_fraction}, {"mocast_chunk_fraction", defaults.chunk_fraction},
           {"zstd_level", kZstdLevel}, {"zstd_bits", zstd_bits}, {"zstd_raw_all", cfg.zstd_raw_all},
           {"zstd_header_bytes", kZstdHeaderBytes}, {"draco_speed", cfg.draco_speed}, {"draco_bits", draco_bits},
           {"gltf_bits", gltf_bits}, {"pca_layouts", cfg.pca_layouts}});

  std::vector<SequenceResult> results;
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
    res.at.resize(targets.size());
    const mocast::ValidationReport vr = mocast::validate(anim);
    out.text("== %s: %u vertices, %u frames, %zu triangles (%zu unreferenced vertices)\n", name.c_str(),
             anim.num_vertices, anim.num_frames, anim.num_triangles(), vr.unreferenced_vertices);
    out.row({{"table", "sequence"}, {"sequence", name}, {"vertices", anim.num_vertices},
             {"frames", anim.num_frames}, {"triangles", anim.num_triangles()},
             {"unreferenced_vertices", vr.unreferenced_vertices}});

    // --- mocast
    if (cfg.want("mocast")) {
      out.text("  mocast:\n    %9s %10s %8s %8s | %8s %9s %9s %8s | %3s %4s %3s %10s\n", "target_kg", "bytes",
               "bpvf", "KG%", "enc_s", "dec_ms", "basis_ms", "parse_ms", "K", "segs", "chk", "step");
      std::vector<std::pair<double, double>> dedicated;  // (bytes, KG) of every target's encode
      std::unique_ptr<MocastRun> curve;  // the 0.5 % encode (else the last), for its embedded curve
      for (size_t t = 0; t < targets.size(); ++t) {
        const double target = targets[t];
        progress("[%6.1f s] %s: mocast encode target_kg %g", seconds_since(bench_t0), name.c_str(), target);
        auto run = std::make_unique<MocastRun>(run_mocast(anim, cfg, target, 0, 0));
        if (!run->ok) {
          out.text("    %9g failed: %s\n", target, run->error.c_str());
          out.row({{"table", "mocast"}, {"sequence", name}, {"target_kg", target}, {"error", run->error}});
          ++failures;
          continue;
        }
        char setting[96];
        std::snprintf(setting, sizeof setting, "K %u, %u segs, step %.4g", run->report.clusters, run->report.segments,
                      run->report.step);
        res.at[t][column("mocast")] = {run->bpvf, run->kg, false, setting};
        constexpr uint64_t kIndexEntryBytes = 24;  // codec/FORMAT.md, "Layout"
        const uint64_t without_order =
            run->bytes - (run->report.vertex_order_bytes > 0 ? run->report.vertex_order_bytes + kIndexEntryBytes : 0);
        res.at[t][column("mocast-nv")] = {mocast::bits_per_vertex_frame(without_order, anim.num_vertices, anim.num_frames),
                                          run->kg, false, ""};
        out.text("    %9g %10llu %8.4f %8.4f | %8.2f %9.1f %9.1f %8.1f | %3u %4u %3u %10.4g\n", target,
                 (unsigned long long)run->bytes, run->bpvf, run->kg, run->encode_s, run->decode_s * 1e3,
                 run->basis_s * 1e3, run->parse_s * 1e3, run->report.clusters, run->report.segments,
                 run->report.chunks, run->report.step);
        out.row({{"table", "mocast"}, {"sequence", name}, {"target_kg", target}, {"bytes", run->bytes},
                 {"bpvf", run->bpvf}, {"kg", run->kg}, {"kg_encoder", run->report.kg_error},
                 {"encode_s", run->encode_s}, {"decode_s", run->decode_s}, {"basis_s", run->basis_s},
                 {"parse_s", run->parse_s}, {"clusters", run->report.clusters},
                 {"segments", run->report.segments}, {"chunks", run->report.chunks},
                 {"step", run->report.step}, {"base_bytes", run->report.base_bytes},
                 {"connectivity_bytes", run->report.connectivity_bytes},
                 {"connectivity_bits_per_triangle", run->report.connectivity_bits_per_triangle}});
        if (target == kRatioKg) {
          res.encode_s = run->encode_s;
          res.decode_s = run->decode_s;
          res.basis_s = run->basis_s;
        }
        dedicated.push_back({double(run->bytes), run->kg});
        if (!curve || target == kRatioKg || curve->target_kg != kRatioKg) curve = std::move(run);
      }
      if (curve) print_rd_curve(out, name, anim, *curve, dedicated, cfg);
    }

    // --- trajectory PCA (anchor_pca.h)
    if (cfg.want("pca")) {
      mocast::bench::PcaOptions po;
      po.targets_kg = targets;
      po.layouts = pca_layouts;
      po.threads = cfg.threads;
      po.progress = [&](const std::string& msg) {
        progress("[%6.1f s] %s: %s", seconds_since(bench_t0), name.c_str(), msg.c_str());
      };
      auto pca = mocast::bench::run_pca_anchor(anim, po);
      if (!pca.ok()) {
        out.text("  trajectory PCA failed: %s\n", pca.status().to_string().c_str());
        out.row({{"table", "pca"}, {"sequence", name}, {"error", pca.status().to_string()}});
        ++failures;
      } else {
        print_pca(out, name, *pca);
        for (size_t t = 0; t < targets.size(); ++t) {
          const auto& p = pca->best[t];
          if (!p.ok) {
            ++failures;
            continue;
          }
          char setting[96];
          std::snprintf(setting, sizeof setting, "%s k %u step %.4g r %.2f (%d-bit basis)", p.layout.name().c_str(),
                        p.k, p.step, p.basis_ratio, p.basis_bits);
          res.at[t][column("pca")] = {p.bpvf, p.kg, false, setting};
        }
      }
    }

    // --- quantised positions + zstd
    if (cfg.want("zstd")) {
      progress("[%6.1f s] %s: quantised positions + zstd", seconds_since(bench_t0), name.c_str());
      const uint64_t conn_bytes = zstd_connectivity_bytes(anim);
      out.text("  quantised positions + zstd -%d (connectivity %llu bytes):\n    %4s", kZstdLevel,
               (unsigned long long)conn_bytes, "bits");
      for (const char* m : kZstdModeNames) out.text(" %10s", m);
      out.text(" %8s %8s %8s\n", "best", "bpvf", "KG%");
      std::vector<RatePoint> points;
      sweep_bits(out, zstd_bits, 3, 16, kg_hi, kg_lo, [&](int bits) {
        const bool raw = cfg.zstd_raw_all || bits % 4 == 0;
        const ZstdPoint z = run_zstd(anim, bits, conn_bytes, raw);
        const int best = z.best();
        points.push_back({z.bpvf[best], z.kg, std::to_string(bits) + " " + kZstdModeNames[best]});
        out.text("    %4d", z.bits);
        for (int m = 0; m < kZstdModes; ++m)
          out.text(" %10s", z.measured[m] ? std::to_string(z.bytes[m]).c_str() : "-");
        out.text(" %8s %8.4f %8.4f\n", kZstdModeNames[best], z.bpvf[best], z.kg);
        nlohmann::json row = {{"table", "zstd"}, {"sequence", name}, {"bits", z.bits}, {"best", kZstdModeNames[best]},
                              {"best_bpvf", z.bpvf[best]}, {"kg", z.kg}, {"connectivity_bytes", conn_bytes}};
        for (int m = 0; m < kZstdModes; ++m)
          if (z.measured[m]) row[std::string("bytes_") + kZstdModeNames[m]] = z.bytes[m];
        out.row(row);
        return std::pair{z.kg, z.kg};
      });
      for (size_t t = 0; t < targets.size(); ++t) {
        Cell& c = res.at[t][column("zstd")];
        c.bpvf = bpvf_at_kg(points, targets[t], &c.extrapolated, &c.setting);
      }
    }

    // --- Draco per frame, and with the connectivity once
    if (cfg.want("draco")) {
      out.text("  Draco per frame (edgebreaker, speed %d/%d); 'once' counts the connectivity once:\n"
               "    %4s %10s %8s %8s %10s %9s %8s %8s %7s\n",
               cfg.draco_speed, cfg.draco_speed, "bits", "bytes", "bpvf", "conn_B", "once_B", "once_bpvf", "KG%",
               "enc_s", "dropped");
      std::vector<RatePoint> per_frame, once;
      sweep_bits(out, draco_bits, 3, 20, kg_hi, kg_lo, [&](int bits) {
        progress("[%6.1f s] %s: draco %d bits", seconds_since(bench_t0), name.c_str(), bits);
        const DracoPoint d = run_draco(anim, bits, cfg.draco_speed);
        if (!d.ok) {
          out.text("    %4d failed: %s\n", d.bits, d.error.c_str());
          out.row({{"table", "draco"}, {"sequence", name}, {"bits", d.bits}, {"error", d.error}});
          ++failures;
          return std::pair{-1.0, -1.0};
        }
        per_frame.push_back({d.bpvf, d.kg, std::to_string(bits) + " bits"});
        once.push_back({d.bpvf_once, d.kg, std::to_string(bits) + " bits"});
        out.text("    %4d %10llu %8.4f %8llu %10llu %9.4f %8.4f %8.2f %7u\n", d.bits, (unsigned long long)d.bytes,
                 d.bpvf, (unsigned long long)d.connectivity, (unsigned long long)d.bytes_once, d.bpvf_once, d.kg,
                 d.encode_s, d.dropped);
        out.row({{"table", "draco"}, {"sequence", name}, {"bits", d.bits}, {"speed", cfg.draco_speed},
                 {"bytes", d.bytes}, {"bpvf", d.bpvf}, {"connectivity_bytes", d.connectivity},
                 {"bytes_once", d.bytes_once}, {"bpvf_once", d.bpvf_once}, {"kg", d.kg}, {"encode_s", d.encode_s},
                 {"decode_s", d.decode_s}, {"dropped_vertices", d.dropped}});
        return std::pair{d.kg, d.kg};
      });
      for (size_t t = 0; t < targets.size(); ++t) {
        Cell& c = res.at[t][column("draco")];
        c.bpvf = bpvf_at_kg(per_frame, targets[t], &c.extrapolated, &c.setting);
        Cell& o = res.at[t][column("draco-once")];
        o.bpvf = bpvf_at_kg(once, targets[t], &o.extrapolated, &o.setting);
      }
    }

    // --- glTF morph targets, gltfpack layout, meshopt codecs, zstd
    if (cfg.want("gltf")) {
      out.text("  glTF morph targets (gltfpack layout, meshopt codecs, zstd -%d over the GLB):\n"
               "    %4s %-9s %10s %10s %8s %8s %9s %7s %3s %8s %8s %7s\n",
               kZstdLevel, "bits", "layout", "glb_B", "zstd_B", "json_B", "index_B", "vertex_B", "anim_B", "dw",
               "bpvf", "KG%", "dropped");
      std::vector<RatePoint> layouts[2];
      sweep_bits(out, gltf_bits, 3, 16, kg_hi, kg_lo, [&](int bits) {
        progress("[%6.1f s] %s: gltf %d bits", seconds_since(bench_t0), name.c_str(), bits);
        double kg_min = -1, kg_max = -1;
        for (int l = 0; l < 2; ++l) {
          const bool deltas = l == 0;
          if (!deltas && bits > 15) continue;
          const mocast::bench::GltfPoint g = mocast::bench::run_gltf_anchor(anim, bits, deltas);
          if (!g.ok) {
            out.text("    %4d %-9s n/a: %s\n", bits, g.layout.c_str(), g.error.c_str());
            out.row({{"table", "gltf"}, {"sequence", name}, {"bits", bits}, {"layout", g.layout}, {"error", g.error}});
            continue;
          }
          layouts[l].push_back({g.bpvf, g.kg, std::to_string(bits) + " " + g.layout});
          kg_min = kg_min < 0 ? g.kg : std::min(kg_min, g.kg);
          kg_max = std::max(kg_max, g.kg);
          out.text("    %4d %-9s %10llu %10llu %8llu %8llu %9llu %7llu %3d %8.4f %8.4f %7u\n", bits, g.layout.c_str(),
                   (unsigned long long)g.glb_bytes, (unsigned long long)g.bytes, (unsigned long long)g.json_bytes,
                   (unsigned long long)g.index_bytes, (unsigned long long)g.vertex_bytes,
                   (unsigned long long)g.animation_bytes, g.delta_width, g.bpvf, g.kg, g.dropped);
          out.row({{"table", "gltf"}, {"sequence", name}, {"bits", bits}, {"layout", g.layout},
                   {"glb_bytes", g.glb_bytes}, {"bytes", g.bytes}, {"json_bytes", g.json_bytes},
                   {"index_bytes", g.index_bytes}, {"vertex_bytes", g.vertex_bytes},
                   {"animation_bytes", g.animation_bytes}, {"delta_width", g.delta_width}, {"bpvf", g.bpvf},
                   {"kg", g.kg}, {"dropped_vertices", g.dropped}});
        }
        return std::pair{kg_min, kg_max};
      });
      for (size_t t = 0; t < targets.size(); ++t) {
        Cell& c = res.at[t][column("gltf")];
        for (const auto& points : layouts) {
          Cell x;
          x.bpvf = bpvf_at_kg(points, targets[t], &x.extrapolated, &x.setting);
          if (std::isfinite(x.bpvf) && !(x.bpvf >= c.bpvf)) c = x;
        }
      }
    }
    out.text("\n");
    results.push_back(res);
    if (cfg.table3 && cfg.want("mocast")) loaded.emplace_back(name, std::move(*read));
  }

  // --- Summary: every method at every target
  auto cell_text = [](const Cell& c) { return fmt_num(c.bpvf, "%.3f") + (c.extrapolated ? "e" : " "); };
  for (size_t t = 0; t < targets.size(); ++t) {
    out.text("== bpvf at KG %g %% ('e': extrapolated; draco = per frame, draco-once = connectivity once)\n",
             targets[t]);
    out.text("%-16s", "sequence");
    for (const char* c : kColumns) out.text(" %11s", c);
    out.text("\n");
    for (const SequenceResult& r : results) {
      out.text("%-16s", r.name.c_str());
      nlohmann::json row = {{"table", "summary"}, {"sequence", r.name}, {"target_kg", targets[t]}};
      for (size_t c = 0; c < kColumnCount; ++c) {
        out.text(" %11s", cell_text(r.at[t][c]).c_str());
        row[std::string(kColumns[c]) + "_bpvf"] = r.at[t][c].bpvf;
        row[std::string(kColumns[c]) + "_extrapolated"] = r.at[t][c].extrapolated;
        row[std::string(kColumns[c]) + "_setting"] = r.at[t][c].setting;
      }
      out.text("\n");
      out.row(row);
    }
    out.text("  winning settings:\n");
    for (const SequenceResult& r : results) {
      for (size_t c = 0; c < kColumnCount; ++c)
        if (!r.at[t][c].setting.empty())
          out.text("    %-16s %-10s %s\n", r.name.c_str(), kColumns[c], r.at[t][c].setting.c_str());
    }
    out.text("\n");
  }

  // --- Issue 11's targets: at KG 0.5 % mocast <= 0.6 x PCA and <= 1/10 Draco-once; at every
  // target mocast below every anchor.
  out.text("== issue 11: at KG %g %% mocast <= 0.6 x pca and <= 0.1 x draco-once ('x' = ratio / allowed,\n"
           "   <= 1 passes); at every target mocast below every anchor. 'nv': mocast without VORD, on the\n"
           "   anchors' footing (none of them pays for a vertex permutation)\n", kRatioKg);
  out.text("%-16s %9s %-14s %9s %-14s %9s %-14s   %s\n", "sequence", "m/pca", "<= 0.6", "nv/pca", "<= 0.6", "m/drc1",
           "<= 0.1", "anchors at or below mocast (nv)");
  auto verdict = [](double ratio, double allowed) {
    if (!std::isfinite(ratio)) return std::string("n/a");
    char buf[48];
    std::snprintf(buf, sizeof buf, "%s x%.2f", ratio <= allowed ? "PASS" : "FAIL", ratio / allowed);
    return std::string(buf);
  };
  const size_t t_ratio = size_t(std::find(targets.begin(), targets.end(), kRatioKg) - targets.begin());
  const size_t nv = column("mocast-nv");
  for (const SequenceResult& r : results) {
    double rp = NAN, rpn = NAN, rd = NAN;
    if (t_ratio < targets.size()) {
      rp = r.at[t_ratio][0].bpvf / r.at[t_ratio][column("pca")].bpvf;
      rpn = r.at[t_ratio][nv].bpvf / r.at[t_ratio][column("pca")].bpvf;
      rd = r.at[t_ratio][0].bpvf / r.at[t_ratio][column("draco-once")].bpvf;
    }
    std::string beaten;
    bool missing = false;
    for (size_t t = 0; t < targets.size(); ++t)
      for (size_t c = kFirstAnchorColumn; c < kColumnCount; ++c) {
        missing |= !std::isfinite(r.at[t][c].bpvf);
        if (std::isfinite(r.at[t][nv].bpvf) && r.at[t][c].bpvf <= r.at[t][nv].bpvf)
          beaten += (beaten.empty() ? "" : ", ") + std::string(kColumns[c]) + " at " + fmt_num(targets[t], "%g");
      }
    if (beaten.empty()) beaten = missing ? "none of those measured" : "none (PASS)";
    for (size_t t = 0; t < targets.size(); ++t)
      if (!std::isfinite(r.at[t][0].bpvf)) beaten = "n/a (mocast not measured)";
    out.text("%-16s %9s %-14s %9s %-14s %9s %-14s   %s\n", r.name.c_str(), fmt_num(rp).c_str(),
             verdict(rp, 0.6).c_str(), fmt_num(rpn).c_str(), verdict(rpn, 0.6).c_str(), fmt_num(rd).c_str(),
             verdict(rd, 0.1).c_str(), beaten.c_str());
    out.row({{"table", "issue11"}, {"sequence", r.name}, {"target_kg", kRatioKg}, {"mocast_over_pca", rp},
             {"mocast_nv_over_pca", rpn}, {"mocast_over_draco_once", rd}, {"pca_verdict", verdict(rp, 0.6)},
             {"pca_nv_verdict", verdict(rpn, 0.6)}, {"draco_once_verdict", verdict(rd, 0.1)},
             {"anchors_at_or_below_mocast", beaten}});
  }
  out.text("\n");

  // --- Times at the KG 0.5 % encode
  if (cfg.want("mocast")) {
    out.text("== times of the target_kg = %g encode (issue 11, cow: encode <= 1 s, full decode <= 40 ms warm,\n"
             "   basis rebuild <= 50 ms)\n", kRatioKg);
    out.text("%-16s %9s %10s %10s   %s\n", "sequence", "encode_s", "decode_ms", "basis_ms", "cow targets");
    for (const SequenceResult& r : results) {
      std::string verdicts;
      if (r.name == "pcow" && std::isfinite(r.encode_s)) {
        verdicts = std::string("encode ") + (r.encode_s <= 1 ? "PASS" : "FAIL") + ", decode " +
                   (r.decode_s <= 0.04 ? "PASS" : "FAIL") + ", basis " + (r.basis_s <= 0.05 ? "PASS" : "FAIL");
      }
      out.text("%-16s %9s %10s %10s   %s\n", r.name.c_str(), fmt_num(r.encode_s, "%.2f").c_str(),
               fmt_num(r.decode_s * 1e3, "%.1f").c_str(), fmt_num(r.basis_s * 1e3, "%.1f").c_str(), verdicts.c_str());
      out.row({{"table", "times"}, {"sequence", r.name}, {"target_kg", kRatioKg}, {"encode_s", r.encode_s},
               {"decode_s", r.decode_s}, {"basis_s", r.basis_s}, {"verdicts", verdicts}});
    }
    out.text("\n");
  }

  // --- Paper Table 3
  if (cfg.table3 && cfg.want("mocast")) {
    out.text("== paper Table 3 settings (analysis.segments = S, clusters automatic, target_bpvf = r)\n"
             "   paper KG as printed, and read as a fraction (x100 = %%); issues 7 and 11: ours < 1/4 of that\n");
    out.text("%-16s %3s %6s %8s %8s | %8s %9s | %8s %s\n", "sequence", "S", "r", "bpvf", "KG%", "paper",
             "paper%", "enc_s", "issue 7/11");
    for (const PaperRow& row : kPaperTable3) {
      const Animation* anim = nullptr;
      for (const auto& [n, a] : loaded)
        if (n == row.sequence) anim = &a;
      if (!anim) continue;
      if (cfg.quick && !row.target) continue;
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
      if (row.target) {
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
