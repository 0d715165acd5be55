#pragma once
// Is a fitted rigid transform determined by its data? Judged from the fit's own covariance,
// sigma^2 (J^T J)^-1 of the least-squares problem at the solution, not from how small the
// residuals are: three pairs on one line fit to a few microns and leave the rotation about
// that line free.
//
// For target_i = T source_i with per-coordinate residual sigma, the motion about the points'
// centroid has the covariance sigma^2 [ (tr(S) I - S)^-1, 0; 0, I / n ] (S: the points' scatter
// about their centroid, summed). So the worst-determined rotation is the one about S's principal
// axis, with standard uncertainty sigma / sqrt(lambda_2 + lambda_3), and the translation at the
// centroid has sigma / sqrt(n) along every axis. Both are compared with a tolerance.
#include <Eigen/Core>
#include <cstddef>
#include <string>
#include <vector>

namespace coreg {

struct PosednessPolicy {
  /// The largest acceptable standard uncertainty (1 sigma) of the rotation about its
  /// worst-determined axis (deg).
  double max_rotation_deg = 1.0;
  /// The largest acceptable standard uncertainty of the translation at the points' centroid,
  /// in the data's unit; 0: `translation_share` of the points' RMS extent along their
  /// principal axis.
  double max_translation = 0;
  double translation_share = 0.01;
  /// A fit whose residuals vanish (exact data) is judged as if each coordinate carried this
  /// share of the points' extent as noise (1 ppm; a laser tracker's best is about 10 ppm), so
  /// that round-off never makes a weak geometry look determined.
  double noise_floor_share = 1e-6;
  /// A cloud registration's motion that moves the overlapping points off the target's surface
  /// by less than this share of its size is not determined by the surfaces
  /// (determinacy.hpp: sqrt(s); the shapes that fix nothing measure at most 0.08, PCL's bunny
  /// pair and the Kinect pair at least 0.21).
  double min_surface_constraint = 0.1;
  /// Give an ill-conditioned result anyway (marked so) instead of no result.
  bool allow_ill_conditioned = false;
  /// Throws InputError for tolerances that are not positive numbers.
  void validate() const;
};

/// One of the six generalised eigen-motions of the overlap, in the target's frame.
struct SurfaceMotion {
  /// sqrt(s): how far the motion moves the overlap's points off the target's surface, as a
  /// share of how far it moves them (RMS): 0 the surface does not see it, 1 it is all across it.
  double constraint = 0;
  /// The rotation's share of the motion's mean square (0: a translation, 1: a pure turn).
  double rotation_share = 0;
  Eigen::Vector3d axis = Eigen::Vector3d::UnitX();   ///< turn axis, or translation direction
  Eigen::Vector3d point = Eigen::Vector3d::Zero();   ///< a point on the turn axis
  /// 1-sigma uncertainty of the motion's size from the fit's residuals: sigma /
  /// sqrt(covered s), as an RMS displacement of the points (the data's unit) and, for the
  /// turn, in deg.
  double std_displacement = 0, std_rotation_deg = 0;
  bool determined = true;
};

struct SurfaceDeterminacy {
  bool assessed = false;         ///< false: too few overlapping points to judge (see posedness)
  std::size_t overlap = 0;       ///< source points taking part (within the distance)
  std::size_t covered = 0;       ///< thinned target points they lie on
  double voxel = 0;              ///< the thinning voxel (the data's unit)
  /// RMS distance of the overlap's points from the target's surface along its normals
  double sigma = 0;
  double min_constraint = 0;     ///< the bound applied
  std::vector<SurfaceMotion> motions;  ///< the six, least constrained first
  bool undetermined = false;
  /// Empty when determined; else what the surface leaves free, with the figures.
  std::string message;
};

struct Posedness {
  std::size_t n = 0;        ///< pairs judged (the inliers)
  double sigma_fit = 0;     ///< per-coordinate residual sigma, sqrt(SSR / (3n - 6))
  double sigma = 0;         ///< the sigma judged: sigma_fit, at least the noise floor
  double extent = 0;        ///< RMS extent of the points along their principal axis
  Eigen::Vector3d spread = Eigen::Vector3d::Zero();  ///< RMS extents along the principal axes
  /// The worst-determined rotation axis (the points' principal axis, in the frame of the points
  /// given: the source's).
  Eigen::Vector3d weak_axis = Eigen::Vector3d::UnitX();
  double rotation_deg = 0;      ///< 1-sigma rotation uncertainty about weak_axis (deg)
  double translation = 0;       ///< 1-sigma translation uncertainty at the centroid
  double max_rotation_deg = 0;  ///< the tolerances applied
  double max_translation = 0;
  /// Cloud registration: what the target's surface fixes where the source overlaps it
  /// (determinacy.hpp); not assessed for known pairs.
  SurfaceDeterminacy surfaces;
  bool ill_conditioned = false;
  /// Empty when determined; else "ill-conditioned: ..." with the figures.
  std::string message;
  bool ok() const { return !ill_conditioned; }
};

/// Judges the fit from its points (the source, or the source moved by T: the scatter is the
/// same), each pair's residual |T source_i - target_i| and the pairs taking part (`keep`, all
/// when null). `unit` names the data's unit in the message ("mm").
Posedness assess_posedness(const Eigen::Matrix3Xd& points, const Eigen::VectorXd& residual,
                           const std::vector<bool>* keep, const PosednessPolicy& policy,
                           const std::string& unit = "mm");

/// The same from the sums alone: `pairs` taking part, the scatter of their points about their
/// centroid (summed) and the sum of their squared residuals.
Posedness assess_posedness(std::size_t pairs, const Eigen::Matrix3d& scatter, double ssr,
                           const PosednessPolicy& policy, const std::string& unit = "mm");

/// Throws IllConditionedError with p.message unless p is determined or the policy allows it.
void require_well_posed(const Posedness& p, const PosednessPolicy& policy);

}  // namespace coreg
