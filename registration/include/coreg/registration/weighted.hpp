#pragma once
// Fits weighted by each measurement's own uncertainty: a covariance for every measured point
// (from per-point sigma columns, or a laser tracker's range and angle model), and the rigid
// transform that minimises the pairs' Mahalanobis distances.
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "coreg/registration/outcome.hpp"

namespace coreg {

/// Each pair's two measurement covariances (mm^2) in the pairs' frame: one 3x3 a point, or
/// empty for a side measured without one (it then counts as exact).
struct PairCovariances {
  std::vector<Eigen::Matrix3d> source, target;
  bool empty() const { return source.empty() && target.empty(); }
  /// Throws InputError unless each side is empty or has n finite, symmetric, positive
  /// semi-definite matrices, and every pair's sum is positive definite.
  void validate(std::size_t n) const;
  /// The covariances of the pairs with keep[i].
  PairCovariances select(const std::vector<bool>& keep) const;
  /// Every matrix turned by R: R S R^T (a change of frame).
  PairCovariances rotated(const Eigen::Matrix3d& R) const;
};

/// A laser tracker's uncertainty: `range_sigma_mm` along its line of sight and
/// `angle_sigma_urad` (micro-radians, that is micrometres per metre) across it, about the
/// tracker at `origin` (the frame's origin: the tracker's own frame S).
struct TrackerUncertainty {
  double range_sigma_mm = 0;
  double angle_sigma_urad = 0;
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
};

/// "R,A": R mm, A micro-radians; throws InputError naming `flag` otherwise.
TrackerUncertainty parse_tracker_uncertainty(const std::string& spec, const std::string& flag);

/// The covariance (mm^2, frame of p) of a point measured at p: sigma_R^2 u u^T along the line of
/// sight u and (d sigma_A)^2 across it, d the distance from the tracker.
Eigen::Matrix3d tracker_covariance(const Eigen::Vector3d& p, const TrackerUncertainty& t);

struct MahalanobisFit {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  int iterations = 0;  ///< Gauss-Newton steps after the least-squares start
  Termination termination = Termination::Failed;
  std::string detail;
  double chi2 = 0;  ///< sum of r_i^T W_i r_i at T (each pair's squared Mahalanobis distance)
  Eigen::VectorXd distance;  ///< each pair's Mahalanobis distance sqrt(r^T W r) at T
};

/// The rigid T minimising sum c_i r_i^T W_i r_i, r_i = T s_i - t_i, W_i = (R S_i R^T + T_i)^-1
/// with the solution's own rotation R (S_i, T_i: the pair's source and target covariances), each
/// pair counted `counts[i]` times (all once when null). Gauss-Newton from `start` (kabsch when
/// null), the weights formed again from each step's rotation; converged when a step moves no
/// pair by more than 1e-12 of the pairs' extent (at least 1e-9 mm), else MaxIterations at
/// `max_iterations`. Throws std::invalid_argument for sizes that differ.
MahalanobisFit fit_mahalanobis(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                               const PairCovariances& cov, const double* counts = nullptr,
                               const Eigen::Isometry3d* start = nullptr, int max_iterations = 50);

/// Each pair's Mahalanobis distance sqrt(r^T W r) at T, W = (R S R^T + T)^-1 (R: T's rotation).
Eigen::VectorXd mahalanobis_distances(const Eigen::Matrix3Xd& source,
                                      const Eigen::Matrix3Xd& target, const PairCovariances& cov,
                                      const Eigen::Isometry3d& T);

/// The Gauss-Newton terms of pairs i0 .. i0 + len - 1 at T for the motion about `about` (E x =
/// exp(w) (x - about) + about + v): per pair the upper triangle of J^T W J, row by row (21), then
/// J^T W r (6), into out (kGaussNewtonTerms a pair). Summed with counts they make one step.
constexpr int kGaussNewtonTerms = 27;
void gauss_newton_terms(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                        const PairCovariances& cov, const Eigen::Isometry3d& T,
                        const Eigen::Vector3d& about, Eigen::Index i0, Eigen::Index len,
                        double* out);
/// The step those summed terms give: exp(w) about `about`, + v, applied to T.
Eigen::Isometry3d gauss_newton_update(const double* sums, const Eigen::Isometry3d& T,
                                      const Eigen::Vector3d& about);

/// Sum J_i^T W_i J_i over the pairs (counts as above) for the motion E T of T (E x = exp(w) x +
/// v about `about`): the normal matrix of the fit, whose inverse is the covariance of (w, v) when
/// the covariances are right.
Eigen::Matrix<double, 6, 6> mahalanobis_normal(const Eigen::Matrix3Xd& source,
                                               const PairCovariances& cov,
                                               const Eigen::Isometry3d& T,
                                               const Eigen::Vector3d& about,
                                               const double* counts = nullptr);

}  // namespace coreg
