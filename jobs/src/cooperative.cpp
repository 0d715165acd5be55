// Both robots of a cell calibrated and validated as library calls (jobs/cooperative.hpp).
#include "coreg/jobs/cooperative.hpp"

#include <filesystem>

#include <iomanip>
#include <map>
#include <sstream>

#include "coreg/core/error.hpp"
#include "coreg/core/warnings.hpp"
#include "coreg/io/point_file.hpp"
#include "coreg/io/text_table.hpp"
#include "coreg/io/transform_file.hpp"
#include "coreg/jobs/kinematics.hpp"
#include "coreg/jobs/text.hpp"
#include "coreg/registration/result_json.hpp"

namespace coreg {
namespace {

using PointsById = std::map<std::string, Eigen::Vector3d, std::less<>>;

PointsById points_by_id(const std::string& path) {
  const PointSet s = read_points(path, PointReadOptions{});
  if (s.ids.empty())
    throw InputError(path + ": no id column: the points are paired with the plan by id");
  PointsById at;
  for (Eigen::Index i = 0; i < s.xyz.cols(); ++i)
    at.emplace(std::string(s.ids[static_cast<std::size_t>(i)]), s.xyz.col(i));
  return at;
}

Eigen::Matrix3Xd columns(const std::vector<Eigen::Vector3d>& v) {
  Eigen::Matrix3Xd m(3, static_cast<Eigen::Index>(v.size()));
  for (std::size_t k = 0; k < v.size(); ++k) m.col(static_cast<Eigen::Index>(k)) = v[k];
  return m;
}

// Rows x'_e .. eps' of two statistics side by side (the paper's Table 2 layout, twice).
std::string side_by_side(const std::string& title, const std::string& left, const DeviationStats& a,
                         const std::string& right, const DeviationStats& b) {
  std::ostringstream o;
  o << title << " (" << a.n << " points; mm; sigma: sample standard deviation)\n";
  o << std::setw(8) << "" << std::left << std::setw(44) << ("  " + left) << ("  " + right)
    << std::right << '\n';
  o << std::setw(8) << "";
  for (int k = 0; k < 2; ++k)
    o << std::setw(11) << "mean" << std::setw(11) << "min" << std::setw(11) << "max"
      << std::setw(11) << "sigma";
  o << '\n';
  auto row = [&](const char* name, const ComponentStats& x, const ComponentStats& y) {
    o << std::setw(8) << std::left << name << std::right << std::fixed << std::setprecision(4);
    for (const ComponentStats* c : {&x, &y})
      o << std::setw(11) << c->mean << std::setw(11) << c->min << std::setw(11) << c->max
        << std::setw(11) << c->std;
    o << '\n';
  };
  row("x'_e", a.x, b.x);
  row("y'_e", a.y, b.y);
  row("z'_e", a.z, b.z);
  row("eps'", a.eps, b.eps);
  return o.str();
}

nlohmann::json robot_json(const RobotCalibrationResult& r, const CooperativeSettings& s) {
  nlohmann::json j = calibration_to_json(r.fit);
  if (r.base_only && r.full)
    j["held_out"] = {{"points", "held-out"},
                     {"folds", s.folds},
                     {"seed", s.seed},
                     {"base_only", residuals_to_json(r.base_only->held_out)},
                     {"full", residuals_to_json(r.full->held_out)},
                     {"all_converged", r.base_only->all_converged && r.full->all_converged}};
  return j;
}

// Warns of each solver that stopped before converging (both robots' and their folds'); true
// when none did.
bool converged_or_warn(const CooperativeCalibration& c) {
  bool converged = true;
  for (Role r : {Role::Tool, Role::Workpiece}) {
    const RobotCalibrationResult& rc = c.robot(r);
    if (!rc.fit.converged) {
      warn("the " + role_name(r) +
           " robot's solver stopped before converging: " + rc.fit.termination);
      converged = false;
    }
    if (rc.base_only && rc.full && (!rc.base_only->all_converged || !rc.full->all_converged)) {
      warn("a fold of the " + role_name(r) + " robot's solver stopped before converging");
      converged = false;
    }
  }
  return converged;
}

nlohmann::json relative_error_json(const CooperativeCalibration& c, const CooperativeSettings& s) {
  nlohmann::json rel;
  rel["frame"] = "B_T";
  rel["std_definition"] = "sample standard deviation (N - 1)";
  rel["before"] = stats_to_json(c.rigid.before);
  rel["rigid"] = {{"method", method_name(s.rigid.method)},
                  {"rejection", rejection_name(s.rigid.rejection)},
                  {"what", "e' = p_T - inverse(C) p_W"},
                  {"fitting", stats_to_json(deviation_stats(c.e_rigid_fit))}};
  rel["kinematic"] = {
      {"what",
       "e' = delta_T - delta_W, delta = measured - predicted by the robot's calibrated model"},
      {"fitting", stats_to_json(deviation_stats(c.e_kinematic_fit))}};
  if (!c.fold.empty()) {
    rel["folds"] = s.folds;
    rel["seed"] = s.seed;
    rel["rigid"]["held_out"] = stats_to_json(deviation_stats(c.e_rigid_held_out));
    rel["kinematic"]["held_out"] = stats_to_json(deviation_stats(c.e_kinematic_held_out));
  }
  return rel;
}

}  // namespace

PlanMeasurements pair_with_plan(const Plan& plan, const std::string& tool_file,
                                const std::string& workpiece_file, bool allow_unpaired) {
  PointsById tool = points_by_id(tool_file), work = points_by_id(workpiece_file);
  PlanMeasurements m;
  m.plan = plan;
  m.plan.points.clear();
  std::vector<Eigen::Vector3d> t, w;
  for (const PlanPoint& p : plan.points) {
    const auto it = tool.find(p.id), iw = work.find(p.id);
    if (it == tool.end() || iw == work.end()) {
      if (!allow_unpaired)
        throw InputError((it == tool.end() ? tool_file : workpiece_file) + ": the plan's point " +
                         quote_text(p.id) + " (" + plan.source + " line " + std::to_string(p.line) +
                         ") is not measured; {allow_unpaired} leaves such points out");
      m.skipped.push_back(p.id);
      continue;
    }
    m.plan.points.push_back(p);
    t.push_back(it->second);
    w.push_back(iw->second);
    tool.erase(it);
    work.erase(iw);
  }
  for (const PointsById* rest : {&tool, &work})
    if (!rest->empty())
      warn((rest == &tool ? tool_file : workpiece_file) + ": " + std::to_string(rest->size()) +
           " points are not in the plan and are not used");
  m.tool = columns(t);
  m.work = columns(w);
  return m;
}

CooperativeJob read_cooperative_job(const std::string& cell_file, const std::string& plan_file,
                                    const std::string& tool_file, const std::string& workpiece_file,
                                    bool allow_unpaired) {
  CooperativeJob job;
  job.cell = load_cell(cell_file);
  const Plan plan = read_plan(plan_file);
  check_plan_against_cell(plan, job.cell, 0.01);
  job.measured = pair_with_plan(plan, tool_file, workpiece_file, allow_unpaired);
  job.plan_file = plan_file;
  return job;
}

CooperativeReport run_calibrate_cooperative(const CooperativeJob& job) {
  const Plan& plan = job.measured.plan;
  const int folds = job.settings.folds;
  if (folds == 1 || static_cast<std::size_t>(folds) > plan.points.size())
    throw InputError("{folds} " + std::to_string(folds) + ": give 0 or between 2 and the " +
                     std::to_string(plan.points.size()) + " measured points of the plan");
  CooperativeReport r;
  r.calibration =
      calibrate_cooperative(job.cell, plan, job.measured.tool, job.measured.work, job.settings);
  r.settings = job.settings;
  r.cell = job.cell.name;
  r.nominal_B_T_T_B_W = job.cell.B_T_T_B_W();
  r.plan_file = job.plan_file;
  r.points = plan.points.size();
  r.skipped = job.measured.skipped;
  r.converged = converged_or_warn(r.calibration);
  if (!job.corrected_plan) return r;
  r.corrected = corrected_plan(job.cell, r.calibration.calibrated, plan, &r.unreachable);
  for (const auto& id : r.unreachable)
    warn("corrected plan: skipped " + id +
         ": a calibrated robot cannot reach it within the joint margin");
  if (r.corrected.points.size() < 3)
    throw InputError(job.plan_file + ": the calibrated models reach only " +
                     std::to_string(r.corrected.points.size()) + " of its points");
  return r;
}

void CooperativeReport::write_corrected_plan(const std::string& path) const {
  write_plan(path, corrected,
             {"coreg calibrate cooperative: the points of " +
                  std::filesystem::path(plan_file).filename().string() +
                  ", joint values from the calibrated models of cell '" +
                  calibration.calibrated.name + "'",
              "reflector positions in the calibrated B_T (mm), joints in deg"});
}

std::string CooperativeReport::progress_text() const {
  std::ostringstream o;
  for (const auto& id : skipped) o << "skipped: " << id << " (not measured by both robots)\n";
  for (Role role : {Role::Tool, Role::Workpiece}) {
    const RobotCalibrationResult& rc = calibration.robot(role);
    o << role_name(role) << " robot: " << rc.fit.n_free << " free parameters, condition number "
      << std::fixed << std::setprecision(1) << rc.fit.condition_number << ", " << rc.fit.iterations
      << " iterations\n";
    o << residuals_line("  fitting points, nominal model (base and offset fitted)", rc.fit.start)
      << residuals_line("  fitting points, calibrated", rc.fit.fit);
    if (rc.base_only && rc.full)
      o << residuals_line("  held-out points, base + offset", rc.base_only->held_out)
        << residuals_line("  held-out points, calibrated", rc.full->held_out);
  }
  return o.str();
}

std::string CooperativeReport::text() const {
  const CooperativeCalibration& c = calibration;
  std::ostringstream out;
  out << stats_table("Before compensation: e = p_T - p_W, frame B_T", c.rigid.before, false)
      << '\n';
  out << side_by_side("After compensation, fitting points: e', frame B_T",
                      "rigid T_C (" + method_name(settings.rigid.method) + ", " +
                          rejection_name(settings.rigid.rejection) + "), every point",
                      deviation_stats(c.e_rigid_fit), "both robots' models calibrated",
                      deviation_stats(c.e_kinematic_fit))
      << '\n';
  if (!c.fold.empty())
    out << side_by_side("After compensation, held-out points (" + std::to_string(settings.folds) +
                            " folds, seed " + std::to_string(settings.seed) + "): e', frame B_T",
                        "rigid T_C", deviation_stats(c.e_rigid_held_out),
                        "both robots' models calibrated", deviation_stats(c.e_kinematic_held_out))
        << '\n';
  out << "T_C rigid (frame B_W):      " << pose_line(c.rigid.T_C) << '\n';
  out << "T_C kinematic (frame B_W):  " << pose_line(c.T_C) << '\n';
  out << "B_T_T_B_W calibrated:       " << pose_line(c.B_T_T_B_W) << '\n';
  return out.str();
}

nlohmann::json CooperativeReport::to_json(const std::string& corrected_plan_file) const {
  const CooperativeCalibration& c = calibration;
  nlohmann::json j;
  j["what"] =
      "cooperative kinematic calibration by coreg calibrate cooperative: both robots' bases, "
      "reflector offsets and geometric parameters from the paired grid; relative errors in mm, "
      "frame B_T";
  j["cell"] = cell;
  j["plan"] = plan_file;
  j["points"] = points;
  j["redundancy_tolerance"] = settings.kinematic.redundancy_tolerance;
  for (Role r : {Role::Tool, Role::Workpiece})
    j["robots"][role_name(r)] = robot_json(c.robot(r), settings);
  j["B_T_T_B_W_nominal"] = transform_to_json(nominal_B_T_T_B_W);
  j["B_T_T_B_W_calibrated"] = transform_to_json(c.B_T_T_B_W);
  j["T_C_kinematic"] = transform_to_json(c.T_C);
  j["T_C_kinematic_note"] =
      "inverse(nominal B_T_T_B_W) * calibrated B_T_T_B_W; the geometric parameters carry the rest";
  j["T_C_rigid"] = transform_to_json(c.rigid.T_C);
  j["skipped_unpaired"] = skipped;
  j["relative_error"] = relative_error_json(c, settings);
  j["converged"] = converged;
  if (!corrected_plan_file.empty())
    j["corrected_plan"] = {{"file", corrected_plan_file},
                           {"points", corrected.points.size()},
                           {"unreachable", unreachable}};
  return j;
}

CooperativeValidationReport run_validate_cooperative(const Cell& model, const Cell& nominal,
                                                     const PlanMeasurements& measured,
                                                     Refit refit) {
  CooperativeValidationReport r;
  r.validation =
      validate_cooperative(model, nominal, measured.plan, measured.tool, measured.work, refit);
  r.cell = model.name;
  r.nominal_cell = nominal.name;
  r.refit = refit;
  r.points = measured.plan.points.size();
  r.skipped = measured.skipped;
  return r;
}

std::string CooperativeValidationReport::progress_text() const {
  std::ostringstream o;
  for (const auto& id : skipped) o << "skipped: " << id << " (not measured by both robots)\n";
  o << "calibrate validate: cell '" << cell << "' on " << points << " paired points, refit "
    << refit_name(refit) << "\n"
    << residuals_line("tool robot", validation.tool.error)
    << residuals_line("workpiece robot", validation.workpiece.error);
  return o.str();
}

std::string CooperativeValidationReport::text() const {
  return side_by_side("Relative error of the pair e' = delta_T - delta_W, frame B_T",
                      "the cell's calibrated models", deviation_stats(validation.e_model),
                      "the nominal models (base and offset fitted)",
                      deviation_stats(validation.e_nominal));
}

nlohmann::json CooperativeValidationReport::to_json() const {
  const CooperativeValidation& v = validation;
  auto robot = [](const KinematicValidation& k) {
    return nlohmann::json{{"error", residuals_to_json(k.error)},
                          {"nominal_error", residuals_to_json(k.nominal)}};
  };
  return {{"what", "a calibrated cell's robots predicting another paired measurement; mm"},
          {"cell", cell},
          {"nominal_cell", nominal_cell},
          {"refit", refit_name(refit)},
          {"points", points},
          {"skipped_unpaired", skipped},
          {"robots", {{"tool", robot(v.tool)}, {"workpiece", robot(v.workpiece)}}},
          {"relative_error",
           {{"model", stats_to_json(deviation_stats(v.e_model))},
            {"nominal", stats_to_json(deviation_stats(v.e_nominal))}}}};
}

}  // namespace coreg
