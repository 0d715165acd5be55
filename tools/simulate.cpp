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
  bool sweeps = false;
  std::uint64_t seed = 1;
  std::optional<double> tracker_noise, repeatability, outliers;
  bool perfect = false;
  bool allow_ill_conditioned = false, overwrite = false;
};

SimulationOverrides simulation_changes(const SimulateOptions& o) {
  SimulationOverrides c;
  c.perfect_robots = o.perfect;
  c.tracker_noise_mm = o.tracker_noise;
  c.repeatability_mm = o.repeatability;
  c.outlier_fraction = o.outliers;
  if (!o.true_T_C.empty()) c.T_C = read_transform(o.true_T_C);
  return c;
}

int run(const SimulateOptions& o) {
  refuse_stdout(o.output, "-o", "a folder of measurement files");
  const std::vector<std::string> inputs = {o.cell, o.plan, o.compensation, o.true_T_C, o.plan_cell};
  check_folder_outputs(o.output, simulation_files(), inputs, "-o");
  SimulateJob job;
  job.cell = load_cell(o.cell);
  job.spec = simulation_spec(job.cell, simulation_changes(o));
  if (!o.plan_cell.empty()) job.plan_cell = load_cell(o.plan_cell);
  job.plan = read_plan(o.plan);
  job.plan_name = std::filesystem::path(o.plan).filename().string();
  job.seed = o.seed;
  job.sweeps = o.sweeps;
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
  add_input(*cmd, "--plan", o->plan, "the plan CSV written by coreg grid for this cell")
      ->required();
  cmd->add_option("-o,--output", o->output, "the folder to write into (created if missing)")
      ->required();
  cmd->add_option("--seed", o->seed, "seed of every random draw (robot errors, noise, outliers)");
  add_input(*cmd, "--compensation", o->compensation,
            "closed loop: the JSON of coreg compensate --json for this cell; measures "
            "again with the workpiece robot driven by Eq. 6 and writes "
            "tool_compensated.csv, workpiece_compensated.csv and closed_loop.json "
            "(predicted and measured residuals)");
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
  add_input(*cmd, "--true-compensation", o->true_T_C,
            "a transform file with the true T_C (frame B_W), replacing the cell's");
  return [o]() { return run(*o); };
}

}  // namespace coreg::cli
