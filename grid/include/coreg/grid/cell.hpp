#pragma once
// A measurement cell (paper sections 3.1, 4.1): the tool and the workpiece robot, each with its
// model, its nominal base pose in the tracker frame S, its flange -> reflector transform and the
// reflector orientation it holds while measuring, and the box and step of the measurement grid.
// Cell files are JSON (docs/cli.md, "Cell files"); the preset "paper" is the paper's setup.
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "coreg/robot/kinematics.hpp"

namespace coreg {

enum class Role { Tool, Workpiece };
std::string role_name(Role r);  ///< "tool", "workpiece"
/// "tool" or "workpiece"; throws InputError naming `where` otherwise.
Role parse_role(const std::string& s, const std::string& where);

struct CellRobot {
  std::string model_name;  ///< the preset or file the model came from
  RobotModel model;
  Eigen::Isometry3d S_T_B = Eigen::Isometry3d::Identity();  ///< nominal base, tracker frame
  Eigen::Isometry3d F_T_R = Eigen::Isometry3d::Identity();  ///< flange -> reflector centre
  /// Orientation of the reflector frame in the robot's base frame while measuring (for a
  /// reflector on the flange axis: where the flange's z axis points).
  Eigen::Matrix3d B_R_R = Eigen::Matrix3d::Identity();
  Joints reference = Joints::Zero();  ///< the first grid point's IK solution is nearest to this
};

/// The grid box in the tool robot's base frame B_T (mm).
struct MeasurementBox {
  Eigen::Vector3d min_mm = Eigen::Vector3d::Zero();
  Eigen::Vector3d max_mm = Eigen::Vector3d::Zero();
  double step_mm = 50;
};

/// Throws InputError naming `where` unless the box is a robot cell's: min <= max, corners within
/// 1e6 mm, a positive step giving at most 10^6 grid points (10^4 along an axis).
void check_box(const MeasurementBox& box, const std::string& where);

struct Cell {
  std::string name;
  std::string source;  ///< file or "preset paper", for messages
  CellRobot tool, workpiece;
  MeasurementBox box;
  double joint_margin_deg = 0;  ///< IK solutions keep this distance to every joint limit
  /// The simulator's error model (read by coreg::sim); null when the cell has none.
  nlohmann::json simulation;

  const CellRobot& robot(Role r) const { return r == Role::Tool ? tool : workpiece; }
  CellRobot& robot(Role r) { return r == Role::Tool ? tool : workpiece; }
  /// Eq. 7: B_T_T_B_W = inverse(S_T_B_T) * S_T_B_W, from the nominal bases.
  Eigen::Isometry3d B_T_T_B_W() const { return tool.S_T_B.inverse() * workpiece.S_T_B; }
};

/// Presets: "paper" (two KR 6 R900 sixx about 1325 mm apart in y, the paper's t_B, r_B and
/// reflector offsets, a 500 x 400 x 400 mm box between them, step 50 mm).
Cell cell_preset(const std::string& name);
std::vector<std::string> cell_preset_names();

/// A cell file (JSON) or a preset name. Robot models named in the file are presets or files
/// relative to the cell file's folder.
Cell load_cell(const std::string& file_or_preset);
Cell cell_from_json(const nlohmann::json& j, const std::string& where,
                    const std::string& folder = ".");
nlohmann::json cell_to_json(const Cell& c);

}  // namespace coreg
