// The cross-product matrix [v]x, with [v]x u = v x u: the Jacobian of a small turn w applied to a
// point, d(exp(w) x)/dw = -[x]x at w = 0.
#pragma once

#include <Eigen/Core>

namespace coreg::detail {

inline Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d S;
  S << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return S;
}

}  // namespace coreg::detail
