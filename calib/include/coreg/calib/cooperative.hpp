#pragma once
// Cooperative kinematic calibration (issue 8, beyond the paper's rigid T_C): both robots of a
// cell identified from the paired grid measurements, each from its own plan joints and its
// measured reflector positions, and the relative error of the pair recomputed with the
// calibrated models beside the rigid T_C's.
//
// With calibrated models, robot r commanded to a point x reaches x + delta_r, delta_r its
// model's residual (measured - predicted, frame S). The relative error of the pair after the
// correction is e'_i = delta_T,i - delta_W,i, rotated into the cell's B_T (as the rigid e'): the
// kinematic counterpart of the rigid e'_i = p_T,i - inverse(C) p_W,i. Both are given on the
// fitting points and, with folds, on held-out points (every point predicted by fits that did not
// see it; the same folds for both robots and for the rigid C).
#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "coreg/calib/kinematic.hpp"
#include "coreg/grid/cell.hpp"
#include "coreg/grid/plan.hpp"
#include "coreg/registration/compensation.hpp"
#include "coreg/registration/estimation.hpp"
#include "coreg/registration/statistics.hpp"

namespace coreg {

struct CooperativeSettings {
  KinematicSettings kinematic;  ///< tool_start is taken from each robot's F_T_R
  EstimationSettings rigid;     ///< the rigid C it is compared with (method, rejection)
  int folds = 5;                ///< 0: no held-out figures
  std::uint64_t seed = 1;       ///< of the fold shuffle (grid points are the groups)
};

struct RobotCalibrationResult {
  KinematicCalibration fit;  ///< on every point
  std::optional<KinematicCrossValidation> base_only, full;
};

struct CooperativeCalibration {
  Cell calibrated;  ///< the cell with both calibrated models, bases and reflector offsets
  RobotCalibrationResult tool, workpiece;
  const RobotCalibrationResult& robot(Role r) const { return r == Role::Tool ? tool : workpiece; }
  Eigen::Isometry3d B_T_T_B_W = Eigen::Isometry3d::Identity();  ///< Eq. 7, calibrated bases
  /// inverse(nominal B_T_T_B_W) * calibrated B_T_T_B_W: the base error the kinematic
  /// calibration finds, in the form of the rigid T_C (frame B_W).
  Eigen::Isometry3d T_C = Eigen::Isometry3d::Identity();
  CompensationResult rigid;  ///< the paper's rigid compensation on the same pairs
  std::vector<std::string> ids;
  Eigen::Matrix3Xd e_before;                               ///< Eq. 3, nominal B_T (Table 1)
  Eigen::Matrix3Xd e_rigid_fit, e_rigid_held_out;          ///< e' of the rigid C (B_T)
  Eigen::Matrix3Xd e_kinematic_fit, e_kinematic_held_out;  ///< e' of the calibrated models (B_T)
  std::vector<int> fold;  ///< each point's fold (empty without folds)
};

/// The calibration. tool_s, workpiece_s: the measured reflectors (frame S, mm), column i the
/// plan's point i. Throws InputError for sizes that differ, non-finite values and too few points.
CooperativeCalibration calibrate_cooperative(const Cell& cell, const Plan& plan,
                                             const Eigen::Matrix3Xd& tool_s,
                                             const Eigen::Matrix3Xd& workpiece_s,
                                             const CooperativeSettings& settings);

/// The plan's points, where they are in the tracker frame (through the measured cell's tool
/// base S_T_B_T) and written in the calibrated cell's B_T, with joint values from the calibrated
/// models: the reflector on the point, the flange in the orientation the calibrated model gives
/// it at the plan's joints (where it was measured), by Gauss-Newton from the plan's joints (the
/// closed form's nearest solution where that fails), rounded as plans are. Points a robot
/// cannot reach within the cell's joint margin are left out and listed in `unreachable`.
Plan corrected_plan(const Cell& measured, const Cell& calibrated, const Plan& plan,
                    std::vector<std::string>* unreachable);

/// Both robots of a calibrated cell validated on another paired measurement along `plan`, as
/// validate_kinematics validates one (each robot with its own refit), and the pair's relative
/// error e' = delta_T - delta_W (in `model`'s B_T) beside the nominal cell's: each nominal robot
/// with base and offset fitted to the same points.
struct CooperativeValidation {
  KinematicValidation tool, workpiece;
  Eigen::Matrix3Xd e_model, e_nominal;  ///< e' per plan point (B_T, mm)
};
CooperativeValidation validate_cooperative(const Cell& model, const Cell& nominal,
                                           const Plan& plan, const Eigen::Matrix3Xd& tool_s,
                                           const Eigen::Matrix3Xd& workpiece_s, Refit refit);

}  // namespace coreg
