// Property tests of the rigid estimators (kabsch, svd, dq, lm, icp), rejection and statistics.
#include <algorithm>
#include <map>
#include <numeric>
#include <random>

#include "coreg/core/error.hpp"
#include "coreg/io/text_table.hpp"
#include "coreg/registration/compensation.hpp"
#include "coreg/registration/cloud.hpp"
#include "coreg/registration/estimation.hpp"
#include "coreg/registration/pairs.hpp"
#include "coreg/registration/statistics.hpp"
#include "support/support.hpp"

namespace coreg {
namespace {

using test::near_transform;

EstimationSettings with(Method m) {
  EstimationSettings s;
  s.method = m;
  return s;
}

// Closed forms: noise-free pairs with any rotation up to 180 deg and 3 to 10,000 pairs give the
// transform back to 1e-9 (points within 500 mm: 1e-9 mm is 1e-12 relative, 4000 x round-off).
TEST(Estimation, ClosedFormsRecoverRandomTransforms) {
  std::mt19937_64 g(20240101);
  for (const Method m : {Method::Kabsch, Method::Svd, Method::DualQuaternion}) {
    for (const Eigen::Index n : {3, 4, 10, 100, 1000, 10000}) {
      for (int trial = 0; trial < 20; ++trial) {
        const Eigen::Isometry3d T = test::random_transform(g, trial == 0 ? 180.0 : 179.9, 1000);
        const Eigen::Matrix3Xd s = test::random_points(g, n, 500);
        const RegistrationResult r = estimate_rigid(s, T * s, with(m));
        ASSERT_EQ(r.termination, Termination::Converged)
            << method_name(m) << " n=" << n << r.detail;
        EXPECT_TRUE(near_transform(r.T_target_source, T, 1e-9, 1e-9))
            << method_name(m) << " n=" << n << " trial " << trial;
        EXPECT_LT(r.rms_inliers_mm, 1e-9);
      }
    }
  }
}

// PCL's LM (with coreg's scaled rigid warp) is a local method started at identity: rotations up
// to 90 deg, at least 6 pairs; noise-free it gets to within its tolerance of 1e-7 mm.
TEST(Estimation, LmRecoversRandomTransforms) {
  std::mt19937_64 g(20240102);
  for (const Eigen::Index n : {6, 10, 1000}) {
    for (int trial = 0; trial < 10; ++trial) {
      const Eigen::Isometry3d T = test::random_transform(g, 90, 1000);
      const Eigen::Matrix3Xd s = test::random_points(g, n, 500);
      const RegistrationResult r = estimate_rigid(s, T * s, with(Method::Lm));
      ASSERT_TRUE(r.usable()) << r.detail;
      EXPECT_EQ(r.termination, Termination::Converged) << r.detail;
      EXPECT_TRUE(near_transform(r.T_target_source, T, 1e-9, 2e-7)) << "n=" << n << " " << r.detail;
    }
  }
}

// 1e6 mm from the origin (a tracker's frame far from the cell), every estimator keeps one part
// in a billion: each point lands within 1e-9 of its distance from the origin (here 2.3e-3 mm;
// double round-off of the coordinates alone is 5e-10 mm), the rotation within 1e-9 rad.
TEST(Estimation, FarFromTheOriginToOnePartInABillion) {
  std::mt19937_64 g(20261215);
  const Eigen::Vector3d far(1e6, -2e6, 5e5);
  for (const Method m :
       {Method::Kabsch, Method::Svd, Method::DualQuaternion, Method::Lm, Method::Icp}) {
    for (const Eigen::Index n : {6, 50, 2000}) {
      for (int trial = 0; trial < 5; ++trial) {
        // The motion of a cell: a few degrees and millimetres about the far centre.
        Eigen::Isometry3d T = test::random_transform(g, m == Method::Icp ? 0.5 : 30, 20);
        T.translation() += far - T.linear() * far;
        const Eigen::Matrix3Xd s = test::random_points(g, n, 500).colwise() + far;
        const Eigen::Matrix3Xd t = T * s;
        const RegistrationResult r = estimate_rigid(s, t, with(m));
        ASSERT_TRUE(r.usable()) << method_name(m) << " n=" << n << ": " << r.detail;
        const Eigen::Matrix3Xd d = r.T_target_source * s - t;
        const double rel = (d.colwise().norm().array() / t.colwise().norm().array()).maxCoeff();
        EXPECT_LT(rel, 1e-9) << method_name(m) << " n=" << n << " trial " << trial;
        EXPECT_LT((r.T_target_source.linear() - T.linear()).cwiseAbs().maxCoeff(), 1e-9)
            << method_name(m) << " n=" << n << " trial " << trial;
      }
    }
  }
}

TEST(Estimation, ReversedInputsGiveTheInverse) {
  std::mt19937_64 g(7);
  for (const Method m : {Method::Kabsch, Method::Svd, Method::DualQuaternion}) {
    const Eigen::Isometry3d T = test::random_transform(g, 150, 800);
    Eigen::Matrix3Xd s = test::random_points(g, 200, 400);
    Eigen::Matrix3Xd t = T * s;
    t += 0.05 * test::random_points(g, 200, 1.0);  // noise, so that the fit is not exact
    const auto ab = estimate_rigid(s, t, with(m));
    const auto ba = estimate_rigid(t, s, with(m));
    EXPECT_TRUE(near_transform(ba.T_target_source, ab.T_target_source.inverse(), 1e-12, 1e-9))
        << method_name(m);
  }
}

TEST(Estimation, ShuffledPairsChangeNothing) {
  std::mt19937_64 g(8);
  const Eigen::Isometry3d T = test::random_transform(g, 60, 300);
  Eigen::Matrix3Xd s = test::random_points(g, 500, 400);
  Eigen::Matrix3Xd t = T * s + 0.1 * test::random_points(g, 500, 1.0);
  std::vector<Eigen::Index> perm(500);
  std::iota(perm.begin(), perm.end(), 0);
  std::shuffle(perm.begin(), perm.end(), g);
  Eigen::Matrix3Xd s2(3, 500), t2(3, 500);
  for (Eigen::Index i = 0; i < 500; ++i) {
    s2.col(i) = s.col(perm[static_cast<std::size_t>(i)]);
    t2.col(i) = t.col(perm[static_cast<std::size_t>(i)]);
  }
  for (const Method m : {Method::Kabsch, Method::Svd, Method::DualQuaternion, Method::Lm}) {
    const auto a = estimate_rigid(s, t, with(m));
    const auto b = estimate_rigid(s2, t2, with(m));
    ASSERT_EQ(a.termination, Termination::Converged) << a.detail;
    ASSERT_EQ(b.termination, Termination::Converged) << b.detail;
    const double tol = m == Method::Lm ? 2e-5 : 1e-11;  // LM: 1e-4 x RMS 0.06 mm, both runs
    EXPECT_TRUE(near_transform(a.T_target_source, b.T_target_source, tol, tol)) << method_name(m);
  }
}

TEST(Estimation, PlanarAndReflectedInputsGiveAProperRotation) {
  std::mt19937_64 g(9);
  Eigen::Matrix3Xd s = test::random_points(g, 50, 300);
  s.row(2).setZero();  // coplanar
  const Eigen::Isometry3d T = test::random_transform(g, 170, 500);
  for (const Method m : {Method::Kabsch, Method::Svd, Method::DualQuaternion, Method::Lm}) {
    const auto r = estimate_rigid(s, T * s, with(m));
    ASSERT_TRUE(r.usable()) << method_name(m) << r.detail;
    EXPECT_NEAR(r.T_target_source.linear().determinant(), 1.0, 1e-12) << method_name(m);
    const double tol = m == Method::Lm ? 1e-6 : 1e-9;
    EXPECT_TRUE(near_transform(r.T_target_source, T, tol, tol)) << method_name(m);
  }
  // A mirror image cannot be reached by a rotation: the estimate must still be one.
  Eigen::Matrix3Xd s3 = test::random_points(g, 50, 300);
  Eigen::Matrix3Xd mirrored = s3;
  mirrored.row(0) *= -1.0;
  for (const Method m : {Method::Kabsch, Method::Svd, Method::DualQuaternion, Method::Lm}) {
    const auto r = estimate_rigid(s3, mirrored, with(m));
    ASSERT_TRUE(r.usable()) << method_name(m);
    EXPECT_NEAR(r.T_target_source.linear().determinant(), 1.0, 1e-12) << method_name(m);
  }
}

TEST(Estimation, DegenerateGeometryIsReportedNotSolved) {
  Eigen::Matrix3Xd line(3, 10);
  for (Eigen::Index i = 0; i < 10; ++i)
    line.col(i) = Eigen::Vector3d(1, 2, 3) * static_cast<double>(i);
  Eigen::Matrix3Xd same = Eigen::Matrix3Xd::Constant(3, 10, 5.0);
  Eigen::Matrix3Xd two(3, 2);
  two << 0, 1, 0, 1, 0, 1;
  for (const Method m :
       {Method::Kabsch, Method::Svd, Method::DualQuaternion, Method::Lm, Method::Icp}) {
    const auto a = estimate_rigid(line, line, with(m));
    EXPECT_EQ(a.termination, Termination::Degenerate) << method_name(m);
    EXPECT_NE(a.detail.find("lie on one line"), std::string::npos) << a.detail;
    const auto b = estimate_rigid(same, same, with(m));
    EXPECT_EQ(b.termination, Termination::Degenerate);
    EXPECT_NE(b.detail.find("coincide"), std::string::npos) << b.detail;
    const auto c = estimate_rigid(two, two, with(m));
    EXPECT_EQ(c.termination, Termination::Degenerate) << method_name(m);
    EXPECT_NE(c.detail.find("the 2 points lie on one line"), std::string::npos) << c.detail;
    for (const auto* r : {&a, &b, &c}) {
      EXPECT_FALSE(r->usable());
      EXPECT_TRUE(r->T_target_source.matrix().allFinite());
    }
  }
}

TEST(Estimation, IcpPairsByNearestNeighbourAndConverges) {
  // A grid with 50 mm spacing moved by a few mm and a small rotation: ICP from identity must
  // find the right neighbours and the exact transform, with ids ignored (pairs shuffled).
  std::mt19937_64 g(10);
  Eigen::Matrix3Xd s(3, 8 * 8 * 8);
  Eigen::Index k = 0;
  for (int x = 0; x < 8; ++x)
    for (int y = 0; y < 8; ++y)
      for (int z = 0; z < 8; ++z) s.col(k++) = Eigen::Vector3d(x, y, z) * 50.0;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(0.2 * test::kPi / 180, test::random_unit(g)).toRotationMatrix();
  T.translation() = Eigen::Vector3d(3, -5, 2);
  Eigen::Matrix3Xd t = T * s;
  std::vector<Eigen::Index> perm(static_cast<std::size_t>(s.cols()));
  std::iota(perm.begin(), perm.end(), 0);
  std::shuffle(perm.begin(), perm.end(), g);
  Eigen::Matrix3Xd t2(3, s.cols());
  for (Eigen::Index i = 0; i < s.cols(); ++i) t2.col(i) = t.col(perm[static_cast<std::size_t>(i)]);
  const auto r = estimate_rigid(s, t2, with(Method::Icp));
  ASSERT_EQ(r.termination, Termination::Converged) << r.detail;
  EXPECT_TRUE(near_transform(r.T_target_source, T, 1e-9, 1e-9));
  EXPECT_GE(r.iterations, 2);

  // Capped at 1 iteration, it must say so.
  EstimationSettings capped = with(Method::Icp);
  capped.icp.max_iterations = 1;
  const auto c = estimate_rigid(s, t2, capped);
  EXPECT_EQ(c.termination, Termination::MaxIterations) << c.detail;
  EXPECT_NE(c.detail.find("iteration cap (1)"), std::string::npos) << c.detail;

  // No neighbour within 0.1 mm: no correspondences, not a perfect fit.
  EstimationSettings tight = with(Method::Icp);
  tight.icp.max_correspondence_distance_mm = 0.1;
  const auto n = estimate_rigid(s, t2, tight);
  EXPECT_EQ(n.termination, Termination::TooFewCorrespondences) << n.detail;
}

TEST(Rejection, ParsesAndValidatesSpecs) {
  EXPECT_FALSE(parse_rejection("none").active());
  const auto r = parse_rejection("ransac:0.5");
  ASSERT_TRUE(r.active());
  EXPECT_TRUE(r.rule->one_shot());
  EXPECT_EQ(r.rule->pcl().kind, PclRejection::Ransac);
  EXPECT_EQ(r.rule->pcl().value, 0.5);
  EXPECT_EQ(parse_rejection("trimmed:0.9").rule->name(), "trimmed:0.9");
  EXPECT_THROW(parse_rejection("ransac"), std::exception);
  EXPECT_THROW(parse_rejection("ransac:-1"), std::exception);
  EXPECT_THROW(parse_rejection("median:0.5"), std::exception);
  EXPECT_THROW(parse_rejection("trimmed:1.5"), std::exception);
  EXPECT_THROW(parse_rejection("bogus:1"), std::exception);
}

TEST(Rejection, EveryRejectorFindsPlantedOutliers) {
  std::mt19937_64 g(11);
  const Eigen::Index n = 400;
  const Eigen::Isometry3d T = test::random_transform(g, 30, 200);
  const Eigen::Matrix3Xd s = test::random_points(g, n, 300);
  Eigen::Matrix3Xd t = T * s + 0.01 * test::random_points(g, n, 1.0);
  std::vector<bool> planted(static_cast<std::size_t>(n), false);
  for (Eigen::Index i = 0; i < n; i += 20) {  // 5 %
    t.col(i) += test::uniform(g, 3, 10) * test::random_unit(g);
    planted[static_cast<std::size_t>(i)] = true;
  }
  std::vector<bool> clean_pairs(planted.size());
  for (std::size_t i = 0; i < planted.size(); ++i) clean_pairs[i] = !planted[i];
  const RegistrationResult clean = estimate_rigid(
      select_columns(s, clean_pairs), select_columns(t, clean_pairs), with(Method::Svd));
  for (const std::string spec : {"distance:0.5", "median:5", "ransac:0.5", "trimmed:0.95"}) {
    EstimationSettings es = with(Method::Svd);
    es.rejection = parse_rejection(spec);
    const auto r = estimate_rigid(s, t, es);
    ASSERT_EQ(r.termination, Termination::Converged) << spec << ": " << r.detail;
    std::vector<bool> out(static_cast<std::size_t>(n));
    for (std::size_t i = 0; i < out.size(); ++i) out[i] = !r.inlier[i];
    EXPECT_EQ(out, planted) << spec;
    EXPECT_EQ(r.rejected.size(), 20u) << spec;
    // With the same pairs kept, the fit is the plain fit of the clean pairs, to round-off ...
    EXPECT_TRUE(near_transform(r.T_target_source, clean.T_target_source, 1e-12, 1e-9)) << spec;
    // ... which is within 4 sigma of the truth (uniform noise of +-0.01 mm per axis: sigma of the
    // translation about 3e-4 mm, of the rotation about 2e-6 over a 300 mm cloud;
    // measured 3.9e-4, 3.4e-7).
    EXPECT_TRUE(near_transform(r.T_target_source, T, 1e-5, 2e-3)) << spec;
  }
}

// Table 1/2 statistics against values worked out by hand.
TEST(Statistics, MatchHandComputedValues) {
  Eigen::Matrix3Xd e(3, 3);
  e.col(0) << 1, 2, 2;   // |e| = 3
  e.col(1) << 0, 0, -5;  // |e| = 5
  e.col(2) << 2, -3, 6;  // |e| = 7
  const DeviationStats s = deviation_stats(e);
  EXPECT_EQ(s.n, 3u);
  EXPECT_DOUBLE_EQ(s.x.mean, 1.0);
  EXPECT_DOUBLE_EQ(s.x.min, 0.0);
  EXPECT_DOUBLE_EQ(s.x.max, 2.0);
  EXPECT_DOUBLE_EQ(s.x.std, 1.0);  // deviations -0,-1,+1 -> (0+1+1)/(3-1) = 1
  EXPECT_DOUBLE_EQ(s.y.mean, -1.0 / 3.0);
  EXPECT_DOUBLE_EQ(s.z.mean, 1.0);
  EXPECT_DOUBLE_EQ(s.eps.mean, 5.0);
  EXPECT_DOUBLE_EQ(s.eps.min, 3.0);
  EXPECT_DOUBLE_EQ(s.eps.max, 7.0);
  EXPECT_DOUBLE_EQ(s.eps.std, 2.0);  // (4 + 0 + 4) / 2 = 4
  const DeviationStats one = deviation_stats(e.leftCols(1));
  EXPECT_TRUE(std::isnan(one.x.std));
  DeviationStats after = s;
  after.eps.mean = 0.5;
  EXPECT_DOUBLE_EQ(reduction(s, after), 0.9);
}

// Two-pass sigma keeps its digits on data far from zero (a one-pass sum of squares would not).
TEST(Statistics, SigmaIsStableFarFromZero) {
  Eigen::Matrix3Xd e(3, 4);
  for (Eigen::Index i = 0; i < 4; ++i)
    e.col(i) = Eigen::Vector3d::Constant(1e8 + static_cast<double>(i));
  EXPECT_NEAR(deviation_stats(e).x.std, std::sqrt(5.0 / 3.0), 1e-7);
}

// Statistics of deviations that are not stored, over a mask, are the stored ones' over the
// selected columns, to the last bit; compensate without its per-pair deviations has the same
// statistics, and with them e' = p_T - inverse(C) p_W column by column.
TEST(Statistics, StreamedAndMaskedAreTheStoredOnes) {
  std::mt19937_64 g(31);
  const Eigen::Matrix3Xd e = test::random_points(g, 1001, 3.0);
  std::vector<bool> keep(1001);
  for (std::size_t i = 0; i < keep.size(); ++i) keep[i] = g() % 3 != 0;
  const auto col = [&](std::size_t i) {
    return Eigen::Vector3d(e.col(static_cast<Eigen::Index>(i)));
  };
  const DeviationStats a = deviation_stats_of(1001, col, &keep);
  const DeviationStats b = deviation_stats(select_columns(e, keep));
  EXPECT_EQ(a.n, b.n);
  for (const auto& [x, y] : {std::pair{a.x, b.x}, {a.y, b.y}, {a.z, b.z}, {a.eps, b.eps}}) {
    EXPECT_EQ(x.mean, y.mean);
    EXPECT_EQ(x.min, y.min);
    EXPECT_EQ(x.max, y.max);
    EXPECT_EQ(x.std, y.std);
  }
  std::vector<bool> none(1001, false);
  EXPECT_THROW(deviation_stats_of(1001, col, &none), std::invalid_argument);

  Pairs p;
  p.source = test::random_points(g, 500, 400.0);
  const Eigen::Isometry3d C = test::random_transform(g, 2.0, 5.0);
  p.target = C * p.source + test::random_points(g, 500, 0.05);
  for (int i = 0; i < 500; ++i) p.ids.push_back(std::to_string(i));
  const Eigen::Isometry3d B = test::random_transform(g, 30.0, 1000.0);
  const CompensationResult kept = compensate(p, B, with(Method::Kabsch), true);
  const CompensationResult lean = compensate(p, B, with(Method::Kabsch), false);
  ASSERT_TRUE(kept.fit.usable());
  EXPECT_EQ(lean.e_before.cols(), 0);
  EXPECT_EQ(lean.e_after.cols(), 0);
  EXPECT_EQ(kept.T_C.matrix(), lean.T_C.matrix());
  EXPECT_EQ(kept.before.eps.mean, lean.before.eps.mean);
  EXPECT_EQ(kept.after.eps.std, lean.after.eps.std);
  EXPECT_EQ(kept.after_all.z.max, lean.after_all.z.max);
  const Eigen::Isometry3d Ci = kept.fit.T_target_source.inverse();
  for (Eigen::Index i = 0; i < 500; ++i) {
    EXPECT_EQ(kept.e_before.col(i), p.source.col(i) - p.target.col(i));
    EXPECT_LT((kept.e_after.col(i) - (p.source.col(i) - Ci * p.target.col(i))).norm(), 1e-12);
  }
  EXPECT_EQ(kept.before.eps.mean, deviation_stats(kept.e_before).eps.mean);
  EXPECT_EQ(kept.after.eps.mean,
            deviation_stats(select_columns(kept.e_after, kept.fit.inlier)).eps.mean);
}

// Pairing by id against a brute-force join (std::map): the source's order, every coordinate,
// the unpaired ids; the same whether the sets are copied or moved in. 150,000 points are
// gathered in several chunks on every core.
TEST(Pairing, ByIdIsTheJoinAMapMakes) {
  std::mt19937_64 g(5);
  // "P-12": through the hash index; "12": plain numbers, through the table indexed by the
  // number (with one id of the target that is no plain number, "007", back through the index).
  for (const std::string prefix : {"P-", "", "n"})
    for (const bool partial : {false, true}) {
      for (const std::size_t n : {1u, 2u, 7u, 3000u, 150000u}) {
        if (n > 3000 && prefix != "") continue;
        const std::string pre = prefix == "n" ? "" : prefix;
        PointSet src, tgt;
        src.source = "tool.csv";
        tgt.source = "workpiece.csv";
        src.xyz = test::random_points(g, static_cast<Eigen::Index>(n), 100.0);
        std::vector<std::size_t> order(n);
        std::iota(order.begin(), order.end(), 0);
        std::shuffle(order.begin(), order.end(), g);
        std::vector<std::size_t> kept_order;
        for (std::size_t k = 0; k < n; ++k)
          if (!partial || order[k] % 4 != 1) kept_order.push_back(order[k]);
        tgt.xyz.resize(3, static_cast<Eigen::Index>(kept_order.size() + (partial ? 1 : 0)));
        for (std::size_t i = 0; i < n; ++i) src.ids.push_back(pre + std::to_string(i));
        std::map<std::string, Eigen::Vector3d> by_id;
        for (std::size_t k = 0; k < kept_order.size(); ++k) {
          const std::string id = pre + std::to_string(kept_order[k]);
          tgt.ids.push_back(id);
          const Eigen::Vector3d v = test::random_points(g, 1, 100.0).col(0);
          tgt.xyz.col(static_cast<Eigen::Index>(k)) = v;
          by_id[id] = v;
        }
        const std::string extra = prefix == "P-"  ? "only-in-target"
                                  : prefix == "n" ? "007"
                                                  : std::to_string(3 * n + 5);
        if (partial) {
          tgt.ids.push_back(extra);
          tgt.xyz.col(tgt.xyz.cols() - 1).setZero();
        }
        PairingReport copied_report, moved_report;
        const Pairs copied =
            pair_points(src, tgt, PairBy::Id, partial, "--tool", "--workpiece", &copied_report);
        PointSet src2 = src, tgt2 = tgt;
        const Pairs moved = pair_points(std::move(src2), std::move(tgt2), PairBy::Id, partial,
                                        "--tool", "--workpiece", &moved_report);
        std::vector<std::string> only_source;
        Eigen::Index k = 0;
        for (std::size_t i = 0; i < n; ++i) {
          const std::string id(src.ids[i]);
          const auto it = by_id.find(id);
          if (it == by_id.end()) {
            only_source.push_back(id);
            continue;
          }
          ASSERT_LT(k, copied.source.cols());
          EXPECT_EQ(copied.ids[static_cast<std::size_t>(k)], id);
          EXPECT_EQ(copied.source.col(k), src.xyz.col(static_cast<Eigen::Index>(i)));
          EXPECT_EQ(copied.target.col(k), it->second);
          ++k;
        }
        EXPECT_EQ(copied.source.cols(), k);
        EXPECT_EQ(copied.target.cols(), k);
        EXPECT_EQ(copied.size(), static_cast<std::size_t>(k));
        EXPECT_EQ(moved.ids, copied.ids);
        EXPECT_EQ(moved.source, copied.source);
        EXPECT_EQ(moved.target, copied.target);
        EXPECT_EQ(copied_report.only_in_source, only_source);
        EXPECT_EQ(moved_report.only_in_source, only_source);
        const std::vector<std::string> only_target =
            partial ? std::vector<std::string>{extra} : std::vector<std::string>{};
        EXPECT_EQ(copied_report.only_in_target, only_target);
        EXPECT_EQ(moved_report.only_in_target, only_target);
        if (partial) {
          EXPECT_THROW(pair_points(src, tgt, PairBy::Id, false, "--tool", "--workpiece"),
                       InputError);
        }
      }
    }
}

// A rule of the user's, registered by one line, works as coreg's own: in paired fits' rounds and
// inside PCL's ICP loop (through the adapter), where it drops what a median rule drops.
class FarRule final : public Rejector {
 public:
  explicit FarRule(double mm) : mm_(mm) {}
  std::string name() const override { return "far:" + format_number(mm_); }
  std::vector<bool> keep(const Eigen::VectorXd& r) const override {
    std::vector<bool> in(static_cast<std::size_t>(r.size()));
    for (Eigen::Index i = 0; i < r.size(); ++i) in[static_cast<std::size_t>(i)] = r[i] <= mm_;
    return in;
  }
  std::string reason(double r, const Eigen::VectorXd&) const override {
    return "farther than " + format_number(mm_) + " mm: " + format_number(r);
  }

 private:
  double mm_;
};

TEST(Rejection, AUsersRuleWorksWhereCoregsDo) {
  register_rejector({"far", "<mm>", "far:1", "farther than the threshold",
                     [](double v, const std::string&, const RejectorOptions&) {
                       return std::make_shared<const FarRule>(v);
                     }});
  EXPECT_THROW(register_rejector({"far", "", "", "", [](double, const std::string&,
                                                         const RejectorOptions&) {
                                    return std::shared_ptr<const Rejector>();
                                  }}),
               std::logic_error);
  const auto kinds = rejector_kinds();
  ASSERT_GE(kinds.size(), 5u);
  EXPECT_EQ(kinds[0].kind, "distance");
  EXPECT_EQ(kinds.back().kind, "far");
  std::mt19937_64 g(3);
  Eigen::Matrix3Xd s = Eigen::Matrix3Xd::Random(3, 200) * 100;
  const Eigen::Isometry3d T = Eigen::Translation3d(1, 2, 3) * Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitZ());
  Eigen::Matrix3Xd t = T * s;
  for (int i = 0; i < 200; i += 10) t(0, i) += 8;  // 20 gross outliers
  EstimationSettings es;
  es.method = Method::Kabsch;
  es.rejection = parse_rejection("far:1");
  const RegistrationResult r = estimate_rigid(s, t, es);
  ASSERT_TRUE(r.usable()) << r.detail;
  EXPECT_EQ(r.n_inliers(), 180u);
  EXPECT_TRUE(test::near_transform(r.T_target_source, T, 1e-9, 1e-9));
  EXPECT_EQ(r.rejected.front().reason.rfind("farther than 1 mm: ", 0), 0u);
  // Inside PCL's loop: the same clouds, the rule against the distance rule it mirrors.
  // From near the truth (the points are 30 mm apart, the outliers 8 mm off), the rule drops the
  // outliers from the correspondences and ICP lands on the truth, as the distance rule does.
  CloudSettings cs;
  cs.max_iterations = 30;
  const Eigen::Isometry3d start = Eigen::Translation3d(0.5, 0, 0) * T;
  cs.rejection = parse_rejection("far:2");
  const CloudResult a = register_clouds(s, {}, t, {}, start, cs);
  cs.rejection = parse_rejection("distance:2");
  const CloudResult b = register_clouds(s, {}, t, {}, start, cs);
  ASSERT_TRUE(a.usable() && b.usable()) << a.detail << " / " << b.detail;
  EXPECT_TRUE(test::near_transform(a.T_target_source, T, 1e-5, 1e-5));
  EXPECT_TRUE(test::near_transform(a.T_target_source, b.T_target_source, 1e-9, 1e-9));
}

}  // namespace
}  // namespace coreg
