#pragma once
// Registration of whole point clouds with no known pairing, through PCL's registration classes:
// ICP, ICP with Levenberg-Marquardt, point-to-plane ICP, generalized ICP and the normal
// distributions transform. Coordinates stay doubles in mm outside; PCL's float clouds are
// shifted to the target's centroid first (so that clouds far from the origin keep their
// accuracy) and the transform shifted back. Termination is said as it was: PCL calls a run that
// stopped at its iteration cap "converged", coreg does not.
#include <Eigen/Geometry>
#include <limits>
#include <string>

#include "coreg/registration/estimation.hpp"

namespace coreg {

enum class CloudMethod {
  Icp,           ///< pcl::IterativeClosestPoint (point to point, SVD)
  IcpNonLinear,  ///< pcl::IterativeClosestPointNonLinear (point to point, Levenberg-Marquardt)
  PointToPlane,  ///< pcl::IterativeClosestPointWithNormals (linear least squares point to plane)
  Gicp,          ///< pcl::GeneralizedIterativeClosestPoint (plane to plane, BFGS)
  Ndt,           ///< pcl::NormalDistributionsTransform (Newton on voxel Gaussians)
};
/// "icp", "icp-nl", "point-to-plane", "gicp", "ndt"; throws InputError otherwise.
CloudMethod parse_cloud_method(const std::string& name);
std::string cloud_method_name(CloudMethod m);
/// Whether the method has a correspondence step that PCL's rejectors can thin out.
bool cloud_method_rejects(CloudMethod m);

/// The criteria (outcome.hpp: 50 iterations; a source point farther than the maximum
/// correspondence distance is not an inlier either) and each method's own parameters. An
/// epsilon of 0 is the method's PCL default: translation (ICP family and NDT) a squared 1e-6
/// mm^2, that is 1e-3 mm, GICP no translation entry changed by more than 1e-6 mm; rotation (ICP
/// family) 1.4e-4 rad, 0.0081 deg, NDT not watched, GICP no rotation-matrix entry changed by
/// more than 1e-6, about 5.7e-5 deg. GICP watches entries, so it takes the turn in radians as
/// its entry bound.
struct CloudSettings : ConvergenceCriteria {
  CloudMethod method = CloudMethod::Icp;
  /// PCL's Euclidean fitness epsilon (ICP family): stop when the mean squared error changes by
  /// less than this share of itself between iterations; 0 leaves it out.
  double fitness_epsilon = 0;
  bool reciprocal = false;       ///< ICP family: only mutual nearest neighbours are correspondences
  double voxel_mm = 0;           ///< voxel-grid leaf (mm) both clouds are thinned to first; 0: none
  int normal_neighbours = 20;    ///< point-to-plane: neighbours per estimated normal
  int gicp_neighbours = 20;      ///< GICP: neighbours per covariance (PCL's k_correspondences)
  double ndt_resolution_mm = 0;  ///< NDT voxel size (mm); 0: 1/10 of the target's diagonal
  double ndt_step_size_mm = 0;   ///< NDT largest Newton step (mm); 0: the resolution
  double ndt_outlier_ratio = 0.55;
  RejectionSettings rejection;  ///< ICP family only
  /// icp only: each correspondence weighed by its distance under a kernel (robust.hpp; not gnc,
  /// whose schedule is the paired fit's), instead of a rejection.
  RobustSettings robust;
  /// A result with fewer source points within max_correspondence_distance than this share is
  /// flagged (low_overlap).
  double min_inlier_fraction = 0.3;
  /// Threads for the nearest-neighbour queries and normal estimation; 0: all cores. The result
  /// does not depend on it.
  int threads = 0;
  /// How well the final step's correspondences must determine the transform.
  PosednessPolicy posedness;
  void validate() const;
};

/// A cloud registration: the outcome (its posedness from the final step's point-to-point
/// correspondences: every source point within the distance and its nearest target point) and
/// what the clouds add.
struct CloudResult : RegistrationOutcome {
  std::size_t source_used = 0, target_used = 0;  ///< points after the voxel grid
  bool normals_estimated = false;                ///< point-to-plane: normals were estimated
  double ndt_resolution_mm = 0, ndt_step_size_mm = 0;
  /// Evaluated on every source point (not thinned) moved by T, against every target point:
  /// distance to its nearest target point (mm).
  Eigen::VectorXd distance_mm;
  /// PCL's getFitnessScore formula: the mean squared distance over the source points whose
  /// nearest target point lies within max_correspondence_distance (mm^2). (PCL itself compares
  /// the squared distance with the limit it is given.)
  double fitness_mm2 = 0;
  std::size_t inliers = 0;     ///< source points within max_correspondence_distance
  double inlier_fraction = 0;  ///< inliers / source points (what Open3D calls fitness)
  double inlier_rmse_mm = 0;   ///< sqrt(fitness): RMS distance of the inliers
  bool low_overlap = false;    ///< inlier_fraction < CloudSettings::min_inlier_fraction
  double seconds = 0;          ///< time in PCL's align (and normal estimation), wall clock
};

/// Registers `source` onto `target` (3xN, mm; normals 3xN or empty) from `initial`. Too few or
/// degenerate points (coincident, collinear), no correspondences, and a run that ends with a
/// larger median distance than it started (diverged: 1.5 x) are outcomes, not exceptions; bad
/// settings, non-finite coordinates and spans beyond 1e15 mm throw InputError.
CloudResult register_clouds(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& source_normals,
                            const Eigen::Matrix3Xd& target, const Eigen::Matrix3Xd& target_normals,
                            const Eigen::Isometry3d& initial, const CloudSettings& settings);

}  // namespace coreg
