#include "coreg/registration/uncertainty.hpp"

#include "coreg/core/memory.hpp"

#include "coreg/registration/statistics.hpp"

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>

#include "moments.hpp"

namespace coreg {
namespace {

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d S;
  S << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return S;
}

// The value below which the share p of the sorted values lies (linear between neighbours).
double quantile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  const double at = p * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(at));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (at - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

}  // namespace

Eigen::Matrix<double, 6, 1> motion_between(const Eigen::Isometry3d& T,
                                           const Eigen::Isometry3d& T2) {
  const Eigen::Isometry3d E = T2 * T.inverse();
  const Eigen::AngleAxisd aa(E.linear());
  Eigen::Matrix<double, 6, 1> x;
  x.head<3>() = aa.angle() * aa.axis();
  x.tail<3>() = E.translation();
  return x;
}

namespace {

// The covariance of the fit at its solution (Gauss-Newton, isotropic residuals), for
// inverse(A) T A: u.sigma_mm, u.covariance, u.std_dev.
void covariance_at_solution(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                            const std::vector<Eigen::Index>& use, const Eigen::Isometry3d& T,
                            const Eigen::Isometry3d& A, RigidUncertainty& u) {
  // Gauss-Newton at the solution: d(E T s)/d(w, v) = [-[x]x, I] with x = T s - c, the points
  // about their centroid c (the motion about c, moved back to the origin below). Summed over
  // the pairs, J^T J = [tr(S) I - S, 0; 0, n I] with S = sum (x x^T): one pass of moments
  // about the first point (for the sums' accuracy), in blocks on the machine's cores, the same
  // on any number of them.
  struct Moments {
    Eigen::Vector3d s1 = Eigen::Vector3d::Zero();
    Eigen::Matrix3d s2 = Eigen::Matrix3d::Zero();
    double ssr = 0;
  };
  const Eigen::Vector3d c0 = T * source.col(use.front());
  const std::size_t blocks = (use.size() + detail::kStatsBlock - 1) / detail::kStatsBlock;
  std::vector<Moments> part(blocks);
  detail::for_each_block(blocks, [&](std::size_t b) {
    Moments& m = part[b];
    const std::size_t end = std::min(use.size(), (b + 1) * detail::kStatsBlock);
    for (std::size_t k = b * detail::kStatsBlock; k < end; ++k) {
      const Eigen::Vector3d q = T * source.col(use[k]);
      const Eigen::Vector3d x = q - c0;
      m.s1 += x;
      m.s2 += x * x.transpose();
      m.ssr += (target.col(use[k]) - q).squaredNorm();
    }
  });
  Moments all;
  for (const Moments& m : part) {
    all.s1 += m.s1;
    all.s2 += m.s2;
    all.ssr += m.ssr;
  }
  const auto count = static_cast<double>(use.size());
  const Eigen::Vector3d c = c0 + all.s1 / count;
  const Eigen::Matrix3d S = all.s2 - all.s1 * all.s1.transpose() / count;
  Eigen::Matrix<double, 6, 6> N = Eigen::Matrix<double, 6, 6>::Zero();
  N.topLeftCorner<3, 3>() = S.trace() * Eigen::Matrix3d::Identity() - S;
  N.bottomRightCorner<3, 3>() = count * Eigen::Matrix3d::Identity();
  const double ssr = all.ssr;
  const double dof = 3.0 * static_cast<double>(use.size()) - 6.0;
  u.sigma_mm = dof > 0 ? std::sqrt(ssr / dof) : 0.0;
  // About the centroid c: E_c x = exp(w)(x - c) + c + v_c, so v = v_c + (I - exp(w)) c, to
  // first order v = v_c + [c]x w.
  Eigen::Matrix<double, 6, 6> toOrigin = Eigen::Matrix<double, 6, 6>::Identity();
  toOrigin.bottomLeftCorner<3, 3>() = skew(c);
  const Eigen::Matrix<double, 6, 6> cov_c =
      N.ldlt().solve(Eigen::Matrix<double, 6, 6>::Identity()) * (u.sigma_mm * u.sigma_mm);
  const Eigen::Matrix<double, 6, 6> cov = toOrigin * cov_c * toOrigin.transpose();
  // For inverse(A) T A: w' = R_A^T w, v' = R_A^T (v + w x t_A).
  const Eigen::Matrix3d Rt = A.linear().transpose();
  Eigen::Matrix<double, 6, 6> M = Eigen::Matrix<double, 6, 6>::Zero();
  M.topLeftCorner<3, 3>() = Rt;
  M.bottomLeftCorner<3, 3>() = -Rt * skew(A.translation());
  M.bottomRightCorner<3, 3>() = Rt;
  u.covariance = M * cov * M.transpose();
  u.std_dev = u.covariance.diagonal().cwiseMax(0.0).cwiseSqrt();
}

// The seeded bootstrap over the pairs `use`: each resample draws as many with replacement and
// refits them from their moments (percentile intervals of inverse(A) T A's motion).
void bootstrap_intervals(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                         const std::vector<Eigen::Index>& use, const Eigen::Isometry3d& T,
                         const Eigen::Isometry3d& A, RigidUncertainty& u) {
  const int bootstrap = u.bootstrap;
  const double level = u.level;
  const Eigen::Isometry3d TA = A.inverse() * T * A;
  std::mt19937_64 g(u.seed);
  std::vector<std::vector<double>> par(6);
  std::vector<double> angle, shift;
  const double* s = source.data();
  const double* t = target.data();
  const Eigen::Index r0 = use.front();
  const double a0[3] = {s[3 * r0], s[3 * r0 + 1], s[3 * r0 + 2]};
  const double b0[3] = {t[3 * r0], t[3 * r0 + 1], t[3 * r0 + 2]};
  for (int b = 0; b < bootstrap; ++b) {
    detail::PairMoments m;
    for (std::size_t k = 0; k < use.size(); ++k) {
      const Eigen::Index i = use[g() % use.size()];
      const double a[3] = {s[3 * i] - a0[0], s[3 * i + 1] - a0[1], s[3 * i + 2] - a0[2]};
      const double bb[3] = {t[3 * i] - b0[0], t[3 * i + 1] - b0[1], t[3 * i + 2] - b0[2]};
      m.add(a, bb);
    }
    const Eigen::Isometry3d Tb =
        m.solve(Eigen::Vector3d(a0[0], a0[1], a0[2]), Eigen::Vector3d(b0[0], b0[1], b0[2]));
    const Eigen::Matrix<double, 6, 1> x = motion_between(TA, A.inverse() * Tb * A);
    for (int k = 0; k < 6; ++k) par[static_cast<std::size_t>(k)].push_back(x[k]);
    angle.push_back(x.head<3>().norm() * 180.0 / 3.14159265358979323846);
    shift.push_back(x.tail<3>().norm());
  }
  const double tail = (1 - level) / 2;
  for (int k = 0; k < 6; ++k) {
    u.lower[k] = quantile(par[static_cast<std::size_t>(k)], tail);
    u.upper[k] = quantile(par[static_cast<std::size_t>(k)], 1 - tail);
  }
  u.rotation_deg = quantile(angle, level);
  u.translation_mm = quantile(shift, level);
}

}  // namespace

RigidUncertainty rigid_uncertainty(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                                   const std::vector<bool>* keep, const Eigen::Isometry3d& T,
                                   const Eigen::Isometry3d& A, int bootstrap, std::uint64_t seed,
                                   double level) {
  if (source.cols() != target.cols())
    throw std::invalid_argument("rigid_uncertainty: source and target differ in size");
  std::vector<Eigen::Index> use;
  reserve_huge(use, keep ? static_cast<std::size_t>(std::count(keep->begin(), keep->end(), true))
                         : static_cast<std::size_t>(source.cols()));
  for (Eigen::Index i = 0; i < source.cols(); ++i)
    if (!keep || (*keep)[static_cast<std::size_t>(i)]) use.push_back(i);
  if (use.size() < 3) throw std::invalid_argument("rigid_uncertainty: fewer than 3 pairs");
  RigidUncertainty u;
  u.n = use.size();
  u.bootstrap = bootstrap;
  u.seed = seed;
  u.level = level;

  covariance_at_solution(source, target, use, T, A, u);
  if (bootstrap > 0) bootstrap_intervals(source, target, use, T, A, u);
  return u;
}

}  // namespace coreg
