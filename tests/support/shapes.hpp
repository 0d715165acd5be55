#pragma once
// Surfaces whose free motions are known in closed form, sampled at random with seeded noise: a
// sphere (every turn about its centre), a cylinder (the turn about its axis and, being long, the
// slide along it), a plane (the slides within it and the turn about its normal), a corridor of
// two walls and a floor (the slide along it), and a bumpy closed surface that fixes all six.
// Header-only; portable draws (support.hpp).
#include <Eigen/Geometry>
#include <cmath>
#include <random>
#include <string>

#include "support/support.hpp"

namespace coreg::test {

struct Shape {
  std::string name;
  Eigen::Matrix3Xd points;  ///< mm
};

inline Eigen::Matrix3Xd with_noise(Eigen::Matrix3Xd p, double sigma, std::mt19937_64& g) {
  for (Eigen::Index i = 0; i < p.cols(); ++i)
    for (int k = 0; k < 3; ++k) p(k, i) += sigma * normal(g);
  return p;
}

/// A sphere of radius r about the origin.
inline Eigen::Matrix3Xd sphere(Eigen::Index n, double r, std::mt19937_64& g) {
  Eigen::Matrix3Xd p(3, n);
  for (Eigen::Index i = 0; i < n; ++i) p.col(i) = r * random_unit(g);
  return p;
}

/// A cylinder of radius r and length h along z, centred at the origin (no caps).
inline Eigen::Matrix3Xd cylinder(Eigen::Index n, double r, double h, std::mt19937_64& g) {
  Eigen::Matrix3Xd p(3, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double a = uniform(g, 0, 2 * kPi);
    p.col(i) = Eigen::Vector3d(r * std::cos(a), r * std::sin(a), uniform(g, -h / 2, h / 2));
  }
  return p;
}

/// A square of side a in the plane z = 0.
inline Eigen::Matrix3Xd plane(Eigen::Index n, double a, std::mt19937_64& g) {
  Eigen::Matrix3Xd p(3, n);
  for (Eigen::Index i = 0; i < n; ++i)
    p.col(i) = Eigen::Vector3d(uniform(g, -a / 2, a / 2), uniform(g, -a / 2, a / 2), 0);
  return p;
}

/// A corridor along x: walls at y = +-w/2 from z = 0 to h and the floor z = 0 between them,
/// length L; each point on a wall or the floor in proportion to its area.
inline Eigen::Matrix3Xd corridor(Eigen::Index n, double w, double h, double L,
                                 std::mt19937_64& g) {
  Eigen::Matrix3Xd p(3, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double x = uniform(g, -L / 2, L / 2), u = uniform(g, 0, 2 * h + w);
    if (u < h)
      p.col(i) = Eigen::Vector3d(x, -w / 2, u);
    else if (u < 2 * h)
      p.col(i) = Eigen::Vector3d(x, w / 2, u - h);
    else
      p.col(i) = Eigen::Vector3d(x, u - 2 * h - w / 2, 0);
  }
  return p;
}

/// A closed, bumpy, asymmetric surface: an ellipsoid 240 x 160 x 100 mm with ripples, whose
/// shape fixes every one of the six degrees of freedom.
inline Eigen::Matrix3Xd bumpy_surface(Eigen::Index n, std::mt19937_64& g) {
  Eigen::Matrix3Xd p(3, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Vector3d u = random_unit(g);
    const double r =
        1 + 0.12 * std::sin(3 * u.x() + 1) * std::cos(2 * u.y()) + 0.08 * u.z() * u.x();
    p.col(i) = Eigen::Vector3d(120 * u.x(), 80 * u.y(), 50 * u.z()) * r;
  }
  return p;
}

/// A turn of `deg` about `axis` through `point`, then a shift.
inline Eigen::Isometry3d motion(const Eigen::Vector3d& axis, double deg,
                                const Eigen::Vector3d& shift = Eigen::Vector3d::Zero(),
                                const Eigen::Vector3d& point = Eigen::Vector3d::Zero()) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(deg * kPi / 180, axis.normalized()).toRotationMatrix();
  T.translation() = point - T.linear() * point + shift;
  return T;
}

}  // namespace coreg::test
