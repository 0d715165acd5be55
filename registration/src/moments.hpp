// The first and second moments of paired points, summed in double precision about a reference
// pair, and the least-squares rigid transform they fix (Arun et al. 1987, Umeyama 1991, no scale,
// reflection excluded). Shared by coreg's paired estimator (kabsch) and its ICP step.
#pragma once

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <cstddef>

namespace coreg::detail {

struct PairMoments {
  // Sums of a = source - a0, b = target - b0 and of b a^T, as scalars (the compiler keeps them
  // in registers; Eigen's 3-vectors would not vectorise).
  // A weighted pair adds w a, w b and w b a^T; `weight` is the sum of the weights (n for
  // unweighted pairs), `n` the count of pairs.
  double sa[3] = {0, 0, 0}, sb[3] = {0, 0, 0}, sba[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
  double weight = 0;
  std::size_t n = 0;

  void add(const double a[3], const double b[3]) {
    for (int r = 0; r < 3; ++r) {
      sa[r] += a[r];
      sb[r] += b[r];
      for (int c = 0; c < 3; ++c) sba[3 * r + c] += b[r] * a[c];
    }
    weight += 1;
    ++n;
  }
  void add(const double a[3], const double b[3], double w) {
    for (int r = 0; r < 3; ++r) {
      sa[r] += w * a[r];
      sb[r] += w * b[r];
      for (int c = 0; c < 3; ++c) sba[3 * r + c] += w * b[r] * a[c];
    }
    weight += w;
    ++n;
  }
  void merge(const PairMoments& o) {
    for (int k = 0; k < 3; ++k) sa[k] += o.sa[k], sb[k] += o.sb[k];
    for (int k = 0; k < 9; ++k) sba[k] += o.sba[k];
    weight += o.weight;
    n += o.n;
  }
  // The T minimising sum w_i |T (a0 + a_i) - (b0 + b_i)|^2; identity for no weight.
  Eigen::Isometry3d solve(const Eigen::Vector3d& a0, const Eigen::Vector3d& b0) const {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    if (!(weight > 0)) return T;
    const double w = 1.0 / weight;
    const Eigen::Vector3d ma = Eigen::Vector3d(sa[0], sa[1], sa[2]) * w;
    const Eigen::Vector3d mb = Eigen::Vector3d(sb[0], sb[1], sb[2]) * w;
    Eigen::Matrix3d H;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) H(r, c) = sba[3 * r + c] * w - mb[r] * ma[c];
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
    if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) D(2, 2) = -1;
    const Eigen::Matrix3d R = svd.matrixU() * D * svd.matrixV().transpose();
    T.linear() = R;
    T.translation() = (mb + b0) - R * (ma + a0);
    return T;
  }
};

}  // namespace coreg::detail
