#include "coreg/registration/robust.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>

#include "coreg/core/error.hpp"
#include "coreg/core/parallel.hpp"
#include "coreg/io/text_table.hpp"
#include "coreg/registration/estimation.hpp"
#include "coreg/registration/geometry.hpp"

namespace coreg {
namespace {

struct KernelName {
  RobustKernel kernel;
  const char* name;
};
constexpr KernelName kKernels[] = {{RobustKernel::Huber, "huber"},
                                   {RobustKernel::Cauchy, "cauchy"},
                                   {RobustKernel::GemanMcClure, "geman-mcclure"},
                                   {RobustKernel::Tukey, "tukey"},
                                   {RobustKernel::Gnc, "gnc"}};

const char* kernel_name(RobustKernel k) {
  for (const KernelName& e : kKernels)
    if (e.kernel == k) return e.name;
  return "none";
}

}  // namespace

std::string robust_kinds() {
  return "none, huber:K, cauchy:K, geman-mcclure:K, tukey:K (K in mm), gnc or gnc:K";
}

void RobustSettings::validate() const {
  if (!active()) return;
  const bool needs_scale = kernel != RobustKernel::Gnc;
  if (!std::isfinite(scale_mm) || scale_mm < 0 || (needs_scale && scale_mm == 0))
    throw InputError("--robust " + robust_name(*this) + ": K must be a positive number of mm");
  if (max_iterations < 1) throw InputError("--robust: at least 1 reweighting step");
  if (!(zero_weight > 0 && zero_weight < 1))
    throw InputError("--robust: the weight below which a pair counts as left out is in (0, 1)");
}

RobustSettings parse_robust(const std::string& spec) {
  RobustSettings r;
  if (spec == "none" || spec.empty()) return r;
  const std::size_t colon = spec.find(':');
  const std::string kind = spec.substr(0, colon);
  for (const KernelName& e : kKernels)
    if (kind == e.name) r.kernel = e.kernel;
  if (!r.active())
    throw InputError("--robust: " + quote_text(spec) + " is not one of " + robust_kinds());
  if (colon == std::string::npos) {
    if (r.kernel != RobustKernel::Gnc)
      throw InputError("--robust " + spec + ": needs its scale K in mm, e.g. " + kind + ":2");
    return r;
  }
  TextFormat f;
  f.decimal = Decimal::Point;
  r.scale_mm = parse_number(spec.substr(colon + 1), f, "--robust", 0, "");
  if (!(r.scale_mm > 0))
    throw InputError("--robust " + spec + ": K must be a positive number of mm");
  return r;
}

std::string robust_name(const RobustSettings& r) {
  if (!r.active()) return "none";
  const std::string k = kernel_name(r.kernel);
  if (r.kernel == RobustKernel::Gnc && r.scale_mm == 0) return k;
  return k + ":" + format_number(r.scale_mm);
}

double robust_weight(RobustKernel kernel, double r, double K) {
  const double u = r / K;
  switch (kernel) {
    case RobustKernel::None:
      return 1;
    case RobustKernel::Huber:
      return r <= K ? 1.0 : K / r;
    case RobustKernel::Cauchy:
      return 1 / (1 + u * u);
    case RobustKernel::GemanMcClure:
      return 1 / ((1 + u * u) * (1 + u * u));
    case RobustKernel::Tukey:
      return u < 1 ? (1 - u * u) * (1 - u * u) : 0.0;
    case RobustKernel::Gnc:
      return r < K ? 1.0 : 0.0;
  }
  return 1;
}

namespace {

// "1.021 mm": four significant digits, for messages.
std::string mm(double v) {
  return format_significant(v, 4) + " mm";
}

// The pairs, their extent and what every stage of a robust fit shares.
class RobustProblem {
 public:
  RobustProblem(const Eigen::Matrix3Xd& s, const Eigen::Matrix3Xd& t, const RobustSettings& rs,
                RobustFit& f)
      : s_(s), t_(t), rs_(rs), f_(f), n_(s.cols()) {
    centroid_ = s.rowwise().mean();
    extent_ = (s.colwise() - centroid_).colwise().norm().maxCoeff();
    // 1e-13 of the pairs' extent, or the coordinates' round-off where that is larger.
    tolerance_mm_ = std::max(1e-13 * extent_, 1e-15 * s.cwiseAbs().maxCoeff());
    f_.weight = Eigen::VectorXd::Ones(n_);
    f_.residual_mm.resize(n_);
  }

  void update_residuals() {
    const Eigen::Matrix3d R = f_.T.linear();
    const Eigen::Vector3d d = f_.T.translation();
    parallel_chunks(static_cast<std::size_t>(n_), n_ < (1 << 17) ? 1 : hardware_threads(), 1 << 15,
                    [&](std::size_t i0, std::size_t i1) {
                      for (auto i = static_cast<Eigen::Index>(i0);
                           i < static_cast<Eigen::Index>(i1); ++i)
                        f_.residual_mm[i] = (R * s_.col(i) + d - t_.col(i)).norm();
                    });
  }

  // How far the step from T to T2 moves the farthest pair, at most (mm).
  double step_mm(const Eigen::Isometry3d& T2) const {
    const Eigen::AngleAxisd turn(T2.linear() * f_.T.linear().transpose());
    return (T2 * centroid_ - f_.T * centroid_).norm() + std::abs(turn.angle()) * extent_;
  }

  // One weighted fit with the current weights; false when too few pairs count.
  bool refit(double& step) {
    if ((f_.weight.array() > 0).count() < 3) {
      f_.termination = Termination::TooFewCorrespondences;
      f_.detail = "fewer than 3 pairs kept a positive weight under --robust " + robust_name(rs_) +
                  (rs_.kernel == RobustKernel::Gnc
                       ? std::string(" (is K below the pairs' own scatter?)")
                       : std::string(" (the kernel starts from the least-squares fit: with gross "
                                     "errors its K must reach the pairs' residuals there; gnc "
                                     "needs no start)"));
      return false;
    }
    const Eigen::Isometry3d T2 = weighted_kabsch(s_, t_, f_.weight);
    step = step_mm(T2);
    f_.T = T2;
    ++f_.iterations;
    update_residuals();
    return true;
  }

  // Reweights by `weight(r)` and refits until a step is below the tolerance; false when it ended
  // without a transform. Sets Converged or MaxIterations.
  template <class Weight>
  bool reweight(const Weight& weight, const std::string& what) {
    double previous = std::numeric_limits<double>::infinity();
    while (f_.iterations < rs_.max_iterations) {
      for (Eigen::Index i = 0; i < n_; ++i) f_.weight[i] = weight(f_.residual_mm[i]);
      double step = 0;
      if (!refit(step)) return false;
      // Reweighting converges linearly: the way left is about step * rate / (1 - rate), the
      // rate the ratio of successive steps (a slow rate, as Huber's, takes many steps more).
      const double rate = step / previous;  // 0 on the first step: no rate yet
      previous = step;
      const double left = rate > 0 && rate < 1 ? step * rate / (1 - rate) : step;
      if (left <= tolerance_mm_) {
        f_.termination = Termination::Converged;
        f_.detail = what + ": converged to " + mm(tolerance_mm_) + " (the steps' geometric " +
                    "bound) after " + std::to_string(f_.iterations) + " weighted fits";
        return true;
      }
    }
    f_.termination = Termination::MaxIterations;
    f_.detail = what + ": still moving after " + std::to_string(rs_.max_iterations) +
                " weighted fits (the cap)";
    return true;
  }

  // Graduated non-convexity for truncated least squares at K (Yang et al. 2020, Prop. 5): from
  // the surrogate that is convex over every residual, mu grows by 1.4 a fit until every weight is
  // 0 or 1 or the band of partial weights is K (1 +- 5e-5); the start needs no guess beyond the
  // least-squares fit.
  bool graduate(double K) {
    const double K2 = K * K;
    const double rmax2 = f_.residual_mm.cwiseAbs2().maxCoeff();
    if (rmax2 <= K2) return true;  // every pair is below K: the least-squares fit is the answer
    for (double mu = K2 / (2 * rmax2 - K2); mu < 1e4 && f_.iterations < rs_.max_iterations;
         mu *= 1.4) {
      const double lo = mu / (mu + 1) * K2, hi = (mu + 1) / mu * K2,
                   root = std::sqrt(mu * (mu + 1));
      bool binary = true;
      for (Eigen::Index i = 0; i < n_; ++i) {
        const double r2 = f_.residual_mm[i] * f_.residual_mm[i];
        const double w = r2 <= lo ? 1.0 : r2 >= hi ? 0.0 : K / std::sqrt(r2) * root - mu;
        f_.weight[i] = w;
        binary = binary && (w == 0 || w == 1);
      }
      if (binary) return true;
      double step = 0;
      if (!refit(step)) return false;
    }
    return true;
  }

  // The pairs below K refitted until a step is below the tolerance.
  bool truncate(double K) {
    return reweight([K](double r) { return r < K ? 1.0 : 0.0; },
                    "truncated least squares at " + mm(K));
  }

  // 4.03 robust standard deviations of the pairs of weight 1: the deviation from their median
  // residual (a 3-D Gaussian's residual has its median at 1.538 sigma), 4.03 sigma its 99.9 %.
  double scale_from_data() const {
    std::vector<double> r;
    for (Eigen::Index i = 0; i < n_; ++i)
      if (f_.weight[i] == 1) r.push_back(f_.residual_mm[i]);
    std::nth_element(r.begin(), r.begin() + static_cast<std::ptrdiff_t>(r.size() / 2), r.end());
    const double median = r[r.size() / 2];
    return std::max(4.03 * median / 1.538, tolerance_mm_);
  }

  // Graduated at K (given, or from the least-squares residuals), truncated; with K from the
  // data, K found again from the pairs kept and the fit truncated there until they are stable.
  bool gnc() {
    const bool given = rs_.scale_mm > 0;
    f_.scale_mm = given ? rs_.scale_mm : scale_from_data();
    if (!graduate(f_.scale_mm) || !truncate(f_.scale_mm)) return false;
    if (given || f_.termination == Termination::MaxIterations) return true;
    constexpr int kStages = 10;
    for (int stage = 1; stage <= kStages; ++stage) {
      // At the cap the fit stops where it is, K the one it was fitted at (said in detail).
      if (f_.termination == Termination::MaxIterations) return true;
      const Eigen::VectorXd before = f_.weight;
      f_.scale_mm = scale_from_data();
      if (!truncate(f_.scale_mm)) return false;
      if (f_.termination == Termination::MaxIterations) return true;
      if (f_.weight == before) {
        f_.detail += "; K from the data (4.03 robust sd of the pairs kept), stable after " +
                     std::to_string(stage + 1) + " stages";
        return true;
      }
    }
    f_.termination = Termination::MaxIterations;
    f_.detail += "; K from the data still changed the pairs kept after " +
                 std::to_string(kStages + 1) + " stages (the cap)";
    return true;
  }

  bool run() {
    f_.T = kabsch(s_, t_);
    update_residuals();
    if (rs_.kernel == RobustKernel::Gnc) return gnc();
    f_.scale_mm = rs_.scale_mm;
    const RobustKernel k = rs_.kernel;
    const double K = rs_.scale_mm;
    if (!reweight([k, K](double r) { return robust_weight(k, r, K); }, robust_name(rs_)))
      return false;
    // The weights that go with the final T (the fit's fixed point).
    for (Eigen::Index i = 0; i < n_; ++i) f_.weight[i] = robust_weight(k, f_.residual_mm[i], K);
    return true;
  }

 private:
  const Eigen::Matrix3Xd& s_;
  const Eigen::Matrix3Xd& t_;
  const RobustSettings& rs_;
  RobustFit& f_;
  Eigen::Index n_;
  Eigen::Vector3d centroid_;
  double extent_ = 0, tolerance_mm_ = 0;
};

}  // namespace

RobustFit fit_robust(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                     const RobustSettings& settings) {
  settings.validate();
  if (source.cols() != target.cols())
    throw std::invalid_argument("fit_robust: source and target differ in size");
  if (source.cols() < 3) throw std::invalid_argument("fit_robust: fewer than 3 pairs");
  RobustFit f;
  RobustProblem problem(source, target, settings, f);
  if (!problem.run()) return f;
  if (settings.kernel == RobustKernel::Gnc) {
    // The truncated fit's weights at its final T: 1 below K, 0 above.
    for (Eigen::Index i = 0; i < f.weight.size(); ++i)
      f.weight[i] = f.residual_mm[i] < f.scale_mm ? 1.0 : 0.0;
  }
  return f;
}

}  // namespace coreg
