// coreg calibrate kinematics: one robot's base pose, flange -> point offset and geometric
// parameters from tracker measurements (calib/kinematic.hpp), with held-out accuracy by k-fold
// cross-validation.
#include <iomanip>
#include <iostream>
#include <map>
#include <memory>
#include <thread>

#include "commands.hpp"
#include "common.hpp"
#include "coreg/calib/kinematic.hpp"
#include "coreg/io/bounds.hpp"
#include "coreg/io/error.hpp"
#include "coreg/io/point_file.hpp"
#include "coreg/io/text_table.hpp"
#include "coreg/io/transform_file.hpp"

namespace coreg::cli {

nlohmann::json summary_json(const ResidualSummary& s) {
  return {{"n", s.n}, {"mean", s.mean}, {"rms", s.rms}, {"max", s.max}};
}

void print_summary(const std::string& what, const ResidualSummary& s) {
  std::cerr << std::fixed << std::setprecision(4) << what << ": mean " << s.mean << " mm, rms "
            << s.rms << " mm, max " << s.max << " mm (" << s.n << " points)\n";
}

nlohmann::json calibration_json(const KinematicCalibration& c) {
  nlohmann::json cal;
  cal["S_T_B"] = transform_to_json(c.S_T_B);
  cal["tool_mm"] = {c.tool.x(), c.tool.y(), c.tool.z()};
  cal["n_free"] = c.n_free;
  cal["condition_number"] = c.condition_number;
  cal["iterations"] = c.iterations;
  cal["converged"] = c.converged;
  cal["termination"] = c.termination;
  cal["fit"] = {{"points", "fitting"},
                {"nominal", summary_json(c.start)},
                {"calibrated", summary_json(c.fit)}};
  nlohmann::json params = nlohmann::json::array();
  for (const auto& p : c.parameters) {
    nlohmann::json pj = {
        {"name", p.name}, {"unit", p.unit}, {"value", p.value}, {"status", status_name(p.status)}};
    if (p.status == ParameterStatus::Free) pj["uncertainty"] = p.uncertainty;
    if (!p.why.empty()) pj["why"] = p.why;
    params.push_back(pj);
  }
  cal["parameters"] = params;
  return cal;
}

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

struct KinOptions {
  std::string robot = "kr6-r900-sixx", joints, measured, output, json, joint_unit = "deg",
              measured_unit = "mm", id_column, fold_by, model = "full", temperature_column;
  bool compliance = false;
  std::string joint_columns = "a1,a2,a3,a4,a5,a6", measured_columns = "x,y,z";
  std::vector<double> tool_start = {0, 0, 0};
  int folds = 0, threads = 0, max_iterations = 100;
  std::uint64_t seed = 1;
  double tolerance = 1e-3;
};

struct Samples {
  std::vector<Joints> q;
  std::vector<double> temperature;
  Eigen::Matrix3Xd p;
  std::vector<std::size_t> group;
  std::size_t groups = 0;
};

Samples read_samples(const KinOptions& o) {
  TextFormat fmt;
  const TextTable t = read_text_table(o.joints, fmt);
  fmt.delimiter = t.delimiter;
  const std::vector<std::string> jc = split_list(o.joint_columns);
  if (jc.size() != 6)
    throw InputError("--joint-columns: expected 6 columns A1..A6, got " +
                     std::to_string(jc.size()));
  std::vector<std::size_t> col;
  for (const auto& c : jc) col.push_back(resolve_column(t, c, "--joint-columns"));
  const double to_deg = o.joint_unit == "rad" ? 1 / kDeg : 1.0;
  if (o.joint_unit != "rad" && o.joint_unit != "deg")
    throw InputError("--joint-unit: '" + o.joint_unit + "' is neither deg nor rad");
  std::vector<std::size_t> fold_cols;
  if (!o.fold_by.empty())
    for (const auto& c : split_list(o.fold_by))
      fold_cols.push_back(resolve_column(t, c, "--fold-by"));
  const std::size_t id_col =
      o.id_column.empty() ? 0 : resolve_column(t, o.id_column, "--id-column");
  const std::size_t temp_col =
      o.temperature_column.empty()
          ? 0
          : resolve_column(t, o.temperature_column, "--temperature-column");

  PointReadOptions po;
  po.columns = split_list(o.measured_columns);
  po.id_column = o.id_column.empty() ? "none" : o.id_column;
  po.unit_to_mm = unit_factor(o.measured_unit, "--measured-unit");
  const PointSet m = read_points(o.measured, po);
  std::map<std::string, Eigen::Index, std::less<>> by_id;
  if (!o.id_column.empty())
    for (Eigen::Index i = 0; i < m.xyz.cols(); ++i)
      by_id.emplace(std::string(m.ids[static_cast<std::size_t>(i)]), i);
  else if (static_cast<std::size_t>(m.xyz.cols()) != t.rows.size())
    throw InputError(o.joints + " holds " + std::to_string(t.rows.size()) + " rows and " +
                     o.measured + " " + std::to_string(m.xyz.cols()) +
                     " points: without --id-column they are paired by order");

  Samples s;
  s.p.resize(3, static_cast<Eigen::Index>(t.rows.size()));
  std::map<std::string, std::size_t> groups;
  for (std::size_t i = 0; i < t.rows.size(); ++i) {
    const TextRow& r = t.rows[i];
    Joints q;
    for (int k = 0; k < 6; ++k) {
      const std::size_t c = col[static_cast<std::size_t>(k)];
      const std::string& name = jc[static_cast<std::size_t>(k)];
      if (c >= r.fields.size()) throw InputError(o.joints, r.line, name, "missing");
      q[k] = within(parse_number(r.fields[c], fmt, o.joints, r.line, name) * to_deg, kMaxJointDeg,
                    "deg", "joint value", o.joints, r.line, name);
    }
    s.q.push_back(q);
    if (!o.temperature_column.empty()) {
      if (temp_col >= r.fields.size())
        throw InputError(o.joints, r.line, o.temperature_column, "missing");
      s.temperature.push_back(
          parse_number(r.fields[temp_col], fmt, o.joints, r.line, o.temperature_column));
    }
    Eigen::Index at = static_cast<Eigen::Index>(i);
    if (!o.id_column.empty()) {
      if (id_col >= r.fields.size()) throw InputError(o.joints, r.line, o.id_column, "missing");
      const auto it = by_id.find(r.fields[id_col]);
      if (it == by_id.end())
        throw InputError(o.joints, r.line, o.id_column,
                         "id '" + r.fields[id_col] + "' is not in " + o.measured);
      at = it->second;
    }
    s.p.col(static_cast<Eigen::Index>(i)) = m.xyz.col(at);
    std::string key;
    for (const std::size_t c : fold_cols) {
      if (c >= r.fields.size()) throw InputError(o.joints, r.line, "--fold-by column", "missing");
      key += r.fields[c] + '\x1f';
    }
    if (fold_cols.empty()) key = std::to_string(i);
    s.group.push_back(groups.emplace(key, groups.size()).first->second);
  }
  s.groups = groups.size();
  return s;
}

int run_kinematics(const KinOptions& o) {
  check_outputs({{o.output, "-o"}, {o.json, "--json"}}, {o.joints, o.measured, o.robot});
  if (o.model != "full" && o.model != "base")
    throw InputError("--model: '" + o.model + "' is neither full nor base");
  if (o.tool_start.size() != 3) throw InputError("--tool-offset: expected x,y,z (mm)");
  const RobotModel nominal = load_robot(o.robot);
  const Samples s = read_samples(o);
  KinematicSettings ks;
  ks.geometric = o.model == "full";
  ks.redundancy_tolerance = o.tolerance;
  ks.max_iterations = o.max_iterations;
  ks.threads = o.threads > 0 ? o.threads
                             : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  ks.tool_start = Eigen::Vector3d(o.tool_start[0], o.tool_start[1], o.tool_start[2]);
  ks.compliance = o.compliance;
  ks.thermal = !o.temperature_column.empty();
  if (!ks.geometric && (ks.compliance || ks.thermal))
    throw InputError("--model base: --compliance and --temperature-column need --model full");
  const std::vector<double>* temps = ks.thermal ? &s.temperature : nullptr;

  const KinematicCalibration c = calibrate_kinematics(nominal, s.q, s.p, ks, temps);
  std::cerr << "calibrate kinematics: " << s.q.size() << " samples, " << c.n_free
            << " free parameters (model " << o.model << "), condition number " << std::fixed
            << std::setprecision(1) << c.condition_number << ", " << c.iterations
            << " iterations\n";
  if (!c.converged)
    std::cerr << "warning: the solver stopped before converging: " << c.termination << "\n";
  print_summary("fitting points, nominal model (base and offset fitted)", c.start);
  print_summary("fitting points, calibrated", c.fit);

  nlohmann::json j = robot_to_json(c.robot);
  j["name"] = nominal.name + "-calibrated";
  nlohmann::json cal = calibration_json(c);
  cal["what"] = "kinematic calibration by coreg calibrate kinematics (" + o.model +
                " model); residuals in mm";
  cal["nominal_robot"] = o.robot;
  cal["samples"] = s.q.size();
  cal["redundancy_tolerance"] = o.tolerance;
  cal["terms"] = {
      {"geometric", ks.geometric}, {"compliance", ks.compliance}, {"thermal", ks.thermal}};
  if (ks.thermal) {
    cal["temperature_column"] = o.temperature_column;
    cal["reference_temperature"] = c.reference_temperature;
  }

  if (o.folds > 0) {
    KinematicSettings base = ks;
    base.geometric = false;
    base.compliance = base.thermal = false;
    const KinematicCrossValidation rigid =
        cross_validate_kinematics(nominal, s.q, s.p, s.group, o.folds, o.seed, base);
    print_summary("held-out points, base + offset", rigid.held_out);
    nlohmann::json h = {{"points", "held-out"},
                        {"folds", o.folds},
                        {"seed", o.seed},
                        {"groups", s.groups},
                        {"base_only", summary_json(rigid.held_out)}};
    bool converged = rigid.all_converged;
    if (ks.geometric && (ks.compliance || ks.thermal)) {
      KinematicSettings geo = ks;
      geo.compliance = geo.thermal = false;
      const KinematicCrossValidation g =
          cross_validate_kinematics(nominal, s.q, s.p, s.group, o.folds, o.seed, geo);
      print_summary("held-out points, geometric parameters only", g.held_out);
      h["geometric"] = summary_json(g.held_out);
      converged = converged && g.all_converged;
    }
    if (ks.geometric) {
      const KinematicCrossValidation full =
          cross_validate_kinematics(nominal, s.q, s.p, s.group, o.folds, o.seed, ks, temps);
      print_summary("held-out points, calibrated", full.held_out);
      h["full"] = summary_json(full.held_out);
      converged = converged && full.all_converged;
    }
    h["all_converged"] = converged;
    if (!converged) std::cerr << "warning: a fold's solver stopped before converging\n";
    cal["held_out"] = h;
  }
  j["calibration"] = cal;
  if (!o.json.empty()) write_json(o.json, cal);
  write_json(o.output, j);
  return kOk;
}

}  // namespace

CLI::App* add_calibrate_kinematics(CLI::App& calibrate, Runner& run) {
  auto o = std::make_shared<KinOptions>();
  CLI::App* k = calibrate.add_subcommand(
      "kinematics",
      "one robot's base pose (tracker frame), flange -> point offset and geometric parameters\n"
      "(DH deltas of every row, joint zero offsets, Hayati's tilt for parallel axes) from\n"
      "tracker measurements of a point on its flange, by Levenberg-Marquardt (Ceres);\n"
      "parameters the data cannot separate are fixed and listed. Writes a robot description\n"
      "(the calibrated rows, readable wherever a robot file is) with a 'calibration' section.");
  k->add_option("--robot", o->robot, "nominal robot description file or preset")
      ->capture_default_str();
  k->add_option("--joints", o->joints, "table of joint values, one row a sample")
      ->check(CLI::ExistingFile)
      ->required();
  k->add_option("--joint-columns", o->joint_columns,
                "the six columns A1..A6 of --joints (header names or 1-based indices)")
      ->capture_default_str();
  k->add_option("--joint-unit", o->joint_unit, "unit of the joint values: deg or rad")
      ->capture_default_str();
  k->add_option("--measured", o->measured,
                "the measured points (tracker frame; may be the --joints file)")
      ->check(CLI::ExistingFile)
      ->required();
  k->add_option("--measured-columns", o->measured_columns, "x, y, z columns of --measured")
      ->capture_default_str();
  k->add_option("--measured-unit", o->measured_unit, "unit of --measured: mm or m")
      ->capture_default_str();
  k->add_option("--id-column", o->id_column,
                "pair joint rows and measured points by this column of both files (default: by "
                "order)");
  k->add_option("--model", o->model,
                "full (base, offset and geometric parameters) or base (base and offset only)")
      ->capture_default_str();
  k->add_option("--tool-offset", o->tool_start,
                "start of the flange -> point offset x,y,z (mm, flange frame)")
      ->expected(3)
      ->delimiter(',');
  k->add_flag("--compliance", o->compliance,
              "also identify joint compliance under gravity (base z up): per joint, a yield "
              "(deg per m) of the measured point's lever and of the next axis's (a payload, the "
              "link's own mass); not part of the written robot, reported in the calibration");
  k->add_option("--temperature-column", o->temperature_column,
                "a column of --joints with each sample's temperature (any unit, e.g. deg C): "
                "also identify a thermal drift of the point (mm per unit) and a thermal scale of "
                "the arm (ppm per unit), linear in the departure from the mean");
  k->add_option("--folds", o->folds,
                "k-fold cross-validation (0: none): held-out errors of the base + offset fit and "
                "of the full one")
      ->check(CLI::Range(0, 1000))
      ->capture_default_str();
  k->add_option("--fold-by", o->fold_by,
                "columns of --joints whose equal values keep rows in one fold (for instance the "
                "commanded position); default: each row on its own")
      ->capture_default_str();
  k->add_option("--seed", o->seed, "seed of the fold shuffle")->capture_default_str();
  k->add_option("--redundancy-tolerance", o->tolerance,
                "a parameter whose Jacobian column lies within this share of the span of those "
                "kept before it is fixed as redundant")
      ->check(positive_number())
      ->capture_default_str();
  k->add_option("--max-iterations", o->max_iterations, "Levenberg-Marquardt iteration cap")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  k->add_option("--threads", o->threads,
                "folds fitted at a time (0: the machine's cores; results do not depend on it)")
      ->capture_default_str();
  k->add_option("--json", o->json,
                "the calibration section alone (parameters, residuals in mm, held_out)");
  k->add_option("-o,--output", o->output, "the calibrated robot description (JSON)")->required();
  run = [o]() { return run_kinematics(*o); };
  return k;
}

}  // namespace coreg::cli
