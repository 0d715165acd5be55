#pragma once
// Test helpers: seeded random transforms and point sets, and comparisons that print both values
// and their difference.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cstdint>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace coreg::test {

constexpr double kPi = 3.14159265358979323846;

/// Uniform in [lo, hi) from a mt19937_64 (portable, unlike std::uniform_real_distribution).
inline double uniform(std::mt19937_64& g, double lo, double hi) {
  return lo + (hi - lo) * (static_cast<double>(g() >> 11) * (1.0 / 9007199254740992.0));
}

/// A standard normal draw (Box-Muller, portable).
inline double normal(std::mt19937_64& g) {
  const double u = 1 - uniform(g, 0, 1);  // (0, 1]
  const double v = uniform(g, 0, 1);
  return std::sqrt(-2 * std::log(u)) * std::cos(2 * kPi * v);
}

inline Eigen::Vector3d random_unit(std::mt19937_64& g) {
  // Uniform on the sphere: z uniform in [-1, 1], azimuth uniform.
  const double z = uniform(g, -1, 1);
  const double phi = uniform(g, 0, 2 * kPi);
  const double r = std::sqrt(1 - z * z);
  return {r * std::cos(phi), r * std::sin(phi), z};
}

/// A rigid transform with a rotation angle in [0, max_angle_deg] about a random axis and a
/// translation of up to `max_translation` per axis.
inline Eigen::Isometry3d random_transform(std::mt19937_64& g, double max_angle_deg,
                                          double max_translation) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  // Axis, then angle; translation z, y, x: one order on every compiler (the order GCC gave the
  // one-expression forms, whose arguments C++ may evaluate in any order).
  const Eigen::Vector3d axis = random_unit(g);
  const double angle = uniform(g, 0, max_angle_deg) * kPi / 180;
  T.linear() = Eigen::AngleAxisd(angle, axis).toRotationMatrix();
  const double z = uniform(g, -1, 1);
  const double y = uniform(g, -1, 1);
  const double x = uniform(g, -1, 1);
  T.translation() = Eigen::Vector3d(x, y, z) * max_translation;
  return T;
}

inline Eigen::Matrix3Xd random_points(std::mt19937_64& g, Eigen::Index n, double half_size) {
  Eigen::Matrix3Xd p(3, n);
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index k = 0; k < 3; ++k) p(k, i) = uniform(g, -half_size, half_size);
  return p;
}

/// Largest element-wise difference of the rotations and of the translations.
inline ::testing::AssertionResult near_transform(const Eigen::Isometry3d& actual,
                                                 const Eigen::Isometry3d& expected, double rot_tol,
                                                 double trans_tol) {
  const double dr = (actual.linear() - expected.linear()).cwiseAbs().maxCoeff();
  const double dt = (actual.translation() - expected.translation()).cwiseAbs().maxCoeff();
  if (dr <= rot_tol && dt <= trans_tol && actual.matrix().allFinite())
    return ::testing::AssertionSuccess();
  std::ostringstream o;
  o.precision(17);
  o << "\nactual:\n"
    << actual.matrix() << "\nexpected:\n"
    << expected.matrix() << "\nrotation difference " << dr << " (tolerance " << rot_tol
    << "), translation difference " << dt << " (tolerance " << trans_tol << ")";
  return ::testing::AssertionFailure() << o.str();
}

// Horn (1987): the rotation is the eigenvector of the largest eigenvalue of a 4x4 matrix.
inline Eigen::Isometry3d horn(const Eigen::Matrix3Xd& a, const Eigen::Matrix3Xd& b) {
  const Eigen::Vector3d ca = a.rowwise().mean();
  const Eigen::Vector3d cb = b.rowwise().mean();
  const Eigen::Matrix3d S = (a.colwise() - ca) * (b.colwise() - cb).transpose();
  Eigen::Matrix4d N;
  N << S(0, 0) + S(1, 1) + S(2, 2), S(1, 2) - S(2, 1), S(2, 0) - S(0, 2), S(0, 1) - S(1, 0),
      S(1, 2) - S(2, 1), S(0, 0) - S(1, 1) - S(2, 2), S(0, 1) + S(1, 0), S(2, 0) + S(0, 2),
      S(2, 0) - S(0, 2), S(0, 1) + S(1, 0), -S(0, 0) + S(1, 1) - S(2, 2), S(1, 2) + S(2, 1),
      S(0, 1) - S(1, 0), S(2, 0) + S(0, 2), S(1, 2) + S(2, 1), -S(0, 0) - S(1, 1) + S(2, 2);
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> es(N);
  const Eigen::Vector4d q = es.eigenvectors().col(3);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(q[0], q[1], q[2], q[3]).toRotationMatrix();
  T.translation() = cb - T.linear() * ca;
  return T;
}

/// Angle of the rotation between two transforms, in degrees.
inline double angle_between_deg(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle() * 180 / kPi;
}

/// The fields of a delimited line, '\r' dropped (the IPA dataset's ';' lines, read without coreg).
inline std::vector<std::string> split_fields(const std::string& line, char delimiter) {
  std::vector<std::string> f(1);
  for (const char c : line) {
    if (c == delimiter)
      f.emplace_back();
    else if (c != '\r')
      f.back() += c;
  }
  return f;
}

/// A number written with a decimal comma or point.
inline double comma_number(std::string s) {
  std::replace(s.begin(), s.end(), ',', '.');
  return std::stod(s);
}

}  // namespace coreg::test
