// coreg simulate: a laser tracker measuring two simulated robots along a plan (and, with
// --compensation, again with the workpiece robot driven by Eq. 6).
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>

#include "commands.hpp"
#include "common.hpp"
#include "coreg/io/transform_file.hpp"
#include "coreg/jobs/simulate.hpp"

namespace coreg::cli {
namespace {

struct SimulateOptions {
  std::string cell, plan, output, compensation, true_T_C, plan_cell;
  SimulateJob job;                ///< seed, sweeps
  SimulationOverrides overrides;  ///< noise, repeatability, outliers, perfect robots
  bool allow_ill_conditioned = false, overwrite = false;
};

int run(const SimulateOptions& o) {
  refuse_stdout(o.output, "-o", "a folder of measurement files");
  const std::vector<std::string> inputs = {o.cell, o.plan, o.compensation, o.true_T_C, o.plan_cell};
  check_folder_outputs(o.output, simulation_files(), inputs, "-o");
  SimulateJob job = o.job;
  job.cell = load_cell(o.cell);
  SimulationOverrides overrides = o.overrides;
  if (!o.true_T_C.empty()) overrides.T_C = read_transform(o.true_T_C);
  job.spec = simulation_spec(job.cell, overrides);
  if (!o.plan_cell.empty()) job.plan_cell = load_cell(o.plan_cell);
  job.plan = read_plan(o.plan);
  job.plan_name = std::filesystem::path(o.plan).filename().string();
  if (!o.compensation.empty())
    job.compensation = read_compensation(o.compensation, o.allow_ill_conditioned);
  job.command = command_line();
  const SimulationReport rep = run_simulate(job);
  write_simulation(rep, o.output, o.overwrite, inputs);
  std::cerr << rep.text << "wrote " << o.output << "\n";
  return kOk;
}

}  // namespace

Runner add_simulate(CLI::App& app) {
  auto o = std::make_shared<SimulateOptions>();
  CLI::App* cmd = app.add_subcommand("simulate", job_text("simulate"));
  add_parameter(*cmd, "setup.cell", o->cell)->required();
  add_input(*cmd, "simulate.plan", o->plan)->required();
  add_parameter(*cmd, "simulate.output", o->output)->required();
  add_parameter(*cmd, "simulate.seed", o->job.seed);
  add_input(*cmd, "simulate.compensation", o->compensation);
  add_parameter(*cmd, "simulate.allow_ill_conditioned", o->allow_ill_conditioned);
  add_parameter(*cmd, "simulate.overwrite", o->overwrite);
  SimulationOverrides& c = o->overrides;
  add_parameter(*cmd, "simulate.tracker_noise", c.tracker_noise_mm)->check(CLI::Range(0.0, 10.0));
  add_parameter(*cmd, "simulate.repeatability", c.repeatability_mm)->check(CLI::Range(0.0, 10.0));
  add_parameter(*cmd, "simulate.outliers", c.outlier_fraction)->check(CLI::Range(0.0, 0.5));
  add_parameter(*cmd, "simulate.perfect_robots", c.perfect_robots);
  add_parameter(*cmd, "simulate.sweeps", o->job.sweeps);
  add_parameter(*cmd, "simulate.plan_cell", o->plan_cell);
  add_input(*cmd, "simulate.true_compensation", o->true_T_C);
  return [o]() { return run(*o); };
}

}  // namespace coreg::cli
