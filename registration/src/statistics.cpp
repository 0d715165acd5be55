#include "coreg/registration/statistics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace coreg {

DeviationStats deviation_stats(const Eigen::Matrix3Xd& e) {
  return deviation_stats_of(static_cast<std::size_t>(e.cols()), [&](std::size_t i) {
    return Eigen::Vector3d(e.col(static_cast<Eigen::Index>(i)));
  });
}

double reduction(const DeviationStats& before, const DeviationStats& after) {
  return 1.0 - after.eps.mean / before.eps.mean;
}

double median(std::vector<double> v) {
  const std::size_t n = v.size();
  if (n == 0) return std::numeric_limits<double>::quiet_NaN();
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(n / 2);
  std::nth_element(v.begin(), mid, v.end());
  if (n % 2) return *mid;
  return 0.5 * (*std::max_element(v.begin(), mid) + *mid);
}

}  // namespace coreg
