// coreg calibrate kinematics: one robot's base pose, flange -> point offset and geometric
// parameters from tracker measurements (calib/kinematic.hpp), with held-out accuracy by k-fold
// cross-validation.
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <optional>
#include <memory>
#include <thread>

#include "commands.hpp"
#include "common.hpp"
#include "coreg/calib/kinematic.hpp"
#include "coreg/io/bounds.hpp"
#include "coreg/io/error.hpp"
#include "coreg/io/json_fields.hpp"
#include "coreg/io/output_file.hpp"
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
  if (c.condition_number_with_prior > 0)
    cal["condition_number_with_prior"] = c.condition_number_with_prior;
  cal["sigma_mm"] = c.sigma_mm;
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
    if (p.status == ParameterStatus::Free) {
      pj["uncertainty"] = p.uncertainty;
      if (p.prior_sigma > 0) {
        pj["prior_sigma"] = p.prior_sigma;
        pj["determined_by"] = p.by_data ? "data" : "prior";
      }
    }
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
  std::string prior = "default";
  bool allow_unpaired = false;
};

// --prior: "none", "default", or LENGTH_MM,ANGLE_DEG,OFFSET_DEG,TOOL_MM.
KinematicPrior parse_prior(const std::string& spec) {
  KinematicPrior p;
  if (spec == "default") return p;
  if (spec == "none") {
    p.enabled = false;
    return p;
  }
  const std::vector<std::string> v = split_list(spec);
  if (v.size() != 4)
    throw InputError("--prior '" + spec.substr(0, 80) +
                     "': expected none, default or LENGTH_MM,ANGLE_DEG,OFFSET_DEG,TOOL_MM");
  TextFormat f;
  f.decimal = Decimal::Point;
  double* fields[4] = {&p.length_mm, &p.angle_deg, &p.joint_offset_deg, &p.tool_mm};
  const char* names[4] = {"LENGTH_MM", "ANGLE_DEG", "OFFSET_DEG", "TOOL_MM"};
  for (int k = 0; k < 4; ++k) *fields[k] = parse_number(v[static_cast<std::size_t>(k)], f, "--prior", 0, names[k]);
  p.validate();
  return p;
}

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
  std::vector<std::string> skipped;
  for (std::size_t i = 0; i < t.rows.size(); ++i) {
    const TextRow& r = t.rows[i];
    // The measured point of this row (by id, or the row's own by order).
    Eigen::Index at = static_cast<Eigen::Index>(s.q.size());
    if (!o.id_column.empty()) {
      if (id_col >= r.fields.size()) throw InputError(o.joints, r.line, o.id_column, "missing");
      const auto it = by_id.find(r.fields[id_col]);
      if (it == by_id.end()) {
        if (!o.allow_unpaired)
          throw InputError(o.joints, r.line, o.id_column,
                           "id " + quote_text(r.fields[id_col]) + " is not in " + o.measured +
                               "; --allow-unpaired leaves such rows out");
        skipped.push_back(r.fields[id_col]);
        continue;
      }
      at = it->second;
      by_id.erase(it);
    } else {
      at = static_cast<Eigen::Index>(i);
    }
    Joints q;
    for (int k = 0; k < 6; ++k) {
      const std::size_t c = col[static_cast<std::size_t>(k)];
      const std::string& name = jc[static_cast<std::size_t>(k)];
      if (c >= r.fields.size()) throw InputError(o.joints, r.line, name, "missing");
      q[k] = within(parse_number(r.fields[c], fmt, o.joints, r.line, name) * to_deg, kMaxJointDeg,
                    "deg", "joint value", o.joints, r.line, name);
    }
    if (!o.temperature_column.empty()) {
      if (temp_col >= r.fields.size())
        throw InputError(o.joints, r.line, o.temperature_column, "missing");
      s.temperature.push_back(
          parse_number(r.fields[temp_col], fmt, o.joints, r.line, o.temperature_column));
    }
    s.p.col(static_cast<Eigen::Index>(s.q.size())) = m.xyz.col(at);
    s.q.push_back(q);
    std::string key;
    for (const std::size_t c : fold_cols) {
      if (c >= r.fields.size()) throw InputError(o.joints, r.line, "--fold-by column", "missing");
      key += r.fields[c] + '\x1f';
    }
    if (fold_cols.empty()) key = std::to_string(i);
    s.group.push_back(groups.emplace(key, groups.size()).first->second);
  }
  s.groups = groups.size();
  s.p.conservativeResize(3, static_cast<Eigen::Index>(s.q.size()));
  for (const auto& id : skipped) std::cerr << "skipped: " << id << " (not in " << o.measured << ")\n";
  if (!o.id_column.empty() && !by_id.empty())
    std::cerr << "warning: " << o.measured << ": " << by_id.size()
              << " points have no row in " << o.joints << " and are not used\n";
  return s;
}

// Which free parameters the prior rather than the data determined: they stay near nominal.
void print_prior_determined(const KinematicCalibration& c) {
  std::string names;
  for (const KinematicParameter& p : c.parameters)
    if (p.status == ParameterStatus::Free && !p.by_data) names += (names.empty() ? "" : ", ") + p.name;
  if (!names.empty())
    std::cerr << "determined by the prior (the data do not fix them; they stay near nominal): "
              << names << "\n";
}

int run_kinematics(const KinOptions& o) {
  check_outputs({{o.output, "-o"}, {o.json, "--json"}}, {o.joints, o.measured, o.robot});
  const bool automatic = o.model == "auto";
  if (automatic && o.folds < 2)
    throw InputError("--model auto: chooses by held-out error, so it needs --folds (2 or more)");
  if (o.tool_start.size() != 3) throw InputError("--tool-offset: expected x,y,z (mm)");
  const RobotModel nominal = load_robot(o.robot);
  KinematicSettings ks;
  ks.model = automatic ? KinematicModel::Full : parse_kinematic_model(o.model);
  ks.prior = parse_prior(o.prior);
  const Samples s = read_samples(o);
  ks.redundancy_tolerance = o.tolerance;
  ks.max_iterations = o.max_iterations;
  ks.threads = o.threads > 0 ? o.threads
                             : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  ks.tool_start = Eigen::Vector3d(o.tool_start[0], o.tool_start[1], o.tool_start[2]);
  ks.compliance = o.compliance;
  ks.thermal = !o.temperature_column.empty();
  if (ks.model == KinematicModel::Base && (ks.compliance || ks.thermal))
    throw InputError("--model base: --compliance and --temperature-column need a larger model");
  const std::vector<double>* temps = ks.thermal ? &s.temperature : nullptr;

  nlohmann::json selection;
  if (automatic) {
    const KinematicModelChoice ch =
        select_kinematic_model(nominal, s.q, s.p, s.group, o.folds, o.seed, ks, temps);
    selection = nlohmann::json::array();
    for (std::size_t k = 0; k < ch.models.size(); ++k) {
      print_summary("held-out points, model " + kinematic_model_name(ch.models[k]) +
                        (k == ch.chosen ? " (chosen)" : ""),
                    ch.held_out[k].held_out);
      selection.push_back({{"model", kinematic_model_name(ch.models[k])},
                           {"held_out", summary_json(ch.held_out[k].held_out)},
                           {"chosen", k == ch.chosen}});
    }
    ks.model = ch.models[ch.chosen];
    if (ks.model == KinematicModel::Base) ks.compliance = ks.thermal = false;
  }
  const std::string model = kinematic_model_name(ks.model);
  const KinematicCalibration c = calibrate_kinematics(nominal, s.q, s.p, ks, temps);
  std::cerr << "calibrate kinematics: " << s.q.size() << " samples, " << c.n_free
            << " free parameters (model " << model << ", prior "
            << (ks.prior.enabled ? o.prior : "none") << "), condition number " << std::fixed
            << std::setprecision(1) << c.condition_number << ", " << c.iterations
            << " iterations\n";
  if (!c.converged)
    std::cerr << "warning: the solver stopped before converging: " << c.termination << "\n";
  for (const std::string& w : calibration_warnings(c)) std::cerr << "warning: " << w << "\n";
  print_summary("fitting points, nominal model (base and offset fitted)", c.start);
  print_summary("fitting points, calibrated", c.fit);
  print_prior_determined(c);

  nlohmann::json j = robot_to_json(c.robot);
  j["name"] = nominal.name + "-calibrated";
  nlohmann::json cal = calibration_json(c);
  cal["what"] = "kinematic calibration by coreg calibrate kinematics (" + model +
                " model); residuals in mm";
  cal["model"] = model;
  if (automatic) cal["model_selection"] = selection;
  cal["prior"] = ks.prior.enabled
                     ? nlohmann::json{{"length_mm", ks.prior.length_mm},
                                      {"angle_deg", ks.prior.angle_deg},
                                      {"joint_offset_deg", ks.prior.joint_offset_deg},
                                      {"tool_mm", ks.prior.tool_mm}}
                     : nlohmann::json("none");
  cal["nominal_robot"] = o.robot;
  cal["nominal_model"] = robot_to_json(nominal);
  cal["samples"] = s.q.size();
  cal["redundancy_tolerance"] = o.tolerance;
  cal["terms"] = {{"geometric", ks.model != KinematicModel::Base},
                  {"compliance", ks.compliance},
                  {"thermal", ks.thermal}};
  if (ks.thermal) {
    cal["temperature_column"] = o.temperature_column;
    cal["reference_temperature"] = c.reference_temperature;
  }

  if (o.folds > 0) {
    KinematicSettings base = ks;
    base.model = KinematicModel::Base;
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
    const bool geometric = ks.model != KinematicModel::Base;
    if (geometric && (ks.compliance || ks.thermal)) {
      KinematicSettings geo = ks;
      geo.compliance = geo.thermal = false;
      const KinematicCrossValidation g =
          cross_validate_kinematics(nominal, s.q, s.p, s.group, o.folds, o.seed, geo);
      print_summary("held-out points, geometric parameters only", g.held_out);
      h["geometric"] = summary_json(g.held_out);
      converged = converged && g.all_converged;
    }
    if (geometric) {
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

// The model's own base and point offset (the calibration section a calibrated robot file
// carries), and the nominal model it was calibrated from; none for a preset or a plain file.
struct ModelFile {
  RobotModel model, nominal;
  std::optional<Eigen::Isometry3d> S_T_B;
  std::optional<Eigen::Vector3d> tool;
};

ModelFile read_model_file(const std::string& robot, const std::string& nominal) {
  ModelFile f;
  f.model = load_robot(robot);
  f.nominal = f.model;
  if (std::ifstream(robot)) {
    const nlohmann::json j = read_json_file(robot);
    if (j.contains("calibration") && j["calibration"].is_object()) {
      const nlohmann::json& c = j["calibration"];
      if (c.contains("S_T_B")) f.S_T_B = transform_from_json(c["S_T_B"], robot + ": calibration.S_T_B");
      if (c.contains("tool_mm")) f.tool = json_vec3(c["tool_mm"], robot + ": calibration.tool_mm");
      if (c.contains("nominal_model"))
        f.nominal = robot_from_json(c["nominal_model"], robot + ": calibration.nominal_model");
    }
  }
  if (!nominal.empty()) f.nominal = load_robot(nominal);
  return f;
}

int run_validate(const KinOptions& o, const std::string& refit_text, const std::string& nominal,
                 const std::string& per_point) {
  check_outputs({{o.json, "--json"}, {per_point, "--per-point"}}, {o.joints, o.measured, o.robot});
  Refit refit = parse_refit(refit_text);
  const ModelFile f = read_model_file(o.robot, nominal);
  const bool given_tool = !(o.tool_start == std::vector<double>{0, 0, 0});
  Eigen::Vector3d tool = f.tool.value_or(Eigen::Vector3d::Zero());
  if (given_tool) tool = Eigen::Vector3d(o.tool_start[0], o.tool_start[1], o.tool_start[2]);
  std::string note;
  if (refit == Refit::None && !f.S_T_B)
    throw InputError("--refit none: " + o.robot +
                     " has no base of its own (no calibration section): refit it with --refit "
                     "base or base+offset");
  if (refit == Refit::Base && !f.tool && !given_tool) {
    // A model without a point offset of its own cannot hold one: it is fitted with the base.
    refit = Refit::BaseAndOffset;
    note = " (the model has no point offset of its own: base and offset refit)";
  }
  const Samples s = read_samples(o);
  const KinematicValidation v =
      validate_kinematics(f.model, f.S_T_B.value_or(Eigen::Isometry3d::Identity()), tool,
                          f.nominal, s.q, s.p, refit);
  std::cerr << "calibrate validate: " << o.robot << " on " << s.q.size() << " samples, refit "
            << refit_name(refit) << note << "\n";
  print_summary("the model", v.error);
  print_summary("the nominal model (base and offset fitted)", v.nominal);
  nlohmann::json j = {{"what", "how well a robot model predicts a measurement series; mm"},
                      {"model_file", o.robot},
                      {"nominal_model", f.nominal.name},
                      {"refit", refit_name(refit)},
                      {"samples", s.q.size()},
                      {"error", summary_json(v.error)},
                      {"S_T_B", transform_to_json(v.S_T_B)},
                      {"tool_mm", {v.tool.x(), v.tool.y(), v.tool.z()}},
                      {"nominal", {{"what", "the nominal geometry, base and offset fitted to these points"},
                                   {"error", summary_json(v.nominal)}}}};
  if (!o.json.empty()) write_json(o.json, j);
  if (!per_point.empty())
    write_file_atomic(per_point, [&](std::ostream& out) {
      out << "sample,error_mm,nominal_error_mm\n";
      for (Eigen::Index i = 0; i < s.p.cols(); ++i)
        out << i + 1 << ',' << format_number((s.p.col(i) - v.predicted.col(i)).norm()) << ','
            << format_number((s.p.col(i) - v.predicted_nominal.col(i)).norm()) << '\n';
    });
  return kOk;
}

// The flags that say where the samples are: shared by kinematics and validate.
void add_sample_flags(CLI::App& k, KinOptions& o, bool required = true) {
  k.add_option("--joints", o.joints, "table of joint values, one row a sample")
      ->check(CLI::ExistingFile)
      ->required(required);
  k.add_option("--joint-columns", o.joint_columns,
               "the six columns A1..A6 of --joints (header names or 1-based indices)")
      ->capture_default_str();
  k.add_option("--joint-unit", o.joint_unit, "unit of the joint values: deg or rad")
      ->capture_default_str();
  k.add_option("--measured", o.measured,
               "the measured points (tracker frame; may be the --joints file)")
      ->check(CLI::ExistingFile)
      ->required(required);
  k.add_option("--measured-columns", o.measured_columns, "x, y, z columns of --measured")
      ->capture_default_str();
  k.add_option("--measured-unit", o.measured_unit, "unit of --measured: mm or m")
      ->capture_default_str();
  k.add_option("--id-column", o.id_column,
               "pair joint rows and measured points by this column of both files (default: by "
               "order)");
  k.add_flag("--allow-unpaired", o.allow_unpaired,
             "with --id-column: leave out (and list) joint rows whose id is not measured instead "
             "of stopping with an error");
}

}  // namespace

CLI::App* add_calibrate_validate(CLI::App& calibrate, Runner& run) {
  auto o = std::make_shared<KinOptions>();
  auto refit = std::make_shared<std::string>("base");
  auto nominal = std::make_shared<std::string>();
  auto per_point = std::make_shared<std::string>();
  auto coop = std::make_shared<CoopValidateOptions>();
  CLI::App* v = calibrate.add_subcommand(
      "validate",
      "how well a robot model (a calibrated description, or a preset) predicts a separate\n"
      "measurement series: the error statistics beside the nominal model's on the same points;\n"
      "with --cell, both robots of a calibrated cell on a paired measurement, pair by pair");
  o->robot.clear();
  v->add_option("--robot", o->robot,
                "the robot model: a file of calibrate kinematics -o (its calibration section "
                "gives its base, point offset and nominal model), another robot file, or a preset");
  v->add_option("--nominal", *nominal,
                "the nominal model to compare with (default: the one the file was calibrated "
                "from; a preset is its own)");
  add_sample_flags(*v, *o, false);
  v->add_option("--refit", *refit,
                "none (the model's own base and point offset: the same tracker set-up), base (the "
                "tracker base refit, the model's point offset kept; a model without one has both "
                "refit) or base+offset")
      ->check(CLI::IsMember({"none", "base", "base+offset"}))
      ->capture_default_str();
  v->add_option("--tool-offset", o->tool_start,
                "the point offset x,y,z (mm, flange frame) to use instead of the model's")
      ->expected(3)
      ->delimiter(',');
  v->add_option("--json", o->json, "write the statistics as JSON ('-': stdout)");
  v->add_option("--per-point", *per_point,
                "write per sample its error and the nominal model's (mm) as CSV");
  add_cooperative_validation(*v, *coop);
  run = [o, refit, nominal, per_point, coop, v]() {
    if (!coop->cell.empty()) {
      refuse_unused(*v,
                    {"--robot", "--joints", "--measured", "--nominal", "--per-point",
                     "--tool-offset", "--id-column"},
                    "with --cell (the cell names the robots, the plan their joints)");
      coop->allow_unpaired = o->allow_unpaired;
      return run_cooperative_validation(*coop, *refit, o->json);
    }
    if (o->robot.empty() || o->joints.empty() || o->measured.empty())
      throw InputError("calibrate validate needs --robot, --joints and --measured (one robot) or "
                       "--cell, --plan, --tool and --workpiece (a calibrated cell)");
    return run_validate(*o, *refit, *nominal, *per_point);
  };
  return v;
}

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
  add_sample_flags(*k, *o);
  k->add_option("--model", o->model,
                "the parameters freed, nested: base (base and offset only), offsets (and the "
                "joints' zero offsets), lengths (and a, d), full (every DH parameter), or auto "
                "(the one of these with the lowest held-out error; needs --folds)")
      ->check(CLI::IsMember({"base", "offsets", "lengths", "full", "auto"}))
      ->capture_default_str();
  k->add_option("--prior", o->prior,
                "how far the parameters may plausibly deviate from the nominal robot, as a "
                "regularising term (MAP): default (lengths 1 mm, angles 0.1 deg, joint zero "
                "offsets 0.1 deg, the point offset 25 mm from --tool-offset), "
                "LENGTH_MM,ANGLE_DEG,OFFSET_DEG,TOOL_MM, or none (plain least squares)")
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
