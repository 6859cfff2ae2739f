// Trajectory-PCA anchor (anchor_pca.h has the method and the search).
#include "tests/bench/anchor_pca.h"

#include <lzma.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <mutex>

#include "codec/analysis.h"
#include "codec/connectivity.h"
#include "codec/gft.h"
#include "codec/mesh_graph.h"
#include "codec/stream_header.h"
#include "common/bytes.h"
#include "common/metrics.h"
#include "common/thread_pool.h"
#include "common/timer.h"

namespace mocast::bench {

std::vector<uint8_t> lzma_compress(const std::vector<uint8_t>& data, uint32_t preset) {
  lzma_options_lzma opt;
  lzma_lzma_preset(&opt, preset);
  uint32_t dict = 4096;
  while (dict < data.size() && dict < opt.dict_size) dict *= 2;
  opt.dict_size = dict;
  const lzma_filter filters[] = {{LZMA_FILTER_LZMA2, &opt}, {LZMA_VLI_UNKNOWN, nullptr}};
  std::vector<uint8_t> out(data.size() + data.size() / 8 + 256);
  size_t out_pos = 0;
  const lzma_ret ret = lzma_raw_buffer_encode(filters, nullptr, data.data(), data.size(), out.data(), &out_pos,
                                              out.size());
  if (ret != LZMA_OK) {
    std::fprintf(stderr, "lzma_raw_buffer_encode failed (%d)\n", int(ret));
    std::abort();  // a bound too small is a bug of this function, not bad data
  }
  out.resize(out_pos);
  return out;
}

StatusOr<std::vector<uint8_t>> lzma_decompress(const uint8_t* data, size_t size, size_t raw_size) {
  lzma_options_lzma opt;
  lzma_lzma_preset(&opt, 9 | LZMA_PRESET_EXTREME);
  uint32_t dict = 4096;
  while (dict < raw_size && dict < opt.dict_size) dict *= 2;
  opt.dict_size = dict;
  const lzma_filter filters[] = {{LZMA_FILTER_LZMA2, &opt}, {LZMA_VLI_UNKNOWN, nullptr}};
  std::vector<uint8_t> out(raw_size);
  size_t in_pos = 0, out_pos = 0;
  const lzma_ret ret = lzma_raw_buffer_decode(filters, nullptr, data, &in_pos, size, out.data(), &out_pos, out.size());
  if ((ret != LZMA_OK && ret != LZMA_STREAM_END) || out_pos != raw_size || in_pos != size)
    return make_error(ErrorCode::kCorrupt, "lzma stream does not inflate to its declared size");
  return out;
}

std::string PcaLayout::name() const {
  return std::string(per_coordinate ? "coord" : "vertex") + (subtract_mean ? "-mean" : "-nomean") +
         (gft ? "-gft" : "-plain");
}

namespace {

// What every layout shares: the animation in the connectivity coder's numbering, the KG
// denominator, the segmentation and its GFT bases.
struct Shared {
  const Animation* original = nullptr;
  std::vector<uint32_t> new_to_old;  // the connectivity coder's numbering
  Animation coded;
  uint32_t N = 0, F = 0;
  double signal_energy = 0;
  uint64_t connectivity_bytes = 0, map_bytes = 0;
  std::vector<std::vector<uint32_t>> segments;  // ascending vertex lists, in segment order
  std::vector<Eigen::MatrixXd> gft;             // per segment: n x n canonical basis
};

// mocast's segment size bound raised from 256 to 1024 vertices: the anchor's coefficients are
// smooth fields whose GFT compacts better on larger segments (cow, KG 0.5 %: 256 -> 0.961,
// 512 -> 0.943, 1024 -> 0.933 bpvf; the whole mesh as one segment 0.949).
constexpr uint32_t kMaxSegmentSize = 1024;

Status prepare(const Animation& anim, int threads, Shared& s) {
  const ConnectivityEncoding conn = encode_connectivity(anim.triangles, anim.num_vertices);
  MOCAST_ASSIGN_OR_RETURN(DecodedConnectivity decoded,
                          decode_connectivity(conn.bytes.data(), conn.bytes.size(), anim.num_vertices,
                                              uint32_t(anim.num_triangles())));
  s.connectivity_bytes = conn.bytes.size();
  s.original = &anim;
  s.new_to_old = conn.new_to_old;
  s.N = anim.num_vertices;
  s.F = anim.num_frames;
  s.coded = anim;
  s.coded.triangles = std::move(decoded.triangles);
  for (uint32_t f = 0; f < s.F; ++f)
    for (uint32_t v = 0; v < s.N; ++v)
      std::copy(anim.vertex(f, conn.new_to_old[v]), anim.vertex(f, conn.new_to_old[v]) + 3,
                s.coded.frame(f) + size_t(v) * 3);
  for (uint32_t f = 0; f < s.F; ++f) {
    double c[3] = {0, 0, 0};
    for (uint32_t v = 0; v < s.N; ++v)
      for (int a = 0; a < 3; ++a) c[a] += anim.vertex(f, v)[a];
    for (double& x : c) x /= s.N;
    for (uint32_t v = 0; v < s.N; ++v)
      for (int a = 0; a < 3; ++a) s.signal_energy += std::pow(anim.vertex(f, v)[a] - c[a], 2);
  }

  // mocast's segmentation of one cluster (all frames), automatic S and its size bounds.
  AnalysisOptions ao;
  ao.clusters = 1;
  ao.threads = threads;
  ao.max_segment_size = kMaxSegmentSize;
  MOCAST_ASSIGN_OR_RETURN(AnalysisResult analysis, analyze(s.coded, ao));
  const Cluster& cluster = analysis.clusters.at(0);
  for (const Segment& seg : cluster.segments) s.segments.push_back(seg.vertices);
  // The segment map as the decoder needs it, in mocast's own MAPS format (codec/FORMAT.md) for
  // one cluster: labels coded against the mesh, all segments in one group with no modes,
  // no block planes.
  StreamMaps maps;
  maps.cluster_of_frame.assign(s.F, 0);
  maps.labels.push_back(cluster.segment_of_vertex);
  maps.group_of_segment.emplace_back(cluster.segments.size(), 0);
  maps.group_classes.push_back(MotionClass::kDrastic);
  maps.scale_codes.emplace_back();
  const VertexAdjacency adjacency = build_vertex_adjacency(s.N, s.coded.triangles);
  s.map_bytes = write_maps(maps, adjacency).size();
  std::vector<const std::vector<uint32_t>*> lists;
  for (const auto& seg : s.segments) lists.push_back(&seg);
  ThreadPool pool(threads);
  const SharedBases bases = build_shared_bases(adjacency, lists, pool);
  for (uint32_t b : bases.basis_of_segment) s.gft.push_back(bases.bases[b].vectors.cast<double>());
  return {};
}

// The trajectory matrix of one row kind, its mean and eigendecomposition, and the projections.
struct Decomposition {
  bool per_coordinate = false, subtract_mean = false;
  uint32_t rows = 0, dim = 0, kcap = 0;
  Eigen::VectorXd mean;                 // dim (vertex rows) or 3F (coordinate rows: axis a at a*F)
  Eigen::VectorXd sigma;                // kcap singular values, descending
  Eigen::MatrixXd basis;                // dim x kcap, orthonormal columns
  Eigen::MatrixXd coef;                 // rows x kcap: X' basis (column j has norm sigma_j)
  Eigen::MatrixXd spectral;             // rows x kcap: coef after the per-segment GFT, spectral order
  std::vector<double> residual;         // residual[k] = ||X' - X' V_k V_k^T||^2, k = 0..kcap
};

// Row of (vertex v, axis a) in the matrix of a row kind.
inline uint32_t row_of(bool per_coordinate, uint32_t v, int a) { return per_coordinate ? 3 * v + a : v; }

// The per-segment GFT of the columns of `in` (rows of a row kind) into spectral order (segment,
// then axis for coordinate rows, then spectral index), or back with `inverse`.
void gft_apply(const Shared& s, bool per_coordinate, bool inverse, const Eigen::MatrixXd& in, Eigen::MatrixXd& out) {
  out.resize(in.rows(), in.cols());
  uint32_t at = 0;
  const int axes = per_coordinate ? 3 : 1;
  for (size_t g = 0; g < s.segments.size(); ++g) {
    const auto& verts = s.segments[g];
    const Eigen::Index n = Eigen::Index(verts.size());
    for (int a = 0; a < axes; ++a) {
      if (inverse) {
        const Eigen::MatrixXd block = s.gft[g] * in.middleRows(at, n);
        for (Eigen::Index i = 0; i < n; ++i) out.row(row_of(per_coordinate, verts[i], a)) = block.row(i);
      } else {
        Eigen::MatrixXd block(n, in.cols());
        for (Eigen::Index i = 0; i < n; ++i) block.row(i) = in.row(row_of(per_coordinate, verts[i], a));
        out.middleRows(at, n).noalias() = s.gft[g].transpose() * block;
      }
      at += uint32_t(n);
    }
  }
}

Decomposition decompose(const Shared& s, bool per_coordinate, bool subtract_mean, bool need_spectral) {
  Decomposition d;
  d.per_coordinate = per_coordinate;
  d.subtract_mean = subtract_mean;
  const uint32_t N = s.N, F = s.F;
  d.rows = per_coordinate ? 3 * N : N;
  d.dim = per_coordinate ? F : 3 * F;
  Eigen::MatrixXd x(d.rows, d.dim);
  for (uint32_t f = 0; f < F; ++f)
    for (uint32_t v = 0; v < N; ++v)
      for (int a = 0; a < 3; ++a) {
        const double p = s.coded.vertex(f, v)[a];
        if (per_coordinate)
          x(3 * v + a, f) = p;
        else
          x(v, a * F + f) = p;
      }
  d.mean = Eigen::VectorXd::Zero(3 * F);
  if (subtract_mean) {
    for (uint32_t v = 0; v < N; ++v)
      for (int a = 0; a < 3; ++a)
        for (uint32_t f = 0; f < F; ++f) d.mean(a * F + f) += per_coordinate ? x(3 * v + a, f) : x(v, a * F + f);
    d.mean /= double(N);
    for (uint32_t v = 0; v < N; ++v)
      for (int a = 0; a < 3; ++a)
        for (uint32_t f = 0; f < F; ++f) (per_coordinate ? x(3 * v + a, f) : x(v, a * F + f)) -= d.mean(a * F + f);
  }
  const double total = x.squaredNorm();
  Eigen::MatrixXd gram = Eigen::MatrixXd::Zero(d.dim, d.dim);
  gram.selfadjointView<Eigen::Lower>().rankUpdate(x.transpose());
  gram.triangularView<Eigen::StrictlyUpper>() = gram.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(gram);
  d.kcap = std::min({d.dim, d.rows, 512u});
  d.basis.resize(d.dim, d.kcap);
  d.sigma.resize(d.kcap);
  for (uint32_t j = 0; j < d.kcap; ++j) {
    const Eigen::Index src = Eigen::Index(d.dim) - 1 - j;  // eigenvalues come ascending
    d.basis.col(j) = eig.eigenvectors().col(src);
    d.sigma(j) = std::sqrt(std::max(0.0, eig.eigenvalues()(src)));
  }
  d.coef.noalias() = x * d.basis;
  // Residual energies from the projections (more accurate than from the eigenvalues).
  d.residual.assign(d.kcap + 1, total);
  for (uint32_t j = 0; j < d.kcap; ++j) {
    const double e = d.coef.col(j).squaredNorm();
    d.sigma(j) = std::sqrt(e);
    d.residual[j + 1] = std::max(0.0, d.residual[j] - e);
  }
  if (need_spectral) gft_apply(s, per_coordinate, false, d.coef, d.spectral);
  return d;
}

// The integers of one point and the estimate of its error energy.
struct Quantized {
  uint32_t k = 0;
  double step = 0, basis_ratio = 0;
  std::vector<float> scales;          // f32 sigma_j as sent
  std::vector<int64_t> mean, basis;   // basis: k x dim, vector-major
  std::vector<int64_t> coefficients;  // k x rows, component-major
  double error_energy = 0;
};

// Round to nearest (ties to even) by the 1.5 * 2^52 trick: exact for |x| < 2^51, branch-free and
// vectorisable (llround was a third of the search's time).
inline double round_nearest(double x) { return (x + 0x1.8p52) - 0x1.8p52; }
inline int64_t quantise(double x, double step) { return int64_t(round_nearest(x / step)); }

Quantized quantise_point(const Shared& s, const Decomposition& d, bool gft, uint32_t k, double step,
                         double basis_ratio) {
  Quantized q;
  q.k = k;
  q.step = step;
  q.basis_ratio = basis_ratio;
  double err = d.residual[k];
  if (d.subtract_mean) {
    const double scale = std::sqrt(double(s.N));
    q.mean.resize(d.mean.size());
    double e = 0;
    for (Eigen::Index i = 0; i < d.mean.size(); ++i) {
      q.mean[i] = quantise(d.mean(i) * scale, step);
      e += std::pow(d.mean(i) - double(q.mean[i]) * step / scale, 2);
    }
    err += e * s.N;
  }
  const double basis_step = step * basis_ratio;
  q.scales.resize(k);
  q.basis.resize(size_t(k) * d.dim);
  for (uint32_t j = 0; j < k; ++j) {
    q.scales[j] = float(d.sigma(j));
    const double sc = q.scales[j];
    double e = 0;
    for (uint32_t t = 0; t < d.dim; ++t) {
      const double v = d.basis(t, j);
      const int64_t iv = sc > 0 ? quantise(v * sc, basis_step) : 0;
      q.basis[size_t(j) * d.dim + t] = iv;
      const double back = sc > 0 ? double(iv) * basis_step / sc : 0;
      e += (v - back) * (v - back);
    }
    err += e * d.sigma(j) * d.sigma(j);
  }
  const Eigen::MatrixXd& c = gft ? d.spectral : d.coef;
  q.coefficients.resize(size_t(k) * d.rows);
  double e = 0;
  for (uint32_t j = 0; j < k; ++j)
    for (uint32_t r = 0; r < d.rows; ++r) {
      const double v = c(r, j);
      const int64_t iv = quantise(v, step);
      q.coefficients[size_t(j) * d.rows + r] = iv;
      e += std::pow(v - double(iv) * step, 2);
    }
  q.error_energy = err + e;
  return q;
}

// Only the error estimate (no integers kept): the bisection's inner loop.
double estimate_error(const Shared& s, const Decomposition& d, bool gft, uint32_t k, double step,
                      double basis_ratio) {
  double err = d.residual[k];
  if (d.subtract_mean) {
    const double scale = std::sqrt(double(s.N));
    double e = 0;
    for (Eigen::Index i = 0; i < d.mean.size(); ++i)
      e += std::pow(d.mean(i) - round_nearest(d.mean(i) * scale / step) * step / scale, 2);
    err += e * s.N;
  }
  const double basis_step = step * basis_ratio;
  for (uint32_t j = 0; j < k; ++j) {
    const double sc = float(d.sigma(j));
    if (!(sc > 0)) continue;
    double e = 0;
    for (uint32_t t = 0; t < d.dim; ++t) {
      const double v = d.basis(t, j);
      const double r = v - round_nearest(v * sc / basis_step) * basis_step / sc;
      e += r * r;
    }
    err += e * d.sigma(j) * d.sigma(j);
  }
  const Eigen::MatrixXd& c = gft ? d.spectral : d.coef;
  double e = 0;
  const double inv = 1 / step;
  for (uint32_t j = 0; j < k; ++j) {
    const double* col = c.col(j).data();
    for (uint32_t r = 0; r < d.rows; ++r) {
      const double x = col[r] * inv;
      const double q = x - round_nearest(x);
      e += q * q;
    }
  }
  return err + e * step * step;
}

// Time differences within each block of F values (first value as is), zigzag varints.
void put_blocks(ByteWriter& w, const int64_t* v, size_t count, uint32_t block) {
  for (size_t i = 0; i < count; ++i) w.svarint(i % block == 0 ? v[i] : v[i] - v[i - 1]);
}

struct Coded {
  std::vector<uint8_t> header, meta, coefficients;  // meta: mean and basis
  uint64_t bytes(const Shared& s) const {
    return header.size() + meta.size() + coefficients.size() + s.map_bytes + s.connectivity_bytes;
  }
};

// Fast estimate of lzma's output in the search (liblzma preset 1; the final points use 9e).
constexpr uint32_t kSearchPreset = 1;

Coded serialise(const Shared& s, const Decomposition& d, const PcaLayout& layout, const Quantized& q,
                uint32_t preset = 9 | LZMA_PRESET_EXTREME) {
  ByteWriter meta;
  if (d.subtract_mean) put_blocks(meta, q.mean.data(), q.mean.size(), s.F);
  put_blocks(meta, q.basis.data(), q.basis.size(), s.F);
  ByteWriter coef;
  for (int64_t v : q.coefficients) coef.svarint(v);
  Coded c;
  c.meta = lzma_compress(meta.data(), preset);
  c.coefficients = lzma_compress(coef.data(), preset);
  ByteWriter h;
  h.varint(s.N);
  h.varint(s.F);
  h.u8(uint8_t((layout.per_coordinate ? 1 : 0) | (layout.subtract_mean ? 2 : 0) | (layout.gft ? 4 : 0)));
  h.varint(q.k);
  h.f64(q.step);
  h.f64(q.basis_ratio);
  for (float sc : q.scales) h.f32(sc);
  h.varint(meta.size());
  h.varint(c.meta.size());
  h.varint(coef.size());
  h.varint(c.coefficients.size());
  c.header = h.take();
  return c;
}

// The decoder: from the bytes (and the segmentation and bases the decoder rebuilds from the
// connectivity and the map) to positions in the coded numbering, frame-major.
StatusOr<std::vector<float>> decode(const Shared& s, const Coded& c) {
  ByteReader h(c.header);
  uint64_t n = 0, f = 0, k = 0, meta_raw = 0, meta_size = 0, coef_raw = 0, coef_size = 0;
  uint8_t flags = 0;
  double step = 0, ratio = 0;
  MOCAST_RETURN_IF_ERROR(h.varint(n, "N"));
  MOCAST_RETURN_IF_ERROR(h.varint(f, "F"));
  MOCAST_RETURN_IF_ERROR(h.u8(flags, "flags"));
  MOCAST_RETURN_IF_ERROR(h.varint(k, "k"));
  MOCAST_RETURN_IF_ERROR(h.f64(step, "step"));
  MOCAST_RETURN_IF_ERROR(h.f64(ratio, "basis ratio"));
  if (n != s.N || f != s.F || k == 0 || k > 4096) return make_error(ErrorCode::kCorrupt, "pca header");
  std::vector<float> scales(k);
  for (float& sc : scales) MOCAST_RETURN_IF_ERROR(h.f32(sc, "scale"));
  MOCAST_RETURN_IF_ERROR(h.varint(meta_raw, "meta size"));
  MOCAST_RETURN_IF_ERROR(h.varint(meta_size, "meta packed size"));
  MOCAST_RETURN_IF_ERROR(h.varint(coef_raw, "coefficient size"));
  MOCAST_RETURN_IF_ERROR(h.varint(coef_size, "coefficient packed size"));
  if (meta_size != c.meta.size() || coef_size != c.coefficients.size())
    return make_error(ErrorCode::kCorrupt, "pca stream sizes");
  const bool per_coordinate = flags & 1, mean = flags & 2, gft = flags & 4;
  const uint32_t N = s.N, F = s.F;
  const uint32_t rows = per_coordinate ? 3 * N : N, dim = per_coordinate ? F : 3 * F;
  MOCAST_ASSIGN_OR_RETURN(std::vector<uint8_t> meta, lzma_decompress(c.meta.data(), c.meta.size(), meta_raw));
  MOCAST_ASSIGN_OR_RETURN(std::vector<uint8_t> coef,
                          lzma_decompress(c.coefficients.data(), c.coefficients.size(), coef_raw));
  ByteReader mr(meta);
  auto get_blocks = [&](std::vector<double>& out, size_t count) -> Status {
    out.resize(count);
    int64_t prev = 0;
    for (size_t i = 0; i < count; ++i) {
      int64_t v = 0;
      MOCAST_RETURN_IF_ERROR(mr.svarint(v, "meta value"));
      prev = i % F == 0 ? v : prev + v;
      out[i] = double(prev);
    }
    return {};
  };
  std::vector<double> m(3 * F, 0.0), b;
  if (mean) {
    MOCAST_RETURN_IF_ERROR(get_blocks(m, 3 * size_t(F)));
    const double scale = std::sqrt(double(N));
    for (double& x : m) x = x * step / scale;
  }
  MOCAST_RETURN_IF_ERROR(get_blocks(b, size_t(k) * dim));
  Eigen::MatrixXd basis(dim, k);
  const double basis_step = step * ratio;
  for (uint64_t j = 0; j < k; ++j)
    for (uint32_t t = 0; t < dim; ++t)
      basis(t, Eigen::Index(j)) = scales[j] > 0 ? b[j * dim + t] * basis_step / double(scales[j]) : 0.0;
  ByteReader cr(coef);
  Eigen::MatrixXd values(rows, k);
  for (uint64_t j = 0; j < k; ++j)
    for (uint32_t r = 0; r < rows; ++r) {
      int64_t v = 0;
      MOCAST_RETURN_IF_ERROR(cr.svarint(v, "coefficient"));
      values(r, Eigen::Index(j)) = double(v) * step;
    }
  if (mr.left() || cr.left()) return make_error(ErrorCode::kCorrupt, "pca streams have trailing bytes");
  Eigen::MatrixXd coefficients;
  if (gft)
    gft_apply(s, per_coordinate, true, values, coefficients);
  else
    coefficients = std::move(values);
  const Eigen::MatrixXd x = coefficients * basis.transpose();
  std::vector<float> out(size_t(N) * F * 3);
  for (uint32_t fr = 0; fr < F; ++fr)
    for (uint32_t v = 0; v < N; ++v)
      for (int a = 0; a < 3; ++a) {
        const double p = per_coordinate ? x(3 * v + a, fr) : x(v, a * F + fr);
        out[(size_t(fr) * N + v) * 3 + a] = float(p + m[a * F + fr]);
      }
  return out;
}

int bits_of(const std::vector<int64_t>& v) {
  int64_t m = 0;
  for (int64_t x : v) m = std::max(m, x < 0 ? -x : x);
  int bits = 1;
  while (m > 0) {
    ++bits;
    m >>= 1;
  }
  return bits;
}

// The search for one layout and one target KG (anchor_pca.h).
PcaPoint search(const Shared& s, const Decomposition& d, const PcaLayout& layout, double target_kg) {
  PcaPoint best;
  best.layout = layout;
  best.target_kg = target_kg;
  const double budget = std::pow(target_kg / 100.0, 2) * s.signal_energy;
  const double aim = budget * (1 - 2e-3);  // a hair below the target: float synthesis adds noise

  uint32_t tries = 0;
  // Largest step whose estimated error meets the budget (bisection in log(step)); 0 if none.
  auto step_for = [&](uint32_t k, double ratio) {
    double hi = std::sqrt(s.signal_energy), lo = hi * 1e-6;
    if (estimate_error(s, d, layout.gft, k, lo, ratio) > aim) return 0.0;
    for (int it = 0; it < 24; ++it) {
      const double mid = std::sqrt(lo * hi);
      if (estimate_error(s, d, layout.gft, k, mid, ratio) <= aim)
        lo = mid;
      else
        hi = mid;
    }
    return lo;
  };
  struct Eval {
    uint64_t bytes = std::numeric_limits<uint64_t>::max();  // with the search's fast lzma preset
    double step = 0, ratio = 0;
    uint32_t k = 0;
  };
  std::vector<Eval> evaluated;
  auto eval = [&](uint32_t k, double ratio) {
    Eval e;
    e.k = k;
    e.ratio = ratio;
    const double step = step_for(k, ratio);
    if (step <= 0) return e;
    ++tries;
    const Quantized q = quantise_point(s, d, layout.gft, k, step, ratio);
    e.bytes = serialise(s, d, layout, q, kSearchPreset).bytes(s);
    e.step = step;
    evaluated.push_back(e);
    return e;
  };

  uint32_t k_min = 1;
  while (k_min < d.kcap && d.residual[k_min] >= aim) ++k_min;
  if (d.residual[k_min] >= aim) {
    best.error = "k up to " + std::to_string(d.kcap) + " cannot reach the target";
    return best;
  }
  // Geometric grid from the smallest feasible k, stopping two points past the best.
  std::vector<std::pair<uint32_t, Eval>> grid;
  size_t best_i = 0;
  for (double kk = k_min; kk <= d.kcap + 0.5;) {
    const uint32_t k = uint32_t(std::lround(kk));
    if (grid.empty() || k != grid.back().first) {
      grid.emplace_back(k, eval(k, 1.0));
      if (grid.back().second.bytes < grid[best_i].second.bytes) best_i = grid.size() - 1;
      if (grid.size() - 1 >= best_i + 2) break;
    }
    kk = std::max(kk * 1.25, kk + 1);
  }
  // Refine k between the grid neighbours of the best by halving either side.
  uint32_t lo_k = best_i > 0 ? grid[best_i - 1].first : grid[best_i].first;
  uint32_t hi_k = best_i + 1 < grid.size() ? grid[best_i + 1].first : grid[best_i].first;
  uint32_t k_best = grid[best_i].first;
  Eval e_best = grid[best_i].second;
  for (int guard = 0; guard < 64; ++guard) {
    const uint32_t a = (lo_k + k_best) / 2, b = (k_best + hi_k + 1) / 2;
    const bool left = a > lo_k && a < k_best;
    if (!left && !(b > k_best && b < hi_k)) break;
    const uint32_t k = left ? a : b;
    const Eval e = eval(k, 1.0);
    if (e.bytes < e_best.bytes) {
      (left ? hi_k : lo_k) = k_best;
      k_best = k;
      e_best = e;
    } else {
      (left ? lo_k : hi_k) = k;
    }
  }
  // Basis precision: hill-climb the ratio of the basis step to the coefficient step.
  double ratio = 1.0;
  for (double factor : {std::sqrt(2.0), 1 / std::sqrt(2.0)}) {
    for (int i = 0; i < 4; ++i) {
      const Eval e = eval(k_best, ratio * factor);
      if (e.bytes >= e_best.bytes) break;
      ratio *= factor;
      e_best = e;
    }
    if (ratio != 1.0) break;  // the first direction improved: do not walk back
  }

  // The two best points of the search coded for real (lzma 9e; the fast preset ranks the top
  // points within 0.5 % of each other); the smaller is decoded and measured, its step shrunk
  // while the decode misses the target.
  std::sort(evaluated.begin(), evaluated.end(), [](const Eval& a, const Eval& b) { return a.bytes < b.bytes; });
  evaluated.resize(std::min<size_t>(evaluated.size(), 2));
  Eval chosen;
  Coded coded;
  uint64_t chosen_bytes = std::numeric_limits<uint64_t>::max();
  for (const Eval& e : evaluated) {
    Coded c = serialise(s, d, layout, quantise_point(s, d, layout.gft, e.k, e.step, e.ratio));
    if (c.bytes(s) < chosen_bytes) {
      chosen_bytes = c.bytes(s);
      chosen = e;
      coded = std::move(c);
    }
  }
  double step = chosen.step;
  for (int attempt = 0;; ++attempt) {
    const Quantized q = quantise_point(s, d, layout.gft, chosen.k, step, chosen.ratio);
    if (attempt > 0) coded = serialise(s, d, layout, q, kSearchPreset);  // the decode does not depend on the preset
    auto decoded = decode(s, coded);
    if (!decoded.ok()) {
      best.error = "decode: " + decoded.status().to_string();
      return best;
    }
    // Measured against the original in its own vertex order (the decode put back through the
    // connectivity coder's permutation), so nothing of the coded numbering can hide an error.
    std::vector<float> back(decoded->size());
    for (uint32_t f = 0; f < s.F; ++f)
      for (uint32_t v = 0; v < s.N; ++v)
        std::copy_n(decoded->data() + (size_t(f) * s.N + v) * 3, 3,
                    back.data() + (size_t(f) * s.N + s.new_to_old[v]) * 3);
    const double kg = kg_error(s.original->positions.data(), back.data(), s.N, s.F);
    if (kg > target_kg && attempt < 40) {
      step *= 0.995;
      ++tries;
      continue;
    }
    if (attempt > 0) coded = serialise(s, d, layout, q);
    best.ok = kg <= target_kg;
    if (!best.ok) best.error = "decoded KG above the target after 40 step reductions";
    best.k = chosen.k;
    best.step = step;
    best.basis_ratio = chosen.ratio;
    best.basis_bits = bits_of(q.basis);
    best.coefficient_bits = bits_of(q.coefficients);
    best.kg = kg;
    best.kg_estimate = 100 * std::sqrt(q.error_energy / s.signal_energy);
    best.header_bytes = coded.header.size();
    best.mean_basis_bytes = coded.meta.size();
    best.coefficient_bytes = coded.coefficients.size();
    best.map_bytes = s.map_bytes;
    best.connectivity_bytes = s.connectivity_bytes;
    best.bytes = coded.bytes(s);
    best.bpvf = bits_per_vertex_frame(best.bytes, s.N, s.F);
    best.tries = tries;
    return best;
  }
}

}  // namespace

StatusOr<PcaResult> run_pca_anchor(const Animation& anim, const PcaOptions& options) {
  const Stopwatch clock;
  MOCAST_RETURN_IF_ERROR(validate_status(anim));
  Shared s;
  MOCAST_RETURN_IF_ERROR(prepare(anim, options.threads, s));
  std::vector<PcaLayout> layouts = options.layouts;
  if (layouts.empty())
    for (bool pc : {false, true})
      for (bool mean : {true, false})
        for (bool gft : {true, false}) layouts.push_back({pc, mean, gft});

  // One task per row kind and mean choice (the decomposition is shared by GFT on and off).
  struct Task {
    bool per_coordinate, mean;
    std::vector<size_t> layouts;
  };
  std::vector<Task> tasks;
  for (size_t i = 0; i < layouts.size(); ++i) {
    auto it = std::find_if(tasks.begin(), tasks.end(), [&](const Task& t) {
      return t.per_coordinate == layouts[i].per_coordinate && t.mean == layouts[i].subtract_mean;
    });
    if (it == tasks.end()) {
      tasks.push_back({layouts[i].per_coordinate, layouts[i].subtract_mean, {}});
      it = tasks.end() - 1;
    }
    it->layouts.push_back(i);
  }
  std::vector<std::vector<PcaPoint>> per_layout(layouts.size());
  std::mutex progress_mutex;
  ThreadPool pool(options.threads);
  pool.parallel_for(tasks.size(), 1, [&](size_t begin, size_t end) {
    for (size_t t = begin; t < end; ++t) {
      const Task& task = tasks[t];
      bool spectral = false;
      for (size_t li : task.layouts) spectral |= layouts[li].gft;
      const Decomposition d = decompose(s, task.per_coordinate, task.mean, spectral);
      for (size_t li : task.layouts)
        for (double target : options.targets_kg) {
          per_layout[li].push_back(search(s, d, layouts[li], target));
          if (options.progress) {
            const PcaPoint& p = per_layout[li].back();
            std::lock_guard<std::mutex> lock(progress_mutex);
            options.progress("pca " + layouts[li].name() + " KG " + std::to_string(target) + ": " +
                             (p.ok ? std::to_string(p.bpvf) + " bpvf, k " + std::to_string(p.k)
                                   : p.error));
          }
        }
    }
  });

  PcaResult result;
  result.segments = uint32_t(s.segments.size());
  result.connectivity_bytes = s.connectivity_bytes;
  result.map_bytes = s.map_bytes;
  for (const auto& pts : per_layout) result.points.insert(result.points.end(), pts.begin(), pts.end());
  for (double target : options.targets_kg) {
    const PcaPoint* b = nullptr;
    for (const PcaPoint& p : result.points)
      if (p.target_kg == target && p.ok && (!b || p.bytes < b->bytes)) b = &p;
    if (b) {
      result.best.push_back(*b);
    } else {
      PcaPoint none;
      none.target_kg = target;
      none.error = "no layout reached the target";
      result.best.push_back(none);
    }
  }
  result.seconds = clock.seconds();
  return result;
}

}  // namespace mocast::bench
