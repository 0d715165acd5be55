// coreg calibrate kinematics: one robot's base pose, flange -> point offset and geometric
// parameters from tracker measurements (calib/kinematic.hpp), with held-out accuracy by k-fold
// cross-validation.
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <thread>

#include "commands.hpp"
#include "common.hpp"
#include "coreg/calib/kinematic.hpp"
#include "coreg/io/bounds.hpp"
#include "coreg/core/error.hpp"
#include "coreg/io/json_fields.hpp"
#include "coreg/io/output_file.hpp"
#include "coreg/io/point_file.hpp"
#include "coreg/io/text_table.hpp"
#include "coreg/io/transform_file.hpp"
#include "coreg/jobs/kinematics.hpp"

namespace coreg::cli {

nlohmann::json summary_json(const ResidualSummary& s) {
  return residuals_to_json(s);
}

void print_summary(const std::string& what, const ResidualSummary& s) {
  std::cerr << residuals_line(what, s);
}

nlohmann::json calibration_json(const KinematicCalibration& c) {
  return calibration_to_json(c);
}

namespace {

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

SampleFiles sample_files(const KinOptions& o) {
  SampleFiles f;
  f.joints = o.joints;
  f.measured = o.measured;
  f.joint_columns = split_list(o.joint_columns);
  f.joint_unit = o.joint_unit;
  f.measured_columns = split_list(o.measured_columns);
  f.measured_unit = o.measured_unit;
  f.id_column = o.id_column;
  if (!o.fold_by.empty()) f.fold_by = split_list(o.fold_by);
  f.temperature_column = o.temperature_column;
  f.allow_unpaired = o.allow_unpaired;
  return f;
}

KinematicSettings kinematic_settings(const KinOptions& o) {
  KinematicSettings ks;
  ks.model = o.model == "auto" ? KinematicModel::Full : parse_kinematic_model(o.model);
  ks.prior = parse_kinematic_prior(o.prior);
  ks.redundancy_tolerance = o.tolerance;
  ks.max_iterations = o.max_iterations;
  ks.threads = o.threads > 0 ? o.threads
                             : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  if (o.tool_start.size() != 3) throw InputError("--tool-offset: expected x,y,z (mm)");
  ks.tool_start = Eigen::Vector3d(o.tool_start[0], o.tool_start[1], o.tool_start[2]);
  ks.compliance = o.compliance;
  ks.thermal = !o.temperature_column.empty();
  return ks;
}

int run_kinematics(const KinOptions& o) {
  check_outputs({{o.output, "-o"}, {o.json, "--json"}}, {o.joints, o.measured, o.robot});
  CalibrateKinematicsJob job;
  job.nominal = load_robot(o.robot);
  job.nominal_name = o.robot;
  job.settings = kinematic_settings(o);
  job.automatic = o.model == "auto";
  job.folds = o.folds;
  job.seed = o.seed;
  job.prior_name = o.prior;
  job.temperature_column = o.temperature_column;
  if (job.automatic && o.folds < 2)
    throw InputError("--model auto: chooses by held-out error, so it needs --folds (2 or more)");
  job.samples = read_kinematic_samples(sample_files(o));
  const KinematicsReport rep = run_calibrate_kinematics(job);
  std::cerr << cli_text(rep.text);
  if (!o.json.empty()) write_json(o.json, rep.section);
  write_json(o.output, rep.robot);
  return kOk;
}

int run_validate(const KinOptions& o, const std::string& refit, const std::string& nominal,
                 const std::string& per_point) {
  check_outputs({{o.json, "--json"}, {per_point, "--per-point"}}, {o.joints, o.measured, o.robot});
  ValidateJob job;
  job.robot = o.robot;
  job.nominal = nominal;
  job.refit = parse_refit(refit);
  if (!(o.tool_start == std::vector<double>{0, 0, 0}))
    job.tool = Eigen::Vector3d(o.tool_start[0], o.tool_start[1], o.tool_start[2]);
  job.samples = read_kinematic_samples(sample_files(o));
  const ValidationReport rep = run_validate(job);
  std::cerr << rep.text();
  if (!o.json.empty()) write_json(o.json, rep.to_json());
  if (!per_point.empty())
    write_output(per_point, [&](std::ostream& out) { rep.write_per_point(out); });
  return kOk;
}

// The flags that say where the samples are: shared by kinematics and validate.
void add_sample_flags(CLI::App& k, KinOptions& o, bool required = true) {
  add_input(k, "--joints", o.joints, "table of joint values, one row a sample")->required(required);
  k.add_option("--joint-columns", o.joint_columns,
               "the six columns A1..A6 of --joints (header names or 1-based indices)");
  k.add_option("--joint-unit", o.joint_unit, "unit of the joint values: deg or rad");
  add_input(k, "--measured", o.measured,
            "the measured points (tracker frame; may be the --joints file)")
      ->required(required);
  k.add_option("--measured-columns", o.measured_columns, "x, y, z columns of --measured");
  k.add_option("--measured-unit", o.measured_unit, "unit of --measured: mm or m");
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
      ->check(CLI::IsMember({"none", "base", "base+offset"}));
  v->add_option("--tool-offset", o->tool_start,
                "the point offset x,y,z (mm, flange frame) to use instead of the model's")
      ->expected(3)
      ->delimiter(',');
  v->add_option("--json", o->json, "write the statistics as JSON ('-': stdout)");
  v->add_option("--per-point", *per_point,
                "write per sample its error and the nominal model's (mm) as CSV ('-': stdout)");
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
      throw InputError(
          "calibrate validate needs --robot, --joints and --measured (one robot) or "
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
  k->add_option("--robot", o->robot, "nominal robot description file or preset");
  add_sample_flags(*k, *o);
  k->add_option("--model", o->model,
                "the parameters freed, nested: base (base and offset only), offsets (and the "
                "joints' zero offsets), lengths (and a, d), full (every DH parameter), or auto "
                "(the one of these with the lowest held-out error; needs --folds)")
      ->check(CLI::IsMember({"base", "offsets", "lengths", "full", "auto"}));
  k->add_option("--prior", o->prior,
                "how far the parameters may plausibly deviate from the nominal robot, as a "
                "regularising term (MAP): default (lengths 1 mm, angles 0.1 deg, joint zero "
                "offsets 0.1 deg, the point offset 25 mm from --tool-offset), "
                "LENGTH_MM,ANGLE_DEG,OFFSET_DEG,TOOL_MM, or none (plain least squares)");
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
      ->check(CLI::Range(0, 1000));
  k->add_option("--fold-by", o->fold_by,
                "columns of --joints whose equal values keep rows in one fold (for instance the "
                "commanded position); default: each row on its own");
  k->add_option("--seed", o->seed, "seed of the fold shuffle");
  k->add_option("--redundancy-tolerance", o->tolerance,
                "a parameter whose Jacobian column lies within this share of the span of those "
                "kept before it is fixed as redundant")
      ->check(positive_number());
  k->add_option("--max-iterations", o->max_iterations, "Levenberg-Marquardt iteration cap")
      ->check(CLI::Range(1, 100000));
  k->add_option("--threads", o->threads,
                "folds fitted at a time (0: the machine's cores; results do not depend on it)");
  k->add_option("--json", o->json,
                "the calibration section alone (parameters, residuals in mm, held_out)");
  k->add_option("-o,--output", o->output, "the calibrated robot description (JSON)")->required();
  run = [o]() { return run_kinematics(*o); };
  return k;
}

}  // namespace coreg::cli
