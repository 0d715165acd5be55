// coreg register: one point file onto another, by PCL's ICP family, GICP, NDT, or known pairs.
#include <cctype>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>

#include "cloud_options.hpp"
#include "commands.hpp"
#include "common.hpp"
#include "coreg/io/error.hpp"
#include "coreg/io/json_fields.hpp"
#include "coreg/io/output_file.hpp"
#include "coreg/io/text_table.hpp"
#include "coreg/io/transform_file.hpp"
#include "coreg/registration/pairs.hpp"
#include "coreg/registration/result_json.hpp"
#include "coreg/viz/figures.hpp"
#include "figures.hpp"

namespace coreg::cli {
namespace {

struct RegisterOptions {
  std::string source, target, method = "icp", initial;
  FormatOptions format;
  CloudOptions cloud;
  std::string estimator = "svd";
  PairOptions pairing;
  PosednessOptions posedness;
  std::string json, matrix, output, output_format, distances, map, view = "xy";
  StyleOptions style;
};

// One outcome for both kinds of method.
struct Outcome {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  Termination termination = Termination::Failed;
  std::string detail;
  int iterations = 0;
  Posedness posedness;
  Eigen::VectorXd distance;  // per source point (pairs: per pair) (mm)
  std::vector<bool> inlier;
  IdList ids;
  Eigen::Matrix3Xd moved;  // the source points (pairs: paired source points) moved by T
  double fitness = 0, inlier_rmse = 0, inlier_fraction = 0;
  std::size_t inliers = 0, source_used = 0, target_used = 0;
  bool low_overlap = false, normals_estimated = false;
  double seconds = 0;
  nlohmann::json extra = nlohmann::json::object();
};

std::string matrix_text(const Eigen::Isometry3d& T) {
  std::ostringstream s;
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) s << (j ? " " : "") << format_number(T.matrix()(i, j));
    s << '\n';
  }
  return s.str();
}

PointFileFormat output_format(const RegisterOptions& o, const PointSet& src) {
  if (!o.output_format.empty()) return parse_point_format(o.output_format, "--output-format");
  const auto dot = o.output.rfind('.');
  std::string ext = dot == std::string::npos ? "" : o.output.substr(dot);
  for (char& ch : ext) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  if (ext == ".pcd") return PointFileFormat::Pcd;
  if (ext == ".ply") return PointFileFormat::Ply;
  if (ext == ".csv") return PointFileFormat::Csv;
  return src.format == "pcd"   ? PointFileFormat::Pcd
         : src.format == "ply" ? PointFileFormat::Ply
                               : PointFileFormat::Csv;
}

Outcome run_pairs(const RegisterOptions& o, const PointSet& src, const PointSet& tgt,
                  const CloudSettings& cs) {
  EstimationSettings es;
  es.method = parse_method(o.estimator);
  if (es.method == Method::Icp)
    throw InputError("--estimator: icp is a method of its own here: use --method icp");
  es.rejection = cs.rejection;
  es.rejection.max_rounds = 20;
  es.posedness = cs.posedness;
  const Pairs pairs =
      pair_points(src, tgt, o.pairing.by(), o.pairing.allow_unpaired, "SOURCE", "TARGET");
  o.pairing.check_scale(pairs, "source", "target");
  const auto t0 = std::chrono::steady_clock::now();
  const RegistrationResult r = estimate_rigid(pairs.source, pairs.target, es);
  Outcome out;
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  out.T = r.T_target_source;
  out.termination = r.termination;
  out.detail = r.detail;
  out.iterations = r.rounds;
  out.posedness = r.posedness;
  if (!r.usable()) return out;
  out.distance = r.residual_mm;
  out.inlier = r.inlier;
  out.ids = pairs.ids;
  out.moved = r.T_target_source * pairs.source;
  out.inliers = r.n_inliers();
  out.inlier_rmse = r.rms_inliers_mm;
  out.fitness = r.rms_inliers_mm * r.rms_inliers_mm;
  out.inlier_fraction = static_cast<double>(out.inliers) / static_cast<double>(pairs.size());
  out.low_overlap = out.inlier_fraction < cs.min_inlier_fraction;
  out.source_used = out.target_used = pairs.size();
  out.extra["estimator"] = method_name(es.method);
  out.extra["rejected"] = r.rejected.size();
  return out;
}

Outcome run_cloud(const PointSet& src, const PointSet& tgt, const Eigen::Isometry3d& initial,
                  const CloudSettings& cs) {
  const CloudResult r = register_clouds(src.xyz, src.normals, tgt.xyz, tgt.normals, initial, cs);
  Outcome out;
  out.T = r.T_target_source;
  out.termination = r.termination;
  out.detail = r.detail;
  out.iterations = r.iterations;
  out.seconds = r.seconds;
  out.posedness = r.posedness;
  if (!r.usable()) return out;
  out.distance = r.distance_mm;
  for (Eigen::Index i = 0; i < r.distance_mm.size(); ++i)
    out.inlier.push_back(r.distance_mm[i] <= cs.max_correspondence_distance_mm);
  out.ids = src.ids;
  out.moved = r.T_target_source * src.xyz;
  out.fitness = r.fitness_mm2;
  out.inlier_rmse = r.inlier_rmse_mm;
  out.inliers = r.inliers;
  out.inlier_fraction = r.inlier_fraction;
  out.low_overlap = r.low_overlap;
  out.normals_estimated = r.normals_estimated;
  out.source_used = r.source_used;
  out.target_used = r.target_used;
  if (cs.method == CloudMethod::Ndt)
    out.extra["ndt"] = {{"resolution_mm", r.ndt_resolution_mm},
                        {"step_size_mm", r.ndt_step_size_mm},
                        {"outlier_ratio", cs.ndt_outlier_ratio}};
  return out;
}

nlohmann::json parameters_json(const CloudSettings& s, const std::string& method) {
  nlohmann::json p = {{"method", method},
                      {"max_iterations", s.max_iterations},
                      {"transformation_epsilon", s.transformation_epsilon},
                      {"rotation_epsilon", s.rotation_epsilon},
                      {"fitness_epsilon", s.fitness_epsilon},
                      {"reciprocal", s.reciprocal},
                      {"voxel_mm", s.voxel_mm},
                      {"reject", rejection_name(s.rejection)},
                      {"min_inlier_fraction", s.min_inlier_fraction}};
  // JSON has no infinity: no limit is null.
  p["max_correspondence_distance_mm"] = std::isfinite(s.max_correspondence_distance_mm)
                                            ? nlohmann::json(s.max_correspondence_distance_mm)
                                            : nlohmann::json(nullptr);
  if (s.method == CloudMethod::PointToPlane) p["normal_neighbours"] = s.normal_neighbours;
  if (s.method == CloudMethod::Gicp) p["gicp_neighbours"] = s.gicp_neighbours;
  return p;
}

int run(const RegisterOptions& o) {
  const std::vector<std::string> inputs = {o.source, o.target, o.initial};
  check_outputs({{o.json, "--json"},
                 {o.matrix, "--matrix"},
                 {o.output, "-o"},
                 {o.distances, "--distances"},
                 {o.map, "--map"}},
                inputs);
  const bool pairs = o.method == "pairs";
  const CloudMethod cm = pairs ? CloudMethod::Icp : parse_cloud_method(o.method);
  CloudSettings cs = o.cloud.read(cm);
  cs.posedness = o.posedness.policy;
  if (pairs && !o.initial.empty())
    throw InputError("--initial: pairs is a closed-form fit and takes no initial guess");
  if (pairs && cs.voxel_mm > 0) throw InputError("--voxel: pairs keeps every pair");
  if (pairs && std::isfinite(cs.max_correspondence_distance_mm))
    throw InputError(
        "--max-correspondence-distance: pairs has its pairs; reject far ones with "
        "--reject distance:<mm>");
  const FigureStyle style = o.style.style();
  const MapView view = parse_view(o.view);

  PointReadOptions ro_s = o.format.for_file("source"), ro_t = o.format.for_file("target");
  ro_s.drop_nonfinite = ro_t.drop_nonfinite = true;
  const PointSet src = read_points(o.source, ro_s);
  const PointSet tgt = read_points(o.target, ro_t);
  if (pairs && o.pairing.by() == PairBy::Order && (src.nonfinite_removed || tgt.nonfinite_removed))
    throw InputError("--pair-by order: points with NaN coordinates were left out of " +
                     (src.nonfinite_removed ? o.source : o.target) +
                     ", so the rows no longer line up; pair by id");
  const Eigen::Isometry3d initial =
      o.initial.empty() ? Eigen::Isometry3d::Identity() : read_transform(o.initial);
  for (const PointSet* p : {&src, &tgt})
    if (p->nonfinite_removed)
      std::cerr << p->source << ": " << p->nonfinite_removed
                << " points with a NaN or infinite coordinate left out, " << p->size() << " kept\n";

  Outcome r = pairs ? run_pairs(o, src, tgt, cs) : run_cloud(src, tgt, initial, cs);
  const std::string name = pairs ? "pairs (" + o.estimator + ")" : o.method;
  if (r.termination != Termination::Converged && r.termination != Termination::MaxIterations)
    throw NoResultError(
        "no transform: " + termination_name(r.termination) + ": " + r.detail +
        (r.termination == Termination::TooManyRejected ? "; --min-kept lowers the floor" : ""));
  judge(r.posedness, cs.posedness, "register");
  nlohmann::json j;
  j["T_target_source"] = transform_to_json(r.T);
  j["initial"] = transform_to_json(initial);
  j["parameters"] = parameters_json(cs, pairs ? "pairs" : o.method);
  if (pairs) j["parameters"]["pair_by"] = o.pairing.pair_by;
  j["source"] = {{"file", o.source},
                 {"points", src.size()},
                 {"nonfinite_removed", src.nonfinite_removed},
                 {"used", r.source_used},
                 {"has_normals", src.has_normals()}};
  j["target"] = {{"file", o.target},
                 {"points", tgt.size()},
                 {"nonfinite_removed", tgt.nonfinite_removed},
                 {"used", r.target_used},
                 {"has_normals", tgt.has_normals()}};
  j["termination"] = termination_name(r.termination);
  j["detail"] = r.detail;
  j["ill_conditioned"] = r.posedness.ill_conditioned;
  j["posedness"] = posedness_to_json(r.posedness);
  j["iterations"] = r.iterations;
  j["fitness_mm2"] = r.fitness;
  j["fitness_formula"] =
      "mean of d_i^2 over the source points i whose distance d_i to the nearest target point "
      "(pairs: to its partner) is at most max_correspondence_distance_mm (PCL's "
      "getFitnessScore)";
  j["inliers"] = r.inliers;
  j["inlier_fraction"] = r.inlier_fraction;
  j["inlier_rmse_mm"] = r.inlier_rmse;
  j["low_overlap"] = r.low_overlap;
  j["normals_estimated"] = r.normals_estimated;
  j["runtime_s"] = r.seconds;
  for (auto& [k, v] : r.extra.items()) j[k] = v;
  require_finite(j, "register's result");
  if (!r.moved.allFinite() || !r.distance.allFinite())
    throw NonFiniteResult("a moved point or a distance is not finite although every input was");

  const double mcd = cs.max_correspondence_distance_mm;
  const std::string within =
      std::isfinite(mcd) ? "within " + format_number(mcd) + " mm of" : "with a neighbour in";
  std::ostream& log = std::cerr;
  log << "coreg register: " << name << ", source " << src.size() << " points"
      << (r.source_used != src.size() && !pairs
              ? " (" + std::to_string(r.source_used) + " after the voxel grid)"
              : "")
      << ", target " << tgt.size() << " points"
      << (r.target_used != tgt.size() && !pairs
              ? " (" + std::to_string(r.target_used) + " after the voxel grid)"
              : "")
      << '\n';
  log << "termination: " << termination_name(r.termination) << " (" << r.detail << ")\n";
  if (pairs)
    log << "fitness " << format_number(r.fitness)
        << " mm^2 (mean squared residual of the inlier pairs)\n";
  else
    log << "fitness " << format_number(r.fitness)
        << " mm^2 (mean squared distance of the source points " << within
        << " the target: PCL's getFitnessScore formula)\n";
  log << "inliers " << r.inliers << " of " << r.distance.size() << " ("
      << format_fixed(100 * r.inlier_fraction, 1) << " %), inlier RMSE "
      << format_number(r.inlier_rmse) << " mm, " << format_fixed(r.seconds, 3) << " s\n";
  log << "T_target_source: " << pose_line(r.T) << '\n';
  if (r.termination == Termination::MaxIterations) log << "warning: " << r.detail << "\n";
  if (r.low_overlap)
    log << "warning: only " << format_fixed(100 * r.inlier_fraction, 1)
        << " % of the source points lie " << within << " the target (--min-inlier-fraction "
        << format_number(cs.min_inlier_fraction) << "): the result may be a wrong local minimum\n";
  if (r.normals_estimated)
    log << "normals estimated from " << cs.normal_neighbours << " neighbours per point\n";


  // Outputs, each written whole or not at all.
  const std::string mtext = matrix_text(r.T);
  if (o.matrix.empty() && o.json != "-")
    std::cout << mtext;
  else if (o.matrix == "-")
    std::cout << mtext;
  else if (!o.matrix.empty())
    write_file_atomic(o.matrix, [&](std::ostream& f) { f << mtext; });
  if (!o.output.empty()) {
    PointSet moved;
    moved.ids = src.ids;
    moved.xyz = r.T * src.xyz;
    if (src.has_normals()) moved.normals = r.T.linear() * src.normals;
    const double unit = ro_s.unit_to_mm;
    write_points(o.output, moved, output_format(o, src), unit,
                 "coreg register: " + o.source + " moved onto " + o.target);
  }
  if (!o.distances.empty())
    write_file_atomic(o.distances, [&](std::ostream& f) {
      f << "# coreg register: per " << (pairs ? "pair" : "source point")
        << ", the moved source point (mm) and its distance (mm) to "
        << (pairs ? "its partner" : "the nearest target point") << '\n';
      f << "id,x,y,z,distance_mm,inlier\n";
      for (Eigen::Index i = 0; i < r.distance.size(); ++i) {
        const auto u = static_cast<std::size_t>(i);
        f << (r.ids.empty() ? std::to_string(i + 1) : r.ids[u]);
        for (int k = 0; k < 3; ++k) f << ',' << format_number(r.moved(k, i));
        f << ',' << format_number(r.distance[i]) << ',' << (r.inlier[u] ? 1 : 0) << '\n';
      }
    });
  if (!o.map.empty()) {
    CloudMapSettings ms;
    ms.view = view;
    ms.title = "Distance to the target after " + name;
    ms.value_label = pairs ? "distance to partner (mm)" : "distance to nearest target point (mm)";
    ms.range = o.style.colour_range();
    render_cloud_map(r.moved, r.distance, ms, style, o.map);
  }
  if (!o.json.empty()) write_json(o.json, j);
  return kOk;
}

// Flags the chosen method (or a missing output) would ignore.
void refuse_unused_flags(const CLI::App& cmd, const RegisterOptions& o) {
  const std::string m = o.method;
  if (m == "pairs")
    refuse_unused(cmd,
                  {"--max-iterations", "--transformation-epsilon", "--rotation-epsilon",
                   "--fitness-epsilon", "--reciprocal", "--min-inlier-fraction", "--threads"},
                  "with --method pairs (a closed-form fit of known pairs)");
  else
    refuse_unused(cmd,
                  {"--estimator", "--pair-by", "--allow-unpaired", "--max-scale-difference",
                   "--min-kept"},
                  "with --method " + m + ": it pairs nothing (--method pairs does)");
  if (m != "point-to-plane")
    refuse_unused(cmd, {"--normal-neighbours"}, "without --method point-to-plane");
  if (m != "gicp") refuse_unused(cmd, {"--gicp-neighbours"}, "without --method gicp");
  if (m != "ndt")
    refuse_unused(cmd, {"--ndt-resolution", "--ndt-step-size", "--ndt-outlier-ratio"},
                  "without --method ndt");
  if (o.cloud.reject.rfind("ransac", 0) != 0)
    refuse_unused(cmd, {"--ransac-iterations"}, "without --reject ransac:<mm>");
  if (m == "pairs" && (o.cloud.reject.empty() || o.cloud.reject == "none"))
    refuse_unused(cmd, {"--min-kept"}, "without --reject");
  if (o.output.empty()) refuse_unused(cmd, {"--output-format"}, "without -o");
  if (o.map.empty())
    refuse_unused(cmd, {"--view", "--colormap", "--range", "--size", "--dpi"}, "without --map");
}

}  // namespace

Runner add_register(CLI::App& app) {
  auto o = std::make_shared<RegisterOptions>();
  CLI::App* cmd = app.add_subcommand(
      "register",
      "Registers the point file SOURCE onto TARGET: the rigid T_target_source with target = T *\n"
      "source, by PCL's ICP family, GICP or NDT (no pairing needed), or from known pairs.\n"
      "Prints the 4x4 matrix (translation in mm) on stdout, the summary on stderr.\n"
      "Lengths are mm (give --unit m for files in metres); NaN points (organised clouds) are "
      "left out and counted.\n"
      "Exit 3 when no transform results (too few correspondences, degenerate points, failure).");
  cmd->add_option("SOURCE", o->source, "the point file to move (text, PCD, PLY)")
      ->check(CLI::ExistingFile)
      ->required();
  cmd->add_option("TARGET", o->target, "the point file to move it onto")
      ->check(CLI::ExistingFile)
      ->required();
  cmd->add_option("--method", o->method,
                  "icp (IterativeClosestPoint, point to point), icp-nl "
                  "(IterativeClosestPointNonLinear, Levenberg-Marquardt), point-to-plane "
                  "(IterativeClosestPointWithNormals; normals from the files or estimated), gicp "
                  "(GeneralizedIterativeClosestPoint), ndt (NormalDistributionsTransform), pairs "
                  "(known correspondences by id or order: --estimator)")
      ->check(CLI::IsMember({"icp", "icp-nl", "point-to-plane", "gicp", "ndt", "pairs"}))
      ->capture_default_str()
      ->group("Method");
  cmd->add_option("--initial", o->initial,
                  "initial guess of T_target_source: coreg transform JSON or a 4x4 text matrix "
                  "(translation in mm; default: identity)")
      ->check(CLI::ExistingFile)
      ->group("Method");
  cmd->add_option("--estimator", o->estimator,
                  "pairs: kabsch (coreg's one-pass closed form), svd "
                  "(TransformationEstimationSVD), dq (dual quaternion) or lm "
                  "(Levenberg-Marquardt)")
      ->check(CLI::IsMember({"kabsch", "svd", "dq", "lm"}))
      ->capture_default_str()
      ->group("Method");
  o->pairing.add_to(*cmd);
  o->cloud.add_to(*cmd, true, "PCL parameters");
  add_min_kept(*cmd, o->cloud.settings.rejection, "PCL parameters");
  o->posedness.add_to(*cmd);
  cmd->add_option("--json", o->json,
                  "write T_target_source (matrix, translation_mm, rotation_deg, kuka_xyzabc), "
                  "the parameters and the summary as JSON ('-': stdout)")
      ->group("Outputs");
  cmd->add_option("--matrix", o->matrix,
                  "write the 4x4 matrix (row-major text, translation in mm) to this file instead "
                  "of stdout ('-': stdout)")
      ->group("Outputs");
  cmd->add_option("-o,--output", o->output,
                  "write the registered source (every point moved by T, normals turned) in the "
                  "source's unit; format by --output-format, else the name's ending .pcd, .ply, "
                  ".csv, else the source's format (PCD and PLY: binary doubles)")
      ->group("Outputs");
  cmd->add_option("--output-format", o->output_format, "format of -o: pcd, ply or csv")
      ->check(CLI::IsMember({"pcd", "ply", "csv"}))
      ->group("Outputs");
  cmd->add_option("--distances", o->distances,
                  "write per source point (pairs: per pair) id, the moved position (mm), its "
                  "distance to the nearest target point (pairs: to its partner; mm) and inlier "
                  "1/0 as CSV")
      ->group("Outputs");
  cmd->add_option("--map", o->map,
                  "draw the moved source coloured by its distance to the target as PNG")
      ->group("Outputs");
  cmd->add_option("--view", o->view, "view of --map: xy, xz, yz or 3d (oblique)")
      ->check(CLI::IsMember({"xy", "xz", "yz", "3d"}))
      ->capture_default_str()
      ->group("Outputs");
  o->style.add_to(*cmd, StyleOptions::Flags::Colour);
  o->format.add_to(*cmd, {"source", "target"}, true);
  return [o, cmd]() {
    refuse_unused_flags(*cmd, *o);
    return run(*o);
  };
}

}  // namespace coreg::cli
