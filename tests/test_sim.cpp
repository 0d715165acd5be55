// The simulator against closed forms: a perfect cell is exactly T_C, one joint zero offset is
// one rotation about that axis, a reflector offset is one constant shift, the gravity torque is
// the gradient of the potential energy, and the random scatter has the sizes it was given. Then
// the paper preset against the paper's Tables 1 and 2.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "coreg/grid/cell.hpp"
#include "coreg/grid/plan.hpp"
#include "coreg/core/error.hpp"
#include "coreg/core/pose.hpp"
#include "coreg/registration/compensation.hpp"
#include "coreg/registration/estimation.hpp"
#include "coreg/registration/validation.hpp"
#include "coreg/sim/simulate.hpp"
#include "support/support.hpp"

namespace coreg {
namespace {

constexpr double kPi = 3.14159265358979323846;

struct Fixture {
  Cell cell = cell_preset("paper");
  Plan plan = make_plan(cell, 0);
  std::vector<std::string> ids;
  std::vector<Joints> qt, qw;  ///< the plan's, rounded to 1e-4 deg as programs hold them
  /// Unrounded IK solutions: both reflectors exactly on the grid points (to 1e-9 mm).
  std::vector<Joints> qt_exact, qw_exact;
  Fixture() {
    for (const auto& p : plan.points) {
      ids.push_back(p.id);
      qt.push_back(p.tool);
      qw.push_back(p.workpiece);
      for (Role r : {Role::Tool, Role::Workpiece}) {
        const auto q = nearest_solution(
            inverse_kinematics(cell.robot(r).model,
                               flange_target(cell.robot(r), point_in_base(cell, r, p.p_b_t))),
            p.joints(r));
        (r == Role::Tool ? qt_exact : qw_exact).push_back(q.value());
      }
    }
  }
  static const Fixture& get() {
    static const Fixture f;
    return f;
  }
};

// Exact robots and no scatter: only T_C (and the decimals, which the library does not apply).
SimulationSpec perfect(const Eigen::Isometry3d& T_C) {
  SimulationSpec s;
  s.T_C = T_C;
  s.tracker_noise_mm = 0;
  s.tool.repeatability_mm = s.workpiece.repeatability_mm = 0;
  return s;
}

Pairs pairs_in_b_t(const Cell& c, const Measurement& m) {
  Pairs p;
  p.ids = m.ids;
  p.source = c.tool.S_T_B.inverse() * m.tool_s;
  p.target = c.tool.S_T_B.inverse() * m.workpiece_s;
  return p;
}

TEST(Simulator, APerfectCellIsExactlyTC) {
  const Fixture& f = Fixture::get();
  const Eigen::Isometry3d T_C = pose_from_deg({-1.81, 6.96, 1.41}, {0.16, 0.00, 0.12});
  const TrueCell t = make_true_cell(f.cell, perfect(T_C), 1);
  const Measurement m = measure(t, f.ids, f.qt_exact, f.qw_exact, 2);
  const Eigen::Isometry3d B = f.cell.B_T_T_B_W();
  const Eigen::Isometry3d C = B * T_C * B.inverse();
  EXPECT_TRUE(test::near_transform(ideal_C(f.cell, m), C, 1e-12, 1e-9));
  const CompensationResult r = compensate(pairs_in_b_t(f.cell, m), B, {});
  ASSERT_TRUE(r.fit.usable());
  EXPECT_TRUE(test::near_transform(r.T_C, T_C, 1e-12, 1e-9));
  EXPECT_LT(r.after.eps.max, 1e-9);
}

TEST(Simulator, AJointZeroOffsetOfA1IsARotationAboutTheBaseZ) {
  const Fixture& f = Fixture::get();
  SimulationSpec s = perfect(Eigen::Isometry3d::Identity());
  s.workpiece.has_dh_deltas = true;
  s.workpiece.dh_deltas[0][3] = 0.05;  // theta0 of joint 1 (deg); A1's DH z is the base's z
  const Measurement m = measure(make_true_cell(f.cell, s, 1), f.ids, f.qt_exact, f.qw_exact, 2);
  const Eigen::Isometry3d Rz(Eigen::AngleAxisd(0.05 * kPi / 180, Eigen::Vector3d::UnitZ()));
  const Eigen::Isometry3d B = f.cell.B_T_T_B_W();
  EXPECT_TRUE(test::near_transform(compensation_from_c(ideal_C(f.cell, m), B), Rz, 1e-12, 1e-9));
}

TEST(Simulator, AReflectorOffsetShiftsEveryPointByOneVector) {
  const Fixture& f = Fixture::get();
  SimulationSpec s = perfect(Eigen::Isometry3d::Identity());
  s.workpiece.has_reflector_offset = true;
  s.workpiece.reflector_offset_mm = {0.02, -0.03, 0.1};  // flange frame
  const TrueCell t = make_true_cell(f.cell, s, 1);
  const Measurement m = measure(t, f.ids, f.qt_exact, f.qw_exact, 2);
  const CellRobot& w = f.cell.workpiece;
  // The flange holds the reflector at B_R_R while measuring: the shift in S is
  // R(S_T_B_W) * B_R_R * offset (F_T_R has no rotation).
  const Eigen::Vector3d shift = w.S_T_B.linear() * w.B_R_R * s.workpiece.reflector_offset_mm;
  double worst = 0;
  for (std::size_t i = 0; i < f.ids.size(); ++i) {
    const Eigen::Vector3d nominal =
        w.S_T_B * (forward_kinematics(w.model, f.qw_exact[i]) * w.F_T_R).translation();
    worst =
        std::max(worst, (m.workpiece_s.col(static_cast<Eigen::Index>(i)) - nominal - shift).norm());
  }
  EXPECT_LT(worst, 1e-9);
}

TEST(Simulator, GravityTorqueIsTheGradientOfThePotentialEnergy) {
  // tau_i = -dU/dtheta_i with U = sum m g z over the lumped masses (virtual work); with a
  // compliance of 1 deg per N m the deflection in deg equals tau_i * sign_i in N m.
  const Fixture& f = Fixture::get();
  RobotSimulation s;
  s.compliance_deg_per_Nm.fill(1.0);
  s.link_mass_kg = {15, 9, 4, 3, 1.5, 0.5};
  s.payload_kg = 0.4;
  SimulationSpec spec = perfect(Eigen::Isometry3d::Identity());
  spec.tool = s;
  const TrueCell t = make_true_cell(f.cell, spec, 1);
  auto energy = [&](const Joints& q) {
    const JointAxes ax = joint_axes(t.tool.model, q);
    double u = 0;
    for (std::size_t i = 0; i < 6; ++i) {
      const Eigen::Vector3d next = i + 1 < 6 ? ax.point[i + 1] : ax.flange.translation();
      u += s.link_mass_kg[i] * 9.80665 * 0.5e-3 * (ax.point[i] + next).z();
    }
    u += s.payload_kg * 9.80665 * 1e-3 * (ax.flange * t.tool.F_T_R).translation().z();
    return u;  // J
  };
  double worst = 0, largest = 0;
  for (std::size_t k = 0; k < f.qt.size(); k += 17) {
    const Joints& q = f.qt[k];
    const Joints dq = gravity_deflection(t.tool, s, q);
    for (int i = 0; i < 6; ++i) {
      const double h = 1e-3;  // deg
      Joints a = q, b = q;
      a[i] += h;
      b[i] -= h;
      const double dU_dq = (energy(a) - energy(b)) / (2 * h * kPi / 180);  // J per rad of q
      const double sign = t.tool.model.rows[static_cast<std::size_t>(i)].sign;
      const double tau = -dU_dq * sign;  // about the DH z axis: theta = sign * q + theta0
      worst = std::max(worst, std::abs(dq[i] - tau * sign));
      largest = std::max(largest, std::abs(tau));
    }
  }
  EXPECT_GT(largest, 50.0);  // A2 holds tens of N m
  EXPECT_LT(worst, 1e-6);    // N m, central differences
  // A1 turns about the vertical: gravity has no torque about it.
  EXPECT_EQ(gravity_deflection(t.tool, s, f.qt[0])[0], 0.0);
}

TEST(Simulator, RepeatabilityAndTrackerNoiseHaveTheirSizes) {
  const Fixture& f = Fixture::get();
  const std::size_t n = 20000;
  std::vector<std::string> ids(n, "P");
  std::vector<Joints> qt(n, f.qt[100]), qw(n, f.qw[100]);
  SimulationSpec s = perfect(Eigen::Isometry3d::Identity());
  s.tool.repeatability_mm = 0.03;
  Measurement m = measure(make_true_cell(f.cell, s, 7), ids, qt, qw, 2);
  // ISO 9283: RP = mean(l) + 3 sd(l), l the distances to the mean position.
  const Eigen::Vector3d mean = m.tool_s.rowwise().mean();
  const Eigen::VectorXd l = (m.tool_s.colwise() - mean).colwise().norm();
  const double lm = l.mean();
  const double ls = std::sqrt((l.array() - lm).square().sum() / static_cast<double>(n - 1));
  EXPECT_NEAR(lm + 3 * ls, 0.03, 0.03 * 0.02);
  EXPECT_LT((m.workpiece_s - m.workpiece_true).cwiseAbs().maxCoeff(), 1e-12);

  s.tool.repeatability_mm = 0;
  s.tracker_noise_mm = 0.015;
  m = measure(make_true_cell(f.cell, s, 7), ids, qt, qw, 3);
  const Eigen::Matrix3Xd d = m.workpiece_s - m.workpiece_true;
  for (int k = 0; k < 3; ++k) {
    const double sd = std::sqrt(d.row(k).squaredNorm() / static_cast<double>(n - 1));
    EXPECT_NEAR(sd, 0.015, 0.015 * 0.02) << "axis " << k;
    EXPECT_NEAR(d.row(k).mean(), 0, 4 * 0.015 / std::sqrt(static_cast<double>(n)));
  }
}

TEST(Simulator, OutliersAreGrossAndListed) {
  const Fixture& f = Fixture::get();
  SimulationSpec s = perfect(Eigen::Isometry3d::Identity());
  s.outlier_fraction = 0.1;
  const Measurement m = measure(make_true_cell(f.cell, s, 5), f.ids, f.qt, f.qw, 2);
  const double n = static_cast<double>(f.ids.size());
  EXPECT_NEAR(static_cast<double>(m.outlier_ids.size()), 0.1 * n, 4 * std::sqrt(n * 0.1 * 0.9));
  std::size_t k = 0;
  for (std::size_t i = 0; i < f.ids.size(); ++i) {
    const auto c = static_cast<Eigen::Index>(i);
    const double dt = (m.tool_s.col(c) - m.tool_true.col(c)).norm();
    const double dw = (m.workpiece_s.col(c) - m.workpiece_true.col(c)).norm();
    if (k < m.outlier_ids.size() && m.outlier_ids[k] == f.ids[i]) {
      const double d = m.outlier_robots[k] == "tool" ? dt : dw;
      EXPECT_GE(d, 3.0 - 1e-9);
      EXPECT_LE(d, 10.0 + 1e-9);
      EXPECT_EQ(std::min(dt, dw), 0.0);
      ++k;
    } else {
      EXPECT_EQ(std::max(dt, dw), 0.0) << f.ids[i];
    }
  }
  EXPECT_EQ(k, m.outlier_ids.size());
}

TEST(Simulator, ASeedGivesTheSameNumbers) {
  const Fixture& f = Fixture::get();
  const SimulationSpec s = simulation_from_json(f.cell.simulation, "paper");
  const Measurement a = measure(make_true_cell(f.cell, s, 9), f.ids, f.qt, f.qw, 2);
  const Measurement b = measure(make_true_cell(f.cell, s, 9), f.ids, f.qt, f.qw, 2);
  const Measurement c = measure(make_true_cell(f.cell, s, 10), f.ids, f.qt, f.qw, 2);
  EXPECT_EQ(a.tool_s, b.tool_s);
  EXPECT_EQ(a.workpiece_s, b.workpiece_s);
  EXPECT_NE(a.tool_s, c.tool_s);
  // The preset's robot errors are fixed: a seed changes only the scatter.
  EXPECT_EQ(a.tool_true, c.tool_true);
}

// The paper's Table 1 and Table 2 (docs/frames.md).
struct Row {
  double mean, min, max, sd;
};
const Row kTable1[4] = {{-0.0262, -1.0007, 0.9037, 0.4044},
                        {-5.8465, -8.1463, -3.6525, 0.9559},
                        {0.0087, -1.2508, 1.1629, 0.6119},
                        {5.8925, 3.6713, 8.1544, 0.9547}};

class PaperPreset : public ::testing::TestWithParam<std::uint64_t> {};

TEST_P(PaperPreset, ReproducesTables1And2InShape) {
  const Fixture& f = Fixture::get();
  const SimulationSpec s = simulation_from_json(f.cell.simulation, "paper");
  const Measurement m = measure(make_true_cell(f.cell, s, GetParam()), f.ids, f.qt, f.qw, 2);
  EstimationSettings es;
  es.method = Method::Icp;
  const CompensationResult r = compensate(pairs_in_b_t(f.cell, m), f.cell.B_T_T_B_W(), es);
  ASSERT_TRUE(r.fit.usable());
  const ComponentStats* before[4] = {&r.before.x, &r.before.y, &r.before.z, &r.before.eps};
  EXPECT_NEAR(r.before.y.mean, kTable1[1].mean, 0.5);
  for (int k = 0; k < 4; ++k)
    EXPECT_NEAR(before[k]->std, kTable1[k].sd, 0.3 * kTable1[k].sd) << "component " << k;
  EXPECT_NEAR(r.before.eps.max, kTable1[3].max, 1.5);
  EXPECT_GE(r.after.eps.mean, 0.25);
  EXPECT_LE(r.after.eps.mean, 0.55);
  EXPECT_GE(r.reduction, 0.85);
  EXPECT_LE(r.reduction, 0.95);
  // The fit finds the ideal T_C (T_C and the rigid part of the robots' errors) to the noise.
  const Eigen::Isometry3d ideal = compensation_from_c(ideal_C(f.cell, m), f.cell.B_T_T_B_W());
  EXPECT_TRUE(test::near_transform(r.T_C, ideal, 3e-5, 0.05));
}

INSTANTIATE_TEST_SUITE_P(Seeds, PaperPreset, ::testing::Values(472, 1, 2, 3));

// The rigid fit of the true positions of the pairs that are not gross outliers: the C an ideal
// estimator finds from them (ideal_C's over the pairs a rejection or kernel must keep).
Eigen::Isometry3d ideal_C_without_outliers(const Cell& cell, const Measurement& m) {
  Measurement clean = m;
  std::vector<Eigen::Index> keep;
  for (std::size_t i = 0; i < m.ids.size(); ++i)
    if (std::find(m.outlier_ids.begin(), m.outlier_ids.end(), m.ids[i]) == m.outlier_ids.end())
      keep.push_back(static_cast<Eigen::Index>(i));
  clean.ids.clear();
  for (Eigen::Index i : keep) clean.ids.push_back(m.ids[static_cast<std::size_t>(i)]);
  clean.tool_true = m.tool_true(Eigen::all, keep);
  clean.workpiece_true = m.workpiece_true(Eigen::all, keep);
  return ideal_C(cell, clean);
}

// The paper preset with 40 to 65 % of its measurements moved 3 to 50 mm: truncated least squares
// by graduated non-convexity (K from the data) keeps exactly the clean pairs and lands within
// 0.05 mm and 0.005 deg of their ideal C; a plain fit does not, nor does the median rule once
// the outliers are the majority (at 40 % it keeps the same pairs as gnc).
TEST(Simulator, GncFindsTheIdealCThroughGrossOutliers) {
  const Fixture& f = Fixture::get();
  SimulationSpec s = simulation_from_json(f.cell.simulation, "paper");
  s.outlier_min_mm = 3;
  s.outlier_max_mm = 50;
  for (const double share : {0.4, 0.55, 0.65}) {
    for (const std::uint64_t seed : {472, 1, 2}) {
      s.outlier_fraction = share;
      const Measurement m = measure(make_true_cell(f.cell, s, seed), f.ids, f.qt, f.qw, 2);
      const Pairs p = pairs_in_b_t(f.cell, m);
      const Eigen::Isometry3d C = ideal_C_without_outliers(f.cell, m);
      const auto fit = [&](const std::string& robust, const std::string& reject) {
        EstimationSettings es;
        es.robust = parse_robust(robust);
        es.rejection = parse_rejection(reject);
        es.rejection.min_kept_fraction = 0.3;  // the floor under a majority of outliers
        return estimate_rigid(p.source, p.target, es);
      };
      const auto near = [&](const RegistrationResult& r) {
        const TransformError e = transform_error(r.T_target_source, C);
        return r.usable() && e.rotation_deg < 0.005 && e.translation_mm < 0.05;
      };
      const RegistrationResult gnc = fit("gnc", "none");
      const std::string at = std::to_string(share) + " seed " + std::to_string(seed);
      EXPECT_TRUE(near(gnc)) << at << ": " << gnc.detail;
      for (std::size_t i = 0; i < p.size(); ++i) {
        const bool outlier = std::find(m.outlier_ids.begin(), m.outlier_ids.end(), p.ids[i]) !=
                             m.outlier_ids.end();
        EXPECT_EQ(gnc.inlier[i], !outlier) << at << " " << p.ids[i];
      }
      EXPECT_FALSE(near(fit("none", "none"))) << at;
      const RegistrationResult median = fit("none", "median:3");
      if (share < 0.5)
        EXPECT_EQ(median.inlier, gnc.inlier) << at;
      else
        EXPECT_FALSE(near(median)) << at;
    }
  }
}

TEST(Simulator, BadSimulationSectionsNameTheKey) {
  auto message = [](const nlohmann::json& j) {
    try {
      simulation_from_json(j, "cell.json: simulation");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(message({{"tracker_noise", 0.01}}),
            "cell.json: simulation: unknown key 'tracker_noise' (expected T_C, tracker_noise_mm, "
            "outlier_fraction, outlier_min_mm, outlier_max_mm, decimals, robots)");
  EXPECT_EQ(message({{"robots", {{"tool", {{"repeatability_mm", -1}}}}}}),
            "cell.json: simulation: robots.tool: repeatability_mm: -1 is not plausible: expected "
            "0 .. 100 mm");
  EXPECT_EQ(message({{"outlier_fraction", 0.7}}),
            "cell.json: simulation: outlier_fraction: 0.7 is not plausible: expected 0 .. 0.5 (a "
            "share)");
  // A finite number that no tracker has would overflow the simulated coordinates.
  EXPECT_EQ(message({{"tracker_noise_mm", 1e308}}),
            "cell.json: simulation: tracker_noise_mm: 1e+308 is not plausible: expected 0 .. 100 "
            "mm");
  EXPECT_EQ(message({{"robots", {{"tool", {{"compliance_deg_per_Nm", {0, 1e300, 0, 0, 0, 0}}}}}}}),
            "cell.json: simulation: robots.tool: compliance_deg_per_Nm[1]: 1e+300 is not "
            "plausible (at most 1 deg/(N m))");
  EXPECT_NE(message({{"robots", {{"tool", {{"dh_deltas", {1, 2}}}}}}}).find("dh_deltas"),
            std::string::npos);
}

}  // namespace
}  // namespace coreg
