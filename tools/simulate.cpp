// coreg simulate: a laser tracker measuring two simulated robots along a plan (and, with
// --compensation, again with the workpiece robot driven by Eq. 6).
#include <filesystem>
#include <sstream>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <optional>

#include "commands.hpp"
#include "common.hpp"
#include "coreg/io/error.hpp"
#include "coreg/io/json_fields.hpp"
#include "coreg/io/output_file.hpp"
#include "coreg/io/text_table.hpp"
#include "coreg/io/transform_file.hpp"
#include "coreg/registration/compensation.hpp"
#include "coreg/registration/result_json.hpp"
#include "coreg/registration/statistics.hpp"
#include "coreg/sim/simulate.hpp"

namespace coreg::cli {
namespace {

struct SimulateOptions {
  std::string cell, plan, output, compensation, true_T_C, plan_cell;
  bool sweeps = false;
  std::uint64_t seed = 1;
  std::optional<double> tracker_noise, repeatability, outliers;
  bool perfect = false;
  bool allow_ill_conditioned = false, overwrite = false;
};

// Everything a run writes, held until the run is complete (a few MB at most). Then a file of an
// earlier measurement that differs from this run's stops it before anything is written, unless
// --overwrite; one with the same bytes (the same seed and plan) is left as it is.
class Outputs {
 public:
  void add(const std::string& path, std::string text) { files_.emplace_back(path, std::move(text)); }
  void add_json(const std::string& path, const nlohmann::json& j) {
    require_finite(j, path);
    add(path, j.dump(2) + "\n");
  }
  void write(bool overwrite, const std::vector<std::string>& inputs) const {
    std::vector<const std::pair<std::string, std::string>*> changed;
    for (const auto& f : files_) {
      check_output(f.first, inputs, "-o");
      if (!std::filesystem::exists(f.first)) {
        changed.push_back(&f);
        continue;
      }
      if (test_slurp(f.first) == f.second) continue;
      if (!overwrite)
        throw InputError(f.first +
                         ": holds an earlier measurement that this run would replace; give "
                         "another -o folder, or --overwrite to replace it");
      changed.push_back(&f);
    }
    for (const auto* f : changed)
      write_file_atomic(f->first, [&](std::ostream& out) { out << f->second; });
  }

 private:
  static std::string test_slurp(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::ostringstream ss;
    ss << in.rdbuf();
    return ss.str();
  }
  std::vector<std::pair<std::string, std::string>> files_;
};

std::string points_text(const std::vector<std::string>& ids, const Eigen::Matrix3Xd& xyz,
                        const std::string& comment, int decimals) {
  if (!xyz.allFinite()) throw NonFiniteResult("a simulated coordinate is not finite");
  std::ostringstream out;
  out << "# " << comment << "\nid,x,y,z\n";
  for (std::size_t i = 0; i < ids.size(); ++i) {
    const auto c = static_cast<Eigen::Index>(i);
    out << ids[i] << ',' << format_fixed(xyz(0, c), decimals) << ','
        << format_fixed(xyz(1, c), decimals) << ',' << format_fixed(xyz(2, c), decimals) << '\n';
  }
  return out.str();
}

/// e = p_T - p_W (Eq. 3) in B_T for measured points in S.
Eigen::Matrix3Xd deviations_b_t(const Cell& cell, const Measurement& m) {
  Pairs p;
  p.ids = IdList(m.ids);
  p.source = cell.tool.S_T_B.inverse() * m.tool_s;
  p.target = cell.tool.S_T_B.inverse() * m.workpiece_s;
  return cooperative_errors(p);
}

int run(const SimulateOptions& o) {
  const Cell cell = load_cell(o.cell);
  SimulationSpec spec = simulation_from_json(cell.simulation, cell.source + ": simulation");
  if (o.perfect) {
    for (Role r : {Role::Tool, Role::Workpiece}) {
      RobotSimulation& s = spec.robot(r);
      const double rp = s.repeatability_mm;
      s = RobotSimulation{};
      s.repeatability_mm = rp;
    }
  }
  if (o.tracker_noise) spec.tracker_noise_mm = *o.tracker_noise;
  if (o.repeatability)
    spec.tool.repeatability_mm = spec.workpiece.repeatability_mm = *o.repeatability;
  if (o.outliers) spec.outlier_fraction = *o.outliers;
  if (!o.true_T_C.empty()) spec.T_C = read_transform(o.true_T_C);

  // The cell the controllers believe (the plan's), and the true one the simulator measures.
  const Cell believed = o.plan_cell.empty() ? cell : load_cell(o.plan_cell);
  const Plan plan = read_plan(o.plan);
  check_plan_against_cell(plan, believed, 0.01);

  const std::filesystem::path dir(o.output);
  auto file = [&](const std::string& name) { return (dir / name).string(); };
  const std::vector<std::string> inputs = {o.cell, o.plan, o.compensation, o.true_T_C,
                                           o.plan_cell};
  std::vector<std::string> names = {file("tool.csv"),       file("workpiece.csv"),
                                    file("tool_base.json"), file("workpiece_base.json"),
                                    file("truth.json"),     file("truth_points.csv")};
  if (!o.compensation.empty())
    for (const char* f : {"tool_compensated.csv", "workpiece_compensated.csv", "closed_loop.json"})
      names.push_back(file(f));
  for (const auto& f : names) check_output(f, inputs, "-o");

  // The closed loop's input is checked before anything is written.
  std::optional<Eigen::Isometry3d> B_corr;
  nlohmann::json predicted;
  if (!o.compensation.empty()) {
    const CompensationFile cf = read_compensation(o.compensation, o.allow_ill_conditioned);
    const nlohmann::json& j = cf.json;
    const Eigen::Isometry3d& used = cf.B_T_T_B_W;
    const Eigen::Isometry3d nominal = believed.B_T_T_B_W();
    if ((used.matrix() - nominal.matrix()).cwiseAbs().maxCoeff() > 1e-6)
      throw InputError(o.compensation, 0, "B_T_T_B_W",
                       "differs from the nominal base transform of cell '" + believed.name + "' (" +
                           pose_line(nominal) + "): was it computed for another cell?");
    B_corr = cf.B_T_T_B_W_corrected;
    predicted = j.value("after", nlohmann::json());
    if (!predicted.is_object() || !predicted.contains("eps") || !predicted["eps"].is_object() ||
        !predicted["eps"].value("mean", nlohmann::json()).is_number())
      throw InputError(o.compensation, 0, "after.eps.mean",
                       "missing: expected the JSON written by coreg compensate --json");
  }

  // Closed loop, Eq. 6 for every point: the workpiece robot's reflector target
  // inverse(B_T_T'_B_W) * p, reached by IK nearest the plan's joints. Computed before anything
  // is written, so that a compensation that leaves too few points writes nothing.
  std::vector<std::string> ids2, skipped;
  std::vector<Joints> qt2, qw2;
  if (B_corr) {
    const Eigen::Isometry3d W_T_T = B_corr->inverse();
    for (const auto& p : plan.points) {
      const auto q =
          reflector_ik(believed.workpiece, W_T_T * p.p_b_t, p.workpiece, believed.joint_margin_deg);
      if (!q) {
        skipped.push_back(p.id);
        continue;
      }
      ids2.push_back(p.id);
      qt2.push_back(p.tool);
      qw2.push_back(*q);
    }
    if (ids2.size() < 3)
      throw InputError(o.compensation + ": the compensated workpiece targets leave " +
                       std::to_string(ids2.size()) + " reachable points");
  }

  std::ostringstream report;  // printed once everything is written

  const TrueCell truth = make_true_cell(cell, spec, o.seed);
  std::vector<std::string> ids;
  std::vector<Joints> q_tool, q_work;
  for (const auto& p : plan.points) {
    ids.push_back(p.id);
    q_tool.push_back(p.tool);
    q_work.push_back(p.workpiece);
  }
  const Measurement m = measure(truth, ids, q_tool, q_work, 2);
  const std::string origin = "coreg simulate, cell '" + cell.name + "', plan " +
                             std::filesystem::path(o.plan).filename().string() + ", seed " +
                             std::to_string(o.seed);
  Outputs outputs;
  outputs.add(file("tool.csv"), points_text(ids, m.tool_s,
                                            "tool robot reflector, measured by the simulated "
                                            "tracker, frame S, mm; " +
                                                origin,
                                            spec.decimals));
  outputs.add(file("workpiece.csv"),
              points_text(ids, m.workpiece_s,
                          "workpiece robot reflector, measured by the simulated tracker, frame S, "
                          "mm; " + origin,
                          spec.decimals));
  outputs.add_json(file("tool_base.json"), transform_to_json(believed.tool.S_T_B));
  outputs.add_json(file("workpiece_base.json"), transform_to_json(believed.workpiece.S_T_B));

  const Eigen::Isometry3d B = believed.B_T_T_B_W();
  const Eigen::Isometry3d C_ideal = ideal_C(believed, m);
  nlohmann::json j;
  j["generator"] = "coreg simulate";
  j["seed"] = o.seed;
  j["cell"] = cell.name;
  j["plan"] = std::filesystem::path(o.plan).filename().string();
  j["n_points"] = ids.size();
  j["simulation"] = simulation_to_json(spec);
  j["T_C_true"] = transform_to_json(spec.T_C);
  j["B_T_T_B_W_nominal"] = transform_to_json(B);
  j["B_T_T_B_W_true"] = transform_to_json(cell.B_T_T_B_W() * spec.T_C);
  if (!o.plan_cell.empty()) j["plan_cell"] = believed.name;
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
  outputs.add_json(file("truth.json"), j);
  {
    std::ostringstream out;
    out << "# true reflector positions (no repeatability, noise or outliers), frame S, mm; "
        << origin << "\nid,tool_x,tool_y,tool_z,workpiece_x,workpiece_y,workpiece_z\n";
    for (std::size_t i = 0; i < ids.size(); ++i) {
      const auto c = static_cast<Eigen::Index>(i);
      out << ids[i];
      for (const Eigen::Matrix3Xd* x : {&m.tool_true, &m.workpiece_true})
        for (int k = 0; k < 3; ++k) out << ',' << format_number((*x)(k, c));
      out << '\n';
    }
    outputs.add(file("truth_points.csv"), out.str());
  }
  if (o.sweeps) {
    // The calibration sweeps of both robots (streams 10 and up), and what a perfect
    // calibration would find from them.
    const std::filesystem::path sd = dir / "sweeps";
    std::uint64_t stream = 10;
    nlohmann::json st;
    for (Role r : {Role::Tool, Role::Workpiece})
      for (const SweepSpec& sw : calibration_sweeps()) {
        const Eigen::Matrix3Xd p = measure_sweep(truth, r, sw, stream++);
        const std::string name = role_name(r) + "_" + sw.name + ".csv";
        std::ostringstream out;
        {
          out << "# " << role_name(r) << " robot, A" << sw.joint << " sweep ("
              << (sw.link ? "reflector on link " + std::to_string(sw.link)
                          : std::string("flange reflector"))
              << "), measured by the simulated tracker, frame S, mm; " << origin
              << "\nid,x,y,z,angle_deg\n";
          for (std::size_t i = 0; i < sw.angles_deg.size(); ++i) {
            const auto c = static_cast<Eigen::Index>(i);
            out << sw.name << "_" << i + 1 << ',' << format_fixed(p(0, c), spec.decimals) << ','
                << format_fixed(p(1, c), spec.decimals) << ','
                << format_fixed(p(2, c), spec.decimals) << ',' << format_number(sw.angles_deg[i])
                << '\n';
          }
        }
        outputs.add((sd / name).string(), out.str());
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
    outputs.add_json((sd / "truth.json").string(), st);
  }
  const DeviationStats before = deviation_stats(deviations_b_t(believed, m));
  report << "simulated " << ids.size() << " points of cell '" << cell.name << "', seed "
            << o.seed << ", " << m.outlier_ids.size() << " outliers; wrote " << o.output << "\n";
  report << "true T_C (B_W):  " << pose_line(spec.T_C) << "\n";
  report << "ideal T_C (B_W): " << pose_line(compensation_from_c(C_ideal, B)) << "\n";
  report << stats_table("Measured: e = p_T - p_W, frame B_T", before, false);

  if (B_corr) {
    const Measurement m2 = measure(truth, ids2, qt2, qw2, 3);
    outputs.add(file("tool_compensated.csv"),
                points_text(ids2, m2.tool_s,
                            "tool robot reflector, measured again (closed loop), frame S, mm; " +
                                origin,
                            spec.decimals));
    outputs.add(file("workpiece_compensated.csv"),
                points_text(ids2, m2.workpiece_s,
                            "workpiece robot reflector driven by Eq. 6 with " +
                                std::filesystem::path(o.compensation).filename().string() +
                                ", measured, frame S, mm; " + origin,
                            spec.decimals));
    const DeviationStats after = deviation_stats(deviations_b_t(believed, m2));
    nlohmann::json cl;
    cl["compensation"] = std::filesystem::path(o.compensation).filename().string();
    cl["frame"] = "B_T";
    cl["std_definition"] = "sample standard deviation (N - 1)";
    cl["before_measured"] = stats_to_json(before);
    cl["after_predicted"] = predicted;
    cl["after_predicted_note"] =
        "e' = p_T - inverse(C) p_W of the first measurement (coreg compensate)";
    cl["after_measured"] = stats_to_json(after);
    cl["after_measured_note"] =
        "e = p_T - p_W measured again with the workpiece robot driven by Eq. 6";
    cl["reduction_measured"] = reduction(before, after);
    cl["skipped_unreachable"] = skipped;
    cl["coreg_version"] = COREG_VERSION;
    cl["command"] = command_line();
    outputs.add_json(file("closed_loop.json"), cl);
    report << stats_table("Closed loop, measured: e = p_T - p_W with Eq. 6, frame B_T", after,
                             true);
    report << std::fixed << std::setprecision(4) << "mean eps' predicted by compensate "
              << predicted["eps"]["mean"].get<double>() << " mm, measured " << after.eps.mean
              << " mm; measured reduction " << std::setprecision(1)
              << 100.0 * reduction(before, after) << " %\n";
    for (const auto& id : skipped)
      report << "skipped " << id << ": its Eq. 6 target is out of the workpiece robot's reach\n";
  }
  make_output_folder(dir.string());
  if (o.sweeps) make_output_folder((dir / "sweeps").string());
  outputs.write(o.overwrite, inputs);
  std::cerr << report.str();
  return kOk;
}

}  // namespace

Runner add_simulate(CLI::App& app) {
  auto o = std::make_shared<SimulateOptions>();
  CLI::App* cmd = app.add_subcommand(
      "simulate",
      "A laser tracker measuring two simulated robots at every point of a plan. The robots\n"
      "differ from their nominal models by the cell's simulation section: a true base transform\n"
      "B_T_T_B_W * T_C, DH deltas and joint zero offsets, joint compliance under gravity,\n"
      "reflector offsets; each measurement adds the robot's repeatability and the tracker's\n"
      "noise, optionally gross outliers. Writes into DIR: tool.csv, workpiece.csv (id,x,y,z,\n"
      "frame S, mm), tool_base.json (S_T_B_T), workpiece_base.json (nominal S_T_B_W),\n"
      "truth.json (every true value), truth_points.csv. The same seed gives the same bytes.");
  cmd->add_option("--cell", o->cell, kCellHelp)->required();
  cmd->add_option("--plan", o->plan, "the plan CSV written by coreg grid for this cell")
      ->check(CLI::ExistingFile)
      ->required();
  cmd->add_option("-o,--output", o->output, "the folder to write into (created if missing)")
      ->required();
  cmd->add_option("--seed", o->seed, "seed of every random draw (robot errors, noise, outliers)")
      ->capture_default_str();
  cmd->add_option("--compensation", o->compensation,
                  "closed loop: the JSON of coreg compensate --json for this cell; measures "
                  "again with the workpiece robot driven by Eq. 6 and writes "
                  "tool_compensated.csv, workpiece_compensated.csv and closed_loop.json "
                  "(predicted and measured residuals)")
      ->check(CLI::ExistingFile);
  cmd->add_flag("--allow-ill-conditioned", o->allow_ill_conditioned,
                "closed loop: use a compensation that compensate marked ill-conditioned");
  cmd->add_flag("--overwrite", o->overwrite,
                "replace the files of an earlier measurement in -o that differ from this one's "
                "(without it such a file stops the run before anything is written)");
  cmd->add_option("--tracker-noise", o->tracker_noise,
                  "tracker noise, per-axis standard deviation (mm), replacing the cell's")
      ->check(CLI::Range(0.0, 10.0));
  cmd->add_option("--repeatability", o->repeatability,
                  "both robots' repeatability RP (ISO 9283, mm), replacing the cell's")
      ->check(CLI::Range(0.0, 10.0));
  cmd->add_option("--outliers", o->outliers,
                  "fraction of points (0..0.5) with a gross error of 3 to 10 mm (outlier_min_mm, "
                  "outlier_max_mm) on one of the two measurements, replacing the cell's")
      ->check(CLI::Range(0.0, 0.5));
  cmd->add_flag("--perfect-robots", o->perfect,
                "robots exactly as their nominal models (no DH, compliance or reflector errors); "
                "T_C, repeatability, noise and outliers stay");
  cmd->add_flag(
      "--sweeps", o->sweeps,
      "also measure the calibration sweeps of both robots into DIR/sweeps: <robot>_a1.csv "
      "(a reflector on link 1, A1 -120..120 deg), _a2.csv (on link 2, A2 -150..-30 deg, A1 "
      "at 0), _a5.csv (the flange reflector, A5 -90..90 deg), every 2 deg at HOME, "
      "id,x,y,z,angle_deg; and sweeps/truth.json");
  cmd->add_option("--plan-cell", o->plan_cell,
                  "the cell the plan was made with, as the controllers believe it (e.g. from "
                  "coreg calibrate cell); --cell stays the truth measured (default: --cell)");
  cmd->add_option("--true-compensation", o->true_T_C,
                  "a transform file with the true T_C (frame B_W), replacing the cell's")
      ->check(CLI::ExistingFile);
  return [o]() { return run(*o); };
}

}  // namespace coreg::cli
