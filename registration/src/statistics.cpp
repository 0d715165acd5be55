#include "coreg/registration/statistics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <thread>

#include "coreg/core/parallel.hpp"

namespace coreg {

DeviationStats deviation_stats(const Eigen::Matrix3Xd& e) {
  return deviation_stats_of(static_cast<std::size_t>(e.cols()), [&](std::size_t i) {
    return Eigen::Vector3d(e.col(static_cast<Eigen::Index>(i)));
  });
}

namespace detail {

void for_each_block(std::size_t blocks, const std::function<void(std::size_t)>& fn) {
  const std::size_t t =
      std::min<std::size_t>(blocks / 2, std::max(1u, std::thread::hardware_concurrency()));
  if (t <= 1) {
    for (std::size_t b = 0; b < blocks; ++b) fn(b);
    return;
  }
  parallel_chunks(blocks, static_cast<int>(t), 1, [&](std::size_t b, std::size_t e) {
    for (std::size_t k = b; k < e; ++k) fn(k);
  });
}

}  // namespace detail

double reduction(const DeviationStats& before, const DeviationStats& after) {
  if (!(before.eps.mean > 0)) return std::numeric_limits<double>::quiet_NaN();  // nothing to reduce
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
