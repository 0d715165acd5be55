// The uncertainty of a rigid fit (registration/uncertainty.hpp) against the spread of the
// estimates themselves: seeded trials with Gaussian noise of known size on known transforms.
#include <Eigen/Geometry>
#include <random>

#include "coreg/registration/estimation.hpp"
#include "coreg/registration/uncertainty.hpp"
#include "coreg/registration/validation.hpp"
#include "support/support.hpp"

namespace coreg {
namespace {

// Over 400 trials (200 points in a 600 mm box, noise 0.05 mm a coordinate) the covariance from
// the fit is the trials' own covariance of the estimate (each standard deviation within 10 %),
// and the 90 % bootstrap intervals (300 resamples) contain the truth in about 90 % of the trials
// (binomial sd 1.5 % each; 86.5 to 91 % here, 85 to 88.5 % with 40 points, where the percentile
// bootstrap's small-sample narrowness shows), for T itself and for a conjugate inverse(A) T A.
TEST(Uncertainty, CovarianceAndBootstrapHoldTheirShare) {
  std::mt19937_64 g(31);
  std::normal_distribution<double> noise(0, 0.05);  // the test's own numbers; any spread works
  const Eigen::Isometry3d truth = test::random_transform(g, 30, 200);
  const Eigen::Isometry3d A = test::random_transform(g, 120, 1500);
  const Eigen::Matrix3Xd src = test::random_points(g, 200, 300);
  for (const bool conj : {false, true}) {
    const Eigen::Isometry3d Au = conj ? A : Eigen::Isometry3d::Identity();
    const Eigen::Isometry3d truth_c = Au.inverse() * truth * Au;
    const int trials = 400;
    std::vector<Eigen::Matrix<double, 6, 1>> err;
    Eigen::Matrix<double, 6, 6> predicted = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> inside = Eigen::Matrix<double, 6, 1>::Zero();
    double sigma = 0;
    for (int t = 0; t < trials; ++t) {
      Eigen::Matrix3Xd dst = truth * src;
      for (Eigen::Index i = 0; i < dst.size(); ++i) dst.data()[i] += noise(g);
      const Eigen::Isometry3d est = kabsch(src, dst, 1);
      const RigidUncertainty u =
          rigid_uncertainty(src, dst, nullptr, est, Au, 300, static_cast<std::uint64_t>(t), 0.9);
      ASSERT_EQ(u.n, 200u);
      const Eigen::Isometry3d est_c = Au.inverse() * est * Au;
      // The motion from the estimate to the truth, where the bootstrap's spread should hold it.
      const Eigen::Matrix<double, 6, 1> x = motion_between(est_c, truth_c);
      err.push_back(motion_between(truth_c, est_c));
      predicted += u.covariance / trials;
      sigma += u.sigma_mm / trials;
      for (int k = 0; k < 6; ++k) inside[k] += (-x[k] >= u.lower[k] && -x[k] <= u.upper[k]) ? 1 : 0;
    }
    Eigen::Matrix<double, 6, 6> empirical = Eigen::Matrix<double, 6, 6>::Zero();
    for (const auto& e : err) empirical += e * e.transpose() / trials;
    EXPECT_NEAR(sigma, 0.05, 0.003) << conj;
    EXPECT_NEAR(inside.mean() / trials, 0.9, 0.025) << conj;
    for (int k = 0; k < 6; ++k) {
      EXPECT_NEAR(std::sqrt(predicted(k, k) / empirical(k, k)), 1.0, 0.1) << conj << " " << k;
      EXPECT_NEAR(inside[k] / trials, 0.9, 0.05) << conj << " " << k;
    }
  }
  // Too few pairs.
  EXPECT_THROW(
      rigid_uncertainty(Eigen::Matrix3Xd::Zero(3, 2), Eigen::Matrix3Xd::Zero(3, 2), nullptr,
                        Eigen::Isometry3d::Identity(), Eigen::Isometry3d::Identity(), 10, 1),
      std::invalid_argument);
}

// At 20,000 pairs the Poisson bootstrap (each pair weighed by a Poisson(1) count) is the
// covariance: its 95 % intervals are +-1.96 standard deviations of the fit's own covariance
// (each half-width within 8 %: the Monte-Carlo error of a 2.5 % quantile of 1,000 resamples is
// about 3 %), centred on the estimate; the pairs left out by `keep` take no part (all kept
// but the corrupted ones give the same intervals as the clean set alone).
TEST(Uncertainty, PoissonBootstrapIsTheCovarianceAtLargeN) {
  std::mt19937_64 g(7);
  std::normal_distribution<double> noise(0, 0.05);
  const Eigen::Isometry3d truth = test::random_transform(g, 30, 200);
  const Eigen::Matrix3Xd src = test::random_points(g, 20000, 400);
  Eigen::Matrix3Xd dst = truth * src;
  for (Eigen::Index i = 0; i < dst.size(); ++i) dst.data()[i] += noise(g);
  const Eigen::Isometry3d est = kabsch(src, dst, 1);
  const RigidUncertainty u =
      rigid_uncertainty(src, dst, nullptr, est, Eigen::Isometry3d::Identity(), 1000, 5);
  for (int k = 0; k < 6; ++k) {
    const double half = 0.5 * (u.upper[k] - u.lower[k]), mid = 0.5 * (u.upper[k] + u.lower[k]);
    EXPECT_NEAR(half / (1.959964 * u.std_dev[k]), 1.0, 0.08) << k;
    EXPECT_LT(std::abs(mid), 0.15 * half) << k;
  }
  Eigen::Matrix3Xd src2(3, 20100), dst2(3, 20100);
  src2 << src, Eigen::Matrix3Xd::Constant(3, 100, 1.0);
  dst2 << dst, Eigen::Matrix3Xd::Constant(3, 100, 900.0);
  std::vector<bool> keep(20100, true);
  for (std::size_t i = 20000; i < keep.size(); ++i) keep[i] = false;
  const RigidUncertainty v =
      rigid_uncertainty(src2, dst2, &keep, est, Eigen::Isometry3d::Identity(), 1000, 5);
  EXPECT_EQ(v.lower, u.lower);
  EXPECT_EQ(v.upper, u.upper);
}

// Held-out folds of a closed-form fit come from the total sums less each fold's: the same as a
// refit of every fold's training pairs by Eigen's Umeyama (to 1e-9 mm), on
// points 2 m from the origin so that the sums' digits matter; a fold left with fewer than 3
// pairs fails and says so.
TEST(Uncertainty, FoldsBySubtractionAreTheRefits) {
  std::mt19937_64 g(11);
  std::normal_distribution<double> noise(0, 0.05);
  const Eigen::Isometry3d truth = test::random_transform(g, 30, 200);
  Eigen::Matrix3Xd src = test::random_points(g, 3000, 400);
  src.colwise() += Eigen::Vector3d(2000, -1500, 800);
  Eigen::Matrix3Xd dst = truth * src;
  for (Eigen::Index i = 0; i < dst.size(); ++i) dst.data()[i] += noise(g);
  EstimationSettings es;
  es.method = Method::Svd;
  const CrossValidation cv = cross_validate(src, dst, es, 5, 3);
  ASSERT_EQ(cv.failed, 0);
  const std::vector<int> fold = make_folds(3000, 5, 3);
  for (int f = 0; f < 5; ++f) {
    std::vector<Eigen::Index> train, test;
    for (Eigen::Index i = 0; i < 3000; ++i)
      (fold[static_cast<std::size_t>(i)] == f ? test : train).push_back(i);
    // Eigen's Umeyama on the fold's training pairs: an estimator that shares no code with coreg's.
    const Eigen::Matrix3Xd s_f = src(Eigen::all, train), t_f = dst(Eigen::all, train);
    const Eigen::Isometry3d T(Eigen::umeyama(s_f, t_f, false));
    for (Eigen::Index i : test) {
      EXPECT_NEAR(cv.residual_mm[i], (T * src.col(i) - dst.col(i)).norm(), 1e-9) << i;
      EXPECT_LT((cv.source_residual.col(i) - (src.col(i) - T.inverse() * dst.col(i))).norm(), 1e-9);
    }
  }
  const CrossValidation tiny = cross_validate(src.leftCols(3), dst.leftCols(3), es, 3, 1);
  EXPECT_EQ(tiny.failed, 3);
  for (Eigen::Index i = 0; i < 3; ++i) {  // a failed fold predicts nothing
    EXPECT_TRUE(std::isnan(tiny.residual_mm[i])) << i;
    EXPECT_TRUE(tiny.source_residual.col(i).array().isNaN().all()) << i;
  }
  EXPECT_NE(tiny.detail.find("fewer than 3 pairs"), std::string::npos) << tiny.detail;
}

}  // namespace
}  // namespace coreg
