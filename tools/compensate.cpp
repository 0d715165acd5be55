// coreg compensate: C from the pairs, T_C (docs/frames.md), Eq. 5, and the Table 2 residuals.
#include <algorithm>
#include <future>
#include <iomanip>
#include <iostream>
#include <memory>
#include <optional>
#include <thread>

#include "commands.hpp"
#include "common.hpp"
#include "coreg/io/error.hpp"
#include "coreg/io/json_fields.hpp"
#include "coreg/io/memory.hpp"
#include "coreg/io/output_file.hpp"
#include "coreg/io/text_table.hpp"
#include "coreg/registration/result_json.hpp"
#include "coreg/registration/uncertainty.hpp"
#include "coreg/registration/validation.hpp"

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
  bool no_json_points = false;
  int bootstrap = 200;
  std::uint64_t seed = 1;
  int folds = 5;
  std::uint64_t fold_seed = 1;
};

// T_C's uncertainty: the parameters (w, v) of a small motion E with T_C' = E T_C, frame B_W.
nlohmann::json uncertainty_json(const RigidUncertainty& u) {
  const double deg = 180.0 / 3.14159265358979323846;
  auto six = [&](const Eigen::Matrix<double, 6, 1>& x) {
    return nlohmann::json{x[0] * deg, x[1] * deg, x[2] * deg, x[3], x[4], x[5]};
  };
  nlohmann::json cov = nlohmann::json::array();
  for (int r = 0; r < 6; ++r) {
    nlohmann::json row = nlohmann::json::array();
    for (int c = 0; c < 6; ++c) row.push_back(u.covariance(r, c));
    cov.push_back(row);
  }
  nlohmann::json j = {
      {"what",
       "T_C' = E * T_C (frame B_W), E x = exp(w) x + v; parameters (w_x, w_y, w_z, v_x, v_y, v_z)"},
      {"pairs", u.n},
      {"sigma_mm", u.sigma_mm},
      {"covariance_rad_mm", cov},
      {"std_deg_mm", six(u.std_dev)}};
  if (u.bootstrap > 0)
    j["bootstrap"] = {{"resamples", u.bootstrap},
                      {"seed", u.seed},
                      {"level", u.level},
                      {"what", "percentile intervals of least-squares refits of resampled inliers"},
                      {"lower_deg_mm", six(u.lower)},
                      {"upper_deg_mm", six(u.upper)},
                      {"rotation_deg", u.rotation_deg},
                      {"translation_mm", u.translation_mm}};
  return j;
}

// The tool and workpiece files, read at the same time (the workpiece's on a second thread; a
// bad tool file is reported first), their points living only until they are paired. Each is
// read on half the cores (a large file in parts, one a thread).
Pairs read_pairs(const CompensateOptions& o, PairingReport& unpaired) {
  const std::size_t half = std::max(1u, std::thread::hardware_concurrency() / 2);
  auto work_read = std::async(std::launch::async, [&] {
    PointReadOptions ro = o.format.for_file("workpiece");
    ro.threads = half;
    return read_points(o.workpiece, ro);
  });
  PointSet tool;
  try {
    PointReadOptions ro = o.format.for_file("tool");
    ro.threads = half;
    tool = read_points(o.tool, ro);
  } catch (...) {
    work_read.wait();
    throw;
  }
  PointSet work = work_read.get();
  return pair_points(std::move(tool), std::move(work), o.pairing.by(), o.pairing.allow_unpaired,
                     "--tool", "--workpiece", &unpaired);
}

// Held-out: every pair predicted by a C fitted (with the same method and rejection) on the
// folds without it; more folds than pairs is leave-one-out (a fold a pair).
struct HeldOut {
  int folds = 0, failed = 0;
  std::optional<DeviationStats> stats;
};
HeldOut held_out(const CompensateOptions& o, const Pairs& pairs, const EstimationSettings& es) {
  HeldOut h;
  h.folds = static_cast<int>(std::min<std::size_t>(static_cast<std::size_t>(o.folds), pairs.size()));
  if (h.folds < 2) return h;
  const CrossValidation cv = cross_validate(pairs.source, pairs.target, es, h.folds, o.fold_seed);
  h.failed = cv.failed;
  std::vector<Eigen::Index> ok;
  for (Eigen::Index i = 0; i < cv.source_residual.cols(); ++i)
    if (cv.source_residual.col(i).allFinite()) ok.push_back(i);
  if (!ok.empty()) h.stats = deviation_stats(cv.source_residual(Eigen::all, ok));
  if (cv.failed > 0)
    std::cerr << "warning: " << cv.failed << " of " << h.folds << " folds gave no usable fit ("
              << cv.detail << "); their pairs are left out\n";
  return h;
}

// Everything the JSON holds but the per-pair array: assembled (and checked finite) before
// anything is printed or written.
nlohmann::json summary_json(const CompensateOptions& o, const CompensationResult& r,
                            const Pairs& pairs, const EstimationSettings& es,
                            const RigidUncertainty& u, const HeldOut& h,
                            const PairingReport& unpaired) {
  nlohmann::json j = compensation_to_json(r, pairs, es);
  j["T_C_uncertainty"] = uncertainty_json(u);
  j["after_points"] = "fitting";
  if (h.stats)
    j["held_out"] = {{"points", "held-out"},
                     {"what", "e' of each pair with C fitted without its fold, every pair"},
                     {"folds", h.folds},
                     {"seed", o.fold_seed},
                     {"failed_folds", h.failed},
                     {"stats", stats_to_json(*h.stats)}};
  j["tool_file"] = o.tool;
  j["workpiece_file"] = o.workpiece;
  j["unpaired"] = {{"only_in_tool", unpaired.only_in_source},
                   {"only_in_workpiece", unpaired.only_in_target}};
  return j;
}

void print_result(std::ostream& out, const CompensationResult& r, const Pairs& pairs,
                  const EstimationSettings& es, const RigidUncertainty& u) {
  out << stats_table("Before compensation: e = p_T - p_W, frame B_T", r.before, false) << '\n';
  out << stats_table("After compensation: e' = p_T - inverse(C) p_W, inliers", r.after, true)
      << '\n';
  out << "method " << method_name(es.method) << ", reject " << rejection_name(es.rejection) << ": "
      << termination_name(r.fit.termination) << " (" << r.fit.detail << ")\n";
  out << "pairs " << pairs.size() << ", inliers " << r.fit.n_inliers() << ", rejected "
      << r.fit.rejected.size() << '\n';
  for (const auto& rp : r.fit.rejected)
    out << "  rejected " << pairs.ids[rp.index] << ": " << rp.reason << '\n';
  out << "T_C (frame B_W):            " << pose_line(r.T_C) << '\n';
  out << "B_T_T_B_W (given):          " << pose_line(r.B_T_T_B_W) << '\n';
  out << "B_T_T'_B_W (Eq. 5):         " << pose_line(r.B_T_T_B_W_corrected) << '\n';
  out << std::fixed << std::setprecision(1) << "reduction of the mean eps:  " << 100.0 * r.reduction
      << " %\n";
  const double deg = 180.0 / 3.14159265358979323846;
  out << std::setprecision(4) << "T_C standard uncertainty:   rx " << u.std_dev[0] * deg << " ry "
      << u.std_dev[1] * deg << " rz " << u.std_dev[2] * deg << " deg, x " << u.std_dev[3] << " y "
      << u.std_dev[4] << " z " << u.std_dev[5] << " mm (from the fit, " << u.n << " inliers)\n";
  if (u.bootstrap > 0)
    out << "T_C bootstrap 95 %:         rotation within " << u.rotation_deg
        << " deg, translation within " << u.translation_mm << " mm (" << u.bootstrap
        << " resamples, seed " << u.seed << ")\n";
}

void write_per_point(const std::string& path, const CompensationResult& r, const Pairs& pairs) {
  write_file_atomic(path, [&](std::ostream& f) {
    f << "id,e_x,e_y,e_z,eps,e_x_after,e_y_after,e_z_after,eps_after,inlier\n";
    for (std::size_t i = 0; i < pairs.size(); ++i) {
      const Eigen::Vector3d a = r.e_before.col(static_cast<Eigen::Index>(i));
      const Eigen::Vector3d b = r.e_after.col(static_cast<Eigen::Index>(i));
      f << pairs.ids[i] << ',' << format_number(a.x()) << ',' << format_number(a.y()) << ','
        << format_number(a.z()) << ',' << format_number(a.norm()) << ',' << format_number(b.x())
        << ',' << format_number(b.y()) << ',' << format_number(b.z()) << ','
        << format_number(b.norm()) << ',' << (r.fit.inlier[i] ? 1 : 0) << '\n';
    }
  });
}

int run(const CompensateOptions& o) {
  release_large_blocks_when_freed();  // the readers' freed buffers leave before the pairing
  std::vector<std::string> inputs = {o.tool, o.workpiece};
  for (const auto& f : o.bases.files()) inputs.push_back(f);
  check_outputs({{o.json, "--json"}, {o.per_point, "--per-point"}}, inputs);
  EstimationSettings es = o.method.read();
  es.posedness = o.posedness.policy;
  const Frames frames = resolve_frames(o.bases.read(), true);
  PairingReport unpaired;
  Pairs pairs = read_pairs(o, unpaired);
  o.pairing.check_scale(pairs, "tool", "workpiece");
  if (frames.B_T_T_S.matrix() != Eigen::Matrix4d::Identity()) {  // --frame B_T: no copy
    pairs.source = frames.B_T_T_S * pairs.source;
    pairs.target = frames.B_T_T_S * pairs.target;
  }
  for (const auto& id : unpaired.only_in_source)
    std::cerr << "skipped: " << id << " only in --tool\n";
  for (const auto& id : unpaired.only_in_target)
    std::cerr << "skipped: " << id << " only in --workpiece\n";

  // The deviations of every pair are kept only for the outputs that list them.
  const bool per_pair = !o.per_point.empty() || (!o.json.empty() && !o.no_json_points);
  const CompensationResult r = compensate(pairs, *frames.B_T_T_B_W, es, per_pair);
  require_usable(r.fit, "no compensation");
  judge(r.fit.posedness, es.posedness, "compensate");
  const RigidUncertainty u =
      rigid_uncertainty(pairs.source, pairs.target, &r.fit.inlier, r.fit.T_target_source,
                        r.B_T_T_B_W, o.bootstrap, o.seed, 0.95);
  const HeldOut h = held_out(o, pairs, es);
  nlohmann::json j = summary_json(o, r, pairs, es, u, h, unpaired);
  require_finite(j, "compensate's result");
  if (per_pair && (!r.e_before.allFinite() || !r.e_after.allFinite()))
    throw NonFiniteResult("a per-pair deviation is not finite although every input was");

  std::ostream& out = o.json == "-" ? std::cerr : std::cout;
  print_result(out, r, pairs, es, u);
  if (h.stats)
    out << '\n'
        << stats_table("Held-out: e' of each pair with C fitted without its fold (" +
                           std::to_string(h.folds) + " folds, seed " +
                           std::to_string(o.fold_seed) + "), every pair",
                       *h.stats, true);
  if (r.fit.termination == Termination::MaxIterations)
    std::cerr << "warning: " << r.fit.detail << "\n";
  if (r.fit.geometry.nearly_collinear)
    std::cerr << "warning: the points are nearly collinear; the rotation about their line is "
                 "poorly determined\n";
  if (!o.per_point.empty()) write_per_point(o.per_point, r, pairs);
  if (!o.json.empty()) {
    if (!o.no_json_points) j["points"] = points_to_json(pairs, r.e_before, &r.e_after, &r.fit.inlier);
    write_json(o.json, j);
  }
  return kOk;
}

}  // namespace

Runner add_compensate(CLI::App& app) {
  auto o = std::make_shared<CompensateOptions>();
  CLI::App* cmd = app.add_subcommand(
      "compensate",
      "Estimates the compensation transform T_C from paired tool and workpiece measurements.\n"
      "C is fitted in B_T with p_W = C * p_T; T_C = inverse(B_T_T_B_W) * C * B_T_T_B_W (frame "
      "B_W);\n"
      "Eq. 5 gives the corrected base transform B_T_T'_B_W = B_T_T_B_W * T_C; the residuals after\n"
      "are e' = p_T - inverse(C) * p_W (Table 2).");
  cmd->add_option("--tool", o->tool, "measured tool robot reflector positions (text, PCD, PLY)")
      ->check(CLI::ExistingFile)
      ->required()
      ->group("Inputs");
  cmd->add_option("--workpiece", o->workpiece, "measured workpiece robot reflector positions")
      ->check(CLI::ExistingFile)
      ->required()
      ->group("Inputs");
  cmd->add_option(
         "--json", o->json,
         "write the result (T_C, B_T_T_B_W_corrected, before, after, rejected, ...) as JSON "
         "to this file ('-': stdout, the tables go to stderr)")
      ->group("Outputs");
  cmd->add_flag("--no-json-points", o->no_json_points,
                "leave the per-pair array (\"points\") out of --json: about 360 bytes a pair, "
                "360 MB for a million; map and report need it (or read --per-point)")
      ->group("Outputs");
  cmd->add_option("--per-point", o->per_point,
                  "write per pair: id, e before, e after (mm) and inlier (1/0) to this CSV file")
      ->group("Outputs");
  cmd->add_option("--bootstrap", o->bootstrap,
                  "resamples of the inlier pairs for T_C's 95 % bootstrap intervals (0: none; "
                  "the covariance from the fit is always given)")
      ->check(CLI::Range(0, 1000000))
      ->capture_default_str()
      ->group("Outputs");
  cmd->add_option("--seed", o->seed, "seed of the bootstrap resampling")
      ->capture_default_str()
      ->group("Outputs");
  cmd->add_option("--folds", o->folds,
                  "k-fold cross-validation (0: none; at least 2; more than the pairs: one a "
                  "pair): the Table 2 statistics of every pair predicted by a C fitted without "
                  "its fold, beside those on the fitting points")
      ->check(CLI::Range(0, 100000) &
              CLI::Validator(
                  [](std::string& v) {
                    return v == "1" ? "1 fold holds out nothing: give 0 or at least 2" : "";
                  },
                  "0 or >= 2"))
      ->capture_default_str()
      ->group("Outputs");
  cmd->add_option("--fold-seed", o->fold_seed, "seed of the fold shuffle")
      ->capture_default_str()
      ->group("Outputs");
  o->pairing.add_to(*cmd);
  o->bases.add_to(*cmd);
  o->method.add_to(*cmd, "svd");
  o->posedness.add_to(*cmd);
  o->format.add_to(*cmd, {"tool", "workpiece"});
  return [o, cmd]() {
    refuse_unused_estimation(*cmd, o->method.read());
    if (o->bootstrap == 0) refuse_unused(*cmd, {"--seed"}, "with --bootstrap 0");
    if (o->folds == 0) refuse_unused(*cmd, {"--fold-seed"}, "with --folds 0");
    if (o->json.empty()) refuse_unused(*cmd, {"--no-json-points"}, "without --json");
    return run(*o);
  };
}

}  // namespace coreg::cli
