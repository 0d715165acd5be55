#include "coreg/jobs/compare.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <limits>
#include <numeric>
#include <sstream>

#include "coreg/core/error.hpp"
#include "coreg/core/progress.hpp"
#include "coreg/core/warnings.hpp"
#include "coreg/io/text_table.hpp"
#include "coreg/io/transform_file.hpp"
#include "coreg/jobs/messages.hpp"
#include "coreg/registration/statistics.hpp"
#include "coreg/registration/validation.hpp"
#include "coreg/sim/simulate.hpp"

namespace coreg {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kPi = 3.14159265358979323846;

struct Spec {
  std::string label;      // as given, e.g. "svd+median:3"
  std::string name;       // "svd"
  std::string rejection;  // "median:3", or empty
  std::string robust;     // "gnc", "tukey:2", or empty
};

// "+RULE" is a robust kernel when its kind is one (huber, cauchy, geman-mcclure, tukey, gnc).
bool names_kernel(const std::string& rule) {
  const std::string kind = rule.substr(0, rule.find(':'));
  for (const char* k : {"huber", "cauchy", "geman-mcclure", "tukey", "gnc"})
    if (kind == k) return true;
  return false;
}

// A kernel where the method takes one: kabsch for pairs, icp for clouds (not gnc).
void check_kernel(const Spec& s, bool paired, const std::string& item) {
  const RobustSettings r = parse_robust(s.robust);
  if (paired && s.name != "kabsch")
    throw InputError("{methods}: '" + item + "': a robust kernel reweighs kabsch (kabsch+" +
                     s.robust + ")");
  if (!paired && (s.name != "icp" || r.kernel == RobustKernel::Gnc))
    throw InputError("{methods}: '" + item +
                     "': among the cloud methods only icp takes a kernel, and not gnc");
}

std::vector<Spec> parse_specs(const std::vector<std::string>& items, bool paired) {
  std::vector<Spec> out;
  for (const std::string& item : items) {
    Spec s;
    s.label = item;
    const auto plus = item.find('+');
    s.name = item.substr(0, plus);
    if (plus != std::string::npos && names_kernel(item.substr(plus + 1))) {
      s.robust = item.substr(plus + 1);
      check_kernel(s, paired, item);  // a bad kernel fails before any work
    } else if (plus != std::string::npos) {
      s.rejection = item.substr(plus + 1);
      parse_rejection(s.rejection);  // a bad rule fails before any work
    }
    if (paired) {
      if (s.name != "kabsch" && s.name != "svd" && s.name != "dq" && s.name != "lm" &&
          s.name != "icp")
        throw InputError("{methods}: '" + item +
                         "': a paired problem takes kabsch, svd, dq, lm or icp, each with an "
                         "optional +rejection (e.g. svd+median:3)");
    } else if (s.name != "global") {
      const CloudMethod m = parse_cloud_method(s.name);
      if (!s.rejection.empty() && !cloud_method_rejects(m))
        throw InputError("{methods}: '" + item + "': " + s.name +
                         " has no correspondence step to reject from");
    }
    for (const Spec& seen : out)
      if (seen.label == s.label) throw InputError("{methods}: '" + item + "' is listed twice");
    out.push_back(s);
  }
  if (out.empty()) throw InputError("{methods}: no method given");
  return out;
}

std::vector<std::string> default_methods(bool paired) {
  if (paired) return {"svd", "dq", "lm", "icp", "svd+median:3", "svd+trimmed:0.9"};
  return {"icp", "icp-nl", "point-to-plane", "gicp", "ndt", "icp+median:3"};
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

std::string fmt(double v, int decimals) {
  return std::isfinite(v) ? format_fixed(v, decimals) : "-";
}
std::string num(double v) {
  return std::isfinite(v) ? format_number(v) : "";
}
nlohmann::json jnum(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json();
}

void check_job(const CompareJob& job) {
  if (job.seeds < 1 || job.seeds > 1000) throw InputError("{seeds}: must lie in 1 .. 1000");
  if (!(job.noise_mm >= 0) || !std::isfinite(job.noise_mm))
    throw InputError("{noise}: must be >= 0 (mm)");
  if (!(job.outliers >= 0 && job.outliers < 1)) throw InputError("{outliers}: must lie in [0, 1)");
  if (!(job.initial_error_deg >= 0 && job.initial_error_deg <= 180))
    throw InputError("{initial_error}: DEG must lie in 0 .. 180 (a turn by more is one by less)");
  if (!(job.initial_error_mm >= 0 && job.initial_error_mm <= 1e9))
    throw InputError("{initial_error}: MM must lie in 0 .. 1e9");
  if (job.paired && (job.initial_error_deg > 0 || job.initial_error_mm > 0))
    throw InputError(
        "{initial_error}: a paired problem starts from no guess; it applies to point clouds");
  if (job.paired && job.pair_by == PairBy::Order &&
      (job.source.nonfinite_removed || job.target.nonfinite_removed))
    throw InputError(
        "{pair_by} order: points with NaN coordinates were left out, so the rows no longer line "
        "up; pair by id");
}

// The perturbed target of one seed (the same for every method) and the cloud methods' start.
struct Perturbed {
  Eigen::Matrix3Xd target;
  Eigen::Isometry3d guess;
};
Perturbed perturb(const CompareJob& job, const Eigen::Matrix3Xd& target0,
                  std::pair<double, double> outlier_mm, int seed) {
  Rng rng(static_cast<std::uint64_t>(seed), 100);
  Perturbed p{target0, job.start};
  if (job.noise_mm > 0)
    for (Eigen::Index i = 0; i < p.target.cols(); ++i)
      for (Eigen::Index k = 0; k < 3; ++k) p.target(k, i) += job.noise_mm * rng.normal();
  if (job.outliers > 0) {
    const auto n = static_cast<std::size_t>(p.target.cols());
    const auto m = static_cast<std::size_t>(std::llround(job.outliers * static_cast<double>(n)));
    std::vector<std::size_t> idx(n);
    std::iota(idx.begin(), idx.end(), 0);
    for (std::size_t i = 0; i < m; ++i) {  // partial Fisher-Yates with the portable draws
      const std::size_t j =
          i + static_cast<std::size_t>(rng.uniform() * static_cast<double>(n - i));
      std::swap(idx[i], idx[std::min(j, n - 1)]);
      p.target.col(static_cast<Eigen::Index>(idx[i])) +=
          rng.unit() * rng.uniform(outlier_mm.first, outlier_mm.second);
    }
  }
  if (job.initial_error_deg > 0 || job.initial_error_mm > 0) {
    const Eigen::Isometry3d base = job.truth ? *job.truth : job.start;
    const Eigen::Vector3d c = base * job.source.xyz.rowwise().mean();
    Eigen::Isometry3d d = Eigen::Isometry3d::Identity();
    d.linear() =
        Eigen::AngleAxisd(job.initial_error_deg * kPi / 180, rng.unit()).toRotationMatrix();
    d.translation() = c - d.linear() * c + job.initial_error_mm * rng.unit();
    p.guess = d * base;
  }
  return p;
}

void fill_stats(CompareRow& row, const Eigen::VectorXd& residual) {
  const Stats all = stats_of(as_vector(residual));
  row.res_mean = all.mean, row.res_rms = all.rms, row.res_max = all.max;
}

// What a cloud row reports of a cloud result.
void fill_cloud_row(const CloudResult& r, double distance_mm, CompareRow& row) {
  row.seconds = r.seconds;
  row.termination = termination_name(r.termination);
  row.detail = r.detail;
  row.iterations = r.iterations;
  row.n = static_cast<std::size_t>(r.distance_mm.size());
  if (!r.usable()) return;
  row.ill_conditioned = r.posedness.ill_conditioned;
  row.posedness = r.posedness.message;
  fill_stats(row, r.distance_mm);
  row.inlier_rms = r.inlier_rmse_mm;
  row.inliers = r.inliers;
  row.low_overlap = r.low_overlap;
  for (Eigen::Index i = 0; i < r.distance_mm.size(); ++i)
    if (r.distance_mm[i] <= distance_mm) row.residuals.push_back(r.distance_mm[i]);
}

// One paired method on one seed's pairs, with its held-out residuals on the seed's folds.
bool paired_row(const CompareJob& job, const Spec& sp, const Pairs& pairs,
                const Eigen::Matrix3Xd& target, CompareRow& row, Eigen::Isometry3d& T) {
  EstimationSettings es;
  es.method = parse_method(sp.name);
  es.rejection.rule = parse_rejection(sp.rejection, job.rejector).rule;
  es.robust = parse_robust(sp.robust);
  es.rejection.min_kept_fraction = job.cloud.rejection.min_kept_fraction;
  es.posedness = job.cloud.posedness;
  const auto t0 = std::chrono::steady_clock::now();
  const RegistrationResult r = estimate_rigid(pairs.source, target, es);
  row.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  row.termination = termination_name(r.termination);
  row.detail = r.detail;
  row.iterations = std::max(r.iterations, r.rounds);
  row.n = pairs.size();
  if (!r.usable()) return false;
  T = r.T_target_source;
  row.ill_conditioned = r.posedness.ill_conditioned;
  row.posedness = r.posedness.message;
  fill_stats(row, r.residual_mm);
  row.inlier_rms = r.rms_inliers_mm;
  row.inliers = r.n_inliers();
  const CrossValidation cv =
      cross_validate(pairs.source, target, es, job.folds, static_cast<std::uint64_t>(row.seed));
  row.residuals = as_vector(cv.residual_mm);
  const Stats h = stats_of(row.residuals);
  row.held_mean = h.mean, row.held_rms = h.rms, row.held_max = h.max;
  row.held_median = h.median;
  row.held_failed = cv.failed;
  return true;
}

// One cloud method on one seed's target from its start.
bool cloud_row(const CompareJob& job, const Spec& sp, const Perturbed& p, CompareRow& row,
               Eigen::Isometry3d& T) {
  CloudSettings cs = job.cloud;
  cs.method = parse_cloud_method(sp.name);
  cs.rejection.rule = parse_rejection(sp.rejection, job.rejector).rule;
  cs.robust = parse_robust(sp.robust);
  const CloudResult r = register_clouds(job.source.xyz, job.source.normals, p.target,
                                        job.target.normals, p.guess, cs);
  row.n = job.source.size();
  fill_cloud_row(r, cs.max_correspondence_distance_mm, row);
  T = r.T_target_source;
  return r.usable();
}

// Global registration on one seed: it takes no guess, so the source is moved by the seed's
// start and the start composed back onto what it finds (T = T_moved * start).
bool global_row(const CompareJob& job, const Spec& sp, const Perturbed& p, CompareRow& row,
                Eigen::Isometry3d& T) {
  GlobalSettings g = job.global;
  g.refine = job.cloud;
  g.refine.method = parse_cloud_method(job.refine);
  g.refine.rejection.rule = parse_rejection(sp.rejection, job.rejector).rule;
  g.threads = job.cloud.threads;
  const GlobalResult r = register_global(p.guess * job.source.xyz, p.target, g);
  const double limit = std::isfinite(g.refine.max_correspondence_distance_mm)
                           ? g.refine.max_correspondence_distance_mm
                           : r.inlier_distance_mm;
  fill_cloud_row(r, limit, row);
  T = r.T_target_source * p.guess;
  return r.usable();
}

}  // namespace

void ResidualSample::add(const std::vector<double>& values) {
  for (const double v : values) {
    ++seen_;
    if (kept_.size() < kCapacity) {
      kept_.push_back(v);
      continue;
    }
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    // An index in [0, seen): the modulo's bias, below seen / 2^64, is nothing here.
    const auto j = static_cast<std::size_t>(z % seen_);
    if (j < kCapacity) kept_[j] = v;
  }
}

CompareRow::CompareRow()
    : rot_err(kNaN),
      trans_err(kNaN),
      res_mean(kNaN),
      res_rms(kNaN),
      res_max(kNaN),
      inlier_rms(kNaN),
      held_mean(kNaN),
      held_rms(kNaN),
      held_max(kNaN),
      held_median(kNaN) {}

// The problem's kind from `problem`, and both sets in the frame `into` names.
void pose_problem(CompareJob& job) {
  if (job.problem != "auto" && job.problem != "pairs" && job.problem != "clouds")
    throw InputError("{problem}: '" + job.problem + "' is not auto, pairs or clouds");
  job.paired = job.problem == "pairs" ||
               (job.problem == "auto" && job.source.has_ids() && job.target.has_ids());
  if (!job.into) return;
  const Eigen::Isometry3d F_inv = job.into->inverse();
  for (PointSet* p : {&job.source, &job.target}) {
    p->xyz = F_inv * p->xyz;
    if (p->has_normals()) p->normals = F_inv.linear() * p->normals;
  }
}

ComparisonReport run_compare(CompareJob job) {
  pose_problem(job);
  check_job(job);
  const std::vector<Spec> specs =
      parse_specs(job.methods.empty() ? default_methods(job.paired) : job.methods, job.paired);
  Pairs pairs;
  if (job.paired)
    pairs =
        pair_points(job.source, job.target, job.pair_by, job.allow_unpaired, "SOURCE", "TARGET");
  const Eigen::Matrix3Xd& target0 = job.paired ? pairs.target : job.target.xyz;
  const double diag = (target0.rowwise().maxCoeff() - target0.rowwise().minCoeff()).norm();
  ComparisonReport rep;
  rep.outlier_mm = job.outlier_mm.value_or(std::make_pair(0.02 * diag, 0.10 * diag));
  if (!(rep.outlier_mm.first > 0 && rep.outlier_mm.second >= rep.outlier_mm.first))
    throw InputError("{outlier_distance}: need 0 < LO <= HI (mm)");
  if (job.paired) make_folds(pairs.size(), job.folds, 1);  // checks the folds before any work
  const bool perturbed =
      job.noise_mm > 0 || job.outliers > 0 || job.initial_error_deg > 0 || job.initial_error_mm > 0;
  if (job.seeds > 1 && !perturbed)
    warn("{seeds} without {noise}, {outliers} or {initial_error} repeats the same problem");
  const std::size_t total = specs.size() * static_cast<std::size_t>(job.seeds);
  ProgressStep progress("compare", total);
  rep.residuals.resize(specs.size());
  for (int seed = 1; seed <= job.seeds; ++seed) {
    const Perturbed p = perturb(job, target0, rep.outlier_mm, seed);
    for (std::size_t m = 0; m < specs.size(); ++m) {
      const Spec& sp = specs[m];
      CompareRow row;
      row.method = sp.label;
      row.seed = seed;
      Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
      const bool usable = job.paired           ? paired_row(job, sp, pairs, p.target, row, T)
                          : sp.name == "global" ? global_row(job, sp, p, row, T)
                                                : cloud_row(job, sp, p, row, T);
      if (usable && job.truth) {
        const TransformError e = transform_error(T, *job.truth);
        row.rot_err = e.rotation_deg;
        row.trans_err = e.translation_mm;
      }
      rep.residuals[m].add(row.residuals);
      std::vector<double>().swap(row.residuals);
      rep.rows.push_back(std::move(row));
      progress(rep.rows.size());
    }
  }
  rep.problem_size = job.paired ? pairs.size() : job.source.size();
  rep.target_size = job.target.size();
  for (const Spec& sp : specs) rep.methods.push_back(sp.label);
  job.source = job.target = PointSet();
  rep.settings = std::move(job);
  if (std::none_of(rep.rows.begin(), rep.rows.end(),
                   [&](const CompareRow& r) { return rep.counts(r); })) {
    const CompareRow& r = rep.rows.front();
    throw NoResultError("compare: no method gave a well-posed transform (" + r.method + ", seed " +
                        std::to_string(r.seed) + ": " +
                        (r.ill_conditioned ? r.posedness : r.termination + ": " + r.detail) + ")");
  }
  return rep;
}

bool ComparisonReport::counts(const CompareRow& r) const {
  return (r.termination == "converged" || r.termination == "max_iterations") &&
         (!r.ill_conditioned || settings.cloud.posedness.allow_ill_conditioned);
}

bool ComparisonReport::converged(const CompareRow& r) const {
  return r.termination == "converged" && counts(r);
}

// One row a method (medians over the seeds), each column as wide as its widest cell, and a
// legend of the columns shown.
std::string ComparisonReport::method_table() const {
  const CompareJob& o = settings;
  const bool truth = o.truth.has_value();
  std::vector<std::string> head = {"method", "ok"};
  if (truth) head.insert(head.end(), {"rot(deg)", "trans(mm)"});
  head.insert(head.end(), {"rms(mm)", "in_rms"});
  if (o.paired) head.insert(head.end(), {"ho_rms", "ho_med"});
  head.insert(head.end(), {"inliers", "iter", "ms"});
  std::vector<std::vector<std::string>> cells = {head};
  for (const std::string& label : methods) {
    std::vector<double> rot, tr, rms, irms, hrms, hmed, inl, it, ms;
    int ok = 0;
    for (const CompareRow& r : rows) {
      if (r.method != label) continue;
      ok += converged(r);
      rot.push_back(r.rot_err), tr.push_back(r.trans_err), rms.push_back(r.res_rms);
      irms.push_back(r.inlier_rms), hrms.push_back(r.held_rms), hmed.push_back(r.held_median);
      inl.push_back(counts(r) ? static_cast<double>(r.inliers) : kNaN);
      it.push_back(static_cast<double>(r.iterations)), ms.push_back(1000 * r.seconds);
    }
    auto med = [](const std::vector<double>& v) { return stats_of(v).median; };
    std::vector<std::string> row = {label, std::to_string(ok) + "/" + std::to_string(o.seeds)};
    if (truth) row.insert(row.end(), {fmt(med(rot), 5), fmt(med(tr), 4)});
    row.insert(row.end(), {fmt(med(rms), 4), fmt(med(irms), 4)});
    if (o.paired) row.insert(row.end(), {fmt(med(hrms), 4), fmt(med(hmed), 4)});
    row.insert(row.end(), {fmt(med(inl), 0), fmt(med(it), 0), fmt(med(ms), 1)});
    cells.push_back(std::move(row));
  }
  std::vector<std::size_t> width(head.size(), 0);
  for (const auto& row : cells)
    for (std::size_t c = 0; c < row.size(); ++c) width[c] = std::max(width[c], row[c].size());
  std::ostringstream t;
  for (const auto& row : cells) {
    t << std::left << std::setw(static_cast<int>(width[0])) << row[0] << std::right;
    for (std::size_t c = 1; c < row.size(); ++c)
      t << "  " << std::setw(static_cast<int>(width[c])) << row[c];
    t << '\n';
  }
  t << "ok: runs that converged with a well-posed fit (not those stopped at max_iterations), of "
       "the seeds; "
    << (truth ? "rot, trans: error against the truth; " : "") << "rms: residual over every "
    << (o.paired ? "pair" : "source point (distance to the nearest target point)")
    << "; in_rms: over the inliers"
    << (o.paired ? "; ho_rms, ho_med: held-out residuals, " + std::to_string(o.folds) +
                       "-fold cross-validation"
                 : "")
    << "; iter: iterations; ms: run time\n";
  return t.str();
}

std::string ComparisonReport::table() const {
  const CompareJob& o = settings;
  std::ostringstream t;
  t << (o.paired ? "Paired problem: " + std::to_string(problem_size) + " pairs"
                 : "Point clouds: " + std::to_string(problem_size) + " -> " +
                       std::to_string(target_size) + " points")
    << ", " << o.seeds << (o.seeds == 1 ? " seed" : " seeds");
  if (o.noise_mm > 0) t << ", noise " << format_number(o.noise_mm) << " mm";
  if (o.outliers > 0)
    t << ", outliers " << format_number(100 * o.outliers) << " % ("
      << format_fixed(outlier_mm.first, 1) << " to " << format_fixed(outlier_mm.second, 1)
      << " mm)";
  if (o.initial_error_deg > 0 || o.initial_error_mm > 0)
    t << ", initial error " << format_number(o.initial_error_deg) << " deg, "
      << format_number(o.initial_error_mm) << " mm";
  t << (o.seeds > 1 ? "; medians over the seeds" : "") << '\n';
  t << method_table();
  for (const CompareRow& r : rows) {
    if (r.termination != "converged")
      t << "  " << r.method << ", seed " << r.seed << ": " << r.termination << ": " << r.detail
        << '\n';
    if (r.ill_conditioned)
      t << "  " << r.method << ", seed " << r.seed << ": " << r.posedness << '\n';
    if (r.low_overlap)
      t << "  " << r.method << ", seed " << r.seed << ": low overlap: " << r.inliers << " of "
        << r.n << " source points within the maximum correspondence distance\n";
  }
  return t.str();
}

void ComparisonReport::write_csv(std::ostream& f) const {
  f << "method,seed,termination,iterations,rotation_error_deg,translation_error_mm,"
       "residual_mean_mm,residual_rms_mm,residual_max_mm,inlier_rms_mm,heldout_mean_mm,"
       "heldout_rms_mm,heldout_max_mm,heldout_median_mm,heldout_failed_folds,inliers,n,"
       "low_overlap,ill_conditioned,seconds\n";
  for (const CompareRow& r : rows)
    f << csv_field(r.method) << ',' << r.seed << ',' << r.termination << ',' << r.iterations << ','
      << num(r.rot_err) << ',' << num(r.trans_err) << ',' << num(r.res_mean) << ','
      << num(r.res_rms) << ',' << num(r.res_max) << ',' << num(r.inlier_rms) << ','
      << num(r.held_mean) << ',' << num(r.held_rms) << ',' << num(r.held_max) << ','
      << num(r.held_median) << ',' << r.held_failed << ',' << r.inliers << ',' << r.n << ','
      << (r.low_overlap ? 1 : 0) << ',' << (r.ill_conditioned ? 1 : 0) << ','
      << format_number(r.seconds) << '\n';
}

nlohmann::json ComparisonReport::to_json() const {
  const CompareJob& o = settings;
  nlohmann::json j;
  j["problem"] = o.paired ? "pairs" : "clouds";
  j["source_file"] = o.source_file;
  j["target_file"] = o.target_file;
  j["truth"] = o.truth ? transform_to_json(*o.truth) : nlohmann::json();
  j["perturbation"] = {{"noise_mm", o.noise_mm},
                       {"outlier_fraction", o.outliers},
                       {"outlier_distance_mm", {outlier_mm.first, outlier_mm.second}},
                       {"initial_error_deg", o.initial_error_deg},
                       {"initial_error_mm", o.initial_error_mm},
                       {"seeds", o.seeds}};
  if (o.paired) j["folds"] = o.folds;
  j["rows"] = nlohmann::json::array();
  for (const CompareRow& r : rows)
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
  j["coreg_version"] = coreg_version();
  return j;
}

void ComparisonReport::draw_chart(FigureStyle style, const std::string& path) const {
  const bool truth = settings.truth.has_value();
  std::vector<BoxPanel> panels(1);
  panels[0].ylabel = settings.paired ? "held-out residual (mm)" : "distance of inliers (mm)";
  if (truth) {
    panels.push_back({"translation error (mm)", {}});
    panels.push_back({"rotation error (deg)", {}});
  }
  for (std::size_t m = 0; m < methods.size(); ++m) {
    const std::string& label = methods[m];
    std::vector<double> tr, rot;
    for (const CompareRow& r : rows)
      if (r.method == label) tr.push_back(r.trans_err), rot.push_back(r.rot_err);
    panels[0].groups.push_back({label, residuals[m].values()});
    if (truth) {
      panels[1].groups.push_back({label, tr});
      panels[2].groups.push_back({label, rot});
    }
  }
  render_box_panels(panels,
                    "coreg compare: " + std::to_string(methods.size()) + " methods, " +
                        std::to_string(settings.seeds) + (settings.seeds == 1 ? " seed" : " seeds"),
                    style, path);
}

}  // namespace coreg
