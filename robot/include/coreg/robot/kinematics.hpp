#pragma once
// Serial-arm kinematics: a robot description (standard or modified DH rows, joint signs and
// offsets, limits, flange), forward kinematics, and the analytic inverse kinematics of
// ortho-parallel arms with a spherical wrist (OPW, Brandstoetter et al. 2014).
// Joint values are the controller's, in degrees; lengths in mm.
#include <Eigen/Geometry>
#include <array>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

namespace coreg {

using Joints = Eigen::Matrix<double, 6, 1>;  ///< A1..A6 (deg)

/// Each row's transform, with Hayati's tilt beta (zero in every preset) for the rows whose axis
/// is parallel to the next one, where DH alone cannot describe a small misalignment.
enum class DhConvention {
  Modified,  ///< Craig: T_i = Rx(alpha_{i-1}) Tx(a_{i-1}) Ry(beta_{i-1}) Rz(theta_i) Tz(d_i)
  Standard,  ///< T_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i) Ry(beta_i)
};

/// One DH row; theta_i = sign * q_i + theta0. For the modified convention a and alpha are
/// a_{i-1} and alpha_{i-1}.
struct DhRow {
  double a_mm = 0;
  double alpha_deg = 0;
  double d_mm = 0;
  double theta0_deg = 0;
  double sign = 1;
  double min_deg = -180;
  double max_deg = 180;
  double beta_deg = 0;  ///< Hayati's tilt about y (see DhConvention)
};

/// OPW parameters (mm, deg), in the layout of Brandstoetter et al.: q = (theta + offset) * sign.
struct OpwParameters {
  double a1 = 0, a2 = 0, b = 0, c1 = 0, c2 = 0, c3 = 0, c4 = 0;
  std::array<double, 6> offsets_deg{};
  std::array<double, 6> signs{1, 1, 1, 1, 1, 1};
};

struct RobotModel {
  std::string name;
  DhConvention convention = DhConvention::Modified;
  std::array<DhRow, 6> rows;
  Eigen::Isometry3d flange = Eigen::Isometry3d::Identity();  ///< last DH frame -> flange
  std::optional<OpwParameters> opw;                          ///< for inverse kinematics
  /// Throws InputError when a limit pair is reversed or a sign is not +-1.
  void validate(const std::string& where) const;
};

/// Presets: "kr6-r900-sixx" (KUKA KR 6 R900 sixx, with OPW) and "ur10" (Universal Robots UR10,
/// standard DH, no analytic IK).
RobotModel robot_preset(const std::string& name);
std::vector<std::string> robot_preset_names();

/// A robot description file (JSON, see docs) or a preset name.
RobotModel load_robot(const std::string& file_or_preset);
RobotModel robot_from_json(const nlohmann::json& j, const std::string& where);
nlohmann::json robot_to_json(const RobotModel& m);

/// B_T_F: the flange in the robot's base frame.
Eigen::Isometry3d forward_kinematics(const RobotModel& m, const Joints& q_deg);

/// Each joint's axis in the base frame at configuration q: a point on it and its direction (the
/// DH z axis, the sense in which theta grows), and the flange pose; for loads and Jacobians.
struct JointAxes {
  std::array<Eigen::Vector3d, 6> point;
  std::array<Eigen::Vector3d, 6> direction;
  Eigen::Isometry3d flange = Eigen::Isometry3d::Identity();
};
JointAxes joint_axes(const RobotModel& m, const Joints& q_deg);

/// B_T_L: the frame of link `link` (1..6, the DH frame after joint `link`) at configuration q;
/// a point fixed to that link moves as link_frame(q) * p_local.
Eigen::Isometry3d link_frame(const RobotModel& m, const Joints& q_deg, int link);

bool within_limits(const RobotModel& m, const Joints& q_deg, double margin_deg = 0);

struct IkSolutions {
  std::vector<Joints> all;        ///< every solution (up to 8) that reaches the pose, before limits
  std::vector<Joints> in_limits;  ///< those within the joint limits (less the margin)
  bool reachable() const { return !in_limits.empty(); }
};

/// All OPW solutions for a flange pose, each polished by Gauss-Newton steps on the model's own
/// forward kinematics (the closed form is the nominal OPW geometry's; a calibrated model's rows
/// differ a little) and kept when it reaches the pose to 1e-6 (mm, and rad as mm at 1 m); each
/// joint is brought into its limits by whole turns where that is possible. Throws InputError when
/// the model has no OPW parameters.
IkSolutions inverse_kinematics(const RobotModel& m, const Eigen::Isometry3d& B_T_F,
                               double margin_deg = 0);

/// The solution reached from `start` by the same Gauss-Newton steps (the configuration a small
/// correction of a known pose continues: a calibrated model driven a little off a measured
/// configuration), if it reaches the pose to 1e-6 and lies within the limits less the margin.
std::optional<Joints> inverse_kinematics_from(const RobotModel& m, const Eigen::Isometry3d& B_T_F,
                                              const Joints& start, double margin_deg = 0);

/// The solution within limits nearest to `reference` (largest joint difference), if any.
std::optional<Joints> nearest_solution(const IkSolutions& s, const Joints& reference);

}  // namespace coreg
