#include "spacing.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include "nearest.hpp"

namespace coreg::detail {

double point_spacing(const Eigen::Matrix3Xd& p) {
  const auto n = static_cast<std::size_t>(p.cols());
  const std::size_t stride = std::max<std::size_t>(1, n / 8000);
  // About the first point, so that clouds far from the origin keep their digits in floats.
  const Eigen::Vector3d origin = n ? Eigen::Vector3d(p.col(0)) : Eigen::Vector3d::Zero();
  std::vector<float> even;
  for (std::size_t i = 0; i < n; i += 2 * stride)
    for (int k = 0; k < 3; ++k)
      even.push_back(static_cast<float>(p(k, static_cast<Eigen::Index>(i)) - origin[k]));
  if (even.empty()) return 0;
  const NearestIndex index(even);
  std::vector<double> d;
  for (std::size_t i = stride; i < n; i += 2 * stride) {
    const Eigen::Vector3f q = (p.col(static_cast<Eigen::Index>(i)) - origin).cast<float>();
    float d2 = 0;
    if (index.nearest(q.data(), INFINITY, d2) >= 0 && d2 > 0) d.push_back(std::sqrt(d2));
  }
  if (d.empty()) return 0;
  std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
  return d[d.size() / 2];
}

}  // namespace coreg::detail
