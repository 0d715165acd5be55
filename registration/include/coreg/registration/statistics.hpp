#pragma once
// The statistics of the paper's Tables 1 and 2, for every report, figure and comparison.
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <functional>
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

/// 1 - mean(eps_after) / mean(eps_before); NaN when there was no deviation before.
double reduction(const DeviationStats& before, const DeviationStats& after);

namespace detail {
/// Deviations a block: the sums of each block, then of the blocks in order, so that the result
/// is the same on any number of threads (and, below one block, that of a plain loop).
constexpr std::size_t kStatsBlock = std::size_t{1} << 16;
/// fn(b) for every block b < blocks, on the machine's cores when there are many.
void for_each_block(std::size_t blocks, const std::function<void(std::size_t)>& fn);
}  // namespace detail

template <typename Deviation>
DeviationStats deviation_stats_of(std::size_t n, const Deviation& e,
                                  const std::vector<bool>* keep) {
  struct Part {
    std::size_t n = 0;
    double sum[4] = {0, 0, 0, 0}, min[4] = {0, 0, 0, 0}, max[4] = {0, 0, 0, 0};
    double ss[4] = {0, 0, 0, 0};
  };
  const std::size_t blocks = (n + detail::kStatsBlock - 1) / detail::kStatsBlock;
  std::vector<Part> part(blocks);
  auto range = [&](std::size_t b, auto&& body) {
    const std::size_t end = std::min(n, (b + 1) * detail::kStatsBlock);
    for (std::size_t i = b * detail::kStatsBlock; i < end; ++i) {
      if (keep && !(*keep)[i]) continue;
      const Eigen::Vector3d v = e(i);
      const double f[4] = {v.x(), v.y(), v.z(), v.norm()};
      body(f);
    }
  };
  // Each block's sums are kept on the stack and stored once: blocks side by side in `part`
  // share cache lines, which two threads writing at every point would pass back and forth.
  detail::for_each_block(blocks, [&](std::size_t b) {
    Part p;
    range(b, [&](const double* f) {
      for (int k = 0; k < 4; ++k) {
        p.sum[k] += f[k];
        if (p.n == 0 || f[k] < p.min[k]) p.min[k] = f[k];
        if (p.n == 0 || f[k] > p.max[k]) p.max[k] = f[k];
      }
      ++p.n;
    });
    part[b] = p;
  });
  DeviationStats d;
  ComponentStats* c[4] = {&d.x, &d.y, &d.z, &d.eps};
  double sum[4] = {0, 0, 0, 0};
  for (const Part& p : part) {
    if (p.n == 0) continue;
    for (int k = 0; k < 4; ++k) {
      sum[k] += p.sum[k];
      if (d.n == 0 || p.min[k] < c[k]->min) c[k]->min = p.min[k];
      if (d.n == 0 || p.max[k] > c[k]->max) c[k]->max = p.max[k];
    }
    d.n += p.n;
  }
  if (d.n == 0) throw std::invalid_argument("deviation_stats: no deviations");
  const auto count = static_cast<double>(d.n);
  double mean[4];
  for (int k = 0; k < 4; ++k) mean[k] = c[k]->mean = sum[k] / count;
  if (d.n < 2) {
    for (auto* ck : c) ck->std = std::numeric_limits<double>::quiet_NaN();
    return d;
  }
  // Second pass: the squared deviations from the means.
  detail::for_each_block(blocks, [&](std::size_t b) {
    double block_ss[4] = {0, 0, 0, 0};
    range(b, [&](const double* f) {
      for (int k = 0; k < 4; ++k) block_ss[k] += (f[k] - mean[k]) * (f[k] - mean[k]);
    });
    std::copy(block_ss, block_ss + 4, part[b].ss);
  });
  double ss[4] = {0, 0, 0, 0};
  for (const Part& p : part)
    for (int k = 0; k < 4; ++k) ss[k] += p.ss[k];
  for (int k = 0; k < 4; ++k) c[k]->std = std::sqrt(ss[k] / (count - 1));
  return d;
}

}  // namespace coreg
