#include "coreg/registration/estimation.hpp"

#include <algorithm>
#include <cmath>

#include "coreg/core/error.hpp"
#include "coreg/core/memory.hpp"
#include "coreg/core/pose.hpp"
#include "coreg/io/text_table.hpp"
#include "coreg/registration/pairs.hpp"
#include "coreg/registration/statistics.hpp"
#include "coreg/registration/weighted.hpp"
#include "pcl_backend.hpp"

namespace coreg {
namespace {

using detail::PairFit;

// Fits target = T * source with the chosen estimator on the given (centred) pairs: coreg's own
// Kabsch here, PCL's through the backend.
PairFit fit_pairs(const Eigen::Matrix3Xd& s, const Eigen::Matrix3Xd& t,
                  const EstimationSettings& es, const PairCovariances* cov) {
  if (es.method != Method::Kabsch) return detail::pcl_backend().fit_pairs(s, t, es);
  PairFit f;
  if (cov) {
    const MahalanobisFit m = fit_mahalanobis(s, t, *cov);
    f.T = m.T;
    f.termination = m.termination;
    f.detail = m.detail;
    f.iterations = m.iterations;
    return f;
  }
  f.T = kabsch(s, t);
  f.termination = Termination::Converged;
  f.detail = "closed-form solution (one pass in double precision, 3x3 SVD)";
  return f;
}

// The fewest pairs a rejection may keep: the settings' share of them, and what the estimator
// needs.
std::size_t rejection_floor(std::size_t n, const EstimationSettings& es) {
  const auto share =
      static_cast<std::size_t>(std::ceil(es.rejection.min_kept_fraction * static_cast<double>(n)));
  return std::max(share, min_pairs(es.method));
}

// "kept 3 of 511 pairs (0.6 %), fewer than the floor of 256 (50 % of the pairs, at least 3)".
std::string below_floor(std::size_t kept, std::size_t n, const EstimationSettings& es) {
  const std::string who = es.robust.active() ? "the kernel (" + robust_name(es.robust) + ")"
                                              : "the rejection (" + rejection_name(es.rejection) + ")";
  return who + " kept " + std::to_string(kept) +
         " of " + std::to_string(n) + " pairs (" +
         format_fixed(100.0 * static_cast<double>(kept) / static_cast<double>(n), 1) +
         " %), fewer than its floor of " + std::to_string(rejection_floor(n, es)) + " (" +
         format_number(100 * es.rejection.min_kept_fraction) + " % of the pairs, at least " +
         std::to_string(min_pairs(es.method)) + " for " + method_name(es.method) +
         "); a fit on so few pairs describes them, not the data";
}

// What a fit weighted by the measurements' covariances takes: coreg's closed form's problem
// (kabsch), the rules, not yet a kernel.
void check_weighted(const EstimationSettings& es, const PairCovariances& cov, std::size_t n) {
  cov.validate(n);
  if (es.method != Method::Kabsch)
    throw InputError("measurement covariances weigh kabsch's problem (a Mahalanobis fit), not " +
                     method_name(es.method) + ": leave {method} at kabsch");
  if (es.robust.active())
    throw InputError("--robust with measurement covariances: not combined yet; give one of them "
                     "(--reject rules work with covariances)");
}

}  // namespace

std::size_t RegistrationResult::n_inliers() const {
  return static_cast<std::size_t>(std::count(inlier.begin(), inlier.end(), true));
}

Method parse_method(const std::string& name) {
  if (name == "kabsch") return Method::Kabsch;
  if (name == "svd") return Method::Svd;
  if (name == "dq") return Method::DualQuaternion;
  if (name == "lm") return Method::Lm;
  if (name == "icp") return Method::Icp;
  throw InputError("--method: '" + name + "' is not one of kabsch, svd, dq, lm, icp");
}

std::string method_name(Method m) {
  switch (m) {
    case Method::Kabsch:
      return "kabsch";
    case Method::Svd:
      return "svd";
    case Method::DualQuaternion:
      return "dq";
    case Method::Lm:
      return "lm";
    case Method::Icp:
      return "icp";
  }
  return "?";
}

std::string termination_name(Termination t) {
  switch (t) {
    case Termination::Converged:
      return "converged";
    case Termination::MaxIterations:
      return "max_iterations";
    case Termination::Degenerate:
      return "degenerate";
    case Termination::TooFewCorrespondences:
      return "too_few_correspondences";
    case Termination::Failed:
      return "failed";
    case Termination::TooManyRejected:
      return "too_many_rejected";
  }
  return "?";
}

void IcpSettings::validate() const {
  if (max_iterations < 1) throw InputError("--max-iterations must be at least 1");
  if (!(max_correspondence_distance_mm > 0))
    throw InputError("--max-correspondence-distance must be > 0 mm");
  if (!(translation_epsilon_mm > 0) || !std::isfinite(translation_epsilon_mm))
    throw InputError("--translation-epsilon must be a positive number of mm");
  if (!(rotation_epsilon_deg > 0) || !(rotation_epsilon_deg < 90))
    throw InputError("--rotation-epsilon must be between 0 and 90 deg");
}

void RejectionSettings::validate() const {
  if (max_rounds < 1) throw InputError("--max-rounds must be at least 1");
  if (!(min_kept_fraction >= 0 && min_kept_fraction <= 1))
    throw InputError("--min-kept must be a share of the pairs from 0 to 1");
}

void EstimationSettings::validate() const {
  icp.validate();
  rejection.validate();
  robust.validate();
  posedness.validate();
  if (!robust.active()) return;
  // The kernels reweigh coreg's closed form; PCL's estimators take no weights.
  if (method != Method::Kabsch)
    throw InputError("--robust " + robust_name(robust) + " fits with kabsch (weighted), not " +
                     method_name(method) + ": leave {method} at kabsch");
  if (rejection.active())
    throw InputError("--robust " + robust_name(robust) + " weighs the pairs that --reject " +
                     rejection_name(rejection) + " would drop: give one of them");
}

std::size_t min_pairs(Method m) {
  return m == Method::Lm ? 6 : 3;
}

RejectionSettings parse_rejection(const std::string& spec, const RejectorOptions& options) {
  RejectionSettings r;
  r.rule = make_rejector(spec, options);
  return r;
}

std::string rejection_name(const RejectionSettings& r) {
  return r.rule ? r.rule->name() : "none";
}

namespace {

// One paired fit: the pairs (shifted by the source centroid for PCL's float estimators), the
// result being made, and the steps of the fit-reject loop.
class PairProblem {
 public:
  PairProblem(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
              const EstimationSettings& settings, const PairCovariances* cov,
              RegistrationResult& res)
      : settings_(settings), cov_(cov), res_(res), n_(static_cast<std::size_t>(source.cols())) {
    // PCL's estimators compute in float: they work in coordinates shifted by the source
    // centroid (the same shift for both sets, so that the iterative methods still start from
    // the identity), numbers of the size of the workspace, not of the distance to the tracker.
    // coreg's kabsch accumulates in double about its first pair: no shifted copies of its pairs.
    const bool shift = settings.method != Method::Kabsch;
    c_ = shift ? Eigen::Vector3d(source.rowwise().mean()) : Eigen::Vector3d::Zero();
    if (shift) {
      shifted_source_ = source.colwise() - c_;
      shifted_target_ = target.colwise() - c_;
    }
    s_ = shift ? &shifted_source_ : &source;
    t_ = shift ? &shifted_target_ : &target;
  }

  /// Fits the pairs res.inlier keeps; false when the fit gave no transform.
  bool fit_inliers() {
    const std::size_t k =
        static_cast<std::size_t>(std::count(res_.inlier.begin(), res_.inlier.end(), true));
    if (k == n_) {
      fit_ = fit_pairs(*s_, *t_, settings_, cov_);  // every pair: checked already, and no copy
    } else {
      const Eigen::Matrix3Xd si = select_columns(*s_, res_.inlier);
      const Eigen::Matrix3Xd ti = select_columns(*t_, res_.inlier);
      const GeometryCheck g = check_geometry(si, "the pairs kept after rejection");
      if (!g.ok()) {
        fit_ = PairFit{};
        fit_.termination = k < 3 ? Termination::TooFewCorrespondences : Termination::Degenerate;
        fit_.detail = g.message;
        return false;
      }
      const PairCovariances kept = cov_ ? cov_->select(res_.inlier) : PairCovariances{};
      fit_ = fit_pairs(si, ti, settings_, cov_ ? &kept : nullptr);
    }
    return fit_.termination == Termination::Converged ||
           fit_.termination == Termination::MaxIterations;
  }

  /// Every pair's residual under the current fit (mm).
  Eigen::VectorXd residuals() const {
    const Eigen::Matrix3d R = fit_.T.linear();
    const Eigen::Vector3d d = fit_.T.translation();
    Eigen::VectorXd r(s_->cols());
    prefer_huge_pages(r.data(), static_cast<std::size_t>(r.size()) * sizeof(double));
    for (Eigen::Index i = 0; i < s_->cols(); ++i) r[i] = (R * s_->col(i) + d - t_->col(i)).norm();
    return r;
  }

  /// True (with the termination set) when `kept` is below the floor under rejection.
  bool too_many_rejected(const std::vector<bool>& kept) {
    const auto k = static_cast<std::size_t>(std::count(kept.begin(), kept.end(), true));
    if (k >= rejection_floor(n_, settings_)) return false;
    res_.termination = Termination::TooManyRejected;
    res_.detail = below_floor(k, n_, settings_);
    return true;
  }

  /// A rule that picks its pairs once (RANSAC), then the fit; false when there is no result.
  bool reject_once() {
    const RejectionSettings& rj = settings_.rejection;
    bool found = false;
    res_.inlier = rj.rule->keep_pairs(*s_, *t_, found);
    res_.rounds = 1;
    if (!found) {
      res_.termination = Termination::Failed;
      res_.detail = rj.rule->name() + " found no consensus of 3 or more pairs";
      return false;
    }
    if (too_many_rejected(res_.inlier)) return false;
    ok_ = fit_inliers();
    return true;
  }

  /// Fit, reject and refit until the rejected set is stable; false when there is no result.
  bool reject_in_rounds() {
    const RejectionSettings& rj = settings_.rejection;
    bool stable = false;
    for (res_.rounds = 1; res_.rounds <= rj.max_rounds; ++res_.rounds) {
      ok_ = fit_inliers();
      if (!ok_) break;
      // Residuals below 1e-9 mm count as 1e-9 mm, so that round-off never decides.
      std::vector<bool> next = rj.rule->keep(residuals().cwiseMax(1e-9));
      if (next == res_.inlier) {
        stable = true;
        break;
      }
      if (too_many_rejected(next)) return false;
      res_.inlier = std::move(next);
    }
    if (ok_ && !stable) {
      res_.rounds = rj.max_rounds;
      fit_.termination = Termination::MaxIterations;
      fit_.detail = "the set of rejected pairs still changed after " +
                    std::to_string(rj.max_rounds) + " fit-reject rounds; " + fit_.detail;
    }
    return true;
  }

  /// A robust kernel's fit (fit_robust); a pair whose weight ends below zero_weight is not an
  /// inlier.
  bool fit_robustly() {
    const RobustFit f = fit_robust(*s_, *t_, settings_.robust);
    res_.weight = f.weight;
    res_.robust_scale_mm = f.scale_mm;
    fit_.T = f.T;
    fit_.termination = f.termination;
    fit_.detail = f.detail;
    fit_.iterations = f.iterations;
    res_.rounds = f.iterations;
    if (f.termination != Termination::Converged && f.termination != Termination::MaxIterations) {
      res_.termination = f.termination;
      res_.detail = f.detail;
      return false;
    }
    for (std::size_t i = 0; i < n_; ++i)
      res_.inlier[i] = f.weight[static_cast<Eigen::Index>(i)] >= settings_.robust.zero_weight;
    if (too_many_rejected(res_.inlier)) return false;
    const GeometryCheck g = check_geometry(select_columns(*s_, res_.inlier),
                                           "the pairs the kernel kept");
    if (!g.ok()) {
      res_.termination = Termination::Degenerate;
      res_.detail = g.message;
    }
    return g.ok();
  }

  /// The fit, rejection included; false when it ended without a result (res says why).
  bool run() {
    const RejectionSettings& rj = settings_.rejection;
    if (settings_.robust.active()) {
      if (!fit_robustly()) return false;
    } else if (!rj.rule)
      ok_ = fit_inliers();
    else if (!(rj.rule->one_shot() ? reject_once() : reject_in_rounds()))
      return false;
    res_.termination = fit_.termination;
    res_.detail = fit_.detail;
    res_.iterations = fit_.iterations;
    return ok_;
  }

  /// The fit in the data's own frame.
  Eigen::Isometry3d transform() const {
    return Eigen::Translation3d(c_) * fit_.T * Eigen::Translation3d(-c_);
  }

 private:
  const EstimationSettings& settings_;
  const PairCovariances* cov_;
  RegistrationResult& res_;
  std::size_t n_;
  Eigen::Vector3d c_;
  Eigen::Matrix3Xd shifted_source_, shifted_target_;
  const Eigen::Matrix3Xd* s_;
  const Eigen::Matrix3Xd* t_;
  PairFit fit_;
  bool ok_ = true;
};

// The RMS residual of the inliers, the posedness, and why each other pair was left out.
void describe_fit(const Eigen::Matrix3Xd& source, const EstimationSettings& settings,
                  RegistrationResult& res) {
  double ss = 0;
  std::size_t k = 0;
  for (std::size_t i = 0; i < res.inlier.size(); ++i)
    if (res.inlier[i]) {
      ss += res.residual_mm[static_cast<Eigen::Index>(i)] *
            res.residual_mm[static_cast<Eigen::Index>(i)];
      ++k;
    }
  res.rms_inliers_mm = std::sqrt(ss / static_cast<double>(k));
  res.posedness = assess_posedness(source, res.residual_mm, &res.inlier, settings.posedness);
  for (std::size_t i = 0; i < res.inlier.size(); ++i) {
    if (res.inlier[i]) continue;
    RejectedPair rp;
    rp.index = i;
    rp.residual_mm = res.residual_mm[static_cast<Eigen::Index>(i)];
    rp.reason = settings.robust.active()
                    ? "weight " + format_fixed(res.weight[static_cast<Eigen::Index>(i)], 4) +
                          " under " + robust_name(settings.robust) + " (K " +
                          format_fixed(res.robust_scale_mm, 4) + " mm) at residual " +
                          format_fixed(rp.residual_mm, 4) + " mm"
                    : settings.rejection.rule->reason(rp.residual_mm, res.residual_mm);
    res.rejected.push_back(rp);
  }
}

}  // namespace

RegistrationResult estimate_rigid(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                                  const EstimationSettings& settings,
                                  const PairCovariances* covariances) {
  settings.validate();
  if (source.cols() != target.cols())
    throw std::invalid_argument("estimate_rigid: source and target differ in size");
  if (covariances) check_weighted(settings, *covariances, static_cast<std::size_t>(source.cols()));
  RegistrationResult res;
  res.method = settings.method;
  const auto n = static_cast<std::size_t>(source.cols());
  res.inlier.assign(n, true);
  res.residual_mm.resize(static_cast<Eigen::Index>(n));
  prefer_huge_pages(res.residual_mm.data(), n * sizeof(double));
  res.residual_mm.setConstant(std::nan(""));
  res.geometry = check_geometry(source, "source");
  if (res.geometry.ok()) res.geometry = check_geometry(target, "target");
  if (!res.geometry.ok()) {
    res.termination = res.geometry.kind == GeometryKind::TooFew ? Termination::TooFewCorrespondences
                                                                : Termination::Degenerate;
    res.detail = res.geometry.message;
    return res;
  }
  PairProblem problem(source, target, settings, covariances, res);
  if (!problem.run()) return res;
  const Eigen::Isometry3d T = problem.transform();
  if (!T.matrix().allFinite() || rotation_defect(T.linear()) > 1e-9) {
    res.termination = Termination::Failed;
    res.detail = "the estimator returned a transform that is not rigid (" + res.detail + ")";
    return res;
  }
  res.T_target_source = T;
  res.residual_mm = problem.residuals();
  describe_fit(source, settings, res);
  return res;
}

}  // namespace coreg
