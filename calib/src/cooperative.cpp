#include "coreg/calib/cooperative.hpp"

#include <cmath>

#include "coreg/core/error.hpp"

namespace coreg {
namespace {

Eigen::Matrix3Xd columns(const Eigen::Matrix3Xd& m, const std::vector<Eigen::Index>& idx) {
  Eigen::Matrix3Xd out(3, static_cast<Eigen::Index>(idx.size()));
  for (std::size_t k = 0; k < idx.size(); ++k)
    out.col(static_cast<Eigen::Index>(k)) = m.col(idx[k]);
  return out;
}

RobotCalibrationResult calibrate_robot(const CellRobot& r, const std::vector<Joints>& q,
                                       const Eigen::Matrix3Xd& measured,
                                       const std::vector<std::size_t>& group,
                                       const CooperativeSettings& s) {
  KinematicSettings ks = s.kinematic;
  ks.tool_start = r.F_T_R.translation();
  RobotCalibrationResult out;
  out.fit = calibrate_kinematics(r.model, q, measured, ks);
  if (s.folds > 0) {
    KinematicSettings base = ks;
    base.model = KinematicModel::Base;
    base.compliance = base.thermal = false;
    out.base_only = cross_validate_kinematics(r.model, q, measured, group, s.folds, s.seed, base);
    if (ks.model != KinematicModel::Base)
      out.full = cross_validate_kinematics(r.model, q, measured, group, s.folds, s.seed, ks);
  }
  return out;
}

// Joints that put the calibrated robot's reflector on the plan's point with the flange in the
// orientation it had at the plan's joints (under the calibrated model): the orientation the
// calibration measured. A single-orientation grid fixes the reflector offset only together
// with the base, so turning the flange to the nominal measuring orientation instead would
// move the reflector by the (unknown) offset error times the turn.
std::optional<Joints> corrected_joints(const Cell& calibrated, Role r, const PlanPoint& p,
                                       const Eigen::Vector3d& p_s) {
  const CellRobot& cr = calibrated.robot(r);
  const Joints& q0 = p.joints(r);
  Eigen::Isometry3d target = forward_kinematics(cr.model, q0);
  const Eigen::Vector3d now = target * cr.F_T_R.translation();
  target.translation() += cr.S_T_B.inverse() * p_s - now;
  // Gauss-Newton from the plan's joints (a correction of a few mm); the closed form's nearest
  // solution where that does not converge.
  auto q = inverse_kinematics_from(cr.model, target, q0, calibrated.joint_margin_deg);
  if (!q)
    q = nearest_solution(inverse_kinematics(cr.model, target, calibrated.joint_margin_deg), q0);
  if (!q) return q;
  *q = round_joints(*q);
  if (!within_limits(cr.model, *q, calibrated.joint_margin_deg)) return std::nullopt;
  return q;
}

}  // namespace

CooperativeCalibration calibrate_cooperative(const Cell& cell, const Plan& plan,
                                             const Eigen::Matrix3Xd& tool_s,
                                             const Eigen::Matrix3Xd& workpiece_s,
                                             const CooperativeSettings& settings) {
  const auto n = static_cast<Eigen::Index>(plan.points.size());
  if (tool_s.cols() != n || workpiece_s.cols() != n)
    throw InputError("calibrate cooperative: the plan holds " + std::to_string(n) +
                     " points, the measurements " + std::to_string(tool_s.cols()) + " (tool) and " +
                     std::to_string(workpiece_s.cols()) + " (workpiece)");
  CooperativeCalibration out;
  std::vector<Joints> qt, qw;
  std::vector<std::size_t> group;
  for (const auto& p : plan.points) {
    out.ids.push_back(p.id);
    qt.push_back(p.tool);
    qw.push_back(p.workpiece);
    group.push_back(group.size());
  }
  out.tool = calibrate_robot(cell.tool, qt, tool_s, group, settings);
  out.workpiece = calibrate_robot(cell.workpiece, qw, workpiece_s, group, settings);

  // The calibrated cell: the believed models become the calibrated ones.
  out.calibrated = cell;
  out.calibrated.name = cell.name + "-calibrated";
  out.calibrated.simulation = nlohmann::json();
  for (Role r : {Role::Tool, Role::Workpiece}) {
    const KinematicCalibration& c = out.robot(r).fit;
    CellRobot& cr = out.calibrated.robot(r);
    cr.model = c.robot;
    cr.model.name = cell.robot(r).model.name + "-calibrated";
    cr.model_name = cr.model.name;
    cr.S_T_B = c.S_T_B;
    cr.F_T_R.translation() = c.tool;
  }
  out.B_T_T_B_W = out.calibrated.B_T_T_B_W();
  out.T_C = cell.B_T_T_B_W().inverse() * out.B_T_T_B_W;

  // Table 1 and the rigid compensation, in the nominal B_T.
  const Eigen::Isometry3d B_T_T_S = cell.tool.S_T_B.inverse();
  Pairs pairs;
  pairs.ids = IdList(out.ids);
  pairs.source = B_T_T_S * tool_s;
  pairs.target = B_T_T_S * workpiece_s;
  out.rigid = compensate(pairs, cell.B_T_T_B_W(), settings.rigid, true);
  if (!out.rigid.fit.usable())
    throw NoResultError("calibrate cooperative: the rigid compensation failed: " +
                        out.rigid.fit.detail);
  require_well_posed(out.rigid.fit.posedness, settings.rigid.posedness);
  out.e_before = out.rigid.e_before;
  out.e_rigid_fit = out.rigid.e_after;

  // The kinematic e' = delta_T - delta_W, in the cell's B_T as the rigid e' (the calibrated
  // B_T is turned from it by hundredths of a degree).
  const Eigen::Matrix3d R_BT_S = cell.tool.S_T_B.rotation().transpose();
  auto kinematic = [&](const Eigen::Matrix3Xd& pred_t, const Eigen::Matrix3Xd& pred_w) {
    return Eigen::Matrix3Xd(R_BT_S * ((tool_s - pred_t) - (workpiece_s - pred_w)));
  };
  out.e_kinematic_fit =
      kinematic(predict_points(out.tool.fit, qt), predict_points(out.workpiece.fit, qw));

  if (out.tool.full && out.workpiece.full) {
    out.fold = out.tool.full->fold;
    out.e_kinematic_held_out = kinematic(out.tool.full->predicted, out.workpiece.full->predicted);
    // The rigid C on the same folds.
    out.e_rigid_held_out.resize(3, n);
    for (int f = 0; f < settings.folds; ++f) {
      std::vector<Eigen::Index> train, held;
      std::vector<std::string> train_ids;
      for (Eigen::Index i = 0; i < n; ++i) {
        if (out.fold[static_cast<std::size_t>(i)] == f) {
          held.push_back(i);
        } else {
          train.push_back(i);
          train_ids.push_back(out.ids[static_cast<std::size_t>(i)]);
        }
      }
      Pairs tp;
      tp.ids = IdList(train_ids);
      tp.source = columns(pairs.source, train);
      tp.target = columns(pairs.target, train);
      const CompensationResult rf = compensate(tp, cell.B_T_T_B_W(), settings.rigid, false);
      if (!rf.fit.usable())
        throw NoResultError("calibrate cooperative: the rigid compensation of fold " +
                            std::to_string(f + 1) + " failed: " + rf.fit.detail);
      const Eigen::Isometry3d C_inv = rf.fit.T_target_source.inverse();
      for (const Eigen::Index i : held)
        out.e_rigid_held_out.col(i) = pairs.source.col(i) - C_inv * pairs.target.col(i);
    }
  }
  return out;
}

Plan corrected_plan(const Cell& measured, const Cell& calibrated, const Plan& plan,
                    std::vector<std::string>* unreachable) {
  const Eigen::Isometry3d S_T_B_T = measured.tool.S_T_B;
  const Eigen::Isometry3d B_T_cal_T_S = calibrated.tool.S_T_B.inverse();
  Plan out;
  out.source = plan.source;
  out.cell_name = calibrated.name;
  out.counts = plan.counts;
  for (const PlanPoint& p : plan.points) {
    PlanPoint c = p;
    c.line = 0;
    const Eigen::Vector3d p_s = S_T_B_T * p.p_b_t;  // where the point is in the cell
    c.p_b_t = B_T_cal_T_S * p_s;
    const auto qt = corrected_joints(calibrated, Role::Tool, p, p_s);
    const auto qw = corrected_joints(calibrated, Role::Workpiece, p, p_s);
    if (!qt || !qw) {
      if (unreachable) unreachable->push_back(p.id);
      continue;
    }
    c.tool = *qt;
    c.workpiece = *qw;
    out.points.push_back(c);
  }
  out.counts.kept = out.points.size();
  return out;
}

CooperativeValidation validate_cooperative(const Cell& model, const Cell& nominal,
                                           const Plan& plan, const Eigen::Matrix3Xd& tool_s,
                                           const Eigen::Matrix3Xd& workpiece_s, Refit refit) {
  const auto n = static_cast<Eigen::Index>(plan.points.size());
  if (tool_s.cols() != n || workpiece_s.cols() != n)
    throw InputError("calibrate validate: the measurements and the plan differ in size");
  CooperativeValidation v;
  for (Role r : {Role::Tool, Role::Workpiece}) {
    std::vector<Joints> q;
    for (const PlanPoint& p : plan.points) q.push_back(p.joints(r));
    const CellRobot& m = model.robot(r);
    (r == Role::Tool ? v.tool : v.workpiece) =
        validate_kinematics(m.model, m.S_T_B, m.F_T_R.translation(), nominal.robot(r).model, q,
                            r == Role::Tool ? tool_s : workpiece_s, refit);
  }
  const Eigen::Matrix3d R_BT_S = model.tool.S_T_B.rotation().transpose();
  v.e_model = R_BT_S * ((tool_s - v.tool.predicted) - (workpiece_s - v.workpiece.predicted));
  v.e_nominal = R_BT_S * ((tool_s - v.tool.predicted_nominal) -
                          (workpiece_s - v.workpiece.predicted_nominal));
  return v;
}

}  // namespace coreg
