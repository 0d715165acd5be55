#include "coreg/jobs/simulate.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>

#include "coreg/calib/circle.hpp"
#include "coreg/core/error.hpp"
#include "coreg/io/json_fields.hpp"
#include "coreg/io/output_file.hpp"
#include "coreg/io/text_table.hpp"
#include "coreg/io/transform_file.hpp"
#include "coreg/jobs/messages.hpp"
#include "coreg/jobs/text.hpp"
#include "coreg/registration/compensation.hpp"
#include "coreg/registration/result_json.hpp"
#include "coreg/registration/statistics.hpp"

namespace coreg {
namespace {

std::string points_text(const std::vector<std::string>& ids, const Eigen::Matrix3Xd& xyz,
                        const std::string& comment, int decimals) {
  if (!xyz.allFinite()) throw NonFiniteResult("a simulated coordinate is not finite");
  std::ostringstream out;
  out << "# " << comment << "\nid,x,y,z\n";
  for (std::size_t i = 0; i < ids.size(); ++i) {
    const auto c = static_cast<Eigen::Index>(i);
    out << csv_field(ids[i]) << ',' << format_fixed(xyz(0, c), decimals) << ','
        << format_fixed(xyz(1, c), decimals) << ',' << format_fixed(xyz(2, c), decimals) << '\n';
  }
  return out.str();
}

std::string json_text(const nlohmann::json& j, const std::string& name) {
  require_finite(j, name);
  return j.dump(2) + "\n";
}

// e = p_T - p_W (Eq. 3) in B_T for measured points in S.
Eigen::Matrix3Xd deviations_b_t(const Cell& cell, const Measurement& m) {
  Pairs p;
  p.ids = IdList(m.ids);
  p.source = cell.tool.S_T_B.inverse() * m.tool_s;
  p.target = cell.tool.S_T_B.inverse() * m.workpiece_s;
  return cooperative_errors(p);
}

// The closed loop's plan: Eq. 6 for every point, the workpiece robot's reflector target
// inverse(B_T_T'_B_W) * p reached by IK nearest the plan's joints. Computed before anything is
// measured, so that a compensation that leaves too few points gives nothing.
struct ClosedLoopPlan {
  std::vector<std::string> ids, skipped;
  std::vector<Joints> tool, workpiece;
  nlohmann::json predicted;
};
ClosedLoopPlan closed_loop_plan(const SimulateJob& job, const Cell& believed) {
  const CompensationFile& cf = *job.compensation;
  const Eigen::Isometry3d nominal = believed.B_T_T_B_W();
  if ((cf.B_T_T_B_W.matrix() - nominal.matrix()).cwiseAbs().maxCoeff() > 1e-6)
    throw InputError(cf.path, 0, "B_T_T_B_W",
                     "differs from the nominal base transform of cell '" + believed.name + "' (" +
                         pose_line(nominal) + "): was it computed for another cell?");
  ClosedLoopPlan c;
  c.predicted = cf.json.value("after", nlohmann::json());
  if (!c.predicted.is_object() || !c.predicted.contains("eps") || !c.predicted["eps"].is_object() ||
      !c.predicted["eps"].value("mean", nlohmann::json()).is_number())
    throw InputError(cf.path, 0, "after.eps.mean",
                     "missing: expected the JSON written by coreg compensate --json");
  const Eigen::Isometry3d W_T_T = cf.B_T_T_B_W_corrected.inverse();
  for (const auto& p : job.plan.points) {
    const auto q =
        reflector_ik(believed.workpiece, W_T_T * p.p_b_t, p.workpiece, believed.joint_margin_deg);
    if (!q) {
      c.skipped.push_back(p.id);
      continue;
    }
    c.ids.push_back(p.id);
    c.tool.push_back(p.tool);
    c.workpiece.push_back(*q);
  }
  if (c.ids.size() < 3)
    throw InputError(cf.path + ": the compensated workpiece targets leave " +
                     std::to_string(c.ids.size()) + " reachable points");
  return c;
}

// truth.json: the seed, the simulation as used, the true and ideal transforms, each robot's
// errors and true model, the outliers.
nlohmann::json truth_json(const SimulateJob& job, const Cell& believed, const TrueCell& truth,
                          const Measurement& m) {
  const Cell& cell = job.cell;
  const SimulationSpec& spec = job.spec;
  const Eigen::Isometry3d B = believed.B_T_T_B_W();
  const Eigen::Isometry3d C_ideal = ideal_C(believed, m);
  nlohmann::json j;
  j["generator"] = "coreg simulate";
  j["seed"] = job.seed;
  j["cell"] = cell.name;
  j["plan"] = job.plan_name;
  j["n_points"] = m.ids.size();
  j["simulation"] = simulation_to_json(spec);
  j["T_C_true"] = transform_to_json(spec.T_C);
  j["B_T_T_B_W_nominal"] = transform_to_json(B);
  j["B_T_T_B_W_true"] = transform_to_json(cell.B_T_T_B_W() * spec.T_C);
  if (job.plan_cell) j["plan_cell"] = believed.name;
  j["S_T_B_T_true"] = transform_to_json(truth.tool.S_T_B);
  j["S_T_B_W_true"] = transform_to_json(truth.workpiece.S_T_B);
  j["C_true_B_T"] = transform_to_json(cell.B_T_T_B_W() * spec.T_C * cell.B_T_T_B_W().inverse());
  j["C_ideal_B_T"] = transform_to_json(C_ideal);
  j["T_C_ideal"] = transform_to_json(compensation_from_c(C_ideal, B));
  j["T_C_ideal_note"] =
      "C_ideal: the best rigid fit (Umeyama) of the true reflector positions without "
      "repeatability, "
      "noise and outliers: T_C plus the rigid part of the robots' own errors, what an ideal "
      "estimator finds";
  for (Role r : {Role::Tool, Role::Workpiece}) {
    const TrueRobot& t = truth.robot(r);
    j["robots"][role_name(r)] = {
        {"dh_deltas", t.dh_deltas},
        {"dh_deltas_columns", {"da_mm", "dalpha_deg", "dd_mm", "dtheta0_deg"}},
        {"reflector_offset_mm",
         {t.reflector_offset_mm.x(), t.reflector_offset_mm.y(), t.reflector_offset_mm.z()}},
        {"F_T_R_true", transform_to_json(t.F_T_R)},
        {"model_true", robot_to_json(t.model)}};
  }
  j["outliers"] = nlohmann::json::array();
  for (std::size_t i = 0; i < m.outlier_ids.size(); ++i)
    j["outliers"].push_back({{"id", m.outlier_ids[i]}, {"robot", m.outlier_robots[i]}});
  return j;
}

std::string truth_points_text(const Measurement& m, const std::string& origin) {
  std::ostringstream out;
  out << "# true reflector positions (no repeatability, noise or outliers), frame S, mm; " << origin
      << "\nid,tool_x,tool_y,tool_z,workpiece_x,workpiece_y,workpiece_z\n";
  for (std::size_t i = 0; i < m.ids.size(); ++i) {
    const auto c = static_cast<Eigen::Index>(i);
    out << csv_field(m.ids[i]);
    for (const Eigen::Matrix3Xd* x : {&m.tool_true, &m.workpiece_true})
      for (int k = 0; k < 3; ++k) out << ',' << format_number((*x)(k, c));
    out << '\n';
  }
  return out.str();
}

// The calibration sweeps of both robots (streams 10 and up), and what a perfect calibration
// would find from them.
void add_sweeps(const SimulateJob& job, const TrueCell& truth, const std::string& origin,
                SimulationReport& rep) {
  const Cell& cell = job.cell;
  std::uint64_t stream = 10;
  nlohmann::json st;
  for (Role r : {Role::Tool, Role::Workpiece})
    for (const SweepSpec& sw : calibration_sweeps()) {
      const Eigen::Matrix3Xd p = measure_sweep(truth, r, sw, stream++);
      std::ostringstream out;
      out << "# " << role_name(r) << " robot, A" << sw.joint << " sweep ("
          << (sw.link ? "reflector on link " + std::to_string(sw.link)
                      : std::string("flange reflector"))
          << "), measured by the simulated tracker, frame S, mm; " << origin
          << "\nid,x,y,z,angle_deg\n";
      for (std::size_t i = 0; i < sw.angles_deg.size(); ++i) {
        const auto c = static_cast<Eigen::Index>(i);
        out << sw.name << "_" << i + 1 << ',' << format_fixed(p(0, c), job.spec.decimals) << ','
            << format_fixed(p(1, c), job.spec.decimals) << ','
            << format_fixed(p(2, c), job.spec.decimals) << ',' << format_number(sw.angles_deg[i])
            << '\n';
      }
      rep.files.emplace_back("sweeps/" + role_name(r) + "_" + sw.name + ".csv", out.str());
      if (sw.name == "a5")
        st[role_name(r)]["reflector_offset_effective_mm"] =
            effective_reflector_offset(truth, cell, r, sw);
    }
  for (Role r : {Role::Tool, Role::Workpiece})
    st[role_name(r)]["S_T_B_axes"] = transform_to_json(axis_defined_base(truth, cell, r));
  st["B_T_T_B_W_axes"] = transform_to_json(axis_defined_base(truth, cell, Role::Tool).inverse() *
                                           axis_defined_base(truth, cell, Role::Workpiece));
  st["note"] =
      "what a perfect circle calibration finds: S_T_B_axes maps the nominal A1/A2 axes onto the "
      "true "
      "ones; reflector_offset_effective_mm is the true radius about A5 less the nominal "
      "axis-to-flange "
      "distance";
  rep.files.emplace_back("sweeps/truth.json", json_text(st, "sweeps/truth.json"));
}

// The closed loop measured: both robots again, the workpiece robot driven by Eq. 6.
void add_closed_loop(const SimulateJob& job, const Cell& believed, const TrueCell& truth,
                     const ClosedLoopPlan& cl, const DeviationStats& before,
                     const std::string& origin, SimulationReport& rep, std::ostringstream& text) {
  const Measurement m2 = measure(truth, cl.ids, cl.tool, cl.workpiece, 3);
  const std::string name = job.compensation->path.substr(job.compensation->path.rfind('/') + 1);
  rep.files.emplace_back("tool_compensated.csv",
                         points_text(cl.ids, m2.tool_s,
                                     "tool robot reflector, measured again (closed loop), frame "
                                     "S, mm; " +
                                         origin,
                                     job.spec.decimals));
  rep.files.emplace_back("workpiece_compensated.csv",
                         points_text(cl.ids, m2.workpiece_s,
                                     "workpiece robot reflector driven by Eq. 6 with " + name +
                                         ", measured, frame S, mm; " + origin,
                                     job.spec.decimals));
  const DeviationStats after = deviation_stats(deviations_b_t(believed, m2));
  nlohmann::json j;
  j["compensation"] = name;
  j["frame"] = "B_T";
  j["std_definition"] = "sample standard deviation (N - 1)";
  j["before_measured"] = stats_to_json(before);
  j["after_predicted"] = cl.predicted;
  j["after_predicted_note"] =
      "e' = p_T - inverse(C) p_W of the first measurement (coreg compensate)";
  j["after_measured"] = stats_to_json(after);
  j["after_measured_note"] =
      "e = p_T - p_W measured again with the workpiece robot driven by Eq. 6";
  const double measured = reduction(before, after);
  j["reduction_measured"] = std::isfinite(measured) ? nlohmann::json(measured) : nlohmann::json();
  j["skipped_unreachable"] = cl.skipped;
  j["coreg_version"] = coreg_version();
  j["command"] = job.command;
  rep.files.emplace_back("closed_loop.json", json_text(j, "closed_loop.json"));
  text << stats_table("Closed loop, measured: e = p_T - p_W with Eq. 6, frame B_T", after, true);
  text << std::fixed << std::setprecision(4) << "mean eps' predicted by compensate "
       << cl.predicted["eps"]["mean"].get<double>() << " mm, measured " << after.eps.mean
       << " mm; measured reduction " << std::setprecision(1) << 100.0 * reduction(before, after)
       << " %\n";
  for (const auto& id : cl.skipped)
    text << "skipped " << id << ": its Eq. 6 target is out of the workpiece robot's reach\n";
}

}  // namespace

CompensationFile read_compensation(const std::string& path, bool allow_ill_conditioned) {
  CompensationFile c;
  c.path = path;
  // Its per-pair results are not needed here: skipped as they are read (a million of them would
  // be over a gigabyte as a tree).
  c.json = read_json_file(path, "points", [](std::size_t, const nlohmann::json&) {});
  for (const char* key : {"B_T_T_B_W_corrected", "B_T_T_B_W"})
    if (!c.json.is_object() || !c.json.contains(key))
      throw InputError(path, 0, key,
                       "missing: expected the JSON written by coreg compensate --json");
  const auto& t = c.json.value("termination", nlohmann::json("converged"));
  const std::string term = t.is_string() ? t.get<std::string>() : t.dump();
  if (term != "converged" && term != "max_iterations")
    throw InputError(path, 0, "termination", "'" + term + "': this compensation is not usable");
  // A T_C its own fit did not determine must not reach a robot controller unasked.
  const nlohmann::json ill = c.json.value("ill_conditioned", nlohmann::json(false));
  if (!ill.is_boolean()) throw InputError(path, 0, "ill_conditioned", "expected true or false");
  if (ill.get<bool>() && !allow_ill_conditioned)
    throw IllConditionedError(
        path + ": this compensation is marked ill-conditioned (its data do not determine T_C: " +
        c.json.value("posedness", nlohmann::json::object())
            .value("message", std::string("see its posedness"))
            .substr(0, 300) +
        "); {allow_ill_conditioned} uses it anyway");
  c.B_T_T_B_W = transform_from_json(c.json["B_T_T_B_W"], path + ": B_T_T_B_W");
  c.B_T_T_B_W_corrected =
      transform_from_json(c.json["B_T_T_B_W_corrected"], path + ": B_T_T_B_W_corrected");
  return c;
}

SimulationReport run_simulate(const SimulateJob& job) {
  const Cell& cell = job.cell;
  const Cell& believed = job.plan_cell ? *job.plan_cell : cell;
  check_plan_against_cell(job.plan, believed, 0.01);
  std::optional<ClosedLoopPlan> loop;
  if (job.compensation) loop = closed_loop_plan(job, believed);
  const TrueCell truth = make_true_cell(cell, job.spec, job.seed);
  std::vector<std::string> ids;
  std::vector<Joints> q_tool, q_work;
  for (const auto& p : job.plan.points) {
    ids.push_back(p.id);
    q_tool.push_back(p.tool);
    q_work.push_back(p.workpiece);
  }
  const Measurement m = measure(truth, ids, q_tool, q_work, 2);
  const std::string origin = "coreg simulate, cell '" + cell.name + "', plan " + job.plan_name +
                             ", seed " + std::to_string(job.seed);
  SimulationReport rep;
  rep.inputs = {job.cell.source, job.plan.source};
  if (job.plan_cell) rep.inputs.push_back(job.plan_cell->source);
  if (job.compensation) rep.inputs.push_back(job.compensation->path);
  const int dec = job.spec.decimals;
  rep.files.emplace_back("tool.csv", points_text(ids, m.tool_s,
                                                 "tool robot reflector, measured by the simulated "
                                                 "tracker, frame S, mm; " +
                                                     origin,
                                                 dec));
  rep.files.emplace_back("workpiece.csv",
                         points_text(ids, m.workpiece_s,
                                     "workpiece robot reflector, measured by the simulated "
                                     "tracker, frame S, mm; " +
                                         origin,
                                     dec));
  rep.files.emplace_back("tool_base.json",
                         json_text(transform_to_json(believed.tool.S_T_B), "tool_base.json"));
  rep.files.emplace_back(
      "workpiece_base.json",
      json_text(transform_to_json(believed.workpiece.S_T_B), "workpiece_base.json"));
  rep.files.emplace_back("truth.json",
                         json_text(truth_json(job, believed, truth, m), "truth.json"));
  rep.files.emplace_back("truth_points.csv", truth_points_text(m, origin));
  if (job.sweeps) add_sweeps(job, truth, origin, rep);
  const DeviationStats before = deviation_stats(deviations_b_t(believed, m));
  const Eigen::Isometry3d C_ideal = ideal_C(believed, m);
  std::ostringstream text;
  text << "simulated " << ids.size() << " points of cell '" << cell.name << "', seed " << job.seed
       << ", " << m.outlier_ids.size() << " outliers\n";
  text << "true T_C (B_W):  " << pose_line(job.spec.T_C) << "\n";
  text << "ideal T_C (B_W): " << pose_line(compensation_from_c(C_ideal, believed.B_T_T_B_W()))
       << "\n";
  text << stats_table("Measured: e = p_T - p_W, frame B_T", before, false);
  if (loop) add_closed_loop(job, believed, truth, *loop, before, origin, rep, text);
  rep.text = text.str();
  return rep;
}

SimulationSpec simulation_spec(const Cell& cell, const SimulationOverrides& changes) {
  SimulationSpec spec = simulation_from_json(cell.simulation, cell.source + ": simulation");
  if (changes.perfect_robots) {
    for (Role r : {Role::Tool, Role::Workpiece}) {
      RobotSimulation& s = spec.robot(r);
      const double rp = s.repeatability_mm;
      s = RobotSimulation{};
      s.repeatability_mm = rp;
    }
  }
  if (changes.tracker_noise_mm) spec.tracker_noise_mm = *changes.tracker_noise_mm;
  if (changes.repeatability_mm)
    spec.tool.repeatability_mm = spec.workpiece.repeatability_mm = *changes.repeatability_mm;
  if (changes.outlier_fraction) spec.outlier_fraction = *changes.outlier_fraction;
  if (changes.T_C) spec.T_C = *changes.T_C;
  return spec;
}

std::vector<std::string> simulation_files() {
  std::vector<std::string> names = {
      "tool.csv",        "workpiece.csv",    "tool_base.json",       "workpiece_base.json",
      "truth.json",      "truth_points.csv", "tool_compensated.csv", "workpiece_compensated.csv",
      "closed_loop.json"};
  for (Role r : {Role::Tool, Role::Workpiece})
    for (const SweepSpec& sw : calibration_sweeps())
      names.push_back("sweeps/" + role_name(r) + "_" + sw.name + ".csv");
  names.emplace_back("sweeps/truth.json");
  return names;
}

namespace {

// An earlier run's files in `dir` that this one does not write (its closed loop, its sweeps),
// removed when the transaction commits; never an input. The sweeps folder goes with the last of
// its files, when it holds nothing else.
void remove_earlier_files(const SimulationReport& report, const std::string& dir,
                          const std::vector<std::string>& inputs) {
  namespace fs = std::filesystem;
  std::error_code ec;
  std::ptrdiff_t sweeps_removed = 0;
  for (const auto& name : simulation_files()) {
    const fs::path path = fs::path(dir) / name;
    if (!fs::exists(path, ec)) continue;
    const bool written = std::any_of(report.files.begin(), report.files.end(),
                                     [&](const auto& f) { return f.first == name; });
    const bool input = std::any_of(inputs.begin(), inputs.end(), [&](const std::string& in) {
      return !in.empty() && fs::equivalent(path, in, ec);
    });
    if (written || input) continue;
    remove_at_commit(path.string());
    sweeps_removed += name.rfind("sweeps/", 0) == 0;
  }
  const fs::path sweeps = fs::path(dir) / "sweeps";
  if (sweeps_removed > 0 &&
      std::distance(fs::directory_iterator(sweeps, ec), fs::directory_iterator()) == sweeps_removed)
    remove_at_commit(sweeps.string());
}

std::string slurp(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace

void write_simulation(const SimulationReport& report, const std::string& dir, bool overwrite,
                      const std::vector<std::string>& inputs) {
  namespace fs = std::filesystem;
  std::vector<std::string> read = report.inputs;
  read.insert(read.end(), inputs.begin(), inputs.end());
  std::vector<std::pair<fs::path, const std::string*>> changed;
  for (const auto& [name, text] : report.files) {
    const fs::path path = fs::path(dir) / name;
    check_output(path.string(), read, "-o");
    if (fs::exists(path) && slurp(path) == text) continue;
    if (fs::exists(path) && !overwrite)
      throw InputError(path.string() +
                       ": holds an earlier measurement that this run would replace; give "
                       "another -o folder, or --overwrite to replace it");
    changed.emplace_back(path, &text);
  }
  OutputTransaction outputs;  // the caller's, or the simulation's own
  make_output_folder(dir);
  for (const auto& [path, text] : changed) {
    make_output_folder(path.parent_path().string());
    write_file_atomic(path.string(), [&, t = text](std::ostream& out) { out << *t; });
  }
  if (overwrite) remove_earlier_files(report, dir, read);
  outputs.commit();
}

}  // namespace coreg
