// coreg register: one point file onto another, by PCL's ICP family, GICP, NDT, globally from
// no guess, or known pairs.
#include <cctype>
#include <chrono>
#include <filesystem>
#include <iostream>
#include <memory>
#include <tuple>

#include "cloud_options.hpp"
#include "commands.hpp"
#include "common.hpp"
#include "coreg/io/output_file.hpp"
#include "coreg/io/transform_file.hpp"
#include "coreg/jobs/register.hpp"
#include "coreg/viz/figures.hpp"
#include "figures.hpp"

namespace coreg::cli {
namespace {

struct RegisterOptions {
  std::string source, target, method = "icp", initial;
  FormatOptions format;
  CloudOptions cloud;
  GlobalOptions global;
  std::string estimator = method_name(EstimationSettings{}.method);  // RegisterJob's default
  PairOptions pairing;
  PosednessOptions posedness;
  std::string json, matrix, output, output_format, distances, map, view = "xy";
  StyleOptions style;
};

// --output-format, else the ending of -o (.pcd, .ply, .csv), else the source's own format.
PointFileFormat output_format(const RegisterOptions& o, const PointSet& src) {
  if (!o.output_format.empty()) return parse_point_format(o.output_format, "--output-format");
  std::string ext = std::filesystem::path(o.output).extension().string();
  for (char& ch : ext) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  if (ext == ".pcd" || ext == ".ply" || ext == ".csv") return point_format_of(o.output);
  return src.format == "pcd"   ? PointFileFormat::Pcd
         : src.format == "ply" ? PointFileFormat::Ply
                               : PointFileFormat::Csv;
}

// The outputs, each written whole or not at all: the matrix (stdout unless written to a file),
// the moved source, the distances, the map, the JSON.
void write_outputs(const RegisterOptions& o, const RegistrationReport& r, const PointSet& src) {
  const std::string mtext = transform_matrix_text(r.T_target_source);
  if (!o.matrix.empty())
    write_output(o.matrix, [&](std::ostream& f) { f << mtext; });
  else if (!is_stdout(o.json) && !is_stdout(o.distances))
    std::cout << mtext;
  if (!o.output.empty())
    write_points(o.output, r.moved_source(src), output_format(o, src), src.unit_to_mm,
                 "coreg register: " + o.source + " moved onto " + o.target);
  if (!o.distances.empty())
    write_output(o.distances, [&](std::ostream& f) { r.write_distances(f); });
  if (!o.map.empty())
    r.draw_distance_map(parse_view(o.view), o.style.colour_range(), o.style.style(), o.map);
  if (!o.json.empty()) write_json(o.json, r.to_json());
}

int run(const RegisterOptions& o) {
  refuse_stdout(o.output, "-o", "a point file");
  refuse_stdout(o.map, "--map", "a PNG image");
  check_outputs({{o.json, "--json"},
                 {o.matrix, "--matrix"},
                 {o.output, "-o"},
                 {o.distances, "--distances"},
                 {o.map, "--map"}},
                {o.source, o.target, o.initial});
  RegisterJob job;
  job.method = o.method;
  job.estimator = parse_method(o.estimator);
  job.pair_by = o.pairing.by();
  job.allow_unpaired = o.pairing.allow_unpaired;
  job.max_scale_difference = o.pairing.max_scale_difference;
  job.source_name = "SOURCE";
  job.target_name = "TARGET";
  job.global = o.global.read();
  job.refine = o.global.refine;
  job.settings = o.cloud.read(o.method == "pairs"    ? CloudMethod::Icp
                              : o.method == "global" ? parse_cloud_method(o.global.refine)
                                                     : parse_cloud_method(o.method));
  job.settings.posedness = o.posedness.policy;
  job.settings.posedness.min_surface_constraint =
      o.cloud.settings.posedness.min_surface_constraint;
  if (!o.initial.empty()) job.initial = read_transform(o.initial);
  o.style.style();  // bad figure flags fail before any work
  parse_view(o.view);
  PointReadOptions ro_s = o.format.for_file("source"), ro_t = o.format.for_file("target");
  ro_s.drop_nonfinite = ro_t.drop_nonfinite = true;
  std::tie(job.source, job.target) = read_two_point_files(o.source, ro_s, o.target, ro_t);
  const PointSet src = job.source;  // for -o: every point with its ids and normals
  const RegistrationReport r = run_register(std::move(job));
  std::cerr << cli_text(r.text());
  write_outputs(o, r, src);
  return kOk;
}

// Flags the chosen method (or a missing output) would ignore.
void refuse_unused_flags(const CLI::App& cmd, const RegisterOptions& o) {
  const std::string m = o.method;
  if (m == "pairs")
    refuse_unused(cmd,
                  {"--max-iterations", "--translation-epsilon", "--rotation-epsilon",
                   "--fitness-epsilon", "--reciprocal", "--min-inlier-fraction", "--threads"},
                  "with --method pairs (a closed-form fit of known pairs)");
  else
    refuse_unused(
        cmd,
        {"--estimator", "--pair-by", "--allow-unpaired", "--max-scale-difference", "--min-kept"},
        "with --method " + m + ": it pairs nothing (--method pairs does)");
  const bool plane = m == "point-to-plane" || (m == "global" && o.global.refine == "point-to-plane");
  if (!plane)
    refuse_unused(cmd, {"--normal-neighbours"}, "without --method point-to-plane (or its refinement)");
  if (m != "global")
    refuse_unused(cmd, GlobalOptions::flags(), "without --method global");
  else
    refuse_unused(cmd, {"--initial"}, "with --method global: it starts from no guess");
  if (m != "gicp") refuse_unused(cmd, {"--gicp-neighbours"}, "without --method gicp");
  if (m != "ndt")
    refuse_unused(cmd, {"--ndt-resolution", "--ndt-step-size", "--ndt-outlier-ratio"},
                  "without --method ndt");
  if (o.cloud.reject.rfind("ransac", 0) != 0)
    refuse_unused(cmd, {"--ransac-iterations"}, "without --reject ransac:<mm>");
  const bool robust = o.cloud.robust != "none";
  if (m == "pairs" && (o.cloud.reject.empty() || o.cloud.reject == "none") && !robust)
    refuse_unused(cmd, {"--min-kept"}, "without --reject or --robust");
  if (!robust) refuse_unused(cmd, {"--robust-iterations"}, "without --robust");
  if (o.output.empty()) refuse_unused(cmd, {"--output-format"}, "without -o");
  if (o.map.empty())
    refuse_unused(cmd, {"--view", "--colormap", "--range", "--size", "--dpi"}, "without --map");
}

}  // namespace

Runner add_register(CLI::App& app) {
  auto o = std::make_shared<RegisterOptions>();
  CLI::App* cmd = app.add_subcommand(
      "register",
      job_text("register") +
          "\nPrints the 4x4 matrix on stdout, the summary on stderr. Exit 3 when no\ntransform "
          "results (too few correspondences, degenerate points, failure).");
  add_input(*cmd, "SOURCE", o->source, "the point file to move (text, PCD, PLY)")->required();
  add_input(*cmd, "TARGET", o->target, "the point file to move it onto")->required();
  add_parameter(*cmd, "register.method", o->method)
      ->check(CLI::IsMember({"icp", "icp-nl", "point-to-plane", "gicp", "ndt", "global", "pairs"}))
      ->group("Method");
  add_input(*cmd, "register.initial", o->initial)->group("Method");
  add_parameter(*cmd, "register.estimator", o->estimator)
      ->check(CLI::IsMember({"kabsch", "svd", "dq", "lm"}))
      ->group("Method");
  o->pairing.add_to(*cmd);
  o->cloud.add_to(*cmd, true, "PCL parameters");
  o->global.add_to(*cmd, "Global registration (--method global)");
  add_min_kept(*cmd, o->cloud.settings.rejection, "PCL parameters");
  o->posedness.add_to(*cmd);
  add_parameter(*cmd, "register.json", o->json)->group("Outputs");
  add_parameter(*cmd, "register.matrix", o->matrix)->group("Outputs");
  add_parameter(*cmd, "register.output", o->output)->group("Outputs");
  add_parameter(*cmd, "register.output_format", o->output_format)
      ->check(CLI::IsMember({"pcd", "ply", "csv"}))
      ->group("Outputs");
  add_parameter(*cmd, "register.distances", o->distances)->group("Outputs");
  add_parameter(*cmd, "register.map", o->map)->group("Outputs");
  add_parameter(*cmd, "register.view", o->view)
      ->check(CLI::IsMember({"xy", "xz", "yz", "3d"}))
      ->group("Outputs");
  o->style.add_to(*cmd, StyleOptions::Flags::Colour);
  o->format.add_to(*cmd, {"source", "target"}, true);
  return [o, cmd]() {
    refuse_unused_flags(*cmd, *o);
    return run(*o);
  };
}

}  // namespace coreg::cli
