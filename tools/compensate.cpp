// coreg compensate: C from the pairs, T_C (docs/frames.md), Eq. 5, and the Table 2 residuals.
#include <memory>
#include <tuple>

#include "commands.hpp"
#include "common.hpp"
#include "coreg/core/memory.hpp"
#include "coreg/io/output_file.hpp"
#include "coreg/jobs/compensate.hpp"

namespace coreg::cli {
namespace {

struct CompensateOptions {
  std::string tool, workpiece;
  FormatOptions format;
  PairOptions pairing;
  BaseOptions bases;
  MethodOptions method;
  PosednessOptions posedness;
  std::string json, per_point;
  std::vector<std::string> sigma_columns;
  std::string tracker_uncertainty;
  bool no_json_points = false;
  CompensateJob job;  ///< the flags' values of the job itself (bootstrap, folds, seeds)
};

// The measurements' uncertainty: each file's sigma columns, or the tracker's model.
void read_uncertainty(const CompensateOptions& o, CompensateJob& job) {
  if (!o.tracker_uncertainty.empty())
    job.tracker = parse_tracker_uncertainty(o.tracker_uncertainty, "--tracker-uncertainty");
  if (o.sigma_columns.empty()) return;
  job.tool_sigma = read_point_columns(o.tool, job.tool, o.format.for_file("tool"), o.sigma_columns,
                                      "--sigma-columns");
  job.workpiece_sigma =
      read_point_columns(o.workpiece, job.workpiece, o.format.for_file("workpiece"),
                         o.sigma_columns, "--sigma-columns");
}

int run(const CompensateOptions& o) {
  std::vector<std::string> inputs = {o.tool, o.workpiece};
  for (const auto& f : o.bases.files()) inputs.push_back(f);
  check_outputs({{o.json, "--json"}, {o.per_point, "--per-point"}}, inputs);
  CompensateJob job = o.job;
  job.tool_name = "--tool";
  job.workpiece_name = "--workpiece";
  job.pair_by = o.pairing.by();
  job.allow_unpaired = o.pairing.allow_unpaired;
  job.max_scale_difference = o.pairing.max_scale_difference;
  job.bases = o.bases.read();
  job.estimation = o.method.read();
  job.estimation.posedness = o.posedness.policy;
  // The deviations of every pair are kept only for the outputs that list them.
  job.keep_deviations = !o.per_point.empty() || (!o.json.empty() && !o.no_json_points);
  resolve_frames(job.bases, true);  // a frame mistake is found before the files are read
  release_large_blocks_when_freed();
  std::tie(job.tool, job.workpiece) = read_two_point_files(
      o.tool, o.format.for_file("tool"), o.workpiece, o.format.for_file("workpiece"));
  read_uncertainty(o, job);
  const CompensationReport rep = run_compensate(std::move(job));
  table_stream({o.json, o.per_point}) << rep.text();
  if (!o.per_point.empty())
    write_output(o.per_point, [&](std::ostream& f) { rep.write_per_point(f); });
  if (!o.json.empty())
    write_output(o.json, [&](std::ostream& f) {
      rep.write_json(f, !o.no_json_points, {{"command", command_line()}});
    });
  return kOk;
}

}  // namespace

Runner add_compensate(CLI::App& app) {
  auto o = std::make_shared<CompensateOptions>();
  CLI::App* cmd = app.add_subcommand("compensate", job_text("compensate"));
  add_input(*cmd, "compensate.tool", o->tool)->required()->group("Inputs");
  add_input(*cmd, "compensate.workpiece", o->workpiece)->required()->group("Inputs");
  add_parameter(*cmd, "compensate.json", o->json)->group("Outputs");
  add_parameter(*cmd, "compensate.no_json_points", o->no_json_points)->group("Outputs");
  add_parameter(*cmd, "compensate.per_point", o->per_point)->group("Outputs");
  add_parameter(*cmd, "compensate.bootstrap", o->job.bootstrap)
      ->check(CLI::Range(0, 1000000))
      ->group("Outputs");
  add_parameter(*cmd, "compensate.seed", o->job.seed)->group("Outputs");
  add_parameter(*cmd, "compensate.folds", o->job.folds)
      ->check(CLI::Range(0, 100000))
      ->group("Outputs");
  add_parameter(*cmd, "compensate.fold_seed", o->job.fold_seed)->group("Outputs");
  add_parameter(*cmd, "compensate.sigma_columns", o->sigma_columns)
      ->delimiter(',')
      ->expected(3)
      ->group("Measurement uncertainty (a weighted fit)");
  add_parameter(*cmd, "compensate.tracker_uncertainty", o->tracker_uncertainty)
      ->group("Measurement uncertainty (a weighted fit)");
  o->pairing.add_to(*cmd);
  o->bases.add_to(*cmd);
  o->method.add_to(*cmd);
  o->posedness.add_to(*cmd);
  o->format.add_to(*cmd, {"tool", "workpiece"});
  return [o, cmd]() {
    refuse_unused_estimation(*cmd, o->method.read());
    if (o->job.bootstrap == 0) refuse_unused(*cmd, {"--seed"}, "with --bootstrap 0");
    if (o->job.folds == 0) refuse_unused(*cmd, {"--fold-seed"}, "with --folds 0");
    if (o->json.empty()) refuse_unused(*cmd, {"--no-json-points"}, "without --json");
    return run(*o);
  };
}

}  // namespace coreg::cli
