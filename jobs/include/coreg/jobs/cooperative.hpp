#pragma once
// coreg calibrate cooperative and calibrate validate --cell as one call each: both robots of a
// cell calibrated from the paired grid measurements (calib/cooperative.hpp), the relative error
// the calibrated models leave beside the paper's rigid T_C, a corrected plan, and the JSON.
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "coreg/calib/cooperative.hpp"
#include "coreg/grid/plan.hpp"

namespace coreg {

/// A plan's points that both measurement files hold, with both measurements in the plan's
/// order (frame S, mm).
struct PlanMeasurements {
  Plan plan;  ///< the measured points only
  Eigen::Matrix3Xd tool, work;
  std::vector<std::string> skipped;  ///< plan ids left out (allow_unpaired)
};

/// Pairs two id,x,y,z files with the plan by id. A plan point missing from a file is an
/// InputError naming it, or with `allow_unpaired` left out and listed; measured points not in
/// the plan are a warning.
PlanMeasurements pair_with_plan(const Plan& plan, const std::string& tool_file,
                                const std::string& workpiece_file, bool allow_unpaired);

struct CooperativeJob {
  Cell cell;
  PlanMeasurements measured;
  std::string plan_file;  ///< for the result
  CooperativeSettings settings;
  bool corrected_plan = false;  ///< also the plan's points with the calibrated models' joints
};

/// The job of cell `cell_file` (a file or preset), the plan `plan_file` (checked against the
/// cell: 0.01 mm) and both measurement files paired with it (pair_with_plan).
CooperativeJob read_cooperative_job(const std::string& cell_file, const std::string& plan_file,
                                    const std::string& tool_file,
                                    const std::string& workpiece_file, bool allow_unpaired);

struct CooperativeReport {
  std::vector<std::string> inputs;  ///< the files it was made from, never written over
  CooperativeCalibration calibration;
  CooperativeSettings settings;
  std::string cell, plan_file;
  Eigen::Isometry3d nominal_B_T_T_B_W = Eigen::Isometry3d::Identity();  ///< the cell's, Eq. 7
  std::size_t points = 0;
  std::vector<std::string> skipped;
  bool converged = true;  ///< both robots' solvers and every fold's
  Plan corrected;         ///< with CooperativeJob::corrected_plan
  std::vector<std::string> unreachable;
  std::string progress_text() const;  ///< each robot's fit (the command's stderr)
  std::string text() const;           ///< the tables and T_C (its stdout)
  /// The corrected plan (CooperativeJob::corrected_plan) as a plan file, its header naming
  /// the plan and the cell it came from.
  void write_corrected_plan(const std::string& path) const;
  /// Every figure; `corrected_plan_file` names the corrected plan where one was written.
  nlohmann::json to_json(const std::string& corrected_plan_file = "") const;
};

/// Calibrates both robots; NoResultError... as calibrate_cooperative. An InputError for folds
/// 1 or more than the points; with corrected_plan, when the calibrated models reach fewer than
/// 3 of the plan's points.
CooperativeReport run_calibrate_cooperative(const CooperativeJob& job);

struct CooperativeValidationReport {
  CooperativeValidation validation;
  std::string cell, nominal_cell;
  Refit refit = Refit::Base;
  std::size_t points = 0;
  std::vector<std::string> skipped;
  std::string progress_text() const;  ///< each robot's error
  std::string text() const;           ///< the relative error, model against nominal
  nlohmann::json to_json() const;
};

/// A calibrated cell's two robots predicting another paired measurement, pair by pair.
CooperativeValidationReport run_validate_cooperative(const Cell& model, const Cell& nominal,
                                                     const PlanMeasurements& measured, Refit refit);

}  // namespace coreg
