#pragma once
// Held-out residuals and errors against a known transform: what keeps a method that only fits
// its own points from looking better than it is.
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

#include "coreg/registration/estimation.hpp"

namespace coreg {

struct TransformError {
  double rotation_deg = 0;    ///< angle of R_estimate * transpose(R_truth)
  double translation_mm = 0;  ///< |t_estimate - t_truth|
};
TransformError transform_error(const Eigen::Isometry3d& estimate, const Eigen::Isometry3d& truth);

/// The fold (0 .. k-1) of each of n items: a seeded random permutation dealt out in turn, so
/// that fold sizes differ by at most one. The same seed gives the same folds on every platform.
/// Throws InputError unless 2 <= k <= n.
std::vector<int> make_folds(std::size_t n, int k, std::uint64_t seed);

struct CrossValidation {
  /// Per pair |T_f * source_i - target_i| (mm), T_f fitted (with the settings' rejection) on
  /// every fold but pair i's; NaN where that fit gave no usable transform.
  Eigen::VectorXd residual_mm;
  /// Per pair source_i - inverse(T_f) * target_i (mm, source frame): for compensate's pairs the
  /// held-out e'_i of Table 2; NaN where the fold's fit failed.
  Eigen::Matrix3Xd source_residual;
  int folds = 0;
  int failed = 0;      ///< folds whose fit gave no usable (or an ill-conditioned) transform
  std::string detail;  ///< why the first failed fold failed
};

/// k-fold cross-validation of an estimator on paired points.
/// `covariances`: each fold's fit weighted by its pairs' (estimate_rigid).
CrossValidation cross_validate(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                               const EstimationSettings& settings, int k, std::uint64_t seed,
                               const PairCovariances* covariances = nullptr);

}  // namespace coreg
