#pragma once
// coreg calibrate base, reflector, circle, pair and cell as one call each (paper sections 3.1,
// 4.2 and Eq. 7): circle fits to joint sweeps, the frames they give, their summaries and the
// JSON the commands write.
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "coreg/calib/circle.hpp"
#include "coreg/grid/cell.hpp"
#include "coreg/io/point_file.hpp"
#include "coreg/registration/posedness.hpp"

namespace coreg {

/// A joint sweep: points in the tracker frame (mm) and, where read, the swept joint's angle
/// (deg) of every point.
struct Sweep {
  Eigen::Matrix3Xd p;
  std::vector<double> angle;
};

/// Reads a sweep by the point-file options (ids ignored); with `need_angles` also the angle of
/// every row from `angle_column` (a header name or a 1-based index) of the same rows. Throws
/// InputError naming file, line and field.
Sweep read_sweep(const std::string& path, const PointReadOptions& options,
                 const std::string& angle_column, bool need_angles);

/// A circle fit's JSON (centre, normal, radius, their uncertainties, residuals).
nlohmann::json circle_to_json(const CircleFit& c);

/// Tolerances of the checks below (docs/cli.md): the measured A1-A2 geometry against the
/// model's, and the largest offset a flange reflector has.
constexpr double kAxisToleranceMm = 5, kAxisToleranceDeg = 1, kMaxReflectorOffsetMm = 500;

struct BaseReport {
  BaseCalibration fit;
  Posedness posedness;
  std::string robot;
  std::string text() const;           ///< the circles, the axis geometry, S_T_B
  nlohmann::json to_json() const;     ///< S_T_B in the transform form, with the fit
};

/// S_T_B from an A1 and an A2 sweep (angles needed); IllConditionedError when the circles do
/// not determine it (unless the policy allows it: then a warning). Warns when the measured
/// axes depart from the model's by more than the tolerances.
BaseReport run_calibrate_base(const RobotModel& model, const Sweep& a1, const Sweep& a2,
                              double a1_during_a2_deg, const PosednessPolicy& policy,
                              const std::string& what);

struct ReflectorReport {
  ReflectorCalibration fit;
  int joint = 5;
  std::string text() const;
  nlohmann::json to_json() const;  ///< radius, offset, F_T_R, the fit
};

/// The flange -> reflector z offset from a sweep about `joint` (1-based) at configuration `at`
/// (deg). Warns when the offset is no flange reflector's (0 .. kMaxReflectorOffsetMm).
ReflectorReport run_calibrate_reflector(const RobotModel& model, const Sweep& sweep,
                                        const Joints& at, int joint, const std::string& what);

struct CircleReport {
  CircleFit fit;
  std::string what;
  std::string text() const;
  nlohmann::json to_json() const;
};

/// A plain 3-D circle through the points.
CircleReport run_fit_circle(const Eigen::Matrix3Xd& points, const std::string& what);

/// Eq. 7: B_T_T_B_W = inverse(S_T_B_T) * S_T_B_W, with the files it came from; to_json() is the
/// JSON of coreg calibrate pair.
struct BaseToBase {
  Eigen::Isometry3d B_T_T_B_W;
  std::string tool_file, workpiece_file;
  nlohmann::json to_json() const;
};
BaseToBase base_to_base(const Eigen::Isometry3d& S_T_B_T, const Eigen::Isometry3d& S_T_B_W,
                        const std::string& tool_file, const std::string& workpiece_file);

/// offset_mm of the JSON coreg calibrate reflector writes; InputError naming the file.
double read_reflector_offset(const std::string& path);

/// What a calibrated cell takes from the calibrations (each optional).
struct CellCalibrations {
  std::optional<Eigen::Isometry3d> tool_base, workpiece_base;
  std::optional<double> tool_reflector_mm, workpiece_reflector_mm;
};

/// The cell with the calibrated values, named NAME-calibrated, without its simulation section
/// (what the controllers believe, not what is true).
Cell calibrated_cell(Cell cell, const CellCalibrations& c);

}  // namespace coreg
