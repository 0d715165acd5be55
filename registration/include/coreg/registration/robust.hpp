#pragma once
// Robust paired fits: M-estimators solved by iteratively reweighted least squares (each step
// coreg's closed-form weighted Kabsch), and graduated non-convexity for the truncated least
// squares cost (Yang, Antonante, Tzoumas and Carlone 2020), which needs no initial guess. Beside
// the rejection rules (rejection.hpp): a rule keeps or drops a pair, a kernel weighs it by its
// residual.
#include <Eigen/Geometry>
#include <string>

#include "coreg/registration/outcome.hpp"

namespace coreg {

enum class RobustKernel {
  None,
  Huber,         ///< w = 1 for r <= K, K / r above: convex, the least-squares fit's start is enough
  Cauchy,        ///< w = 1 / (1 + (r/K)^2)
  GemanMcClure,  ///< w = 1 / (1 + (r/K)^2)^2
  Tukey,         ///< w = (1 - (r/K)^2)^2 for r < K, 0 above (Tukey's biweight)
  Gnc,           ///< truncated least squares at K, by graduated non-convexity: w ends 0 or 1
};

struct RobustSettings {
  RobustKernel kernel = RobustKernel::None;
  /// The kernel's scale K (mm): the residual where a pair starts to count less (huber, cauchy,
  /// geman-mcclure) or no more (tukey, gnc). gnc: 0 takes K from the data (see fit_robust).
  double scale_mm = 0;
  int max_iterations = 200;  ///< reweighting steps (gnc: all its stages together)
  /// Pairs whose final weight is below this are reported as left out (inlier false).
  double zero_weight = 0.01;
  bool active() const { return kernel != RobustKernel::None; }
  void validate() const;
};

/// "none", "huber:K", "cauchy:K", "geman-mcclure:K", "tukey:K" (K in mm, > 0), "gnc" or "gnc:K";
/// throws InputError naming the spec otherwise.
RobustSettings parse_robust(const std::string& spec);
/// The spec that makes it again ("cauchy:2", "gnc").
std::string robust_name(const RobustSettings& r);
/// The kinds and what their value is, for help texts and messages.
std::string robust_kinds();

/// The weight of a pair with residual r (mm) under the kernel at scale K: the IRLS weight
/// rho'(r) / r of its cost rho (gnc: the truncated cost's, 1 below K and 0 above).
double robust_weight(RobustKernel kernel, double r, double K);

/// The T minimising sum w_i |T s_i - t_i|^2 (no scale, no reflection), the weights' moments
/// summed about the first pair of positive weight, then a 3x3 SVD. Throws std::invalid_argument
/// on sizes that differ or no positive weight.
Eigen::Isometry3d weighted_kabsch(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                                  const Eigen::VectorXd& weights);

struct RobustFit {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  Eigen::VectorXd weight;       ///< each pair's final weight, 0 to 1
  Eigen::VectorXd residual_mm;  ///< |T s_i - t_i| at the final T
  double scale_mm = 0;          ///< the K used (gnc: as given or as found)
  int iterations = 0;           ///< weighted fits after the least-squares start
  Termination termination = Termination::Failed;
  std::string detail;
};

/// The robust fit of target_i ~ T source_i, from the least-squares fit of every pair: reweighted
/// until the way left (the last step, the farthest pair's move, times rate / (1 - rate), the rate
/// that of successive steps) is below 1e-13 of the pairs' extent (at least 1e-15 of the largest
/// coordinate, its round-off), or at
/// max_iterations (Termination::MaxIterations, said in detail). gnc raises its
/// control parameter mu from the convex surrogate by 1.4 a step until every weight is 0 or 1,
/// then refits the pairs below K until that set is stable; with no K given, K is 4.03 robust
/// standard deviations (99.9 % of a 3-D Gaussian's residuals; the deviation from the median
/// residual of the pairs kept, / 1.538), found again from each stage's pairs until they are
/// stable. Fewer than 3 pairs of positive weight end as TooFewCorrespondences.
RobustFit fit_robust(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                     const RobustSettings& settings);

}  // namespace coreg
