// coreg calibrate cooperative: both robots of a cell calibrated from the paired grid
// measurements (calib/cooperative.hpp), the relative error recomputed with the calibrated
// models beside the paper's rigid T_C, and a calibrated cell and plan to drive the robots with.
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>
#include <thread>

#include "commands.hpp"
#include "common.hpp"
#include "coreg/calib/cooperative.hpp"
#include "coreg/io/error.hpp"
#include "coreg/io/point_file.hpp"
#include "coreg/io/transform_file.hpp"
#include "coreg/registration/result_json.hpp"

namespace coreg::cli {
namespace {

struct CoopOptions {
  std::string cell, plan, tool, workpiece, output, json, corrected_plan;
  MethodOptions method;
  int folds = 5, threads = 0, max_iterations = 100;
  std::uint64_t seed = 1;
  double tolerance = 1e-3;
  bool allow_unpaired = false;
};

// A measurement file's points by id.
std::map<std::string, Eigen::Vector3d, std::less<>> points_by_id(const std::string& path) {
  const PointSet s = read_points(path, PointReadOptions{});
  if (s.ids.empty())
    throw InputError(path + ": no id column: the points are paired with the plan by id");
  std::map<std::string, Eigen::Vector3d, std::less<>> at;
  for (Eigen::Index i = 0; i < s.xyz.cols(); ++i)
    at.emplace(std::string(s.ids[static_cast<std::size_t>(i)]), s.xyz.col(i));
  return at;
}

// The plan's points that both files measured, with both measurements in the plan's order. A
// plan point missing from a file is an error naming it, or with --allow-unpaired left out and
// listed (a lost beam need not end the calibration).
struct PlanMeasurements {
  Plan plan;
  Eigen::Matrix3Xd tool, work;
  std::vector<std::string> skipped;
};
PlanMeasurements pair_with_plan(const Plan& plan, const std::string& tool_path,
                                const std::string& work_path, bool allow_unpaired) {
  auto tool = points_by_id(tool_path), work = points_by_id(work_path);
  PlanMeasurements m;
  m.plan = plan;
  m.plan.points.clear();
  std::vector<Eigen::Vector3d> t, w;
  for (const PlanPoint& p : plan.points) {
    const auto it = tool.find(p.id), iw = work.find(p.id);
    if (it == tool.end() || iw == work.end()) {
      if (!allow_unpaired)
        throw InputError((it == tool.end() ? tool_path : work_path) + ": the plan's point " +
                         quote_text(p.id) + " (" + plan.source + " line " +
                         std::to_string(p.line) +
                         ") is not measured; --allow-unpaired leaves such points out");
      m.skipped.push_back(p.id);
      continue;
    }
    m.plan.points.push_back(p);
    t.push_back(it->second);
    w.push_back(iw->second);
    tool.erase(it);
    work.erase(iw);
  }
  for (const auto* rest : {&tool, &work})
    if (!rest->empty())
      std::cerr << "warning: " << (rest == &tool ? tool_path : work_path) << ": " << rest->size()
                << " points are not in the plan and are not used\n";
  m.tool.resize(3, static_cast<Eigen::Index>(t.size()));
  m.work.resize(3, static_cast<Eigen::Index>(w.size()));
  for (std::size_t k = 0; k < t.size(); ++k) {
    m.tool.col(static_cast<Eigen::Index>(k)) = t[k];
    m.work.col(static_cast<Eigen::Index>(k)) = w[k];
  }
  for (const auto& id : m.skipped)
    std::cerr << "skipped: " << id << " (not measured by both robots)\n";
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

nlohmann::json robot_json(const RobotCalibrationResult& r, const CoopOptions& o) {
  nlohmann::json j = calibration_json(r.fit);
  if (r.base_only && r.full)
    j["held_out"] = {{"points", "held-out"},
                     {"folds", o.folds},
                     {"seed", o.seed},
                     {"base_only", summary_json(r.base_only->held_out)},
                     {"full", summary_json(r.full->held_out)},
                     {"all_converged", r.base_only->all_converged && r.full->all_converged}};
  return j;
}

int run_cooperative(const CoopOptions& o) {
  const std::vector<std::string> inputs = {o.cell, o.plan, o.tool, o.workpiece};
  check_outputs({{o.output, "-o"}, {o.json, "--json"}, {o.corrected_plan, "--corrected-plan"}},
                inputs);
  const Cell cell = load_cell(o.cell);
  const Plan full_plan = read_plan(o.plan);
  check_plan_against_cell(full_plan, cell, 0.01);
  const PlanMeasurements pm = pair_with_plan(full_plan, o.tool, o.workpiece, o.allow_unpaired);
  const Plan& plan = pm.plan;
  const Eigen::Matrix3Xd& tool = pm.tool;
  const Eigen::Matrix3Xd& work = pm.work;
  if (o.folds == 1 || static_cast<std::size_t>(o.folds) > plan.points.size())
    throw InputError("--folds " + std::to_string(o.folds) +
                     ": give 0 or between 2 and the plan's " + std::to_string(plan.points.size()) +
                     " points");

  CooperativeSettings s;
  s.kinematic.redundancy_tolerance = o.tolerance;
  s.kinematic.max_iterations = o.max_iterations;
  s.kinematic.threads = o.threads > 0
                            ? o.threads
                            : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  s.rigid = o.method.read();
  s.folds = o.folds;
  s.seed = o.seed;
  const CooperativeCalibration c = calibrate_cooperative(cell, plan, tool, work, s);

  bool converged = true;
  for (Role r : {Role::Tool, Role::Workpiece}) {
    const RobotCalibrationResult& rc = c.robot(r);
    std::cerr << role_name(r) << " robot: " << rc.fit.n_free
              << " free parameters, condition number " << std::fixed << std::setprecision(1)
              << rc.fit.condition_number << ", " << rc.fit.iterations << " iterations\n";
    converged = converged && rc.fit.converged;
    if (!rc.fit.converged)
      std::cerr << "warning: the " << role_name(r)
                << " robot's solver stopped before converging: " << rc.fit.termination << "\n";
    print_summary("  fitting points, nominal model (base and offset fitted)", rc.fit.start);
    print_summary("  fitting points, calibrated", rc.fit.fit);
    if (rc.base_only && rc.full) {
      print_summary("  held-out points, base + offset", rc.base_only->held_out);
      print_summary("  held-out points, calibrated", rc.full->held_out);
      if (!rc.base_only->all_converged || !rc.full->all_converged) {
        std::cerr << "warning: a fold's solver stopped before converging\n";
        converged = false;
      }
    }
  }
  std::ostream& out = o.json == "-" ? std::cerr : std::cout;  // stdout holds the JSON then
  out << stats_table("Before compensation: e = p_T - p_W, frame B_T", c.rigid.before, false)
      << '\n';
  out << side_by_side("After compensation, fitting points: e', frame B_T",
                      "rigid T_C (" + method_name(s.rigid.method) + ", " +
                          rejection_name(s.rigid.rejection) + "), every point",
                      deviation_stats(c.e_rigid_fit), "both robots' models calibrated",
                      deviation_stats(c.e_kinematic_fit))
      << '\n';
  if (!c.fold.empty())
    out << side_by_side("After compensation, held-out points (" + std::to_string(o.folds) +
                            " folds, seed " + std::to_string(o.seed) + "): e', frame B_T",
                        "rigid T_C", deviation_stats(c.e_rigid_held_out),
                        "both robots' models calibrated", deviation_stats(c.e_kinematic_held_out))
        << '\n';
  out << "T_C rigid (frame B_W):      " << pose_line(c.rigid.T_C) << '\n';
  out << "T_C kinematic (frame B_W):  " << pose_line(c.T_C) << '\n';
  out << "B_T_T_B_W calibrated:       " << pose_line(c.B_T_T_B_W) << '\n';

  std::vector<std::string> unreachable;
  Plan corrected;
  if (!o.corrected_plan.empty()) {
    corrected = corrected_plan(cell, c.calibrated, plan, &unreachable);
    for (const auto& id : unreachable)
      std::cerr << "corrected plan: skipped " << id
                << ": a calibrated robot cannot reach it within the joint margin\n";
    if (corrected.points.size() < 3)
      throw InputError(o.plan + ": the calibrated models reach only " +
                       std::to_string(corrected.points.size()) + " of its points");
  }

  nlohmann::json j;
  j["what"] =
      "cooperative kinematic calibration by coreg calibrate cooperative: both robots' bases, "
      "reflector offsets and geometric parameters from the paired grid; relative errors in mm, "
      "frame B_T";
  j["cell"] = cell.name;
  j["plan"] = o.plan;
  j["points"] = plan.points.size();
  j["redundancy_tolerance"] = o.tolerance;
  for (Role r : {Role::Tool, Role::Workpiece})
    j["robots"][role_name(r)] = robot_json(c.robot(r), o);
  j["B_T_T_B_W_nominal"] = transform_to_json(cell.B_T_T_B_W());
  j["B_T_T_B_W_calibrated"] = transform_to_json(c.B_T_T_B_W);
  j["T_C_kinematic"] = transform_to_json(c.T_C);
  j["T_C_kinematic_note"] =
      "inverse(nominal B_T_T_B_W) * calibrated B_T_T_B_W; the geometric parameters carry the rest";
  j["T_C_rigid"] = transform_to_json(c.rigid.T_C);
  j["skipped_unpaired"] = pm.skipped;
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
    rel["folds"] = o.folds;
    rel["seed"] = o.seed;
    rel["rigid"]["held_out"] = stats_to_json(deviation_stats(c.e_rigid_held_out));
    rel["kinematic"]["held_out"] = stats_to_json(deviation_stats(c.e_kinematic_held_out));
  }
  j["relative_error"] = rel;
  j["converged"] = converged;
  if (!o.corrected_plan.empty())
    j["corrected_plan"] = {{"file", o.corrected_plan},
                           {"points", corrected.points.size()},
                           {"unreachable", unreachable}};

  // Every output is made before any is written; the cell last, as the result the rest refer to.
  if (!o.corrected_plan.empty())
    write_plan(o.corrected_plan, corrected,
               {"coreg calibrate cooperative: the points of " +
                    std::filesystem::path(o.plan).filename().string() +
                    ", joint values from the calibrated models of cell '" + c.calibrated.name + "'",
                "reflector positions in the calibrated B_T (mm), joints in deg"});
  if (!o.json.empty()) write_json(o.json, j);
  write_json(o.output, cell_to_json(c.calibrated));
  return kOk;
}

}  // namespace

void add_cooperative_validation(CLI::App& v, CoopValidateOptions& o) {
  const std::string g = "A calibrated cell (both robots, pair by pair)";
  v.add_option("--cell", o.cell,
               "a cell file of calibrate cooperative -o (its models, bases and reflector offsets)")
      ->group(g);
  v.add_option("--nominal-cell", o.nominal_cell,
               "the cell whose nominal models the calibrated ones are compared with")
      ->capture_default_str()
      ->group(g);
  v.add_option("--plan", o.plan, "the plan the robots were measured along (its joints)")
      ->check(CLI::ExistingFile)
      ->group(g);
  v.add_option("--tool", o.tool, "the tool robot's measured reflector positions (id,x,y,z, S)")
      ->check(CLI::ExistingFile)
      ->group(g);
  v.add_option("--workpiece", o.workpiece, "the workpiece robot's, likewise")
      ->check(CLI::ExistingFile)
      ->group(g);
}

int run_cooperative_validation(const CoopValidateOptions& o, const std::string& refit_text,
                               const std::string& json) {
  check_outputs({{json, "--json"}}, {o.cell, o.plan, o.tool, o.workpiece});
  if (o.plan.empty() || o.tool.empty() || o.workpiece.empty())
    throw InputError("calibrate validate --cell needs --plan, --tool and --workpiece");
  const Refit refit = parse_refit(refit_text);
  const Cell model = load_cell(o.cell), nominal = load_cell(o.nominal_cell);
  const PlanMeasurements pm = pair_with_plan(read_plan(o.plan), o.tool, o.workpiece, o.allow_unpaired);
  const CooperativeValidation v =
      validate_cooperative(model, nominal, pm.plan, pm.tool, pm.work, refit);
  std::cerr << "calibrate validate: cell '" << model.name << "' on " << pm.plan.points.size()
            << " paired points, refit " << refit_name(refit) << "\n";
  print_summary("tool robot", v.tool.error);
  print_summary("workpiece robot", v.workpiece.error);
  std::cout << side_by_side("Relative error of the pair e' = delta_T - delta_W, frame B_T",
                            "the cell's calibrated models", deviation_stats(v.e_model),
                            "the nominal models (base and offset fitted)",
                            deviation_stats(v.e_nominal));
  nlohmann::json j = {{"what", "a calibrated cell's robots predicting another paired measurement; mm"},
                      {"cell", model.name},
                      {"nominal_cell", nominal.name},
                      {"refit", refit_name(refit)},
                      {"points", pm.plan.points.size()},
                      {"skipped_unpaired", pm.skipped},
                      {"robots",
                       {{"tool", {{"error", summary_json(v.tool.error)},
                                  {"nominal_error", summary_json(v.tool.nominal)}}},
                        {"workpiece", {{"error", summary_json(v.workpiece.error)},
                                       {"nominal_error", summary_json(v.workpiece.nominal)}}}}},
                      {"relative_error",
                       {{"model", stats_to_json(deviation_stats(v.e_model))},
                        {"nominal", stats_to_json(deviation_stats(v.e_nominal))}}}};
  if (!json.empty()) write_json(json, j);
  return kOk;
}

CLI::App* add_calibrate_cooperative(CLI::App& calibrate, Runner& run) {
  auto o = std::make_shared<CoopOptions>();
  CLI::App* k = calibrate.add_subcommand(
      "cooperative",
      "both robots of a cell calibrated from the paired grid measurements (each robot's plan\n"
      "joints and its measured reflector): base pose, reflector offset and geometric\n"
      "parameters as calibrate kinematics finds them; prints the relative error e' the\n"
      "calibrated models leave (Table 2 layout) beside the rigid T_C's, on the fitting points\n"
      "and on held-out ones. Writes the calibrated cell (-o; for grid, program and simulate\n"
      "--plan-cell) and, with --corrected-plan, the plan's points with the calibrated models'\n"
      "joint values (for coreg program).");
  k->add_option("--cell", o->cell, kCellHelp)->required();
  k->add_option("--plan", o->plan, "the plan CSV the robots were measured along (its joints)")
      ->check(CLI::ExistingFile)
      ->required();
  k->add_flag("--allow-unpaired", o->allow_unpaired,
              "leave out (and list) the plan's points that either file did not measure instead of "
              "stopping with an error");
  k->add_option("--tool", o->tool,
                "the tool robot's measured reflector positions, id,x,y,z (frame S, mm)")
      ->check(CLI::ExistingFile)
      ->required();
  k->add_option("--workpiece", o->workpiece,
                "the workpiece robot's measured reflector positions, id,x,y,z (frame S, mm)")
      ->check(CLI::ExistingFile)
      ->required();
  k->add_option("--folds", o->folds,
                "k-fold cross-validation by grid point (0: none): held-out e' of both the rigid "
                "T_C and the calibrated models, and each robot's held-out residuals")
      ->check(CLI::Range(0, 100000))
      ->capture_default_str();
  k->add_option("--seed", o->seed, "seed of the fold shuffle")->capture_default_str();
  o->method.add_to(*k, "svd", "Rigid T_C (for comparison)");
  k->add_option("--redundancy-tolerance", o->tolerance,
                "a parameter whose Jacobian column lies within this share of the span of those "
                "kept before it is fixed as redundant")
      ->check(positive_number())
      ->capture_default_str();
  k->add_option("--lm-iterations", o->max_iterations,
                "iteration cap of each robot's Levenberg-Marquardt fit (--max-iterations is the "
                "rigid method's)")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  k->add_option("--threads", o->threads,
                "folds fitted at a time (0: the machine's cores; results do not depend on it)")
      ->capture_default_str();
  k->add_option("--json", o->json,
                "every figure: both calibrations (parameters, residuals, held_out), T_C, the "
                "relative errors (mm); '-': stdout (the tables go to stderr)");
  k->add_option("--corrected-plan", o->corrected_plan,
                "write the plan's points with joint values from the calibrated models (IK "
                "nearest the plan's joints), for coreg program and simulate --plan-cell");
  k->add_option("-o,--output", o->output, "the calibrated cell (JSON)")->required();
  run = [o]() { return run_cooperative(*o); };
  return k;
}

}  // namespace coreg::cli
