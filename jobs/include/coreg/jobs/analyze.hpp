#pragma once
// coreg analyze as one call: the deviations of two robots (Eq. 3, 4: e = p_T - p_W in B_T) or
// of one robot (Eq. 1, 2: its desired points fitted rigidly into the measuring frame), Table 1,
// and the JSON the command writes.
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>
#include <optional>
#include <ostream>
#include <string>

#include "coreg/core/point_set.hpp"
#include "coreg/registration/compensation.hpp"
#include "coreg/registration/pairs.hpp"

namespace coreg {

struct AnalyzeJob {
  bool two_robots = true;
  /// Two robots: the tool and workpiece measurements; one robot: the measured and the desired.
  PointSet first, second;
  std::string first_name = "tool", second_name = "workpiece";  ///< in messages ("--tool")
  PairBy pair_by = PairBy::Id;
  bool allow_unpaired = false;
  double max_scale_difference = 0.02;
  BaseInputs bases;               ///< two robots
  EstimationSettings estimation;  ///< one robot: the fit of the desired points
};

struct AnalysisReport {
  bool two_robots = true;
  Pairs pairs;  ///< two robots: in B_T; one robot: desired (source) and measured (target)
  PairingReport unpaired;
  Eigen::Matrix3Xd e;  ///< every pair's deviation (mm)
  DeviationStats stats;
  std::optional<RegistrationResult> fit;  ///< one robot
  std::optional<Eigen::Isometry3d> B_T_T_B_W;
  EstimationSettings settings;
  std::string first_file, second_file;
  nlohmann::json to_json() const;  ///< the JSON of analyze --json, coreg_version included
  std::string text() const;
  void write_per_point(std::ostream& out) const;  ///< id,e_x,e_y,e_z,eps
};

AnalysisReport run_analyze(AnalyzeJob job);

}  // namespace coreg
