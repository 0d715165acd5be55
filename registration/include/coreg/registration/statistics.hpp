#pragma once
// The statistics of the paper's Tables 1 and 2, for every report, figure and comparison.
#include <Eigen/Core>
#include <cmath>
#include <cstddef>
#include <limits>
#include <stdexcept>
#include <vector>

namespace coreg {

struct ComponentStats {
  double mean = 0;
  double min = 0;
  double max = 0;
  double std = 0;  ///< sample standard deviation (divides by N - 1); NaN for N < 2
};

struct DeviationStats {
  std::size_t n = 0;
  ComponentStats x, y, z, eps;  ///< x_e, y_e, z_e and eps = |e|
};

/// Statistics of deviation vectors e (3xN, mm). Mean and sample sigma are computed with a
/// two-pass algorithm in double precision. Requires N >= 1.
DeviationStats deviation_stats(const Eigen::Matrix3Xd& e);

/// The same statistics of deviations that are not stored: `e(i)` (an Eigen::Vector3d) for
/// i < n, only those with keep[i] when `keep` is given; e is called twice a deviation (once a
/// pass). Requires at least one deviation. deviation_stats(e) is this over e's columns.
template <typename Deviation>
DeviationStats deviation_stats_of(std::size_t n, const Deviation& e,
                                  const std::vector<bool>* keep = nullptr);

/// The middle value (the mean of the two middle values for an even count); NaN when empty.
double median(std::vector<double> v);

/// 1 - mean(eps_after) / mean(eps_before).
double reduction(const DeviationStats& before, const DeviationStats& after);

template <typename Deviation>
DeviationStats deviation_stats_of(std::size_t n, const Deviation& e,
                                  const std::vector<bool>* keep) {
  DeviationStats d;
  double sum[4] = {0, 0, 0, 0};
  ComponentStats* c[4] = {&d.x, &d.y, &d.z, &d.eps};
  for (std::size_t i = 0; i < n; ++i) {
    if (keep && !(*keep)[i]) continue;
    const Eigen::Vector3d v = e(i);
    const double f[4] = {v.x(), v.y(), v.z(), v.norm()};
    for (int k = 0; k < 4; ++k) {
      sum[k] += f[k];
      if (d.n == 0 || f[k] < c[k]->min) c[k]->min = f[k];
      if (d.n == 0 || f[k] > c[k]->max) c[k]->max = f[k];
    }
    ++d.n;
  }
  if (d.n == 0) throw std::invalid_argument("deviation_stats: no deviations");
  const auto count = static_cast<double>(d.n);
  for (int k = 0; k < 4; ++k) c[k]->mean = sum[k] / count;
  if (d.n < 2) {
    for (auto* ck : c) ck->std = std::numeric_limits<double>::quiet_NaN();
    return d;
  }
  // Second pass: the squared deviations from the means.
  double ss[4] = {0, 0, 0, 0};
  for (std::size_t i = 0; i < n; ++i) {
    if (keep && !(*keep)[i]) continue;
    const Eigen::Vector3d v = e(i);
    const double f[4] = {v.x(), v.y(), v.z(), v.norm()};
    for (int k = 0; k < 4; ++k) ss[k] += (f[k] - c[k]->mean) * (f[k] - c[k]->mean);
  }
  for (int k = 0; k < 4; ++k) c[k]->std = std::sqrt(ss[k] / (count - 1));
  return d;
}

}  // namespace coreg
