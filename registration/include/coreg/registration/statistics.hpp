#pragma once
// The statistics of the paper's Tables 1 and 2, for every report, figure and comparison.
#include <Eigen/Core>
#include <cstddef>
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

/// The middle value (the mean of the two middle values for an even count); NaN when empty.
double median(std::vector<double> v);

/// 1 - mean(eps_after) / mean(eps_before).
double reduction(const DeviationStats& before, const DeviationStats& after);

}  // namespace coreg
