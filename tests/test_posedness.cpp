// Posedness (posedness.hpp): the closed-form uncertainties of a rigid fit against an independent
// numerical one (sigma^2 (J^T J)^-1 from finite differences of the residuals) and against the
// spread of the fitted rotation over seeded noise; the rejection floor; the similarity scale
// against a known one; and the shipped cell far inside the tolerances.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <filesystem>
#include <random>

#include "coreg/core/error.hpp"
#include "coreg/io/point_file.hpp"
#include "coreg/io/transform_file.hpp"
#include "coreg/registration/compensation.hpp"
#include "coreg/registration/estimation.hpp"
#include "coreg/registration/geometry.hpp"
#include "coreg/registration/pairs.hpp"
#include "coreg/registration/posedness.hpp"

namespace coreg {
namespace {

constexpr double kDeg = 180.0 / 3.14159265358979323846;

Eigen::Matrix3d exp_so3(const Eigen::Vector3d& w) {
  const double a = w.norm();
  return a == 0 ? Eigen::Matrix3d::Identity()
                : Eigen::AngleAxisd(a, w / a).toRotationMatrix();
}

// The 3n residuals T' s_i - t_i of T' = E(x) T, E(x) p = exp(w) p + v, x = (w, v).
Eigen::VectorXd residuals(const Eigen::Matrix3Xd& s, const Eigen::Matrix3Xd& t,
                          const Eigen::Isometry3d& T, const Eigen::Matrix<double, 6, 1>& x) {
  const Eigen::Matrix3d R = exp_so3(x.head<3>());
  Eigen::VectorXd r(3 * s.cols());
  for (Eigen::Index i = 0; i < s.cols(); ++i)
    r.segment<3>(3 * i) = R * (T * s.col(i)) + x.tail<3>() - t.col(i);
  return r;
}

// sigma^2 (J^T J)^-1 with J by central differences and sigma^2 = SSR / (3n - 6): the textbook
// covariance, computed without the closed form posedness.cpp uses.
Eigen::Matrix<double, 6, 6> numerical_covariance(const Eigen::Matrix3Xd& s,
                                                 const Eigen::Matrix3Xd& t,
                                                 const Eigen::Isometry3d& T) {
  const Eigen::Matrix<double, 6, 1> zero = Eigen::Matrix<double, 6, 1>::Zero();
  const Eigen::VectorXd r0 = residuals(s, t, T, zero);
  Eigen::MatrixXd J(r0.size(), 6);
  for (int k = 0; k < 6; ++k) {
    Eigen::Matrix<double, 6, 1> h = zero;
    h[k] = 1e-6;
    J.col(k) = (residuals(s, t, T, h) - residuals(s, t, T, -h)) / 2e-6;
  }
  const double sigma2 = r0.squaredNorm() / static_cast<double>(r0.size() - 6);
  return sigma2 * (J.transpose() * J).inverse();
}

struct Problem {
  Eigen::Matrix3Xd source, target;
};

// n points along x over `length` mm, `across` mm wide in y and z, mapped by a known T with
// Gaussian noise on the target.
Problem line_like(int n, double length, double across, double noise, std::uint64_t seed) {
  std::mt19937_64 g(seed);
  std::normal_distribution<double> N(0, 1);
  Problem p;
  p.source.resize(3, n);
  for (int i = 0; i < n; ++i)
    p.source.col(i) = Eigen::Vector3d(length * i / (n - 1), across * N(g), across * N(g)) +
                      Eigen::Vector3d(1500, -300, 200);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(10, -20, 5);
  p.target = T * p.source;
  for (Eigen::Index i = 0; i < p.target.cols(); ++i)
    p.target.col(i) += noise * Eigen::Vector3d(N(g), N(g), N(g));
  return p;
}

TEST(Posedness, MatchesTheNumericalCovarianceOfTheFit) {
  for (const double across : {0.01, 1.0, 100.0}) {
    const Problem p = line_like(12, 300, across, 0.05, 7);
    EstimationSettings es;
    es.method = Method::Kabsch;
    es.posedness.allow_ill_conditioned = true;
    const RegistrationResult r = estimate_rigid(p.source, p.target, es);
    ASSERT_TRUE(r.usable()) << r.detail;
    const Eigen::Matrix<double, 6, 6> C = numerical_covariance(p.source, p.target, r.T_target_source);
    // The rotation block does not depend on where the motion is taken about: its largest
    // eigenvalue is the worst-determined rotation.
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es3(C.topLeftCorner<3, 3>());
    const double rot_deg = std::sqrt(es3.eigenvalues()[2]) * kDeg;
    EXPECT_NEAR(r.posedness.rotation_deg / rot_deg, 1.0, 1e-5) << across;
    // E acts after T (in the target's frame); the weak axis is given in the source's.
    const Eigen::Vector3d axis = r.T_target_source.linear().transpose() * es3.eigenvectors().col(2);
    EXPECT_NEAR(std::fabs(r.posedness.weak_axis.dot(axis)), 1.0, 1e-6) << across;
    // The translation at the centroid c of the moved points: the same motion about c is
    // x -> exp(w)(x - c) + c + v_c with v_c = v + w x c = v - [c]x w, to first order.
    const Eigen::Vector3d c = (r.T_target_source * p.source).rowwise().mean();
    Eigen::Matrix3d cx;
    cx << 0, -c.z(), c.y(), c.z(), 0, -c.x(), -c.y(), c.x(), 0;
    Eigen::Matrix<double, 3, 6> A;
    A << -cx, Eigen::Matrix3d::Identity();
    const Eigen::Matrix3d Cc = A * C * A.transpose();
    for (int k = 0; k < 3; ++k)
      EXPECT_NEAR(std::sqrt(Cc(k, k)) / r.posedness.translation, 1.0, 1e-4) << across << " " << k;
  }
}

TEST(Posedness, PredictsTheSpreadOfTheFittedRotation) {
  // 300 seeded measurements of one near-collinear set: the rotation about the line varies as
  // the posedness says (1 sigma), within the sampling error of 300 trials (about 4 %).
  const Problem base = line_like(10, 100, 0.05, 0, 3);
  std::mt19937_64 g(11);
  std::normal_distribution<double> N(0, 1);
  EstimationSettings es;
  es.method = Method::Kabsch;
  es.posedness.allow_ill_conditioned = true;
  const RegistrationResult ref = estimate_rigid(base.source, base.target, es);
  std::vector<double> about_axis;
  double predicted = 0;
  for (int trial = 0; trial < 300; ++trial) {
    Eigen::Matrix3Xd t = base.target;
    for (Eigen::Index i = 0; i < t.cols(); ++i) t.col(i) += 0.01 * Eigen::Vector3d(N(g), N(g), N(g));
    const RegistrationResult r = estimate_rigid(base.source, t, es);
    ASSERT_TRUE(r.usable());
    const Eigen::AngleAxisd d(r.T_target_source.linear() * ref.T_target_source.linear().transpose());
    about_axis.push_back(d.angle() * d.axis().dot(ref.posedness.weak_axis) * kDeg);
    // The prediction at the true noise (the fit's own sigma scatters from trial to trial).
    predicted += r.posedness.rotation_deg * 0.01 / r.posedness.sigma_fit / 300;
  }
  double mean = 0, var = 0;
  for (double a : about_axis) mean += a / 300;
  for (double a : about_axis) var += (a - mean) * (a - mean) / 299;
  EXPECT_NEAR(std::sqrt(var) / predicted, 1.0, 0.12);
  EXPECT_GT(predicted, 1.0);  // the case is ill-conditioned at the default tolerance
}

TEST(Posedness, NearlyCollinearPairsAreIllConditionedGoodOnesAreNot) {
  // Four points on a 30 mm line, 2 um scatter: the rotation about the line is free.
  const Problem bad = line_like(4, 30, 0.002, 0.002, 5);
  EstimationSettings es;
  es.method = Method::Kabsch;
  const RegistrationResult r = estimate_rigid(bad.source, bad.target, es);
  ASSERT_TRUE(r.usable()) << r.detail;
  EXPECT_TRUE(r.posedness.ill_conditioned);
  EXPECT_GT(r.posedness.rotation_deg, 10);
  EXPECT_EQ(r.posedness.message.rfind("ill-conditioned: the rotation about (", 0), 0u)
      << r.posedness.message;
  EXPECT_THROW(require_well_posed(r.posedness, es.posedness), IllConditionedError);
  PosednessPolicy allow;
  allow.allow_ill_conditioned = true;
  EXPECT_NO_THROW(require_well_posed(r.posedness, allow));
  // A workspace-sized set with tracker noise: determined to thousandths of a degree.
  const Problem good = line_like(100, 500, 150, 0.02, 5);
  const RegistrationResult g = estimate_rigid(good.source, good.target, es);
  EXPECT_FALSE(g.posedness.ill_conditioned) << g.posedness.message;
  EXPECT_LT(g.posedness.rotation_deg, 1e-2);
  // Exact data do not make a weak geometry look determined: the noise floor (1 ppm of the
  // extent) is judged instead of the vanishing residuals.
  Problem exact;
  exact.source.resize(3, 3);
  exact.source << 0, 50, 100, 0, 0, 3e-4, 0, 0, 0;
  exact.target = exact.source.colwise() + Eigen::Vector3d(5, 0, 0);
  const RegistrationResult x = estimate_rigid(exact.source, exact.target, es);
  ASSERT_TRUE(x.usable()) << x.detail;
  EXPECT_LT(x.posedness.sigma_fit, 1e-9);
  EXPECT_NEAR(x.posedness.sigma, 1e-6 * x.posedness.extent, 1e-12);
  EXPECT_TRUE(x.posedness.ill_conditioned) << x.posedness.rotation_deg;
}

TEST(Posedness, RejectionBelowItsFloorGivesNoResult) {
  Problem p = line_like(100, 500, 150, 0.02, 21);
  EstimationSettings es;
  es.method = Method::Kabsch;
  es.rejection = parse_rejection("trimmed:0.03");
  const RegistrationResult r = estimate_rigid(p.source, p.target, es);
  EXPECT_EQ(r.termination, Termination::TooManyRejected);
  EXPECT_FALSE(r.usable());
  EXPECT_NE(r.detail.find("kept 3 of 100 pairs (3.0 %), fewer than its floor of 50"),
            std::string::npos)
      << r.detail;
  es.rejection.min_kept_fraction = 0.01;  // the user's own floor: 3 pairs are allowed then
  EXPECT_TRUE(estimate_rigid(p.source, p.target, es).usable());
  es.rejection = parse_rejection("trimmed:0.6");
  EXPECT_TRUE(estimate_rigid(p.source, p.target, es).usable());
}

TEST(Posedness, SimilarityScaleIsTheUnitRatio) {
  const Problem p = line_like(50, 400, 100, 0.01, 4);
  // 0.01 mm of noise over 400 mm: the scale to about 1e-5.
  EXPECT_NEAR(similarity_scale(p.source, p.target), 1.0, 1e-4);
  EXPECT_NEAR(similarity_scale(p.source / 1000, p.target), 1000.0, 1e-1);
  EXPECT_NEAR(similarity_scale(p.source, p.target * 0.98), 0.98, 1e-4);
  // Gross outliers in random directions hardly move it (they do not correlate with the
  // source).
  Problem o = p;
  std::mt19937_64 g(1);
  std::uniform_real_distribution<double> U(-30, 30);
  for (Eigen::Index i = 0; i < o.target.cols(); i += 3)
    o.target.col(i) += Eigen::Vector3d(U(g), U(g), U(g));
  EXPECT_NEAR(similarity_scale(o.source, o.target), 1.0, 0.01);
}

// The shipped cell, fitted by compensate's default (svd): far inside both tolerances, so the
// check cannot refuse it.
TEST(Posedness, TheShippedCellIsFarFromTheTolerances) {
  const std::string d = std::string(COREG_SOURCE_DIR) + "/datasets/paper-cell/";
  const PointSet t = read_points(d + "tool.csv", {});
  const PointSet w = read_points(d + "workpiece.csv", {});
  Pairs pairs = pair_points(t, w, PairBy::Id, false, "--tool", "--workpiece");
  const Eigen::Isometry3d S_T_B_T = read_transform(d + "tool_base.json");
  pairs.source = S_T_B_T.inverse() * pairs.source;
  pairs.target = S_T_B_T.inverse() * pairs.target;
  EstimationSettings es;
  const RegistrationResult r = estimate_rigid(pairs.source, pairs.target, es);
  ASSERT_TRUE(r.usable());
  EXPECT_FALSE(r.posedness.ill_conditioned);
  EXPECT_LT(r.posedness.rotation_deg, r.posedness.max_rotation_deg / 100);
  EXPECT_LT(r.posedness.translation, r.posedness.max_translation / 100);
  // The two robots' kinematic errors differ in scale by 0.07 %, 30 times inside the 2 % bound.
  EXPECT_NEAR(similarity_scale(pairs.source, pairs.target), 1.0, 1e-3);
}

}  // namespace
}  // namespace coreg
