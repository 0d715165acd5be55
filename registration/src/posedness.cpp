#include "coreg/registration/posedness.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>

#include "coreg/core/error.hpp"
#include "coreg/io/text_table.hpp"

namespace coreg {
namespace {

constexpr double kDeg = 180.0 / 3.14159265358979323846;

// Four significant digits, for messages.
std::string figure(double v) {
  if (!std::isfinite(v)) return "infinity";
  if (v == 0) return "0";
  const int digits = std::max(0, 3 - static_cast<int>(std::floor(std::log10(std::fabs(v)))));
  return format_fixed(v, std::min(digits, 12));
}

struct Scatter {
  std::size_t n = 0;
  double ssr = 0;
  Eigen::Matrix3d S = Eigen::Matrix3d::Zero();  // sum of (x - c)(x - c)^T
};

// The kept points' scatter about their centroid and the sum of their squared residuals, in one
// pass about the first kept point (so that points far from the origin keep their digits).
Scatter scatter_of(const Eigen::Matrix3Xd& p, const Eigen::VectorXd& r,
                   const std::vector<bool>* keep) {
  Scatter s;
  Eigen::Vector3d x0 = Eigen::Vector3d::Zero(), s1 = Eigen::Vector3d::Zero();
  Eigen::Matrix3d s2 = Eigen::Matrix3d::Zero();
  bool first = true;
  for (Eigen::Index i = 0; i < p.cols(); ++i) {
    if (keep && !(*keep)[static_cast<std::size_t>(i)]) continue;
    if (first) x0 = p.col(i), first = false;
    const Eigen::Vector3d d = p.col(i) - x0;
    s1 += d;
    s2.noalias() += d * d.transpose();
    s.ssr += r[i] * r[i];
    ++s.n;
  }
  if (s.n > 0) s.S = s2 - s1 * s1.transpose() / static_cast<double>(s.n);
  return s;
}

std::string describe(const Posedness& p, const std::string& unit) {
  const std::string u = " " + unit;
  const Eigen::Vector3d& a = p.weak_axis;
  std::string m = "ill-conditioned:";
  if (p.rotation_deg > p.max_rotation_deg)
    m += " the rotation about (" + format_fixed(a.x(), 3) + ", " + format_fixed(a.y(), 3) + ", " +
         format_fixed(a.z(), 3) + ") is determined only to +-" + figure(p.rotation_deg) +
         " deg (1 sigma; tolerance " + figure(p.max_rotation_deg) + " deg)";
  if (p.translation > p.max_translation)
    m += std::string(p.rotation_deg > p.max_rotation_deg ? ";" : "") +
         " the translation is determined only to +-" + figure(p.translation) + u +
         " at the points' centroid (1 sigma; tolerance " + figure(p.max_translation) + u + ")";
  m += ": the " + std::to_string(p.n) + " pairs spread " + figure(p.spread[0]) + u +
       " (RMS) along their principal axis and " + figure(p.spread[1]) + " and " +
       figure(p.spread[2]) + u + " across it; residual sigma " + figure(p.sigma_fit) + u;
  if (p.sigma > p.sigma_fit) m += " (judged at the noise floor " + figure(p.sigma) + u + ")";
  return m;
}

}  // namespace

void PosednessPolicy::validate() const {
  if (!(max_rotation_deg > 0) || !std::isfinite(max_rotation_deg))
    throw InputError("the rotation tolerance must be a positive number of deg");
  if (!(max_translation >= 0) || !std::isfinite(max_translation))
    throw InputError("the translation tolerance must be a positive length (0: relative)");
  if (!(translation_share > 0) || !std::isfinite(translation_share))
    throw InputError("the relative translation tolerance must be positive");
  if (!(min_surface_constraint > 0 && min_surface_constraint < 1))
    throw InputError("{min_surface_constraint}: must lie between 0 and 1 (a share)");
}

Posedness assess_posedness(const Eigen::Matrix3Xd& points, const Eigen::VectorXd& residual,
                           const std::vector<bool>* keep, const PosednessPolicy& policy,
                           const std::string& unit) {
  const Scatter s = scatter_of(points, residual, keep);
  return assess_posedness(s.n, s.S, s.ssr, policy, unit);
}

Posedness assess_posedness(std::size_t pairs, const Eigen::Matrix3d& scatter, double ssr,
                           const PosednessPolicy& policy, const std::string& unit) {
  Scatter s;
  s.n = pairs;
  s.S = scatter;
  s.ssr = ssr;
  Posedness p;
  p.n = s.n;
  const double n = static_cast<double>(s.n);
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(s.S);
  const Eigen::Vector3d ev = es.eigenvalues().cwiseMax(0.0);  // ascending
  if (s.n > 0)
    p.spread = Eigen::Vector3d(std::sqrt(ev[2] / n), std::sqrt(ev[1] / n), std::sqrt(ev[0] / n));
  p.extent = p.spread[0];
  p.weak_axis = es.eigenvectors().col(2);
  const double dof = 3.0 * n - 6.0;
  p.sigma_fit = dof > 0 ? std::sqrt(s.ssr / dof) : 0.0;
  p.sigma = std::max(p.sigma_fit, policy.noise_floor_share * p.extent);
  const double lever = ev[0] + ev[1];  // the two smallest: rotation about the principal axis
  p.rotation_deg = lever > 0 && s.n >= 3 ? p.sigma / std::sqrt(lever) * kDeg
                                         : std::numeric_limits<double>::infinity();
  p.translation = s.n > 0 ? p.sigma / std::sqrt(n) : std::numeric_limits<double>::infinity();
  p.max_rotation_deg = policy.max_rotation_deg;
  p.max_translation =
      policy.max_translation > 0 ? policy.max_translation : policy.translation_share * p.extent;
  p.ill_conditioned = !(p.rotation_deg <= p.max_rotation_deg) ||
                      !(p.translation <= p.max_translation) || p.extent <= 0;
  if (p.ill_conditioned) p.message = describe(p, unit);
  return p;
}

void require_well_posed(const Posedness& p, const PosednessPolicy& policy) {
  if (p.ill_conditioned && !policy.allow_ill_conditioned) throw IllConditionedError(p.message);
}

}  // namespace coreg
