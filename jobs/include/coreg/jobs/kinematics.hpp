#pragma once
// coreg calibrate kinematics and calibrate validate as one call each: the samples of a robot
// (joint values paired with measured points), the calibration with its held-out figures and
// model selection, a model's validation on another series, and the JSON the commands write.
#include <Eigen/Geometry>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "coreg/calib/kinematic.hpp"

namespace coreg {

/// Where a robot's samples are: a table of joint values and a point file (may be the same).
struct SampleFiles {
  std::string joints, measured;
  std::vector<std::string> joint_columns = {"a1", "a2", "a3", "a4", "a5", "a6"};
  std::string joint_unit = "deg";  ///< or "rad"
  std::vector<std::string> measured_columns = {"x", "y", "z"};
  std::string measured_unit = "mm";  ///< or "m"
  std::string id_column;             ///< pair rows by this column of both files (empty: by order)
  std::vector<std::string> fold_by;  ///< columns whose equal values keep rows in one fold
  std::string temperature_column;    ///< a column of the joints file
  bool allow_unpaired = false;       ///< leave out (and list) rows whose id is not measured
};

struct KinematicSamples {
  std::vector<Joints> q;  ///< deg
  std::vector<double> temperature;
  Eigen::Matrix3Xd p;  ///< tracker frame, mm
  std::vector<std::size_t> group;
  std::size_t groups = 0;
  std::vector<std::string> skipped;  ///< ids left out (allow_unpaired)
};

/// Reads and pairs the samples. Throws InputError naming file, line and field.
KinematicSamples read_kinematic_samples(const SampleFiles& files);

struct CalibrateKinematicsJob {
  RobotModel nominal;
  std::string nominal_name;  ///< as given (a preset or a file), for the result
  KinematicSamples samples;
  KinematicSettings settings;
  bool automatic = false;  ///< --model auto: the nested model with the lowest held-out error
  int folds = 0;           ///< held-out figures (0: none; auto needs 2 or more)
  std::uint64_t seed = 1;
  std::string prior_name = "default";      ///< as given, for the summary
  std::string temperature_column;          ///< for the result
};

struct KinematicsReport {
  std::vector<std::string> inputs;  ///< the files it was made from, never written over
  KinematicCalibration calibration;
  std::string text;         ///< the summary the command prints
  nlohmann::json section;   ///< the calibration section (--json)
  nlohmann::json robot;     ///< the calibrated robot description with the section (-o)
};

KinematicsReport run_calibrate_kinematics(const CalibrateKinematicsJob& job);

/// The calibration section of a KinematicCalibration (parameters with status, uncertainty and
/// prior, fit residuals): what --json holds beside the held-out figures.
nlohmann::json calibration_to_json(const KinematicCalibration& c);
nlohmann::json residuals_to_json(const ResidualSummary& s);
std::string residuals_line(const std::string& what, const ResidualSummary& s);

struct ValidateJob {
  std::string robot;    ///< a calibrated robot file, another robot file, or a preset
  std::string nominal;  ///< the nominal model to compare with (empty: the file's own or itself)
  KinematicSamples samples;
  Refit refit = Refit::Base;
  std::optional<Eigen::Vector3d> tool;  ///< the point offset to use instead of the model's
};

struct ValidationReport {
  KinematicValidation validation;
  Refit refit = Refit::Base;  ///< as done (a model without an offset of its own: base+offset)
  std::string note;           ///< why the refit differs from the one asked
  nlohmann::json to_json() const;
  std::string text() const;
  std::string robot, nominal_name;
  std::size_t samples = 0;
  Eigen::Matrix3Xd measured;
  void write_per_point(std::ostream& out) const;
};

ValidationReport run_validate(const ValidateJob& job);

}  // namespace coreg
