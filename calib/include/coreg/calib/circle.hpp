#pragma once
// Calibration by circles (paper sections 2.1, 3.1, 4.2): a point on a turning link traces a
// circle about the joint's axis. A 3-D circle fit gives the axis; two axes give a robot's base
// frame; the circle a flange reflector traces about the wrist pitch axis gives its offset.
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "coreg/registration/posedness.hpp"
#include "coreg/robot/kinematics.hpp"

namespace coreg {

struct CircleFit {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();   ///< mm
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  ///< unit; oriented as the caller asked
  double radius = 0;                                  ///< mm
  std::size_t n = 0;
  double rms_mm = 0, max_mm = 0;  ///< point-to-circle distances
  double arc_deg = 0;             ///< the arc the points span (360 less the largest gap)
  bool short_arc = false;         ///< arc below 30 deg: the fit works, the axis is weak
  /// Standard uncertainties from the fit's covariance (sigma^2 (J^T J)^-1, sigma^2 from the
  /// residuals with 2N - 6 degrees of freedom); 0 with exactly 3 points.
  Eigen::Vector3d centre_u = Eigen::Vector3d::Zero();
  double radius_u = 0;
  /// Of the normal's direction: sqrt of the sum of both tilt variances (the true tilt lies
  /// within it in 63 to 68 % of cases, depending on how the two tilts compare).
  double normal_u_deg = 0;
  int iterations = 0;
};

/// Fits a circle to 3-D points: plane by total least squares, an algebraic (Kasa) start in the
/// plane, then Levenberg-Marquardt (Eigen) on the true point-to-circle distances. Throws
/// InputError naming `what` for fewer than 3 points, coincident or collinear points and an arc
/// shorter than 10 deg.
CircleFit fit_circle(const Eigen::Matrix3Xd& points, const std::string& what);

/// Orients the fit's normal so that `angles_deg` (the joint values at the points) turn
/// counter-clockwise about it; throws InputError when the angles do not follow the points.
void orient_by_angles(CircleFit& c, const Eigen::Matrix3Xd& points,
                      const std::vector<double>& angles_deg, const std::string& what);

struct Line3 {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  Eigen::Vector3d direction = Eigen::Vector3d::UnitZ();  ///< unit
};

struct CommonPerpendicular {
  Eigen::Vector3d on_a = Eigen::Vector3d::Zero(), on_b = Eigen::Vector3d::Zero();  ///< feet
  double distance = 0;                                                             ///< mm
  double angle_deg = 0;        ///< between the lines
  bool near_parallel = false;  ///< angle below 1 deg: the feet are poorly determined
};
/// The closest points of two lines. Parallel lines: on_a is a's point.
CommonPerpendicular common_perpendicular(const Line3& a, const Line3& b);

/// A frame from two joint axes: origin at the foot of their common perpendicular on `a`, z along
/// a, y along b's direction made orthogonal to z.
Eigen::Isometry3d frame_from_axes(const Line3& a, const Line3& b);

struct BaseCalibration {
  Eigen::Isometry3d S_T_B = Eigen::Isometry3d::Identity();
  CircleFit a1, a2;
  CommonPerpendicular perpendicular;  ///< of the measured axes
  double perpendicular_nominal_mm = 0;
  double axis_angle_deg = 0, axis_angle_nominal_deg = 0;
};

/// A robot's base frame in S from an A1 sweep (a reflector on link 1) and an A2 sweep (on link 2,
/// A1 at `a1_during_a2_deg`), with the joint values of every point: each circle's axis, oriented
/// by the joint's sense of rotation, is the measured joint axis; the same frame built from the
/// model's nominal axes maps it to the base: S_T_B = F(measured) * inverse(F(nominal)).
BaseCalibration calibrate_base(const RobotModel& model, const Eigen::Matrix3Xd& a1_points,
                               const std::vector<double>& a1_deg, const Eigen::Matrix3Xd& a2_points,
                               const std::vector<double>& a2_deg, double a1_during_a2_deg,
                               const std::string& what);

struct ReflectorCalibration {
  CircleFit circle;
  double axis_to_flange_mm = 0;  ///< the model's distance from the swept axis to the flange
  double offset_mm = 0;          ///< z offset flange -> reflector = radius - axis_to_flange
};
/// The reflector's z offset from a sweep of the wrist pitch axis (A5 of the KR 6) at the
/// configuration `q_deg` (the swept joint `joint` 1-based): radius minus the model's distance
/// from that axis to the flange, for a reflector on the flange axis (no eccentricity).
ReflectorCalibration calibrate_reflector(const RobotModel& model, const Eigen::Matrix3Xd& points,
                                         const Joints& q_deg, int joint, const std::string& what);

/// How well the two circles fix the base frame, from their own uncertainties (1 sigma): its
/// rotation to the larger tilt uncertainty of the two axes, its origin to the larger length of
/// the centres' uncertainty (the translation tolerance, when relative, is that share of the
/// smaller radius).
Posedness base_posedness(const BaseCalibration& b, const PosednessPolicy& policy);

}  // namespace coreg
