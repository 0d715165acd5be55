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
#include "coreg/io/output_file.hpp"
#include "coreg/io/text_table.hpp"
#include "coreg/jobs/kinematics.hpp"

namespace coreg::cli {

namespace {

// The flags bind the library's own structs: one place for every default.
struct KinOptions {
  SampleFiles files;
  KinematicSettings settings;
  std::string robot = "kr6-r900-sixx", output, json, model = "full", prior = "default";
  std::vector<double> tool_offset = {0, 0, 0};
  int folds = 0;
  std::uint64_t seed = 1;
};

int run_kinematics(const KinOptions& o) {
  const SampleFiles& f = o.files;
  check_outputs({{o.output, "-o"}, {o.json, "--json"}}, {f.joints, f.measured, o.robot});
  CalibrateKinematicsJob job;
  job.nominal = load_robot(o.robot);
  job.nominal_name = o.robot;
  job.settings = o.settings;
  job.automatic = o.model == "auto";
  job.settings.model = job.automatic ? KinematicModel::Full : parse_kinematic_model(o.model);
  job.settings.prior = parse_kinematic_prior(o.prior);
  job.settings.tool_start = Eigen::Vector3d(o.tool_offset[0], o.tool_offset[1], o.tool_offset[2]);
  job.settings.thermal = !f.temperature_column.empty();
  job.folds = o.folds;
  job.seed = o.seed;
  job.prior_name = o.prior;
  job.temperature_column = f.temperature_column;
  job.samples = read_kinematic_samples(f);
  const KinematicsReport rep = run_calibrate_kinematics(job);
  std::cerr << cli_text(rep.text);
  if (!o.json.empty()) write_json(o.json, rep.section);
  write_json(o.output, rep.robot);
  return kOk;
}

int run_validate(const KinOptions& o, const std::string& refit, const std::string& nominal,
                 const std::string& per_point) {
  check_outputs({{o.json, "--json"}, {per_point, "--per-point"}},
                {o.files.joints, o.files.measured, o.robot});
  ValidateJob job;
  job.robot = o.robot;
  job.nominal = nominal;
  job.refit = parse_refit(refit);
  if (!(o.tool_offset == std::vector<double>{0, 0, 0}))
    job.tool = Eigen::Vector3d(o.tool_offset[0], o.tool_offset[1], o.tool_offset[2]);
  job.samples = read_kinematic_samples(o.files);
  const ValidationReport rep = run_validate(job);
  std::cerr << rep.text();
  if (!o.json.empty()) write_json(o.json, rep.to_json());
  if (!per_point.empty())
    write_output(per_point, [&](std::ostream& out) { rep.write_per_point(out); });
  return kOk;
}

// The flags that say where the samples are: shared by kinematics and validate.
void add_sample_flags(CLI::App& k, SampleFiles& f, bool required = true) {
  add_input(k, "samples.joints", f.joints)->required(required);
  add_parameter(k, "samples.joint_columns", f.joint_columns)->delimiter(',');
  add_parameter(k, "samples.joint_unit", f.joint_unit);
  add_input(k, "samples.measured", f.measured)->required(required);
  add_parameter(k, "samples.measured_columns", f.measured_columns)->delimiter(',');
  add_parameter(k, "samples.measured_unit", f.measured_unit);
  add_parameter(k, "samples.id_column", f.id_column);
  add_parameter(k, "samples.allow_unpaired", f.allow_unpaired);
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
  add_sample_flags(*v, o->files, false);
  add_parameter(*v, "validate.refit", *refit)
      ->check(CLI::IsMember({"none", "base", "base+offset"}));
  add_parameter(*v, "validate.tool_offset", o->tool_offset)->expected(3)->delimiter(',');
  add_parameter(*v, "validate.json", o->json);
  add_parameter(*v, "validate.per_point", *per_point);
  add_cooperative_validation(*v, *coop);
  run = [o, refit, nominal, per_point, coop, v]() {
    if (!coop->cell.empty()) {
      refuse_unused(*v,
                    {"--robot", "--joints", "--measured", "--nominal", "--per-point",
                     "--tool-offset", "--id-column"},
                    "with --cell (the cell names the robots, the plan their joints)");
      coop->allow_unpaired = o->files.allow_unpaired;
      return run_cooperative_validation(*coop, *refit, o->json);
    }
    if (o->robot.empty() || o->files.joints.empty() || o->files.measured.empty())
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
  add_sample_flags(*k, o->files);
  add_parameter(*k, "kinematics.model", o->model)
      ->check(CLI::IsMember({"base", "offsets", "lengths", "full", "auto"}));
  add_parameter(*k, "kinematics.prior", o->prior);
  add_parameter(*k, "kinematics.tool_offset", o->tool_offset)->expected(3)->delimiter(',');
  add_parameter(*k, "kinematics.compliance", o->settings.compliance);
  add_parameter(*k, "kinematics.temperature_column", o->files.temperature_column);
  add_parameter(*k, "kinematics.folds", o->folds)->check(CLI::Range(0, 1000));
  add_parameter(*k, "kinematics.fold_by", o->files.fold_by)->delimiter(',');
  add_parameter(*k, "kinematics.seed", o->seed);
  add_parameter(*k, "kinematics.redundancy_tolerance", o->settings.redundancy_tolerance)
      ->check(positive_number());
  add_parameter(*k, "kinematics.max_iterations", o->settings.max_iterations)
      ->check(CLI::Range(1, 100000));
  add_parameter(*k, "kinematics.threads", o->settings.threads)->check(CLI::Range(0, 1024));
  add_parameter(*k, "kinematics.json", o->json);
  add_parameter(*k, "kinematics.output", o->output)->required();
  run = [o]() { return run_kinematics(*o); };
  return k;
}

}  // namespace coreg::cli
