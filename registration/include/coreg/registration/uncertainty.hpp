#pragma once
// How well paired points fix a rigid transform: the covariance of its six parameters from the
// fit (Gauss-Newton at the solution, isotropic residuals) and a seeded bootstrap over the pairs
// (percentile intervals), both for T itself or for a conjugate inverse(A) T A, as T_C is of C.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

namespace coreg {

/// Parameters (w, v) of a small rigid motion E x = exp(w) x + v (w: rotation vector, rad; v: mm)
/// that takes the estimate to a nearby transform, T' = E * T, in the frame T maps into.
struct RigidUncertainty {
  std::size_t n = 0;    ///< pairs
  double sigma_mm = 0;  ///< per-coordinate residual standard deviation, sqrt(SSR / (3n - 6))
  /// A fit weighted by measurement covariances: sqrt(chi2 / (3n - 6)), the factor by which the
  /// residuals exceed what the covariances say (1 when they say it right); 0 otherwise.
  double unit_weight_sd = 0;
  /// Covariance of (w_x, w_y, w_z, v_x, v_y, v_z): sigma^2 (J^T J)^-1 (rad, mm).
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 1> std_dev =
      Eigen::Matrix<double, 6, 1>::Zero();  ///< its diagonal's roots
  int bootstrap = 0;                        ///< resamples (0: none)
  std::uint64_t seed = 0;
  double level = 0.95;  ///< of the intervals
  /// Percentile interval of each parameter over the resamples' fits (rad, mm).
  Eigen::Matrix<double, 6, 1> lower = Eigen::Matrix<double, 6, 1>::Zero();
  Eigen::Matrix<double, 6, 1> upper = Eigen::Matrix<double, 6, 1>::Zero();
  double rotation_deg = 0;    ///< the level's quantile of the resamples' rotation angle from T
  double translation_mm = 0;  ///< likewise of |v|
};

/// The uncertainty of T (target_i = T source_i, fitted by least squares) from the pairs with
/// keep[i] (all when null), reported for inverse(A) T A. Each bootstrap resample weighs every one
/// of those pairs by a Poisson(1) count (the Poisson bootstrap; SplitMix64 keyed by `seed`, the
/// resample and the pair's place among them: the same on every platform and thread count) and
/// refits them by weighted least squares. A weighted fit (`weight`, one per pair: a robust
/// kernel's final weights) is judged as the weighted least-squares fit at those weights: sigma
/// the deviation of unit weight sqrt(sum w r^2 / (3n - 6)), the covariance sigma^2 (J^T W J)^-1,
/// each resample weighing a pair by its weight times its count. Throws std::invalid_argument for
/// fewer than 3 pairs.
RigidUncertainty rigid_uncertainty(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                                   const std::vector<bool>* keep, const Eigen::Isometry3d& T,
                                   const Eigen::Isometry3d& A, int bootstrap, std::uint64_t seed,
                                   double level = 0.95, const Eigen::VectorXd* weight = nullptr);

struct PairCovariances;

/// The same for T fitted by fit_mahalanobis with the measurements' covariances `cov`: the
/// covariance max(1, unit_weight_sd)^2 (sum J^T W J)^-1, and each bootstrap resample one
/// Gauss-Newton step from T with its Poisson counts.
RigidUncertainty rigid_uncertainty(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                                   const std::vector<bool>* keep, const PairCovariances& cov,
                                   const Eigen::Isometry3d& T, const Eigen::Isometry3d& A,
                                   int bootstrap, std::uint64_t seed, double level = 0.95);

/// (w, v) of E = T' * inverse(T): the motion that takes T to T'.
Eigen::Matrix<double, 6, 1> motion_between(const Eigen::Isometry3d& T, const Eigen::Isometry3d& T2);

}  // namespace coreg
