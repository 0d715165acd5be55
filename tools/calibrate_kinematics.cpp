// coreg calibrate kinematics: one robot's base pose, flange -> point offset and geometric
// parameters from tracker measurements (calib/kinematic.hpp), with held-out accuracy by k-fold
// cross-validation.
#include <fstream>
#include <iostream>
#include <memory>

#include "commands.hpp"
#include "common.hpp"
#include "coreg/calib/kinematic.hpp"
#include "coreg/core/error.hpp"
#include "coreg/io/bounds.hpp"
#include "coreg/io/json_fields.hpp"
#include "coreg/io/output_file.hpp"
#include "coreg/io/point_file.hpp"
#include "coreg/io/text_table.hpp"
#include "coreg/io/transform_file.hpp"
#include "coreg/jobs/kinematics.hpp"

namespace coreg::cli {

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
  ks.threads = o.threads;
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
  add_input(k, "samples.joints", o.joints)->required(required);
  add_parameter(k, "samples.joint_columns", o.joint_columns);
  add_parameter(k, "samples.joint_unit", o.joint_unit);
  add_input(k, "samples.measured", o.measured)->required(required);
  add_parameter(k, "samples.measured_columns", o.measured_columns);
  add_parameter(k, "samples.measured_unit", o.measured_unit);
  add_parameter(k, "samples.id_column", o.id_column);
  add_parameter(k, "samples.allow_unpaired", o.allow_unpaired);
}

}  // namespace

CLI::App* add_calibrate_validate(CLI::App& calibrate, Runner& run) {
  auto o = std::make_shared<KinOptions>();
  auto refit = std::make_shared<std::string>("base");
  auto nominal = std::make_shared<std::string>();
  auto per_point = std::make_shared<std::string>();
  auto coop = std::make_shared<CoopValidateOptions>();
  CLI::App* v = calibrate.add_subcommand("validate", job_text("calibrate validate"));
  o->robot.clear();
  add_parameter(*v, "validate.robot", o->robot);
  add_parameter(*v, "validate.nominal", *nominal);
  add_sample_flags(*v, *o, false);
  add_parameter(*v, "validate.refit", *refit)
      ->check(CLI::IsMember({"none", "base", "base+offset"}));
  add_parameter(*v, "validate.tool_offset", o->tool_start)->expected(3)->delimiter(',');
  add_parameter(*v, "validate.json", o->json);
  add_parameter(*v, "validate.per_point", *per_point);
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
  CLI::App* k = calibrate.add_subcommand("kinematics", job_text("calibrate kinematics"));
  add_parameter(*k, "kinematics.robot", o->robot);
  add_sample_flags(*k, *o);
  add_parameter(*k, "kinematics.model", o->model)
      ->check(CLI::IsMember({"base", "offsets", "lengths", "full", "auto"}));
  add_parameter(*k, "kinematics.prior", o->prior);
  add_parameter(*k, "kinematics.tool_offset", o->tool_start)->expected(3)->delimiter(',');
  add_parameter(*k, "kinematics.compliance", o->compliance);
  add_parameter(*k, "kinematics.temperature_column", o->temperature_column);
  add_parameter(*k, "kinematics.folds", o->folds)->check(CLI::Range(0, 1000));
  add_parameter(*k, "kinematics.fold_by", o->fold_by);
  add_parameter(*k, "kinematics.seed", o->seed);
  add_parameter(*k, "kinematics.redundancy_tolerance", o->tolerance)->check(positive_number());
  add_parameter(*k, "kinematics.max_iterations", o->max_iterations)->check(CLI::Range(1, 100000));
  add_parameter(*k, "kinematics.threads", o->threads);
  add_parameter(*k, "kinematics.json", o->json);
  add_parameter(*k, "kinematics.output", o->output)->required();
  run = [o]() { return run_kinematics(*o); };
  return k;
}

}  // namespace coreg::cli
