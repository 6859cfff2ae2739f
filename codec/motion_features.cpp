// Motion features of vertex trajectories (§1 of the analysis): curvature, torsion, motion
// strength and the motion strength curve. Contracts are in analysis.h.
#include <algorithm>
#include <cmath>

#include "codec/analysis.h"
#include "codec/analysis_detail.h"

namespace mocast {

namespace {

// Why these rules (header has the exact statement):
// - Discrete curvature with unit step approximates 1/radius of the turning trajectory, so it
//   has units 1/length; multiplying by the bounding-box diagonal D makes kappa and tau
//   independent of the model's scale, which lets `similar` compare a dog with a deer and lets
//   fixed thresholds work on every sequence.
// - |r'| <= 1e-5 D is "still": float coordinates carry ~1e-7 relative noise, so a true still
//   vertex shows differences ~100x below that bound, and a vertex moving 1e-5 of the model
//   size per frame is invisible anyway. Below the bound kappa = |r''| sin / |r'|^2 would be
//   noise amplified without limit.
// - Torsion divides by |r' x r''|^2; for straight or uniform motion that is 0/0. The bounds
//   |r''| <= 1e-5 D and sin(angle(r', r'')) <= 1e-4 declare the motion straight, where kappa
//   is ~0 anyway and tau is undefined: both are set to exactly 0.
// - Above the bounds, values are finite but can still be huge (|tau| up to ~1e9 / D): the
//   sign-preserving log1p keeps the ordering and compresses decades into units, which makes
//   the Euclidean k-means of §2 and §3 meaningful.
// All arithmetic is in double from the float positions; results are stored as float.

constexpr double kStillFraction = 1e-5;  // |r'|, |r''| bound relative to D
constexpr double kCollinearSine = 1e-4;  // sin of the r'-r'' angle below which: straight

struct Vec3 {
  double x, y, z;
};
inline Vec3 load(const float* p) { return {double(p[0]), double(p[1]), double(p[2])}; }
inline Vec3 operator-(Vec3 a, Vec3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline Vec3 operator+(Vec3 a, Vec3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline Vec3 operator*(double s, Vec3 a) { return {s * a.x, s * a.y, s * a.z}; }
inline double dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline Vec3 cross(Vec3 a, Vec3 b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline double norm(Vec3 a) { return std::sqrt(dot(a, a)); }

// sign(x) log1p(|x|). glibc's log1p costs as much as the whole feature computation; log(1 + a)
// is several times faster and exact to float precision for a >= 1e-3, and below that the
// series a - a^2/2 + a^3/3 is (error < a^4/4 < 3e-13).
inline float compress(double x) {
  const double a = std::fabs(x);
  const double c = a < 1e-3 ? a * (1.0 - a * (0.5 - a / 3.0)) : std::log(1.0 + a);
  const double v = x < 0 ? -c : c;
  return std::isfinite(v) ? float(v) : 0.0f;
}

}  // namespace

namespace analysis_detail {

MotionFeatures features_impl(const Animation& anim, double lambda, ThreadPool& pool) {
  MotionFeatures mf;
  const uint32_t n = anim.num_vertices, f = anim.num_frames;
  mf.num_vertices = n;
  mf.num_frames = f;
  const size_t total = size_t(n) * f;
  mf.curvature.assign(total, 0.0f);
  mf.torsion.assign(total, 0.0f);
  mf.strength.assign(total, 0.0f);
  mf.curve.assign(f, 0.0);
  const double diag = bounding_box(anim).diagonal();
  if (f < 2 || n == 0 || !(diag > 0) || !std::isfinite(diag)) return mf;
  const double eps_move = kStillFraction * diag;

  // Frame-major work: frame j reads frames j..j+3 contiguously. Difference indices are clamped
  // to the last available one ("reuse the last available difference").
  pool.parallel_for(f, 1, [&](size_t jb, size_t je) {
    for (size_t j = jb; j < je; ++j) {
      const uint32_t j1 = std::min<uint32_t>(uint32_t(j), f - 2);
      const bool has2 = f >= 3, has3 = f >= 4;
      const uint32_t j2 = has2 ? std::min<uint32_t>(uint32_t(j), f - 3) : 0;
      const uint32_t j3 = has3 ? std::min<uint32_t>(uint32_t(j), f - 4) : 0;
      for (uint32_t v = 0; v < n; ++v) {
        const size_t idx = j * n + v;
        const Vec3 d1 = load(anim.vertex(j1 + 1, v)) - load(anim.vertex(j1, v));
        const double n1 = norm(d1);
        if (!has2 || n1 <= eps_move) continue;  // still (or no r''): exactly 0
        const Vec3 p0 = load(anim.vertex(j2, v)), p1 = load(anim.vertex(j2 + 1, v)),
                   p2 = load(anim.vertex(j2 + 2, v));
        const Vec3 d2 = (p2 - p1) - (p1 - p0);
        const double n2 = norm(d2);
        const Vec3 c = cross(d1, d2);
        const double nc = norm(c);
        if (n2 <= eps_move || nc <= kCollinearSine * n1 * n2) continue;  // straight: exactly 0
        const double kappa = nc / (n1 * n1 * n1) * diag;
        double tau = 0;
        if (has3) {
          const Vec3 q0 = load(anim.vertex(j3, v)), q1 = load(anim.vertex(j3 + 1, v)),
                     q2 = load(anim.vertex(j3 + 2, v)), q3 = load(anim.vertex(j3 + 3, v));
          // r''' = p3 - 3 p2 + 3 p1 - p0, grouped as differences of differences.
          const Vec3 d3 = ((q3 - q2) - (q2 - q1)) - ((q2 - q1) - (q1 - q0));
          tau = dot(c, d3) / (nc * nc) * diag;
        }
        const float kc = compress(kappa), tc = compress(tau);
        mf.curvature[idx] = kc;
        mf.torsion[idx] = tc;
        mf.strength[idx] = float(lambda * double(kc) + (1.0 - lambda) * double(tc));
      }
      double sum = 0;
      for (uint32_t v = 0; v < n; ++v) sum += std::fabs(double(mf.strength[j * n + v]));
      mf.curve[j] = sum / double(n);
    }
  });
  return mf;
}

}  // namespace analysis_detail

MotionFeatures compute_motion_features(const Animation& anim, double lambda, int threads) {
  ThreadPool pool(threads);
  return analysis_detail::features_impl(anim, lambda, pool);
}

}  // namespace mocast
