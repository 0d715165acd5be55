// coreg compare: several registration methods on one problem, side by side, over perturbed
// seeds, with held-out residuals for paired problems and errors against a known transform.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <limits>
#include <memory>
#include <numeric>
#include <optional>
#include <sstream>

#include "cloud_options.hpp"
#include "commands.hpp"
#include "common.hpp"
#include "coreg/core/error.hpp"
#include "coreg/io/json_fields.hpp"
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
  PosednessOptions posedness;
  double noise_mm = 0, outliers = 0;
  std::string outlier_distance, initial_error;
  int seeds = 1, folds = 5;
  std::string csv, json, chart;
  StyleOptions style;
};

std::pair<double, double> initial_error(const std::string& spec) {
  if (spec.empty()) return {0, 0};
  const auto comma = spec.find(',');
  if (comma == std::string::npos)
    throw InputError("--initial-error '" + spec + "': expected DEG,MM, e.g. 5,20");
  const TextFormat f;
  const double d = parse_number(spec.substr(0, comma), f, "--initial-error", 0, "DEG");
  const double m = parse_number(spec.substr(comma + 1), f, "--initial-error", 0, "MM");
  return {d, m};
}

std::optional<std::pair<double, double>> outlier_distance(const std::string& spec) {
  if (spec.empty()) return std::nullopt;
  const auto colon = spec.find(':');
  const TextFormat f;
  if (colon == std::string::npos)
    throw InputError("--outlier-distance '" + spec + "': expected LO:HI in mm, e.g. 10:50");
  return std::make_pair(parse_number(spec.substr(0, colon), f, "--outlier-distance", 0, "LO"),
                        parse_number(spec.substr(colon + 1), f, "--outlier-distance", 0, "HI"));
}

std::optional<Eigen::Isometry3d> read_truth(const CompareOptions& o) {
  if (!o.truth_key.empty() && o.truth.empty())
    throw InputError("--truth-key: give the file with --truth");
  if (o.truth.empty()) return std::nullopt;
  return o.truth_key.empty() ? read_transform(o.truth) : read_transform(o.truth, o.truth_key);
}

// Both files read as scans (NaN points left out), mapped by inverse(--into) when given.
void read_problem(const CompareOptions& o, CompareJob& job) {
  PointReadOptions ro_s = o.format.for_file("source"), ro_t = o.format.for_file("target");
  ro_s.drop_nonfinite = ro_t.drop_nonfinite = true;
  job.source = read_points(o.source, ro_s);
  job.target = read_points(o.target, ro_t);
  job.paired =
      o.problem == "pairs" || (o.problem == "auto" && job.source.has_ids() && job.target.has_ids());
  if (o.into.empty()) return;
  const Eigen::Isometry3d F_inv = read_transform(o.into).inverse();
  for (PointSet* p : {&job.source, &job.target}) {
    p->xyz = F_inv * p->xyz;
    if (p->has_normals()) p->normals = F_inv.linear() * p->normals;
  }
}

int run(const CompareOptions& o) {
  refuse_stdout(o.chart, "--chart", "a PNG image");
  check_outputs({{o.csv, "--csv"}, {o.json, "--json"}, {o.chart, "--chart"}},
                {o.source, o.target, o.truth, o.into, o.initial});
  CompareJob job;
  std::tie(job.initial_error_deg, job.initial_error_mm) = initial_error(o.initial_error);
  job.outlier_mm = outlier_distance(o.outlier_distance);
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
  job.rejector = o.cloud.rejector;
  job.source_file = o.source;
  job.target_file = o.target;
  FigureStyle style = o.style.style();
  read_problem(o, job);
  Progress progress("compare");
  job.progress = [&](std::size_t done, std::size_t total) { progress(done, total); };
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
  cmd.add_option("--noise", o.noise_mm,
                 "add Gaussian noise of this standard deviation (mm, per axis) to the target "
                 "points, drawn anew for each seed");
  cmd.add_option("--outliers", o.outliers,
                 "move this share of the target points (0 to 1) by a random direction and a "
                 "distance from --outlier-distance, drawn anew for each seed");
  cmd.add_option("--outlier-distance", o.outlier_distance,
                 "LO:HI, how far outliers move (mm; default: 2 % to 10 % of the target's "
                 "bounding-box diagonal)");
  cmd.add_option("--initial-error", o.initial_error,
                 "DEG,MM: clouds start from the truth (or --initial) turned by DEG about a random "
                 "axis through the moved source's centroid and shifted by MM in a random "
                 "direction");
  cmd.add_option("--seeds", o.seeds,
                 "run seeds 1..N of the perturbation (at most 1000: every row is kept for the "
                 "table and the chart)")
      ->check(CLI::Range(1, 1000));
}

}  // namespace

Runner add_compare(CLI::App& app) {
  auto o = std::make_shared<CompareOptions>();
  CLI::App* cmd = app.add_subcommand(
      "compare",
      "Runs several registration methods on one problem (paired points, or two point clouds),\n"
      "optionally perturbed over seeds, and prints them side by side: errors against a known\n"
      "transform, residuals, k-fold held-out residuals (paired problems), inliers, iterations,\n"
      "run time. Lengths in mm, angles in deg.");
  add_input(*cmd, "SOURCE", o->source, "the points to move (text, PCD, PLY)")->required();
  add_input(*cmd, "TARGET", o->target, "the points to move them onto")->required();
  cmd->add_option("--problem", o->problem,
                  "pairs (SOURCE and TARGET paired by id or order), clouds (no pairing), or auto "
                  "(pairs when both files have ids)")
      ->check(CLI::IsMember({"auto", "pairs", "clouds"}))
      ->group("Problem");
  cmd->add_option("--methods", o->methods,
                  "comma-separated METHOD[+REJECTION] list. Pairs: svd, dq, lm, icp (default: "
                  "svd,dq,lm,icp,svd+median:3,svd+trimmed:0.9). Clouds: icp, icp-nl, "
                  "point-to-plane, gicp, ndt (default: all five and icp+median:3). REJECTION as "
                  "--reject of coreg register: distance:<mm>, median:<factor>, ransac:<mm>, "
                  "trimmed:<ratio>")
      ->group("Problem");
  add_input(*cmd, "--truth", o->truth,
            "the true T_target_source (transform file), for the rotation error (angle of R "
            "R_true^T, deg) and the translation error (|t - t_true|, at the source frame's "
            "origin, mm)")
      ->group("Problem");
  cmd->add_option("--truth-key", o->truth_key,
                  "the key of the truth in a JSON file holding several transforms, e.g. "
                  "C_ideal_B_T in coreg simulate's truth.json")
      ->group("Problem");
  add_input(*cmd, "--into", o->into,
            "a transform F (e.g. S_T_B_T, the tool robot's base): both files are mapped by "
            "inverse(F) first, so that the estimate is in F's frame (as coreg compensate "
            "fits C in B_T)")
      ->group("Problem");
  add_input(*cmd, "--initial", o->initial,
            "clouds: the initial guess of T_target_source (default: identity)")
      ->group("Problem");
  cmd->add_option("--folds", o->folds,
                  "pairs: k of the k-fold cross-validation (seeded split; held-out residuals)")
      ->group("Problem");
  o->pairing.add_to(*cmd);
  add_perturbation(*cmd, *o);
  o->cloud.add_to(*cmd, false, "PCL parameters (clouds)");
  add_min_kept(*cmd, o->cloud.settings.rejection, "PCL parameters (clouds)");
  o->posedness.add_to(*cmd);
  cmd->add_option("--csv", o->csv, "write one row per method x seed as CSV ('-': stdout)")
      ->group("Outputs");
  cmd->add_option("--json", o->json, "write the rows and the perturbation as JSON ('-': stdout)")
      ->group("Outputs");
  cmd->add_option("--chart", o->chart,
                  "draw box plots per method as PNG: held-out residuals (pairs) or inlier "
                  "distances (clouds) over every seed, and the errors against the truth")
      ->group("Outputs");
  o->style.add_to(*cmd, StyleOptions::Flags::Size);
  o->format.add_to(*cmd, {"source", "target"}, true);
  return [o, cmd]() {
    if (o->outliers == 0) refuse_unused(*cmd, {"--outlier-distance"}, "without --outliers");
    if (o->chart.empty()) refuse_unused(*cmd, {"--size", "--dpi"}, "without --chart");
    return run(*o);
  };
}

}  // namespace coreg::cli
