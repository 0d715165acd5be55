#include "coreg/registration/validation.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>

#include "coreg/core/error.hpp"

namespace coreg {

TransformError transform_error(const Eigen::Isometry3d& estimate, const Eigen::Isometry3d& truth) {
  TransformError e;
  const Eigen::Matrix3d d = estimate.linear() * truth.linear().transpose();
  // acos of (trace - 1) / 2 loses half the digits near 0; atan2 of the axis part keeps them.
  const Eigen::Vector3d axis(d(2, 1) - d(1, 2), d(0, 2) - d(2, 0), d(1, 0) - d(0, 1));
  e.rotation_deg =
      std::atan2(0.5 * axis.norm(), 0.5 * (d.trace() - 1)) * 180.0 / 3.14159265358979323846;
  e.translation_mm = (estimate.translation() - truth.translation()).norm();
  return e;
}

std::vector<int> make_folds(std::size_t n, int k, std::uint64_t seed) {
  if (k < 2 || static_cast<std::size_t>(k) > n)
    throw InputError("--folds: " + std::to_string(k) + " folds need at least 2 and at most the " +
                     std::to_string(n) + " pairs");
  // A permutation from sorting by 64-bit draws (ties by index): portable, unlike std::shuffle.
  std::mt19937_64 g(seed);
  std::vector<std::uint64_t> key(n);
  for (auto& x : key) x = g();
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return key[a] != key[b] ? key[a] < key[b] : a < b;
  });
  std::vector<int> fold(n);
  for (std::size_t i = 0; i < n; ++i)
    fold[order[i]] = static_cast<int>(i % static_cast<std::size_t>(k));
  return fold;
}

CrossValidation cross_validate(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                               const EstimationSettings& settings, int k, std::uint64_t seed) {
  const auto n = static_cast<std::size_t>(source.cols());
  const std::vector<int> fold = make_folds(n, k, seed);
  CrossValidation cv;
  cv.folds = k;
  cv.residual_mm =
      Eigen::VectorXd::Constant(source.cols(), std::numeric_limits<double>::quiet_NaN());
  cv.source_residual =
      Eigen::Matrix3Xd::Constant(3, source.cols(), std::numeric_limits<double>::quiet_NaN());
  for (int f = 0; f < k; ++f) {
    std::vector<Eigen::Index> train, test;
    for (std::size_t i = 0; i < n; ++i)
      (fold[i] == f ? test : train).push_back(static_cast<Eigen::Index>(i));
    const RegistrationResult r =
        estimate_rigid(source(Eigen::all, train), target(Eigen::all, train), settings);
    // A fold's fit that its own data do not determine predicts nothing (unless the caller
    // takes ill-conditioned fits).
    const bool ill = r.usable() && r.posedness.ill_conditioned &&
                     !settings.posedness.allow_ill_conditioned;
    if (!r.usable() || ill) {
      if (cv.failed++ == 0)
        cv.detail = "fold " + std::to_string(f + 1) + ": " + (ill ? r.posedness.message : r.detail);
      continue;
    }
    const Eigen::Isometry3d inv = r.T_target_source.inverse();
    for (Eigen::Index i : test) {
      cv.residual_mm[i] = (r.T_target_source * source.col(i) - target.col(i)).norm();
      cv.source_residual.col(i) = source.col(i) - inv * target.col(i);
    }
  }
  return cv;
}

}  // namespace coreg
