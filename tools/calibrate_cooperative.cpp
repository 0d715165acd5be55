// coreg calibrate cooperative: both robots of a cell calibrated from the paired grid
// measurements (calib/cooperative.hpp), the relative error recomputed with the calibrated
// models beside the paper's rigid T_C, and a calibrated cell and plan to drive the robots with.
#include <filesystem>
#include <iostream>
#include <memory>

#include "commands.hpp"
#include "common.hpp"
#include "coreg/core/error.hpp"
#include "coreg/jobs/cooperative.hpp"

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

CooperativeSettings cooperative_settings(const CoopOptions& o) {
  CooperativeSettings s;
  s.kinematic.redundancy_tolerance = o.tolerance;
  s.kinematic.max_iterations = o.max_iterations;
  s.kinematic.threads = o.threads;
  s.rigid = o.method.read();
  s.folds = o.folds;
  s.seed = o.seed;
  return s;
}

int run_cooperative(const CoopOptions& o) {
  refuse_stdout(o.corrected_plan, "--corrected-plan", "a plan file");
  check_outputs({{o.output, "-o"}, {o.json, "--json"}, {o.corrected_plan, "--corrected-plan"}},
                {o.cell, o.plan, o.tool, o.workpiece});
  CooperativeJob job = read_cooperative_job(o.cell, o.plan, o.tool, o.workpiece, o.allow_unpaired);
  job.settings = cooperative_settings(o);
  job.corrected_plan = !o.corrected_plan.empty();
  const CooperativeReport r = run_calibrate_cooperative(job);
  std::cerr << r.progress_text();
  table_stream({o.json}) << r.text();  // stdout holds the JSON then
  // Every output is made before any is written; the cell last, as the result the rest refer to.
  if (job.corrected_plan) r.write_corrected_plan(o.corrected_plan);
  if (!o.json.empty()) write_json(o.json, r.to_json(o.corrected_plan));
  write_json(o.output, cell_to_json(r.calibration.calibrated));
  return kOk;
}

}  // namespace

void add_cooperative_validation(CLI::App& v, CoopValidateOptions& o) {
  const std::string g = "A calibrated cell (both robots, pair by pair)";
  add_parameter(v, "cooperative_validation.cell", o.cell)->group(g);
  add_parameter(v, "cooperative_validation.nominal_cell", o.nominal_cell)->group(g);
  add_input(v, "cooperative_validation.plan", o.plan)->group(g);
  add_input(v, "cooperative_validation.tool", o.tool)->group(g);
  add_input(v, "cooperative_validation.workpiece", o.workpiece)->group(g);
}

int run_cooperative_validation(const CoopValidateOptions& o, const std::string& refit_text,
                               const std::string& json) {
  check_outputs({{json, "--json"}}, {o.cell, o.plan, o.tool, o.workpiece});
  if (o.plan.empty() || o.tool.empty() || o.workpiece.empty())
    throw InputError("calibrate validate --cell needs --plan, --tool and --workpiece");
  const Refit refit = parse_refit(refit_text);
  const Cell model = load_cell(o.cell), nominal = load_cell(o.nominal_cell);
  const PlanMeasurements pm =
      pair_with_plan(read_plan(o.plan), o.tool, o.workpiece, o.allow_unpaired);
  const CooperativeValidationReport r = run_validate_cooperative(model, nominal, pm, refit);
  std::cerr << r.progress_text();
  table_stream({json}) << r.text();
  if (!json.empty()) write_json(json, r.to_json());
  return kOk;
}

CLI::App* add_calibrate_cooperative(CLI::App& calibrate, Runner& run) {
  auto o = std::make_shared<CoopOptions>();
  CLI::App* k = calibrate.add_subcommand("cooperative", job_text("calibrate cooperative"));
  add_parameter(*k, "setup.cell", o->cell)->required();
  add_input(*k, "cooperative.plan", o->plan)->required();
  add_parameter(*k, "cooperative.allow_unpaired", o->allow_unpaired);
  add_input(*k, "cooperative.tool", o->tool)->required();
  add_input(*k, "cooperative.workpiece", o->workpiece)->required();
  add_parameter(*k, "cooperative.folds", o->folds)->check(CLI::Range(0, 100000));
  add_parameter(*k, "cooperative.seed", o->seed);
  o->method.add_to(*k, "Rigid T_C (for comparison)");
  add_parameter(*k, "cooperative.redundancy_tolerance", o->tolerance)->check(positive_number());
  add_parameter(*k, "cooperative.lm_iterations", o->max_iterations)->check(CLI::Range(1, 100000));
  add_parameter(*k, "cooperative.threads", o->threads);
  add_parameter(*k, "cooperative.json", o->json);
  add_parameter(*k, "cooperative.corrected_plan", o->corrected_plan);
  add_parameter(*k, "cooperative.output", o->output)->required();
  run = [o]() { return run_cooperative(*o); };
  return k;
}

}  // namespace coreg::cli
