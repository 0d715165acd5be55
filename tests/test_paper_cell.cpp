// The paper's cell (docs/frames.md and the paper: t_B, r_B, t_C, r_C, 472 points): every method recovers T_C,
// Eq. 6 makes the robots meet, and rejection finds the planted outliers.
#include <algorithm>

#include "coreg/core/pose.hpp"
#include "coreg/registration/compensation.hpp"
#include "support/support.hpp"
#include "support/synthetic_cell.hpp"

namespace coreg {
namespace {

Pairs pairs_in_b_t(const testcell::Cell& c) {
  Pairs p;
  const Eigen::Isometry3d B_T_T_S = c.S_T_B_T.inverse();
  p.source = B_T_T_S * c.tool_s;
  p.target = B_T_T_S * c.workpiece_s;
  p.ids = c.ids;
  return p;
}

struct Errors {
  double translation_mm;
  double rotation_deg;
};

Errors tc_error(const CompensationResult& r, const testcell::Cell& c) {
  return {(r.T_C.translation() - c.T_C.translation()).norm(),
          test::angle_between_deg(r.T_C, c.T_C)};
}

const Method kMethods[] = {Method::Kabsch, Method::Svd, Method::DualQuaternion, Method::Lm,
                           Method::Icp};

TEST(PaperCell, HasThePapersGridAndFigure4Order) {
  const Eigen::Matrix3Xd g = testcell::paper_grid();
  ASSERT_EQ(g.cols(), 472);
  const Eigen::Vector3d extent = g.rowwise().maxCoeff() - g.rowwise().minCoeff();
  EXPECT_EQ(extent, Eigen::Vector3d(500, 400, 400));
  // z outer, y middle, x inner: z never decreases, y never decreases within a layer, and row k
  // (counting every row of the box, reached or not) runs towards +x for even k, -x for odd k.
  int rows_checked = 0;
  for (Eigen::Index i = 1; i < g.cols(); ++i) {
    EXPECT_GE(g(2, i), g(2, i - 1));
    if (g(2, i) != g(2, i - 1)) continue;
    EXPECT_GE(g(1, i), g(1, i - 1));
    if (g(1, i) != g(1, i - 1)) continue;
    const auto iy = std::lround((g(1, i) + 860) / 50);
    const auto iz = std::lround((g(2, i) - 150) / 50);
    const bool forward = (iz * 9 + iy) % 2 == 0;
    EXPECT_EQ(g(0, i) - g(0, i - 1), forward ? 50.0 : -50.0) << "point " << i;
    ++rows_checked;
  }
  EXPECT_GT(rows_checked, 300);
}

TEST(PaperCell, NoiseFreeEveryMethodRecoversTcAndEq6MakesTheRobotsMeet) {
  const testcell::Cell c = testcell::make_cell({});
  const Pairs p = pairs_in_b_t(c);
  for (const Method m : kMethods) {
    EstimationSettings es;
    es.method = m;
    const CompensationResult r = compensate(p, c.B_T_T_B_W, es);
    ASSERT_EQ(r.fit.termination, Termination::Converged) << method_name(m) << ": " << r.fit.detail;
    const Errors e = tc_error(r, c);
    EXPECT_LT(e.translation_mm, 1e-6) << method_name(m);
    EXPECT_LT(e.rotation_deg, 1e-6) << method_name(m);
    EXPECT_LT(r.after.eps.max, 1e-6) << method_name(m);
    // Eq. 6 for target poses at the grid points: the workpiece robot, commanded in its own base
    // frame with the corrected transform, lands (through its true base B_T_T_B_W * T_C) exactly
    // on the tool robot's target.
    const Eigen::Isometry3d B_true = c.B_T_T_B_W * c.T_C;
    double worst_mm = 0;
    double worst_deg = 0;
    for (Eigen::Index i = 0; i < c.grid_b_t.cols(); i += 7) {
      Eigen::Isometry3d P =
          pose_from_deg(c.grid_b_t.col(i), {10.0 * static_cast<double>(i % 5), 90, -30});
      const Eigen::Isometry3d B_W_T_P = workpiece_target(r.T_C, c.B_T_T_B_W, P);
      const Eigen::Isometry3d reached = B_true * B_W_T_P;
      worst_mm = std::max(worst_mm, (reached.translation() - P.translation()).norm());
      worst_deg = std::max(worst_deg, test::angle_between_deg(reached, P));
      // Eq. 6 both ways: with T_C and B_T_T_B_W, and with the corrected transform of Eq. 5.
      EXPECT_TRUE(test::near_transform(B_W_T_P, r.B_T_T_B_W_corrected.inverse() * P, 1e-12, 1e-9));
    }
    EXPECT_LT(worst_mm, 1e-6) << method_name(m);
    EXPECT_LT(worst_deg, 1e-6) << method_name(m);
  }
}

TEST(PaperCell, TrackerNoiseOf20UmKeepsTcWithin50UmAnd5mdeg) {
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    testcell::Settings s;
    s.seed = seed;
    s.tracker_noise_mm = 0.02;
    const testcell::Cell c = testcell::make_cell(s);
    const Pairs p = pairs_in_b_t(c);
    for (const Method m : kMethods) {
      EstimationSettings es;
      es.method = m;
      const CompensationResult r = compensate(p, c.B_T_T_B_W, es);
      ASSERT_TRUE(r.fit.usable()) << r.fit.detail;
      const Errors e = tc_error(r, c);
      EXPECT_LT(e.translation_mm, 0.05) << method_name(m) << " seed " << seed;
      EXPECT_LT(e.rotation_deg, 0.005) << method_name(m) << " seed " << seed;
    }
  }
}

TEST(PaperCell, RansacAndMedianRejectExactlyTheMovedPairs) {
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    testcell::Settings s;
    s.seed = seed;
    s.tracker_noise_mm = 0.02;
    s.outlier_fraction = 0.05;
    const testcell::Cell c = testcell::make_cell(s);
    ASSERT_EQ(c.outlier_ids.size(), 24u);
    const Pairs p = pairs_in_b_t(c);
    std::vector<std::string> moved = c.outlier_ids;
    std::sort(moved.begin(), moved.end());
    for (const std::string spec : {"ransac:0.5", "median:3"}) {
      for (const Method m : kMethods) {
        EstimationSettings es;
        es.method = m;
        es.rejection = parse_rejection(spec);
        const CompensationResult r = compensate(p, c.B_T_T_B_W, es);
        ASSERT_EQ(r.fit.termination, Termination::Converged) << spec << " " << r.fit.detail;
        std::vector<std::string> rejected;
        for (const auto& rp : r.fit.rejected) rejected.emplace_back(p.ids[rp.index]);
        std::sort(rejected.begin(), rejected.end());
        EXPECT_EQ(rejected, moved) << spec << " " << method_name(m) << " seed " << seed;
        const Errors e = tc_error(r, c);
        EXPECT_LT(e.translation_mm, 0.1) << spec << " " << method_name(m) << " seed " << seed;
        EXPECT_LT(e.rotation_deg, 0.01) << spec << " " << method_name(m) << " seed " << seed;
      }
    }
    // Without rejection the moved pairs pull T_C away: the test above is not trivially met.
    EstimationSettings plain;
    const Errors e = tc_error(compensate(p, c.B_T_T_B_W, plain), c);
    EXPECT_GT(e.translation_mm, 0.1) << "seed " << seed;
  }
}

TEST(PaperCell, CompensationAlgebraFollowsConventions) {
  // T_C = inverse(B) C B and C = B T_C inverse(B) are each other's inverse; Eq. 5 and Eq. 6 agree.
  std::mt19937_64 g(3);
  for (int i = 0; i < 20; ++i) {
    const Eigen::Isometry3d B = test::random_transform(g, 180, 2000);
    const Eigen::Isometry3d T_C = test::random_transform(g, 5, 20);
    const Eigen::Isometry3d C = B * T_C * B.inverse();
    EXPECT_TRUE(test::near_transform(compensation_from_c(C, B), T_C, 1e-12, 1e-9));
    const Eigen::Isometry3d P = test::random_transform(g, 180, 1000);
    EXPECT_TRUE(
        test::near_transform(workpiece_target(T_C, B, P), (B * T_C).inverse() * P, 1e-12, 1e-9));
  }
}

}  // namespace
}  // namespace coreg
