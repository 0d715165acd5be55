#include "coreg/registration/statistics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <thread>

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
  auto run = [&](std::size_t k) {
    for (std::size_t b = blocks * k / t; b < blocks * (k + 1) / t; ++b) fn(b);
  };
  std::vector<std::thread> pool;
  for (std::size_t k = 1; k < t; ++k) pool.emplace_back(run, k);
  run(0);
  for (auto& th : pool) th.join();
}

}  // namespace detail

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
