#pragma once
// The crop trials of issue 28, shared by tests/test_global.cpp and bench/global_vs_open3d: two
// overlapping crops of one real frame, the source moved by a seeded random rotation (uniform
// over all rotations) and a 1 m shift, both with Gaussian noise. Header-only, portable draws
// (std::mt19937_64's bits turned into numbers here, not by a library's distributions).
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

namespace coreg::test {

class CropRng {
 public:
  explicit CropRng(std::uint64_t seed) : g_(seed) {}
  double uniform() { return static_cast<double>(g_() >> 11) * 0x1.0p-53; }  // [0, 1)
  double normal() {  // Box-Muller, one of the pair
    const double u = 1 - uniform(), v = uniform();
    return std::sqrt(-2 * std::log(u)) * std::cos(2 * kPi * v);
  }
  Eigen::Vector3d normal3() {
    const double x = normal(), y = normal(), z = normal();
    return {x, y, z};
  }
  /// Shoemake's uniform random unit quaternion: a rotation uniform over SO(3).
  Eigen::Matrix3d rotation() {
    const double u1 = uniform(), u2 = uniform(), u3 = uniform();
    const double a = std::sqrt(1 - u1), b = std::sqrt(u1);
    const Eigen::Quaterniond q(b * std::cos(2 * kPi * u3), a * std::sin(2 * kPi * u2),
                               a * std::cos(2 * kPi * u2), b * std::sin(2 * kPi * u3));
    return q.normalized().toRotationMatrix();
  }
  static constexpr double kPi = 3.14159265358979323846;

 private:
  std::mt19937_64 g_;
};

struct CropTrial {
  Eigen::Matrix3Xd source, target;  ///< mm
  Eigen::Isometry3d T_target_source = Eigen::Isometry3d::Identity();  ///< the truth
};

/// Crops along x: the source the lowest share L of the points by x, the target the highest L,
/// L = 1 / (2 - overlap), so that the common slab is `overlap` of each crop. The source is then
/// moved by a uniform random rotation and a `shift_mm` shift in a uniform random direction;
/// every point of both gets `noise_mm` Gaussian noise per axis. Every `stride`-th point is kept.
inline CropTrial crop_trial(const Eigen::Matrix3Xd& frame, double overlap, std::uint64_t seed,
                            double shift_mm = 1000, double noise_mm = 1, int stride = 1) {
  std::vector<double> x(static_cast<std::size_t>(frame.cols()));
  for (Eigen::Index i = 0; i < frame.cols(); ++i) x[static_cast<std::size_t>(i)] = frame(0, i);
  std::sort(x.begin(), x.end());
  const double L = 1 / (2 - overlap);
  const auto at = [&](double q) { return x[static_cast<std::size_t>(q * static_cast<double>(x.size() - 1))]; };
  const double hi_source = at(L), lo_target = at(1 - L);
  CropRng rng(seed);
  Eigen::Isometry3d M = Eigen::Isometry3d::Identity();
  M.linear() = rng.rotation();
  M.translation() = shift_mm * rng.normal3().normalized();
  std::vector<Eigen::Vector3d> s, t;
  for (Eigen::Index i = 0; i < frame.cols(); i += stride) {
    const Eigen::Vector3d p = frame.col(i);
    if (p.x() <= hi_source) s.push_back(M * p + noise_mm * rng.normal3());
    if (p.x() >= lo_target) t.push_back(p + noise_mm * rng.normal3());
  }
  CropTrial c;
  c.source.resize(3, static_cast<Eigen::Index>(s.size()));
  c.target.resize(3, static_cast<Eigen::Index>(t.size()));
  for (std::size_t i = 0; i < s.size(); ++i) c.source.col(static_cast<Eigen::Index>(i)) = s[i];
  for (std::size_t i = 0; i < t.size(); ++i) c.target.col(static_cast<Eigen::Index>(i)) = t[i];
  c.T_target_source = M.inverse();
  return c;
}

}  // namespace coreg::test
