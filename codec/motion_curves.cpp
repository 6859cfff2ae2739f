// Comparison of motion strength curves (§9 of the analysis, retrieval). Contracts are in
// analysis.h.
#include <algorithm>
#include <cassert>
#include <cmath>

#include "codec/analysis.h"

namespace mocast {

namespace {
std::vector<double> resample(const std::vector<double>& c, size_t len) {
  std::vector<double> out(len);
  for (size_t i = 0; i < len; ++i) {
    const double t = len == 1 ? 0.0 : double(i) * double(c.size() - 1) / double(len - 1);
    const size_t i0 = std::min(size_t(t), c.size() - 1), i1 = std::min(i0 + 1, c.size() - 1);
    const double w = t - double(i0);
    out[i] = c[i0] * (1.0 - w) + c[i1] * w;
  }
  double mean = 0;
  for (double v : out) mean += v;
  mean /= double(len);
  if (mean != 0 && std::isfinite(mean))
    for (double& v : out) v /= mean;
  return out;
}

uint32_t map_frame(size_t i, size_t len, size_t frames) {
  if (len <= 1) return 0;
  return uint32_t(std::lround(double(i) * double(frames - 1) / double(len - 1)));
}
}  // namespace

CurveComparison compare_motion_curves(const std::vector<double>& a, const std::vector<double>& b) {
  assert(!a.empty() && !b.empty());
  CurveComparison r;
  const size_t len = std::max(a.size(), b.size());
  r.samples = uint32_t(len);
  r.a = resample(a, len);
  r.b = resample(b, len);
  std::vector<double> diff(len);
  double sum_diff = 0, sum_mass = 0;
  for (size_t i = 0; i < len; ++i) {
    diff[i] = std::fabs(r.a[i] - r.b[i]);
    sum_diff += diff[i];
    sum_mass += std::fabs(r.a[i]) + std::fabs(r.b[i]);
  }
  r.score = sum_mass > 0 ? std::clamp(1.0 - sum_diff / sum_mass, 0.0, 1.0) : 1.0;
  double ma = 0, mb = 0;
  for (size_t i = 0; i < len; ++i) {
    ma += r.a[i];
    mb += r.b[i];
  }
  ma /= double(len);
  mb /= double(len);
  double sab = 0, saa = 0, sbb = 0;
  for (size_t i = 0; i < len; ++i) {
    sab += (r.a[i] - ma) * (r.b[i] - mb);
    saa += (r.a[i] - ma) * (r.a[i] - ma);
    sbb += (r.b[i] - mb) * (r.b[i] - mb);
  }
  r.correlation = saa > 0 && sbb > 0 ? sab / std::sqrt(saa * sbb) : 0.0;
  const double mean_diff = sum_diff / double(len);
  size_t imax = 0, imin = 0, iavg = 0;
  for (size_t i = 1; i < len; ++i) {
    if (diff[i] > diff[imax]) imax = i;
    if (diff[i] < diff[imin]) imin = i;
    if (std::fabs(diff[i] - mean_diff) < std::fabs(diff[iavg] - mean_diff)) iavg = i;
  }
  auto sample = [&](size_t i) {
    CurveComparison::Sample s;
    s.index = uint32_t(i);
    s.frame_a = map_frame(i, len, a.size());
    s.frame_b = map_frame(i, len, b.size());
    s.difference = diff[i];
    return s;
  };
  r.largest = sample(imax);
  r.average = sample(iavg);
  r.smallest = sample(imin);
  return r;
}

}  // namespace mocast
