#include "coreg/core/pose.hpp"

#include <algorithm>
#include <cmath>

namespace coreg {
namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
}  // namespace

Eigen::Matrix3d rotation_from_deg(const Eigen::Vector3d& abg) {
  return (Eigen::AngleAxisd(abg.z() * kDeg, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(abg.y() * kDeg, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(abg.x() * kDeg, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

Eigen::Vector3d rotation_to_deg(const Eigen::Matrix3d& R) {
  // R = Rz(g) Ry(b) Rx(a): R(2,0) = -sin b, R(2,1) = cos b sin a, R(2,2) = cos b cos a,
  // R(1,0) = sin g cos b, R(0,0) = cos g cos b.
  const double cb = std::hypot(R(0, 0), R(1, 0));
  const double beta = std::atan2(-R(2, 0), cb);
  double alpha = 0.0;
  double gamma = 0.0;
  if (cb > 1e-12) {
    alpha = std::atan2(R(2, 1), R(2, 2));
    gamma = std::atan2(R(1, 0), R(0, 0));
  } else {
    // Gimbal lock: only alpha - gamma (beta = +90) or alpha + gamma (beta = -90) is defined.
    // With alpha = 0: R(0,1) = -sin g, R(1,1) = cos g.
    gamma = std::atan2(-R(0, 1), R(1, 1));
  }
  return Eigen::Vector3d(alpha, beta, gamma) / kDeg;
}

Eigen::Isometry3d pose_from_deg(const Eigen::Vector3d& t, const Eigen::Vector3d& abg) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = rotation_from_deg(abg);
  T.translation() = t;
  return T;
}

Eigen::Isometry3d pose_from_kuka(const Eigen::Matrix<double, 6, 1>& p) {
  return pose_from_deg(p.head<3>(), Eigen::Vector3d(p[5], p[4], p[3]));
}

Eigen::Matrix<double, 6, 1> pose_to_kuka(const Eigen::Isometry3d& T) {
  const Eigen::Vector3d abg = rotation_to_deg(T.linear());
  Eigen::Matrix<double, 6, 1> p;
  p << T.translation(), abg.z(), abg.y(), abg.x();
  return p;
}

double rotation_defect(const Eigen::Matrix3d& R) {
  const double orth = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  return std::max(orth, std::abs(R.determinant() - 1.0));
}

}  // namespace coreg
