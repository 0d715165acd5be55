#include "coreg/registration/weighted.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "coreg/core/error.hpp"
#include "coreg/io/text_table.hpp"
#include "coreg/registration/estimation.hpp"
#include "skew.hpp"

namespace coreg {
namespace {

using detail::skew;

// Finite, symmetric and positive semi-definite (LDLT's D not negative): cheap for a million.
bool is_covariance(const Eigen::Matrix3d& S) {
  if (!S.allFinite() || (S - S.transpose()).cwiseAbs().maxCoeff() > 1e-12 * S.norm()) return false;
  const Eigen::LDLT<Eigen::Matrix3d> ldlt(S);
  return ldlt.info() == Eigen::Success && ldlt.vectorD().minCoeff() >= 0;
}

void check_side(const std::vector<Eigen::Matrix3d>& side, std::size_t n, const char* which) {
  if (side.empty()) return;
  if (side.size() != n)
    throw InputError(std::string("the ") + which + " covariances: " + std::to_string(side.size()) +
                     " for " + std::to_string(n) + " pairs");
  for (std::size_t i = 0; i < n; ++i)
    if (!is_covariance(side[i]))
      throw InputError(std::string("the ") + which + " covariance of pair " +
                       std::to_string(i + 1) +
                       " is not a finite symmetric positive semi-definite matrix");
}

bool positive_definite(const std::vector<Eigen::Matrix3d>& side, std::size_t i) {
  return !side.empty() && Eigen::LLT<Eigen::Matrix3d>(side[i]).info() == Eigen::Success;
}

// The pair's covariance of r = T s - t: R S R^T + T (a side without covariances adds nothing).
Eigen::Matrix3d residual_covariance(const PairCovariances& c, std::size_t i,
                                    const Eigen::Matrix3d& R) {
  Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
  if (!c.source.empty()) S += R * c.source[i] * R.transpose();
  if (!c.target.empty()) S += c.target[i];
  return S;
}

}  // namespace

void PairCovariances::validate(std::size_t n) const {
  check_side(source, n, "source");
  check_side(target, n, "target");
  if (empty()) throw InputError("no measurement covariances given for a weighted fit");
  // One side positive definite keeps R S R^T + T positive definite at every rotation R.
  for (std::size_t i = 0; i < n; ++i)
    if (!positive_definite(source, i) && !positive_definite(target, i))
      throw InputError("pair " + std::to_string(i + 1) +
                       ": neither measurement's covariance is positive definite (a zero sigma on "
                       "both): a direction without uncertainty would get infinite weight");
}

PairCovariances PairCovariances::select(const std::vector<bool>& keep) const {
  PairCovariances out;
  for (std::size_t i = 0; i < keep.size(); ++i) {
    if (!keep[i]) continue;
    if (!source.empty()) out.source.push_back(source[i]);
    if (!target.empty()) out.target.push_back(target[i]);
  }
  return out;
}

PairCovariances PairCovariances::rotated(const Eigen::Matrix3d& R) const {
  PairCovariances out = *this;
  for (auto* side : {&out.source, &out.target})
    for (Eigen::Matrix3d& S : *side) S = R * S * R.transpose();
  return out;
}

TrackerUncertainty parse_tracker_uncertainty(const std::string& spec, const std::string& flag) {
  const std::size_t comma = spec.find(',');
  TextFormat f;
  f.decimal = Decimal::Point;
  if (comma == std::string::npos || spec.find(',', comma + 1) != std::string::npos)
    throw InputError(flag + " " + quote_text(spec) +
                     ": expected R,A (range sigma in mm, angle sigma in micro-radians)");
  TrackerUncertainty t;
  t.range_sigma_mm = parse_number(spec.substr(0, comma), f, flag, 0, "R");
  t.angle_sigma_urad = parse_number(spec.substr(comma + 1), f, flag, 0, "A");
  if (!(t.range_sigma_mm > 0) || !(t.angle_sigma_urad > 0))
    throw InputError(flag + " " + spec +
                     ": both sigmas must be > 0 (a zero sigma is infinite "
                     "weight)");
  return t;
}

Eigen::Matrix3d tracker_covariance(const Eigen::Vector3d& p, const TrackerUncertainty& t) {
  const Eigen::Vector3d d = p - t.origin;
  const double range = d.norm();
  const double across = range * t.angle_sigma_urad * 1e-6;
  if (!(range > 0)) return Eigen::Matrix3d::Identity() * (t.range_sigma_mm * t.range_sigma_mm);
  const Eigen::Vector3d u = d / range;
  const Eigen::Matrix3d along = u * u.transpose();
  return t.range_sigma_mm * t.range_sigma_mm * along +
         across * across * (Eigen::Matrix3d::Identity() - along);
}

Eigen::Matrix<double, 6, 6> mahalanobis_normal(const Eigen::Matrix3Xd& source,
                                               const PairCovariances& cov,
                                               const Eigen::Isometry3d& T,
                                               const Eigen::Vector3d& about, const double* counts) {
  // r(E T) ~ r + [-[x]x, I] (w, v) with x = T s - about: the motion about `about`.
  Eigen::Matrix<double, 6, 6> N = Eigen::Matrix<double, 6, 6>::Zero();
  const Eigen::Matrix3d R = T.linear();
  for (Eigen::Index i = 0; i < source.cols(); ++i) {
    const double c = counts ? counts[i] : 1.0;
    if (c == 0) continue;
    const Eigen::Matrix3d W = residual_covariance(cov, static_cast<std::size_t>(i), R).inverse();
    Eigen::Matrix<double, 3, 6> J;
    J.leftCols<3>() = -skew(T * source.col(i) - about);
    J.rightCols<3>().setIdentity();
    N.noalias() += c * J.transpose() * W * J;
  }
  return N;
}

void gauss_newton_terms(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                        const PairCovariances& cov, const Eigen::Isometry3d& T,
                        const Eigen::Vector3d& about, Eigen::Index i0, Eigen::Index len,
                        double* out) {
  const Eigen::Matrix3d R = T.linear();
  for (Eigen::Index k = 0; k < len; ++k) {
    const Eigen::Index i = i0 + k;
    const Eigen::Matrix3d W = residual_covariance(cov, static_cast<std::size_t>(i), R).inverse();
    const Eigen::Vector3d q = T * source.col(i);
    Eigen::Matrix<double, 3, 6> J;
    J.leftCols<3>() = -skew(q - about);
    J.rightCols<3>().setIdentity();
    const Eigen::Matrix<double, 6, 6> N = J.transpose() * W * J;
    const Eigen::Matrix<double, 6, 1> g = J.transpose() * (W * (q - target.col(i)));
    double* o = out + kGaussNewtonTerms * k;
    for (int r = 0, at = 0; r < 6; ++r)
      for (int c = r; c < 6; ++c) o[at++] = N(r, c);
    for (int r = 0; r < 6; ++r) o[21 + r] = g[r];
  }
}

Eigen::Isometry3d gauss_newton_update(const double* sums, const Eigen::Isometry3d& T,
                                      const Eigen::Vector3d& about) {
  Eigen::Matrix<double, 6, 6> N;
  for (int r = 0, at = 0; r < 6; ++r)
    for (int c = r; c < 6; ++c) N(r, c) = N(c, r) = sums[at++];
  const Eigen::Matrix<double, 6, 1> g = Eigen::Map<const Eigen::Matrix<double, 6, 1>>(sums + 21);
  const Eigen::Matrix<double, 6, 1> x = -N.ldlt().solve(g);
  const Eigen::Vector3d w = x.head<3>();
  Eigen::Isometry3d E = Eigen::Isometry3d::Identity();
  if (w.norm() > 0) E.linear() = Eigen::AngleAxisd(w.norm(), w / w.norm()).toRotationMatrix();
  // E x = exp(w) (x - about) + about + v.
  E.translation() = about - E.linear() * about + x.tail<3>();
  return E * T;
}

namespace {

// One Gauss-Newton step for the motion about the moved source's centroid, with the weights of
// T's rotation: the pairs' terms summed (each `counts` times), then the update.
Eigen::Isometry3d gauss_newton_step(const Eigen::Matrix3Xd& s, const Eigen::Matrix3Xd& t,
                                    const PairCovariances& cov, const double* counts,
                                    const Eigen::Isometry3d& T) {
  const Eigen::Vector3d about = T * Eigen::Vector3d(s.rowwise().mean());
  double sums[kGaussNewtonTerms] = {};
  double terms[kGaussNewtonTerms];
  for (Eigen::Index i = 0; i < s.cols(); ++i) {
    const double c = counts ? counts[i] : 1.0;
    if (c == 0) continue;
    gauss_newton_terms(s, t, cov, T, about, i, 1, terms);
    for (int k = 0; k < kGaussNewtonTerms; ++k) sums[k] += c * terms[k];
  }
  return gauss_newton_update(sums, T, about);
}

}  // namespace

Eigen::VectorXd mahalanobis_distances(const Eigen::Matrix3Xd& source,
                                      const Eigen::Matrix3Xd& target, const PairCovariances& cov,
                                      const Eigen::Isometry3d& T) {
  Eigen::VectorXd d(source.cols());
  for (Eigen::Index i = 0; i < source.cols(); ++i) {
    const Eigen::Vector3d r = T * source.col(i) - target.col(i);
    const Eigen::Matrix3d W =
        residual_covariance(cov, static_cast<std::size_t>(i), T.linear()).inverse();
    d[i] = std::sqrt(r.dot(W * r));
  }
  return d;
}

MahalanobisFit fit_mahalanobis(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                               const PairCovariances& cov, const double* counts,
                               const Eigen::Isometry3d* start, int max_iterations) {
  if (source.cols() != target.cols())
    throw std::invalid_argument("fit_mahalanobis: source and target differ in size");
  MahalanobisFit f;
  f.T = start ? *start : kabsch(source, target);
  const Eigen::Vector3d centroid = source.rowwise().mean();
  const double extent = (source.colwise() - centroid).colwise().norm().maxCoeff();
  const double tolerance = std::max(1e-12 * extent, 1e-9);
  f.termination = Termination::MaxIterations;
  for (f.iterations = 1; f.iterations <= max_iterations; ++f.iterations) {
    const Eigen::Isometry3d next = gauss_newton_step(source, target, cov, counts, f.T);
    const Eigen::AngleAxisd turn(next.linear() * f.T.linear().transpose());
    const double step = (next * centroid - f.T * centroid).norm() + std::abs(turn.angle()) * extent;
    f.T = next;
    if (!f.T.matrix().allFinite()) {
      f.termination = Termination::Failed;
      f.detail = "the weighted fit's step is not finite: the covariances do not determine it";
      return f;
    }
    if (step <= tolerance) {
      f.termination = Termination::Converged;
      break;
    }
  }
  f.iterations = std::min(f.iterations, max_iterations);
  f.distance = mahalanobis_distances(source, target, cov, f.T);
  f.chi2 = 0;
  for (Eigen::Index i = 0; i < source.cols(); ++i)
    f.chi2 += (counts ? counts[i] : 1.0) * f.distance[i] * f.distance[i];
  char buf[160];
  std::snprintf(buf, sizeof buf, "%s after %d Gauss-Newton steps (chi2 %.6g)",
                f.termination == Termination::Converged
                    ? "weighted by the measurements' covariances: converged"
                    : "weighted by the measurements' covariances: still moving at the cap",
                f.iterations, f.chi2);
  f.detail = buf;
  return f;
}

}  // namespace coreg
