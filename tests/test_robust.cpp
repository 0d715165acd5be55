// Robust kernels and measurement weights against independent solutions: each M-estimator's
// reweighted fit against Ceres minimising the kernel's own cost sum rho(r_i^2) (Ceres' Huber,
// Cauchy and Tukey losses, a Geman-McClure loss written here), the truncated least squares of gnc
// against the brute force over every subset of pairs, the weighted closed form against Ceres on
// the weighted residuals, the weighted uncertainty against the same pairs repeated, and the fit
// weighted by anisotropic measurement covariances against Ceres on the whitened residuals.
#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <gtest/gtest.h>

#include <cctype>
#include <random>

#include "coreg/core/error.hpp"
#include "coreg/registration/cloud.hpp"
#include "coreg/registration/estimation.hpp"
#include "coreg/registration/pairs.hpp"
#include "coreg/registration/robust.hpp"
#include "coreg/registration/uncertainty.hpp"
#include "coreg/registration/validation.hpp"
#include "coreg/registration/weighted.hpp"
#include "support/support.hpp"

namespace coreg {
namespace {

// Two fits agree: their rotations' entries within rot_tol and the pairs' centroid moved to within
// trans_tol (mm) by both (a translation far from the origin carries the rotation's round-off).
::testing::AssertionResult near_fit(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b,
                                    const Eigen::Matrix3Xd& s, double rot_tol, double trans_tol) {
  const Eigen::Vector3d c = s.rowwise().mean();
  const double dr = (a.linear() - b.linear()).cwiseAbs().maxCoeff();
  const double dt = (a * c - b * c).norm();
  if (dr <= rot_tol && dt <= trans_tol) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure()
         << "rotation entries " << dr << " apart (tolerance " << rot_tol
         << "), the centroid's images " << dt << " mm (tolerance " << trans_tol << ")";
}

// r_i = sqrt(w) (R(x) s + t - target), x = (rotation vector, translation).
struct PairResidual {
  Eigen::Vector3d s, t;
  double sqrt_w;
  template <class T>
  bool operator()(const T* x, T* r) const {
    const T p[3] = {T(s.x()), T(s.y()), T(s.z())};
    T q[3];
    ceres::AngleAxisRotatePoint(x, p, q);
    for (int k = 0; k < 3; ++k) r[k] = sqrt_w * (q[k] + x[3 + k] - t[k]);
    return true;
  }
};

// rho(s) = s K^2 / (K^2 + s): its weight rho'(s) = 1 / (1 + s/K^2)^2 is Geman-McClure's.
class GemanMcClureLoss : public ceres::LossFunction {
 public:
  explicit GemanMcClureLoss(double K) : k2_(K * K) {}
  void Evaluate(double s, double rho[3]) const override {
    const double d = k2_ + s;
    rho[0] = s * k2_ / d;
    rho[1] = k2_ * k2_ / (d * d);
    rho[2] = -2 * k2_ * k2_ / (d * d * d);
  }

 private:
  double k2_;
};

ceres::LossFunction* ceres_loss(RobustKernel k, double K) {
  switch (k) {
    case RobustKernel::Huber:
      return new ceres::HuberLoss(K);
    case RobustKernel::Cauchy:
      return new ceres::CauchyLoss(K);
    case RobustKernel::Tukey:
      return new ceres::TukeyLoss(K);
    case RobustKernel::GemanMcClure:
      return new GemanMcClureLoss(K);
    default:
      return nullptr;
  }
}

// The minimiser of sum rho(|T s_i - t_i|^2) (or of sum w_i |T s_i - t_i|^2) by Ceres from
// `start`, to the last digits it can reach.
Eigen::Isometry3d ceres_fit(const Eigen::Matrix3Xd& s, const Eigen::Matrix3Xd& t,
                            const Eigen::VectorXd& w, RobustKernel k, double K,
                            const Eigen::Isometry3d& start) {
  double x[6];
  const Eigen::AngleAxisd aa(start.linear());
  for (int i = 0; i < 3; ++i) x[i] = aa.angle() * aa.axis()[i], x[3 + i] = start.translation()[i];
  ceres::Problem problem;
  for (Eigen::Index i = 0; i < s.cols(); ++i)
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PairResidual, 3, 6>(
                                 new PairResidual{s.col(i), t.col(i), std::sqrt(w[i])}),
                             ceres_loss(k, K), x);
  ceres::Solver::Options o;
  o.linear_solver_type = ceres::DENSE_QR;
  o.function_tolerance = o.gradient_tolerance = 1e-30;
  o.parameter_tolerance = 1e-18;
  o.max_num_iterations = 500;
  ceres::Solver::Summary summary;
  ceres::Solve(o, &problem, &summary);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  const Eigen::Vector3d v(x[0], x[1], x[2]);
  T.linear() = Eigen::AngleAxisd(v.norm(), v.normalized()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(x[3], x[4], x[5]);
  return T;
}

// A small case: 14 pairs over +-100 mm, 0.05 mm noise, 3 of them moved 5 to 20 mm.
struct SmallCase {
  Eigen::Matrix3Xd s, t;
  Eigen::Isometry3d truth;
  explicit SmallCase(std::uint64_t seed, int n = 14, int outliers = 3) {
    std::mt19937_64 g(seed);
    truth = test::random_transform(g, 30, 50);
    s = test::random_points(g, n, 100);
    t = truth * s;
    for (Eigen::Index i = 0; i < n; ++i)
      for (int k = 0; k < 3; ++k) t(k, i) += 0.05 * test::uniform(g, -1.7, 1.7);
    for (Eigen::Index i = 0; i < outliers; ++i)
      t.col(i) += test::random_unit(g) * test::uniform(g, 5, 20);
  }
};

struct KernelCase {
  const char* spec;
  RobustKernel kernel;
};

class Kernels : public ::testing::TestWithParam<KernelCase> {};

TEST_P(Kernels, MatchCeresOnTheKernelsOwnCost) {
  for (std::uint64_t seed : {1, 2, 3}) {
    const SmallCase c(seed);
    const RobustSettings rs = parse_robust(GetParam().spec);
    ASSERT_EQ(rs.kernel, GetParam().kernel);
    const RobustFit f = fit_robust(c.s, c.t, rs);
    ASSERT_EQ(f.termination, Termination::Converged) << f.detail;
    const Eigen::Isometry3d ref = ceres_fit(c.s, c.t, Eigen::VectorXd::Ones(c.s.cols()), rs.kernel,
                                            rs.scale_mm, kabsch(c.s, c.t));
    // The fit is the weighted least squares of its own weights (the stationary point of sum
    // rho), solved apart by Ceres to 1e-9 mm; and Ceres on the kernel's cost lands there too (to
    // what that flat cost lets it resolve).
    Eigen::VectorXd w(c.s.cols());
    for (Eigen::Index i = 0; i < w.size(); ++i)
      w[i] = robust_weight(rs.kernel, (f.T * c.s.col(i) - c.t.col(i)).norm(), rs.scale_mm);
    const Eigen::Isometry3d wls = ceres_fit(c.s, c.t, w, RobustKernel::None, 0, kabsch(c.s, c.t));
    EXPECT_TRUE(near_fit(f.T, wls, c.s, 1e-11, 1e-9)) << GetParam().spec << " " << seed;
    EXPECT_TRUE(near_fit(f.T, ref, c.s, 1e-9, 1e-7)) << GetParam().spec << " " << seed;
    // The weights are those of the final residuals, and the outliers lost theirs.
    for (Eigen::Index i = 0; i < c.s.cols(); ++i)
      EXPECT_NEAR(f.weight[i],
                  robust_weight(rs.kernel, (f.T * c.s.col(i) - c.t.col(i)).norm(), rs.scale_mm),
                  1e-12);
    for (Eigen::Index i = 0; i < 3; ++i) EXPECT_LT(f.weight[i], 0.1) << GetParam().spec;
  }
}

INSTANTIATE_TEST_SUITE_P(Robust, Kernels,
                         ::testing::Values(KernelCase{"huber:0.1", RobustKernel::Huber},
                                           KernelCase{"cauchy:0.2", RobustKernel::Cauchy},
                                           KernelCase{"geman-mcclure:0.3",
                                                      RobustKernel::GemanMcClure},
                                           KernelCase{"tukey:3", RobustKernel::Tukey}),
                         [](const ::testing::TestParamInfo<KernelCase>& i) {
                           std::string name = i.param.spec;
                           for (char& ch : name)
                             if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
                           return name;
                         });

TEST(Robust, WeightedKabschMatchesCeresOnTheWeightedResiduals) {
  const SmallCase c(7, 20, 0);
  std::mt19937_64 g(8);
  Eigen::VectorXd w(c.s.cols());
  for (Eigen::Index i = 0; i < w.size(); ++i) w[i] = test::uniform(g, 0.05, 3);
  w[4] = 0;  // a pair of no weight takes no part
  const Eigen::Isometry3d T = weighted_kabsch(c.s, c.t, w);
  const Eigen::Isometry3d ref = ceres_fit(c.s, c.t, w, RobustKernel::None, 0, kabsch(c.s, c.t));
  EXPECT_TRUE(test::near_transform(T, ref, 1e-12, 1e-10));
  // Scaling every weight changes nothing; weights of 1 are kabsch.
  EXPECT_TRUE(test::near_transform(weighted_kabsch(c.s, c.t, 7.5 * w), T, 1e-13, 1e-11));
  EXPECT_TRUE(test::near_transform(weighted_kabsch(c.s, c.t, Eigen::VectorXd::Ones(w.size())),
                                   kabsch(c.s, c.t), 1e-13, 1e-11));
}

// The truncated least-squares optimum by brute force: every subset of at least 3 pairs fitted by
// least squares, the one of least cost sum min(r^2, K^2) (its fit is the optimum's).
Eigen::Isometry3d truncated_by_brute_force(const Eigen::Matrix3Xd& s, const Eigen::Matrix3Xd& t,
                                           double K) {
  const auto n = static_cast<int>(s.cols());
  double best = std::numeric_limits<double>::infinity();
  Eigen::Isometry3d T_best = Eigen::Isometry3d::Identity();
  for (std::uint32_t mask = 0; mask < (1u << n); ++mask) {
    if (__builtin_popcount(mask) < 3) continue;
    Eigen::VectorXd w(n);
    for (int i = 0; i < n; ++i) w[i] = (mask >> i) & 1u;
    const Eigen::Isometry3d T = weighted_kabsch(s, t, w);
    double cost = 0;
    for (int i = 0; i < n; ++i) cost += std::min((T * s.col(i) - t.col(i)).squaredNorm(), K * K);
    if (cost < best) best = cost, T_best = T;
  }
  return T_best;
}

TEST(Robust, GncFindsTheTruncatedLeastSquaresOptimumOfEverySubset) {
  for (std::uint64_t seed : {11, 12, 13, 14}) {
    const SmallCase c(seed, 12, 4);  // a third of the pairs moved 5 to 20 mm
    const RobustFit f = fit_robust(c.s, c.t, parse_robust("gnc:1"));
    ASSERT_EQ(f.termination, Termination::Converged) << f.detail;
    EXPECT_TRUE(test::near_transform(f.T, truncated_by_brute_force(c.s, c.t, 1), 1e-12, 1e-10))
        << seed;
    EXPECT_EQ(f.weight.head(4), Eigen::VectorXd::Zero(4)) << seed;
    EXPECT_EQ(f.weight.tail(8), Eigen::VectorXd::Ones(8)) << seed;
    // K from the data: the same pairs (their noise is 0.05 mm, the outliers 5 mm away at least).
    const RobustFit a = fit_robust(c.s, c.t, parse_robust("gnc"));
    EXPECT_EQ(a.weight, f.weight) << a.detail;
    EXPECT_GT(a.scale_mm, 0.05);
    EXPECT_LT(a.scale_mm, 1);
  }
}

TEST(Robust, EstimateRigidReportsTheLeftOutPairsAndRefusesMixtures) {
  const SmallCase c(21, 14, 3);
  EstimationSettings es;
  es.robust = parse_robust("gnc:1");
  const RegistrationResult r = estimate_rigid(c.s, c.t, es);
  ASSERT_TRUE(r.usable()) << r.detail;
  EXPECT_EQ(r.n_inliers(), 11u);
  ASSERT_EQ(r.rejected.size(), 3u);
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_EQ(r.rejected[k].index, k);
    EXPECT_NE(r.rejected[k].reason.find("weight 0.0000 under gnc:1 (K 1.0000 mm) at residual"),
              std::string::npos)
        << r.rejected[k].reason;
  }
  // The kept pairs' least-squares fit, as truncated least squares is.
  std::vector<bool> keep(14, true);
  keep[0] = keep[1] = keep[2] = false;
  EXPECT_TRUE(near_fit(r.T_target_source,
                       kabsch(select_columns(c.s, keep), select_columns(c.t, keep)), c.s, 1e-13,
                       1e-11));
  EXPECT_EQ(r.weight.size(), 14);
  es.method = Method::Svd;
  EXPECT_THROW(estimate_rigid(c.s, c.t, es), InputError);
  es.method = Method::Kabsch;
  es.rejection = parse_rejection("median:3");
  EXPECT_THROW(estimate_rigid(c.s, c.t, es), InputError);
  // A kernel that leaves fewer pairs than the floor, or fewer than 3, gives no result.
  es.rejection = {};
  es.rejection.min_kept_fraction = 0.9;
  const RegistrationResult floor = estimate_rigid(c.s, c.t, es);
  EXPECT_EQ(floor.termination, Termination::TooManyRejected);
  EXPECT_NE(floor.detail.find("the kernel (gnc:1) kept 11 of 14 pairs"), std::string::npos)
      << floor.detail;
  es.robust = parse_robust("gnc:1e-6");
  const RegistrationResult few = estimate_rigid(c.s, c.t, es);
  EXPECT_EQ(few.termination, Termination::TooFewCorrespondences);
  EXPECT_NE(few.detail.find("under --robust gnc:1e-06"), std::string::npos) << few.detail;
}

TEST(Robust, SpecsAreCheckedAndNamed) {
  EXPECT_EQ(robust_name(parse_robust("cauchy:2.5")), "cauchy:2.5");
  EXPECT_EQ(robust_name(parse_robust("gnc")), "gnc");
  EXPECT_EQ(robust_name(parse_robust("none")), "none");
  for (const char* bad : {"huber", "huber:0", "tukey:-1", "cauchy:x", "welsch:1", "gnc:inf"})
    EXPECT_THROW(parse_robust(bad), InputError) << bad;
}

TEST(Robust, WeightedUncertaintyIsThatOfThePairsRepeated) {
  // Integer weights are the pairs repeated: the normal matrix is the same, and sigma differs
  // only by its degrees of freedom (3n - 6 for n pairs against 3 sum(w) - 6 repeated).
  const SmallCase c(31, 30, 0);
  Eigen::VectorXd w(c.s.cols());
  std::vector<Eigen::Index> repeat;
  for (Eigen::Index i = 0; i < w.size(); ++i) {
    w[i] = static_cast<double>(1 + i % 3);
    for (int k = 0; k < w[i]; ++k) repeat.push_back(i);
  }
  const Eigen::Isometry3d T = weighted_kabsch(c.s, c.t, w);
  const Eigen::Isometry3d A = Eigen::Isometry3d::Identity();
  const RigidUncertainty u = rigid_uncertainty(c.s, c.t, nullptr, T, A, 0, 1, 0.95, &w);
  const RigidUncertainty r = rigid_uncertainty(c.s(Eigen::all, repeat), c.t(Eigen::all, repeat),
                                               nullptr, T, A, 0, 1, 0.95);
  const double n = static_cast<double>(w.size()), m = static_cast<double>(repeat.size());
  EXPECT_NEAR(u.sigma_mm * u.sigma_mm * (3 * n - 6), r.sigma_mm * r.sigma_mm * (3 * m - 6), 1e-15);
  const Eigen::Matrix<double, 6, 6> a = u.covariance / (u.sigma_mm * u.sigma_mm);
  const Eigen::Matrix<double, 6, 6> b = r.covariance / (r.sigma_mm * r.sigma_mm);
  EXPECT_LT((a - b).cwiseAbs().maxCoeff(), 1e-12 * b.cwiseAbs().maxCoeff());
  // Weights of 0 and 1 are the pairs of weight 1 alone.
  Eigen::VectorXd binary = (w.array() > 1.5).cast<double>();
  std::vector<bool> keep(static_cast<std::size_t>(w.size()));
  for (Eigen::Index i = 0; i < w.size(); ++i) keep[static_cast<std::size_t>(i)] = binary[i] > 0;
  const Eigen::Isometry3d Tb = weighted_kabsch(c.s, c.t, binary);
  const RigidUncertainty ub = rigid_uncertainty(c.s, c.t, &keep, Tb, A, 200, 3, 0.95, &binary);
  const RigidUncertainty uk = rigid_uncertainty(c.s, c.t, &keep, Tb, A, 200, 3, 0.95);
  EXPECT_DOUBLE_EQ(ub.sigma_mm, uk.sigma_mm);
  EXPECT_LT((ub.covariance - uk.covariance).cwiseAbs().maxCoeff(), 1e-18);
  EXPECT_DOUBLE_EQ(ub.rotation_deg, uk.rotation_deg);
  EXPECT_DOUBLE_EQ(ub.translation_mm, uk.translation_mm);
}

// r_i = L_i^T (R(x) s + t - target) with W_i = L_i L_i^T: the whitened residual.
struct WhitenedResidual {
  Eigen::Vector3d s, t;
  Eigen::Matrix3d Lt;
  template <class T>
  bool operator()(const T* x, T* r) const {
    const T p[3] = {T(s.x()), T(s.y()), T(s.z())};
    T q[3];
    ceres::AngleAxisRotatePoint(x, p, q);
    T d[3];
    for (int k = 0; k < 3; ++k) d[k] = q[k] + x[3 + k] - t[k];
    for (int k = 0; k < 3; ++k) r[k] = Lt(k, 0) * d[0] + Lt(k, 1) * d[1] + Lt(k, 2) * d[2];
    return true;
  }
};

// A tracker 3 m from a +-300 mm cloud, its range sigma 10 x its sigma across the line of sight
// (0.05 mm against 0.005 mm at 3 m: 1.67 urad); both points of a pair measured with noise drawn
// from their covariances.
struct TrackedCase {
  Eigen::Matrix3Xd s, t;
  PairCovariances cov;
  Eigen::Isometry3d truth;
  TrackedCase(std::uint64_t seed, int n) {
    std::mt19937_64 g(seed);
    TrackerUncertainty tracker;
    tracker.range_sigma_mm = 0.05;
    tracker.angle_sigma_urad = 0.005 / 3000 * 1e6;
    truth = test::random_transform(g, 1, 5);
    s = test::random_points(g, n, 300);
    s.row(0).array() += 3000;
    t = truth * s;
    for (Eigen::Index i = 0; i < n; ++i) {
      for (auto [side, list] : {std::pair{&s, &cov.source}, std::pair{&t, &cov.target}}) {
        const Eigen::Matrix3d S = tracker_covariance(side->col(i), tracker);
        list->push_back(S);
        Eigen::Vector3d z;
        for (int k = 0; k < 3; ++k) z[k] = test::normal(g);
        side->col(i) += Eigen::Matrix3d(S.llt().matrixL()) * z;
      }
    }
  }
};

TEST(Weighted, MahalanobisFitMatchesCeresOnTheWhitenedResiduals) {
  for (std::uint64_t seed : {41, 42, 43}) {
    const TrackedCase c(seed, 40);
    const MahalanobisFit f = fit_mahalanobis(c.s, c.t, c.cov);
    ASSERT_EQ(f.termination, Termination::Converged) << f.detail;
    // Ceres on r^T W r with W = (R S R^T + T)^-1 at the fit's rotation, from kabsch's answer.
    double x[6];
    const Eigen::Isometry3d start = kabsch(c.s, c.t);
    const Eigen::AngleAxisd aa(start.linear());
    for (int k = 0; k < 3; ++k) x[k] = aa.angle() * aa.axis()[k], x[3 + k] = start.translation()[k];
    ceres::Problem problem;
    const Eigen::Matrix3d R = f.T.linear();
    for (Eigen::Index i = 0; i < c.s.cols(); ++i) {
      const auto k = static_cast<std::size_t>(i);
      const Eigen::Matrix3d W = (R * c.cov.source[k] * R.transpose() + c.cov.target[k]).inverse();
      const Eigen::Matrix3d Lt = Eigen::Matrix3d(W.llt().matrixL()).transpose();
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<WhitenedResidual, 3, 6>(
                                   new WhitenedResidual{c.s.col(i), c.t.col(i), Lt}),
                               nullptr, x);
    }
    ceres::Solver::Options o;
    o.linear_solver_type = ceres::DENSE_QR;
    o.function_tolerance = o.gradient_tolerance = 1e-30;
    o.parameter_tolerance = 1e-18;
    ceres::Solver::Summary summary;
    ceres::Solve(o, &problem, &summary);
    Eigen::Isometry3d ref = Eigen::Isometry3d::Identity();
    const Eigen::Vector3d v(x[0], x[1], x[2]);
    ref.linear() = Eigen::AngleAxisd(v.norm(), v.normalized()).toRotationMatrix();
    ref.translation() = Eigen::Vector3d(x[3], x[4], x[5]);
    EXPECT_TRUE(near_fit(f.T, ref, c.s, 1e-12, 1e-9)) << seed;
  }
}

TEST(Weighted, AnisotropicCovariancesBringTheFitCloserToTheTruth) {
  // Over 20 seeds the weighted fit is nearer the truth than the unweighted one, in the mean and
  // in most seeds, and its deviation of unit weight says the covariances are right (about 1).
  double weighted = 0, plain = 0;
  int better = 0;
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    const TrackedCase c(seed, 100);
    EstimationSettings es;
    const RegistrationResult w = estimate_rigid(c.s, c.t, es, &c.cov);
    const RegistrationResult u = estimate_rigid(c.s, c.t, es);
    ASSERT_TRUE(w.usable()) << w.detail;
    // The error as the farthest point of the cloud is moved by it (mm).
    const auto error = [&](const Eigen::Isometry3d& T) {
      return ((T * c.s) - (c.truth * c.s)).colwise().norm().maxCoeff();
    };
    weighted += error(w.T_target_source);
    plain += error(u.T_target_source);
    better += error(w.T_target_source) < error(u.T_target_source);
    const RigidUncertainty ru = rigid_uncertainty(c.s, c.t, nullptr, c.cov, w.T_target_source,
                                                  Eigen::Isometry3d::Identity(), 0, 1);
    EXPECT_GT(ru.unit_weight_sd, 0.8) << seed;
    EXPECT_LT(ru.unit_weight_sd, 1.2) << seed;
  }
  EXPECT_LT(weighted, 0.6 * plain);
  EXPECT_GE(better, 15);
}

TEST(Weighted, CovariancesAreCheckedAndTheTrackerModelHasItsShape) {
  TrackerUncertainty t;
  t.range_sigma_mm = 0.02;
  t.angle_sigma_urad = 5;
  const Eigen::Matrix3d S = tracker_covariance(Eigen::Vector3d(0, 4000, 0), t);
  EXPECT_NEAR(S(1, 1), 0.02 * 0.02, 1e-18);  // along the line of sight
  EXPECT_NEAR(S(0, 0), 0.02 * 0.02, 1e-18);  // 4 m x 5 urad = 0.02 mm across
  EXPECT_NEAR(S(2, 2), 0.02 * 0.02, 1e-18);
  EXPECT_NEAR(S(0, 1), 0, 1e-18);
  EXPECT_THROW(parse_tracker_uncertainty("0.01", "--tracker-uncertainty"), InputError);
  EXPECT_THROW(parse_tracker_uncertainty("0,5", "--tracker-uncertainty"), InputError);
  PairCovariances c;
  c.source = {Eigen::Matrix3d::Identity(), Eigen::Matrix3d::Zero()};
  c.target = {Eigen::Matrix3d::Identity(), Eigen::Matrix3d::Zero()};
  EXPECT_THROW(c.validate(2), InputError);  // the second pair has no uncertainty at all
  c.source[1] = -Eigen::Matrix3d::Identity();
  EXPECT_THROW(c.validate(2), InputError);
  EXPECT_THROW(c.validate(3), InputError);
}

TEST(Robust, IcpWeighsItsCorrespondencesByTheKernel) {
  // A wavy surface of 3,000 points; the source a copy moved by a small T, a quarter of it lifted
  // 20 to 40 mm off the surface (clutter that pairs with nothing true). Plain ICP is pulled by
  // the clutter, ICP with tukey:3 lets it go.
  std::mt19937_64 g(9);
  Eigen::Matrix3Xd target(3, 3000);
  for (Eigen::Index i = 0; i < target.cols(); ++i) {
    const double x = test::uniform(g, -200, 200), y = test::uniform(g, -200, 200);
    target.col(i) << x, y, 20 * std::sin(x / 40) * std::cos(y / 55);
  }
  Eigen::Isometry3d truth = Eigen::Isometry3d::Identity();
  truth.linear() = Eigen::AngleAxisd(0.02, Eigen::Vector3d(0.3, -0.5, 0.8).normalized()).matrix();
  truth.translation() << 3, -2, 1.5;
  Eigen::Matrix3Xd source = truth.inverse() * target;
  for (Eigen::Index i = 0; i < source.cols(); i += 4) source(2, i) += test::uniform(g, 20, 40);
  CloudSettings cs;
  cs.max_iterations = 100;
  const Eigen::Matrix3Xd none;
  const CloudResult plain =
      register_clouds(source, none, target, none, Eigen::Isometry3d::Identity(), cs);
  cs.robust = parse_robust("tukey:3");
  const CloudResult robust =
      register_clouds(source, none, target, none, Eigen::Isometry3d::Identity(), cs);
  ASSERT_TRUE(robust.usable()) << robust.detail;
  const TransformError p = transform_error(plain.T_target_source, truth);
  const TransformError r = transform_error(robust.T_target_source, truth);
  EXPECT_LT(r.translation_mm, 0.05) << r.rotation_deg;
  EXPECT_LT(r.rotation_deg, 0.01);
  EXPECT_GT(p.translation_mm, 1.0) << p.rotation_deg;
  // A K below every correspondence's distance leaves no weight: no step, and it says so.
  cs.robust = parse_robust("tukey:0.001");
  const CloudResult starved =
      register_clouds(source, none, target, none, Eigen::Isometry3d::Identity(), cs);
  EXPECT_EQ(starved.termination, Termination::TooFewCorrespondences) << starved.detail;
  cs.robust = parse_robust("gnc");
  EXPECT_THROW(cs.validate(), InputError);
  cs.robust = parse_robust("tukey:3");
  cs.method = CloudMethod::Gicp;
  EXPECT_THROW(cs.validate(), InputError);
}

}  // namespace
}  // namespace coreg
