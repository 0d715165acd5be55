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
#include "coreg/io/error.hpp"
#include "coreg/io/output_file.hpp"
#include "coreg/io/text_table.hpp"
#include "coreg/io/transform_file.hpp"
#include "coreg/registration/pairs.hpp"
#include "coreg/registration/statistics.hpp"
#include "coreg/registration/validation.hpp"
#include "coreg/sim/simulate.hpp"
#include "coreg/viz/figures.hpp"
#include "figures.hpp"

namespace coreg::cli {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kPi = 3.14159265358979323846;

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

struct Spec {
  std::string label;  // as given, e.g. "svd+median:3"
  std::string name;   // "svd"
  std::string rejection;  // "median:3", or empty
};

struct Row {
  std::string method;
  int seed = 0;
  std::string termination, detail;
  int iterations = 0;
  double rot_err = kNaN, trans_err = kNaN;
  double res_mean = kNaN, res_rms = kNaN, res_max = kNaN, inlier_rms = kNaN;
  double held_mean = kNaN, held_rms = kNaN, held_max = kNaN, held_median = kNaN;
  int held_failed = 0;
  std::size_t inliers = 0, n = 0;
  bool low_overlap = false;
  bool ill_conditioned = false;  // usable, but not determined by its data (posedness.hpp)
  std::string posedness;         // the message when ill-conditioned
  double seconds = 0;
  std::vector<double> residuals;  // held-out (pairs) or distances of inliers (clouds)
};

std::vector<Spec> parse_specs(const std::string& list, bool paired) {
  std::vector<Spec> out;
  for (const std::string& item : split_list(list)) {
    Spec s;
    s.label = item;
    const auto plus = item.find('+');
    s.name = item.substr(0, plus);
    if (plus != std::string::npos) {
      s.rejection = item.substr(plus + 1);
      parse_rejection(s.rejection);  // a bad rule fails before any work
    }
    if (paired) {
      if (s.name != "kabsch" && s.name != "svd" && s.name != "dq" && s.name != "lm" &&
          s.name != "icp")
        throw InputError(
            "--methods: '" + item +
            "': a paired problem takes kabsch, svd, dq, lm or icp, each with an optional "
            "+rejection (e.g. svd+median:3)");
    } else {
      const CloudMethod m = parse_cloud_method(s.name);
      if (!s.rejection.empty() && !cloud_method_rejects(m))
        throw InputError("--methods: '" + item + "': " + s.name +
                         " has no correspondence step to reject from");
    }
    for (const Spec& seen : out)
      if (seen.label == s.label) throw InputError("--methods: '" + item + "' is listed twice");
    out.push_back(s);
  }
  if (out.empty()) throw InputError("--methods: no method given");
  return out;
}

struct Stats {
  double mean = kNaN, rms = kNaN, max = kNaN, median = kNaN;
};
Stats stats_of(std::vector<double> v) {
  Stats s;
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  if (v.empty()) return s;
  double sum = 0, sq = 0;
  for (double x : v) sum += x, sq += x * x;
  const auto n = static_cast<double>(v.size());
  s.mean = sum / n;
  s.rms = std::sqrt(sq / n);
  s.max = *std::max_element(v.begin(), v.end());
  s.median = median(std::move(v));
  return s;
}

std::vector<double> as_vector(const Eigen::VectorXd& v) {
  return std::vector<double>(v.data(), v.data() + v.size());
}

std::pair<double, double> outlier_range(const std::string& spec, const Eigen::Matrix3Xd& target) {
  const double diag = (target.rowwise().maxCoeff() - target.rowwise().minCoeff()).norm();
  if (spec.empty()) return {0.02 * diag, 0.10 * diag};
  const auto colon = spec.find(':');
  const TextFormat f;
  if (colon == std::string::npos)
    throw InputError("--outlier-distance '" + spec + "': expected LO:HI in mm, e.g. 10:50");
  const double lo = parse_number(spec.substr(0, colon), f, "--outlier-distance", 0, "LO");
  const double hi = parse_number(spec.substr(colon + 1), f, "--outlier-distance", 0, "HI");
  if (!(lo > 0 && hi >= lo)) throw InputError("--outlier-distance: need 0 < LO <= HI (mm)");
  return {lo, hi};
}

std::pair<double, double> initial_error(const std::string& spec) {
  if (spec.empty()) return {0, 0};
  const auto comma = spec.find(',');
  if (comma == std::string::npos)
    throw InputError("--initial-error '" + spec + "': expected DEG,MM, e.g. 5,20");
  const TextFormat f;
  const double d = parse_number(spec.substr(0, comma), f, "--initial-error", 0, "DEG");
  const double m = parse_number(spec.substr(comma + 1), f, "--initial-error", 0, "MM");
  if (!(d >= 0 && d <= 180))
    throw InputError("--initial-error: DEG must lie in 0 .. 180 (a turn by more is one by less)");
  if (!(m >= 0 && m <= 1e9)) throw InputError("--initial-error: MM must lie in 0 .. 1e9");
  return {d, m};
}

std::string fmt(double v, int decimals) {
  return std::isfinite(v) ? format_fixed(v, decimals) : "-";
}
std::string num(double v) {
  return std::isfinite(v) ? format_number(v) : "";
}
nlohmann::json jnum(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json();
}

int run(const CompareOptions& o) {
  std::vector<std::string> inputs = {o.source, o.target, o.truth, o.into, o.initial};
  check_outputs({{o.csv, "--csv"}, {o.json, "--json"}, {o.chart, "--chart"}}, inputs);
  if (!o.truth_key.empty() && o.truth.empty())
    throw InputError("--truth-key: give the file with --truth");
  if (o.seeds < 1) throw InputError("--seeds: must be at least 1");
  if (o.noise_mm < 0 || !std::isfinite(o.noise_mm)) throw InputError("--noise: must be >= 0 (mm)");
  if (!(o.outliers >= 0 && o.outliers < 1)) throw InputError("--outliers: must lie in [0, 1)");
  const auto [ie_deg, ie_mm] = initial_error(o.initial_error);
  const FigureStyle style = o.style.style();

  PointReadOptions ro_s = o.format.for_file("source"), ro_t = o.format.for_file("target");
  ro_s.drop_nonfinite = ro_t.drop_nonfinite = true;
  PointSet src = read_points(o.source, ro_s);
  PointSet tgt = read_points(o.target, ro_t);
  const bool paired =
      o.problem == "pairs" || (o.problem == "auto" && src.has_ids() && tgt.has_ids());
  if (paired && (ie_deg > 0 || ie_mm > 0))
    throw InputError(
        "--initial-error: a paired problem starts from no guess; it applies to "
        "point clouds (--problem clouds)");
  const std::vector<Spec> specs =
      parse_specs(o.methods.empty() ? (paired ? "svd,dq,lm,icp,svd+median:3,svd+trimmed:0.9"
                                              : "icp,icp-nl,point-to-plane,gicp,ndt,icp+median:3")
                                    : o.methods,
                  paired);
  if (!o.into.empty()) {
    const Eigen::Isometry3d F_inv = read_transform(o.into).inverse();
    src.xyz = F_inv * src.xyz;
    tgt.xyz = F_inv * tgt.xyz;
    if (src.has_normals()) src.normals = F_inv.linear() * src.normals;
    if (tgt.has_normals()) tgt.normals = F_inv.linear() * tgt.normals;
  }
  std::optional<Eigen::Isometry3d> truth;
  if (!o.truth.empty()) {
    if (o.truth_key.empty()) {
      truth = read_transform(o.truth);
    } else {
      const nlohmann::json j = read_json_file(o.truth);
      if (!j.is_object() || !j.contains(o.truth_key))
        throw InputError(o.truth + ": --truth-key " + o.truth_key + ": no such key");
      truth = transform_from_json(j.at(o.truth_key), o.truth + ": " + o.truth_key);
    }
  }
  const Eigen::Isometry3d start =
      o.initial.empty() ? Eigen::Isometry3d::Identity() : read_transform(o.initial);
  if (paired && o.pairing.by() == PairBy::Order && (src.nonfinite_removed || tgt.nonfinite_removed))
    throw InputError(
        "--pair-by order: points with NaN coordinates were left out, so the rows no "
        "longer line up; pair by id");
  Pairs pairs;
  if (paired)
    pairs = pair_points(src, tgt, o.pairing.by(), o.pairing.allow_unpaired, "SOURCE", "TARGET");
  const Eigen::Matrix3Xd& target0 = paired ? pairs.target : tgt.xyz;
  const auto [out_lo, out_hi] = outlier_range(o.outlier_distance, target0);
  if (paired) make_folds(pairs.size(), o.folds, 1);  // checks --folds before any work
  const bool perturbed = o.noise_mm > 0 || o.outliers > 0 || ie_deg > 0 || ie_mm > 0;
  if (o.seeds > 1 && !perturbed)
    std::cerr << "warning: --seeds without --noise, --outliers or --initial-error repeats the "
                 "same problem\n";

  std::vector<Row> rows;
  Progress progress("compare");
  const std::size_t total = specs.size() * static_cast<std::size_t>(o.seeds);
  for (int seed = 1; seed <= o.seeds; ++seed) {
    // The perturbed problem of this seed: the same for every method.
    Rng rng(static_cast<std::uint64_t>(seed), 100);
    Eigen::Matrix3Xd target = target0;
    if (o.noise_mm > 0)
      for (Eigen::Index i = 0; i < target.cols(); ++i)
        for (Eigen::Index k = 0; k < 3; ++k) target(k, i) += o.noise_mm * rng.normal();
    if (o.outliers > 0) {
      const auto n = static_cast<std::size_t>(target.cols());
      const auto m = static_cast<std::size_t>(std::llround(o.outliers * static_cast<double>(n)));
      std::vector<std::size_t> idx(n);
      std::iota(idx.begin(), idx.end(), 0);
      for (std::size_t i = 0; i < m; ++i) {  // partial Fisher-Yates with the portable draws
        const std::size_t j =
            i + static_cast<std::size_t>(rng.uniform() * static_cast<double>(n - i));
        std::swap(idx[i], idx[std::min(j, n - 1)]);
        target.col(static_cast<Eigen::Index>(idx[i])) += rng.unit() * rng.uniform(out_lo, out_hi);
      }
    }
    Eigen::Isometry3d guess = start;
    if (ie_deg > 0 || ie_mm > 0) {
      const Eigen::Isometry3d base = truth ? *truth : start;
      const Eigen::Vector3d c = base * src.xyz.rowwise().mean();
      Eigen::Isometry3d d = Eigen::Isometry3d::Identity();
      d.linear() = Eigen::AngleAxisd(ie_deg * kPi / 180, rng.unit()).toRotationMatrix();
      d.translation() = c - d.linear() * c + ie_mm * rng.unit();
      guess = d * base;
    }
    for (const Spec& sp : specs) {
      Row row;
      row.method = sp.label;
      row.seed = seed;
      Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
      bool usable = false;
      const auto t0 = std::chrono::steady_clock::now();
      if (paired) {
        EstimationSettings es;
        es.method = parse_method(sp.name);
        es.rejection.rule = parse_rejection(sp.rejection, o.cloud.rejector).rule;
        es.rejection.min_kept_fraction = o.cloud.settings.rejection.min_kept_fraction;
        es.posedness = o.posedness.policy;
        const RegistrationResult r = estimate_rigid(pairs.source, target, es);
        row.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        row.termination = termination_name(r.termination);
        row.detail = r.detail;
        row.iterations = std::max(r.iterations, r.rounds);
        row.n = pairs.size();
        usable = r.usable();
        if (usable) {
          T = r.T_target_source;
          row.ill_conditioned = r.posedness.ill_conditioned;
          row.posedness = r.posedness.message;
          const Stats all = stats_of(as_vector(r.residual_mm));
          row.res_mean = all.mean, row.res_rms = all.rms, row.res_max = all.max;
          row.inlier_rms = r.rms_inliers_mm;
          row.inliers = r.n_inliers();
          const CrossValidation cv =
              cross_validate(pairs.source, target, es, o.folds, static_cast<std::uint64_t>(seed));
          row.residuals = as_vector(cv.residual_mm);
          const Stats h = stats_of(row.residuals);
          row.held_mean = h.mean, row.held_rms = h.rms, row.held_max = h.max;
          row.held_median = h.median;
          row.held_failed = cv.failed;
        }
      } else {
        const CloudSettings cs = [&] {
          CloudSettings s = o.cloud.read(parse_cloud_method(sp.name));
          s.rejection.rule = parse_rejection(sp.rejection, o.cloud.rejector).rule;
          s.posedness = o.posedness.policy;
          return s;
        }();
        const CloudResult r = register_clouds(src.xyz, src.normals, target, tgt.normals, guess, cs);
        row.seconds = r.seconds;
        row.termination = termination_name(r.termination);
        row.detail = r.detail;
        row.iterations = r.iterations;
        row.n = src.size();
        usable = r.usable();
        if (usable) {
          T = r.T_target_source;
          row.ill_conditioned = r.posedness.ill_conditioned;
          row.posedness = r.posedness.message;
          const Stats all = stats_of(as_vector(r.distance_mm));
          row.res_mean = all.mean, row.res_rms = all.rms, row.res_max = all.max;
          row.inlier_rms = r.inlier_rmse_mm;
          row.inliers = r.inliers;
          row.low_overlap = r.low_overlap;
          for (Eigen::Index i = 0; i < r.distance_mm.size(); ++i)
            if (r.distance_mm[i] <= cs.max_correspondence_distance_mm)
              row.residuals.push_back(r.distance_mm[i]);
        }
      }
      if (usable && truth) {
        const TransformError e = transform_error(T, *truth);
        row.rot_err = e.rotation_deg;
        row.trans_err = e.translation_mm;
      }
      rows.push_back(std::move(row));
      progress(rows.size(), total);
    }
  }

  // Nothing is written when no method gave a transform its data determine.
  const bool any = std::any_of(rows.begin(), rows.end(), [&](const Row& r) {
    return (r.termination == "converged" || r.termination == "max_iterations") &&
           (!r.ill_conditioned || o.posedness.policy.allow_ill_conditioned);
  });
  if (!any) {
    const Row& r = rows.front();
    throw NoResultError("compare: no method gave a well-posed transform (" + r.method + ", seed " +
                        std::to_string(r.seed) + ": " +
                        (r.ill_conditioned ? r.posedness : r.termination + ": " + r.detail) + ")");
  }

  // The table: per method, medians over the seeds.
  std::ostringstream t;
  t << (paired ? "Paired problem: " + std::to_string(pairs.size()) + " pairs"
               : "Point clouds: " + std::to_string(src.size()) + " -> " +
                     std::to_string(tgt.size()) + " points")
    << ", " << o.seeds << (o.seeds == 1 ? " seed" : " seeds");
  if (o.noise_mm > 0) t << ", noise " << format_number(o.noise_mm) << " mm";
  if (o.outliers > 0)
    t << ", outliers " << format_number(100 * o.outliers) << " % (" << format_fixed(out_lo, 1)
      << " to " << format_fixed(out_hi, 1) << " mm)";
  if (ie_deg > 0 || ie_mm > 0)
    t << ", initial error " << format_number(ie_deg) << " deg, " << format_number(ie_mm) << " mm";
  t << (o.seeds > 1 ? "; medians over the seeds" : "") << '\n';
  const bool show_truth = truth.has_value();
  const int w = 9;
  t << std::left << std::setw(22) << "method" << std::right << std::setw(6) << "ok";
  if (show_truth) t << std::setw(w + 1) << "rot(deg)" << std::setw(w + 1) << "trans(mm)";
  t << std::setw(w + 1) << "rms(mm)" << std::setw(w + 1) << "in_rms";
  if (paired) t << std::setw(w + 1) << "ho_rms" << std::setw(w + 1) << "ho_med";
  t << std::setw(w) << "inliers" << std::setw(6) << "iter" << std::setw(w + 1) << "ms" << '\n';
  for (const Spec& sp : specs) {
    std::vector<double> rot, tr, rms, irms, hrms, hmed, inl, it, ms;
    int ok = 0;
    for (const Row& r : rows) {
      if (r.method != sp.label) continue;
      const bool good = (r.termination == "converged" || r.termination == "max_iterations") &&
                        (!r.ill_conditioned || o.posedness.policy.allow_ill_conditioned);
      ok += good;
      rot.push_back(r.rot_err), tr.push_back(r.trans_err), rms.push_back(r.res_rms);
      irms.push_back(r.inlier_rms), hrms.push_back(r.held_rms), hmed.push_back(r.held_median);
      inl.push_back(good ? static_cast<double>(r.inliers) : kNaN);
      it.push_back(static_cast<double>(r.iterations)), ms.push_back(1000 * r.seconds);
    }
    auto med = [](const std::vector<double>& v) { return stats_of(v).median; };
    t << std::left << std::setw(22) << sp.label << std::right << std::setw(6)
      << (std::to_string(ok) + "/" + std::to_string(o.seeds));
    if (show_truth)
      t << std::setw(w + 1) << fmt(med(rot), 5) << std::setw(w + 1) << fmt(med(tr), 4);
    t << std::setw(w + 1) << fmt(med(rms), 4) << std::setw(w + 1) << fmt(med(irms), 4);
    if (paired) t << std::setw(w + 1) << fmt(med(hrms), 4) << std::setw(w + 1) << fmt(med(hmed), 4);
    t << std::setw(w) << fmt(med(inl), 0) << std::setw(6) << fmt(med(it), 0) << std::setw(w + 1)
      << fmt(med(ms), 1) << '\n';
  }
  t << "rot, trans: error against the truth; rms: residual over every "
    << (paired ? "pair" : "source point (distance to the nearest target point)")
    << "; in_rms: over the inliers"
    << (paired ? "; ho_rms, ho_med: held-out residuals, " + std::to_string(o.folds) +
                     "-fold cross-validation"
               : "")
    << '\n';
  for (const Row& r : rows) {
    if (r.termination != "converged")
      t << "  " << r.method << ", seed " << r.seed << ": " << r.termination << ": " << r.detail
        << '\n';
    if (r.ill_conditioned)
      t << "  " << r.method << ", seed " << r.seed << ": " << r.posedness << '\n';
    if (r.low_overlap)
      t << "  " << r.method << ", seed " << r.seed << ": low overlap: " << r.inliers << " of "
        << r.n << " source points within the maximum correspondence distance\n";
  }
  (o.json == "-" ? std::cerr : std::cout) << t.str();

  if (!o.csv.empty())
    write_file_atomic(o.csv, [&](std::ostream& f) {
      f << "method,seed,termination,iterations,rotation_error_deg,translation_error_mm,"
           "residual_mean_mm,residual_rms_mm,residual_max_mm,inlier_rms_mm,heldout_mean_mm,"
           "heldout_rms_mm,heldout_max_mm,heldout_median_mm,heldout_failed_folds,inliers,n,"
           "low_overlap,ill_conditioned,seconds\n";
      for (const Row& r : rows)
        f << r.method << ',' << r.seed << ',' << r.termination << ',' << r.iterations << ','
          << num(r.rot_err) << ',' << num(r.trans_err) << ',' << num(r.res_mean) << ','
          << num(r.res_rms) << ',' << num(r.res_max) << ',' << num(r.inlier_rms) << ','
          << num(r.held_mean) << ',' << num(r.held_rms) << ',' << num(r.held_max) << ','
          << num(r.held_median) << ',' << r.held_failed << ',' << r.inliers << ',' << r.n << ','
          << (r.low_overlap ? 1 : 0) << ',' << (r.ill_conditioned ? 1 : 0) << ','
          << format_number(r.seconds) << '\n';
    });
  if (!o.json.empty()) {
    nlohmann::json j;
    j["problem"] = paired ? "pairs" : "clouds";
    j["source_file"] = o.source;
    j["target_file"] = o.target;
    j["truth"] = truth ? transform_to_json(*truth) : nlohmann::json();
    j["perturbation"] = {{"noise_mm", o.noise_mm},
                         {"outlier_fraction", o.outliers},
                         {"outlier_distance_mm", {out_lo, out_hi}},
                         {"initial_error_deg", ie_deg},
                         {"initial_error_mm", ie_mm},
                         {"seeds", o.seeds}};
    if (paired) j["folds"] = o.folds;
    j["rows"] = nlohmann::json::array();
    for (const Row& r : rows)
      j["rows"].push_back(
          {{"method", r.method},
           {"seed", r.seed},
           {"termination", r.termination},
           {"detail", r.detail},
           {"iterations", r.iterations},
           {"rotation_error_deg", jnum(r.rot_err)},
           {"translation_error_mm", jnum(r.trans_err)},
           {"residual_mm",
            {{"mean", jnum(r.res_mean)}, {"rms", jnum(r.res_rms)}, {"max", jnum(r.res_max)}}},
           {"inlier_rms_mm", jnum(r.inlier_rms)},
           {"held_out_mm",
            {{"mean", jnum(r.held_mean)},
             {"rms", jnum(r.held_rms)},
             {"max", jnum(r.held_max)},
             {"median", jnum(r.held_median)},
             {"failed_folds", r.held_failed}}},
           {"inliers", r.inliers},
           {"n", r.n},
           {"ill_conditioned", r.ill_conditioned},
           {"seconds", r.seconds}});
    write_json(o.json, j);
  }
  if (!o.chart.empty()) {
    std::vector<BoxPanel> panels(1);
    panels[0].ylabel = paired ? "held-out residual (mm)" : "distance of inliers (mm)";
    if (truth) {
      panels.push_back({"translation error (mm)", {}});
      panels.push_back({"rotation error (deg)", {}});
    }
    for (const Spec& sp : specs) {
      std::vector<double> res, tr, rot;
      for (const Row& r : rows)
        if (r.method == sp.label) {
          res.insert(res.end(), r.residuals.begin(), r.residuals.end());
          tr.push_back(r.trans_err), rot.push_back(r.rot_err);
        }
      panels[0].groups.push_back({sp.label, res});
      if (truth) {
        panels[1].groups.push_back({sp.label, tr});
        panels[2].groups.push_back({sp.label, rot});
      }
    }
    FigureStyle st = style;
    if (o.style.size == "8x6") st.width_in = std::max(8.0, 1.2 * static_cast<double>(specs.size()));
    if (o.style.size == "8x6" && truth) st.height_in = 9;
    render_box_panels(panels,
                      "coreg compare: " + std::to_string(specs.size()) + " methods, " +
                          std::to_string(o.seeds) + (o.seeds == 1 ? " seed" : " seeds"),
                      st, o.chart);
  }
  return kOk;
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
  cmd->add_option("SOURCE", o->source, "the points to move (text, PCD, PLY)")
      ->check(CLI::ExistingFile)
      ->required();
  cmd->add_option("TARGET", o->target, "the points to move them onto")
      ->check(CLI::ExistingFile)
      ->required();
  cmd->add_option("--problem", o->problem,
                  "pairs (SOURCE and TARGET paired by id or order), clouds (no pairing), or auto "
                  "(pairs when both files have ids)")
      ->check(CLI::IsMember({"auto", "pairs", "clouds"}))
      ->capture_default_str()
      ->group("Problem");
  cmd->add_option("--methods", o->methods,
                  "comma-separated METHOD[+REJECTION] list. Pairs: svd, dq, lm, icp (default: "
                  "svd,dq,lm,icp,svd+median:3,svd+trimmed:0.9). Clouds: icp, icp-nl, "
                  "point-to-plane, gicp, ndt (default: all five and icp+median:3). REJECTION as "
                  "--reject of coreg register: distance:<mm>, median:<factor>, ransac:<mm>, "
                  "trimmed:<ratio>")
      ->group("Problem");
  cmd->add_option("--truth", o->truth,
                  "the true T_target_source (transform file), for the rotation error (angle of R "
                  "R_true^T, deg) and the translation error (|t - t_true|, at the source frame's "
                  "origin, mm)")
      ->check(CLI::ExistingFile)
      ->group("Problem");
  cmd->add_option("--truth-key", o->truth_key,
                  "the key of the truth in a JSON file holding several transforms, e.g. "
                  "C_ideal_B_T in coreg simulate's truth.json")
      ->group("Problem");
  cmd->add_option("--into", o->into,
                  "a transform F (e.g. S_T_B_T, the tool robot's base): both files are mapped by "
                  "inverse(F) first, so that the estimate is in F's frame (as coreg compensate "
                  "fits C in B_T)")
      ->check(CLI::ExistingFile)
      ->group("Problem");
  cmd->add_option("--initial", o->initial,
                  "clouds: the initial guess of T_target_source (default: identity)")
      ->check(CLI::ExistingFile)
      ->group("Problem");
  cmd->add_option("--folds", o->folds,
                  "pairs: k of the k-fold cross-validation (seeded split; held-out residuals)")
      ->capture_default_str()
      ->group("Problem");
  o->pairing.add_to(*cmd);
  cmd->add_option("--noise", o->noise_mm,
                  "add Gaussian noise of this standard deviation (mm, per axis) to the target "
                  "points, drawn anew for each seed")
      ->capture_default_str()
      ->group("Perturbation");
  cmd->add_option("--outliers", o->outliers,
                  "move this share of the target points (0 to 1) by a random direction and a "
                  "distance from --outlier-distance, drawn anew for each seed")
      ->capture_default_str()
      ->group("Perturbation");
  cmd->add_option("--outlier-distance", o->outlier_distance,
                  "LO:HI, how far outliers move (mm; default: 2 % to 10 % of the target's "
                  "bounding-box diagonal)")
      ->group("Perturbation");
  cmd->add_option("--initial-error", o->initial_error,
                  "DEG,MM: clouds start from the truth (or --initial) turned by DEG about a random "
                  "axis through the moved source's centroid and shifted by MM in a random "
                  "direction")
      ->group("Perturbation");
  cmd->add_option("--seeds", o->seeds,
                  "run seeds 1..N of the perturbation (at most 1000: every row is kept for the "
                  "table and the chart)")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str()
      ->group("Perturbation");
  o->cloud.add_to(*cmd, false, "PCL parameters (clouds)");
  add_min_kept(*cmd, o->cloud.settings.rejection, "PCL parameters (clouds)");
  o->posedness.add_to(*cmd);
  cmd->add_option("--csv", o->csv, "write one row per method x seed as CSV")->group("Outputs");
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
    if (o->chart.empty())
      refuse_unused(*cmd, {"--size", "--dpi"}, "without --chart");
    return run(*o);
  };
}

}  // namespace coreg::cli
