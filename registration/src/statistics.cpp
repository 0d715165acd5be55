#include "coreg/registration/statistics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace coreg {
namespace {

ComponentStats stats_of(const Eigen::Ref<const Eigen::RowVectorXd>& v) {
  ComponentStats s;
  const auto n = v.size();
  s.mean = v.mean();
  s.min = v.minCoeff();
  s.max = v.maxCoeff();
  if (n < 2) {
    s.std = std::numeric_limits<double>::quiet_NaN();
  } else {
    // Two passes: the mean first, then the squared deviations from it.
    const double ss = (v.array() - s.mean).square().sum();
    s.std = std::sqrt(ss / static_cast<double>(n - 1));
  }
  return s;
}

}  // namespace

DeviationStats deviation_stats(const Eigen::Matrix3Xd& e) {
  if (e.cols() == 0) throw std::invalid_argument("deviation_stats: no deviations");
  DeviationStats d;
  d.n = static_cast<std::size_t>(e.cols());
  d.x = stats_of(e.row(0));
  d.y = stats_of(e.row(1));
  d.z = stats_of(e.row(2));
  d.eps = stats_of(e.colwise().norm());
  return d;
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
