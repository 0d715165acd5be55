// coreg compare: several registration methods on one problem, side by side, over perturbed
// seeds, with held-out residuals for paired problems and errors against a known transform.
#include <algorithm>
#include <chrono>
#include <memory>
#include <optional>
#include <tuple>

#include "cloud_options.hpp"
#include "commands.hpp"
#include "common.hpp"
#include "coreg/core/error.hpp"
#include "coreg/io/output_file.hpp"
#include "coreg/io/text_table.hpp"
#include "coreg/io/transform_file.hpp"
#include "coreg/jobs/compare.hpp"
#include "coreg/viz/figures.hpp"
#include "figures.hpp"

namespace coreg::cli {
namespace {

struct CompareOptions {
  std::string source, target, problem = "auto", methods, truth, truth_key, into, initial;
  FormatOptions format;
  PairOptions pairing;
  CloudOptions cloud;
  GlobalOptions global;
  PosednessOptions posedness;
  double noise_mm = 0, outliers = 0;
  std::string outlier_distance, initial_error;
  int seeds = 1, folds = 5;
  std::string csv, json, chart;
  StyleOptions style;
};

std::optional<Eigen::Isometry3d> read_truth(const CompareOptions& o) {
  if (!o.truth_key.empty() && o.truth.empty())
    throw InputError("--truth-key: give the file with --truth");
  if (o.truth.empty()) return std::nullopt;
  return o.truth_key.empty() ? read_transform(o.truth) : read_transform(o.truth, o.truth_key);
}

// Both files read as scans (NaN points left out).
void read_problem(const CompareOptions& o, CompareJob& job) {
  PointReadOptions ro_s = o.format.for_file("source"), ro_t = o.format.for_file("target");
  ro_s.drop_nonfinite = ro_t.drop_nonfinite = true;
  std::tie(job.source, job.target) = read_two_point_files(o.source, ro_s, o.target, ro_t);
  job.problem = o.problem;
  if (!o.into.empty()) job.into = read_transform(o.into);
}

int run(const CompareOptions& o) {
  refuse_stdout(o.chart, "--chart", "a PNG image");
  check_outputs({{o.csv, "--csv"}, {o.json, "--json"}, {o.chart, "--chart"}},
                {o.source, o.target, o.truth, o.into, o.initial});
  CompareJob job;
  if (!o.initial_error.empty())
    std::tie(job.initial_error_deg, job.initial_error_mm) =
        two_numbers(o.initial_error, ',', "--initial-error", {"DEG", "MM"}, ", e.g. 5,20");
  if (!o.outlier_distance.empty())
    job.outlier_mm = two_numbers(o.outlier_distance, ':', "--outlier-distance", {"LO", "HI"},
                                 " in mm, e.g. 10:50");
  job.noise_mm = o.noise_mm;
  job.outliers = o.outliers;
  job.seeds = o.seeds;
  job.folds = o.folds;
  job.truth = read_truth(o);
  if (!o.initial.empty()) job.start = read_transform(o.initial);
  if (!o.methods.empty()) job.methods = split_list(o.methods);
  job.pair_by = o.pairing.by();
  job.allow_unpaired = o.pairing.allow_unpaired;
  job.cloud = o.cloud.read(CloudMethod::Icp);
  job.cloud.posedness = o.posedness.policy;
  job.cloud.posedness.min_surface_constraint = o.cloud.settings.posedness.min_surface_constraint;
  job.rejector = o.cloud.rejector;
  job.global = o.global.read();
  job.refine = o.global.refine;
  job.source_file = o.source;
  job.target_file = o.target;
  FigureStyle style = o.style.style();
  read_problem(o, job);
  const ComparisonReport rep = run_compare(std::move(job));
  table_stream({o.json, o.csv}) << rep.table();
  if (!o.csv.empty()) write_output(o.csv, [&](std::ostream& f) { rep.write_csv(f); });
  if (!o.json.empty()) write_json(o.json, rep.to_json());
  if (!o.chart.empty()) {
    // The default size grows with the methods, and with the truth's two panels.
    if (o.style.size == "8x6") {
      style.width_in = std::max(8.0, 1.2 * static_cast<double>(rep.methods.size()));
      if (rep.settings.truth) style.height_in = 9;
    }
    rep.draw_chart(style, o.chart);
  }
  return kOk;
}

// --noise, --outliers, --outlier-distance, --initial-error, --seeds.
void add_perturbation(CLI::App& cmd, CompareOptions& o) {
  const FlagGroup in_group(cmd, "Perturbation");
  add_parameter(cmd, "compare.noise", o.noise_mm);
  add_parameter(cmd, "compare.outliers", o.outliers);
  add_parameter(cmd, "compare.outlier_distance", o.outlier_distance);
  add_parameter(cmd, "compare.initial_error", o.initial_error);
  add_parameter(cmd, "compare.seeds", o.seeds)->check(CLI::Range(1, 1000));
}

}  // namespace

Runner add_compare(CLI::App& app) {
  auto o = std::make_shared<CompareOptions>();
  CLI::App* cmd = app.add_subcommand("compare", job_text("compare"));
  add_input(*cmd, "SOURCE", o->source, "the points to move (text, PCD, PLY)")->required();
  add_input(*cmd, "TARGET", o->target, "the points to move them onto")->required();
  add_parameter(*cmd, "compare.problem", o->problem)
      ->check(CLI::IsMember({"auto", "pairs", "clouds"}))
      ->group("Problem");
  add_parameter(*cmd, "compare.methods", o->methods)->group("Problem");
  add_input(*cmd, "compare.truth", o->truth)->group("Problem");
  add_parameter(*cmd, "compare.truth_key", o->truth_key)->group("Problem");
  add_input(*cmd, "compare.into", o->into)->group("Problem");
  add_input(*cmd, "compare.initial", o->initial)->group("Problem");
  add_parameter(*cmd, "compare.folds", o->folds)->group("Problem");
  o->pairing.add_to(*cmd);
  add_perturbation(*cmd, *o);
  o->cloud.add_to(*cmd, false, "PCL parameters (clouds)");
  o->global.add_to(*cmd, "Global registration (clouds: the method global)");
  add_min_kept(*cmd, o->cloud.settings.rejection, "PCL parameters (clouds)");
  o->posedness.add_to(*cmd);
  add_parameter(*cmd, "compare.csv", o->csv)->group("Outputs");
  add_parameter(*cmd, "compare.json", o->json)->group("Outputs");
  add_parameter(*cmd, "compare.chart", o->chart)->group("Outputs");
  o->style.add_to(*cmd, StyleOptions::Flags::Size);
  o->format.add_to(*cmd, {"source", "target"}, true);
  return [o, cmd]() {
    if (o->outliers == 0) refuse_unused(*cmd, {"--outlier-distance"}, "without --outliers");
    if (o->chart.empty()) refuse_unused(*cmd, {"--size", "--dpi"}, "without --chart");
    return run(*o);
  };
}

}  // namespace coreg::cli
