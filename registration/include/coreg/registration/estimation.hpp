#pragma once
// Rigid transforms from paired points, through PCL's estimators, with outlier rejection through
// PCL's correspondence rejectors. Everything here speaks Eigen; PCL stays in the .cpp files.
#include <Eigen/Geometry>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "coreg/registration/geometry.hpp"
#include "coreg/registration/outcome.hpp"
#include "coreg/registration/posedness.hpp"
#include "coreg/registration/rejection.hpp"
#include "coreg/registration/robust.hpp"

namespace coreg {

struct PairCovariances;

enum class Method {
  Kabsch,          ///< coreg's: one pass in double precision, then a 3x3 SVD (see kabsch())
  Svd,             ///< pcl::registration::TransformationEstimationSVD (Umeyama, closed form)
  DualQuaternion,  ///< pcl::registration::TransformationEstimationDualQuaternion (Walker, closed
                   ///< form)
  Lm,              ///< pcl::registration::TransformationEstimationLM (Levenberg-Marquardt)
  Icp,             ///< pcl::IterativeClosestPoint: nearest-neighbour correspondences, ids ignored
};

/// "kabsch", "svd", "dq", "lm", "icp".
Method parse_method(const std::string& name);
std::string method_name(Method m);

/// Paired ICP's criteria (outcome.hpp): 100 iterations, converged below 1e-6 mm and 1e-6 deg.
struct IcpSettings : ConvergenceCriteria {
  IcpSettings() {
    max_iterations = 100;
    translation_epsilon_mm = 1e-6;
    rotation_epsilon_deg = 1e-6;
  }
  void validate() const;
};

struct RejectionSettings {
  /// The rule (rejection.hpp); null: every pair takes part.
  std::shared_ptr<const Rejector> rule;
  int max_rounds = 20;  ///< fit-reject rounds of a rule that is not one-shot
  /// The floor under rejection: a rejector that keeps fewer than this share of the pairs (or
  /// fewer than the estimator needs) gives no result (Termination::TooManyRejected).
  double min_kept_fraction = 0.5;
  bool active() const { return rule != nullptr; }
  void validate() const;
};

/// "none", or a rule's KIND:VALUE ("distance:<mm>", "median:<factor>", "ransac:<mm>",
/// "trimmed:<ratio>", or a registered rule of the user's).
RejectionSettings parse_rejection(const std::string& spec, const RejectorOptions& options = {});
std::string rejection_name(const RejectionSettings& r);

struct RejectedPair {
  std::size_t index = 0;   ///< index into the pairs given
  double residual_mm = 0;  ///< |T * source - target| with the final transform
  std::string reason;      ///< e.g. "residual 4.1 mm > 3 x median 0.8 mm"
};

/// A paired fit: the outcome (T, termination, iterations of the final ICP fit, posedness of
/// the inliers) and what the pairs add.
struct RegistrationResult : RegistrationOutcome {
  Method method = Method::Kabsch;
  int rounds = 0;  ///< fit-reject rounds
  std::vector<bool> inlier;
  std::vector<RejectedPair> rejected;
  Eigen::VectorXd residual_mm;  ///< |T * source_i - target_i| for every pair, inlier or not
  /// A robust fit's final weight of each pair (0 to 1; inlier: at least the settings'
  /// zero_weight); empty for a plain or rejecting fit.
  Eigen::VectorXd weight;
  double robust_scale_mm = 0;  ///< the kernel's K (gnc: as found in the data when not given)
  double rms_inliers_mm = 0;
  GeometryCheck geometry;
  std::size_t n_inliers() const;
};

struct EstimationSettings {
  Method method = Method::Kabsch;
  IcpSettings icp;
  RejectionSettings rejection;
  /// A kernel instead of a rule (robust.hpp): the pairs weighed by their residuals, with
  /// coreg's weighted kabsch; only with Method::Kabsch and no rejection.
  RobustSettings robust;
  PosednessPolicy posedness;
  void validate() const;
};

/// The fewest pairs the method can fit: 6 for lm (PCL's LM returns the identity below), else 3.
std::size_t min_pairs(Method m);

/// The least-squares rigid transform T (no scale, no reflection) with target_i ~ T * source_i:
/// the pairs' moments summed in one pass in double precision about the first pair, then the SVD
/// of the 3x3 covariance (Arun, Huang and Blostein 1987; Umeyama 1991). `threads` <= 0: the
/// machine's cores; the result is the same for any count. No geometry check: a degenerate set
/// gives one of its many minimisers (estimate_rigid checks first). Throws std::invalid_argument
/// on sizes that differ or no pairs.
Eigen::Isometry3d kabsch(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                         int threads = 0);

/// Estimates T with target_i = T * source_i from paired points (3xN, mm). Rejection picks the
/// pairs that take part (or a robust kernel weighs them: fit_robust); the method estimates T from them (ICP re-pairs them by nearest
/// neighbour). Degenerate geometry, too few pairs and a rejection below its floor are outcomes
/// (termination), not exceptions; a usable result has a finite rotation with det +1 and its
/// posedness judged (result.posedness: the caller decides with require_well_posed).
/// With `covariances` (weighted.hpp: each measurement's), kabsch's problem is weighted by them:
/// the T minimising the pairs' Mahalanobis distances (fit_mahalanobis), rejection rules judging
/// the Euclidean residuals as before.
RegistrationResult estimate_rigid(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                                  const EstimationSettings& settings,
                                  const PairCovariances* covariances = nullptr);

}  // namespace coreg
