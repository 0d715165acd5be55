// Circle fits, axes and the calibrations against closed forms and the simulator's truth.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "coreg/calib/circle.hpp"
#include "coreg/core/error.hpp"
#include "coreg/core/pose.hpp"
#include "coreg/sim/simulate.hpp"
#include "support/support.hpp"

namespace coreg {
namespace {

constexpr double kPi = 3.14159265358979323846;

struct TrueCircle {
  Eigen::Vector3d c, n;
  double r;
};

Eigen::Matrix3Xd circle_points(const TrueCircle& t, double from_deg, double to_deg, int n,
                               std::vector<double>* angles = nullptr) {
  const Eigen::Vector3d e1 = t.n.unitOrthogonal(), e2 = t.n.cross(e1);
  Eigen::Matrix3Xd p(3, n);
  for (int i = 0; i < n; ++i) {
    const double a = (from_deg + (to_deg - from_deg) * i / (n - 1)) * kPi / 180;
    p.col(i) = t.c + t.r * (std::cos(a) * e1 + std::sin(a) * e2);
    if (angles) angles->push_back(a * 180 / kPi);
  }
  return p;
}

TEST(Circle, NoiseFreeCirclesAreRecoveredExactly) {
  std::mt19937_64 g(11);
  for (int trial = 0; trial < 200; ++trial) {
    TrueCircle t{test::random_points(g, 1, 2000).col(0), test::random_unit(g),
                 test::uniform(g, 20, 900)};
    const double arc = test::uniform(g, 30, 360);
    const Eigen::Matrix3Xd p = circle_points(t, 0, arc, 5 + trial % 30);
    const CircleFit c = fit_circle(p, "trial");
    EXPECT_LT((c.centre - t.c).norm(), 1e-9) << trial;
    EXPECT_NEAR(c.radius, t.r, 1e-9) << trial;
    EXPECT_LT(std::min((c.normal - t.n).norm(), (c.normal + t.n).norm()), 1e-11) << trial;
    EXPECT_LT(c.max_mm, 1e-9);
    const int n = 5 + trial % 30;
    EXPECT_NEAR(c.arc_deg, 360 - std::max(360 - arc, arc / (n - 1)), 1e-6) << trial;
  }
}

TEST(Circle, UncertaintiesHoldTheirShare) {
  // 1,000 seeded trials, 25 points over 120 deg of a 250 mm circle, 0.015 mm noise per axis:
  // the true radius and centre x within one standard uncertainty in about 68 % of the trials.
  std::mt19937_64 g(2026);
  std::normal_distribution<double> noise(0, 0.015);  // this test's own draws
  const TrueCircle t{{100, -200, 300}, Eigen::Vector3d(0.2, -0.3, 1).normalized(), 250};
  int in_r = 0, in_c = 0, in_n = 0, in_cy = 0, in_cz = 0;
  const int trials = 1000;
  for (int k = 0; k < trials; ++k) {
    Eigen::Matrix3Xd p = circle_points(t, 0, 120, 25);
    for (Eigen::Index i = 0; i < p.cols(); ++i)
      p.col(i) += Eigen::Vector3d(noise(g), noise(g), noise(g));
    const CircleFit c = fit_circle(p, "noisy");
    in_r += std::abs(c.radius - t.r) <= c.radius_u;
    in_c += std::abs(c.centre.x() - t.c.x()) <= c.centre_u.x();
    in_cy += std::abs(c.centre.y() - t.c.y()) <= c.centre_u.y();
    in_cz += std::abs(c.centre.z() - t.c.z()) <= c.centre_u.z();
    // Two tilts, u = sqrt(var_a + var_b): the combined angle is within u in 1 - exp(-1) = 63 %
    // of the trials for equal variances, up to 68 % when one dominates.
    const double ang = std::acos(std::min(1.0, std::abs(c.normal.dot(t.n)))) * 180 / kPi;
    in_n += ang <= c.normal_u_deg;
  }
  RecordProperty("radius_share", std::to_string(in_r / 1000.0));
  RecordProperty("centre_x_share", std::to_string(in_c / 1000.0));
  RecordProperty("normal_share", std::to_string(in_n / 1000.0));
  std::cout << "shares within 1 u over 1000 trials: radius " << in_r / 1000.0 << ", centre x "
            << in_c / 1000.0 << " y " << in_cy / 1000.0 << " z " << in_cz / 1000.0
            << ", normal (2-D, expect 0.63..0.68) " << in_n / 1000.0 << "\n";
  // 68.3 % +- 4 sigma of a binomial share over 1000 trials (sigma 1.5 %).
  EXPECT_NEAR(in_r / 1000.0, 0.683, 0.06);
  EXPECT_NEAR(in_c / 1000.0, 0.683, 0.06);
  EXPECT_GE(in_n / 1000.0, 0.632 - 0.06);
  EXPECT_LE(in_n / 1000.0, 0.683 + 0.06);
}

TEST(Circle, DegenerateInputIsAnError) {
  const TrueCircle t{{0, 0, 0}, {0, 0, 1}, 100};
  auto message = [](const Eigen::Matrix3Xd& p) {
    try {
      fit_circle(p, "a1.csv");
    } catch (const NoResultError& e) {  // the data give no circle: exit 3
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(message(circle_points(t, 0, 90, 2)), "a1.csv: 2 points: a circle needs at least 3");
  Eigen::Matrix3Xd line(3, 5);
  for (int i = 0; i < 5; ++i) line.col(i) = Eigen::Vector3d(i, 2 * i, 3 * i);
  EXPECT_EQ(message(line), "a1.csv: the points lie on a line: no circle");
  EXPECT_EQ(message(Eigen::Matrix3Xd::Ones(3, 4)), "a1.csv: the points coincide: no circle");
  EXPECT_NE(message(circle_points(t, 0, 8, 9)).find("an arc of 8"), std::string::npos);
  const CircleFit c = fit_circle(circle_points(t, 0, 20, 9), "short");
  EXPECT_TRUE(c.short_arc);
  EXPECT_NEAR(c.radius, 100, 1e-9);
}

TEST(Axes, CommonPerpendicularOfTheKr6A1AndA2) {
  // A1: the z axis; A2 at A1 = 0: along y through (25, 0, 400) (kr6-r900-sixx.md).
  const CommonPerpendicular p =
      common_perpendicular({{0, 0, 0}, {0, 0, 1}}, {{25, 7, 400}, {0, 1, 0}});
  EXPECT_NEAR((p.on_a - Eigen::Vector3d(0, 0, 400)).norm(), 0, 1e-12);
  EXPECT_NEAR((p.on_b - Eigen::Vector3d(25, 0, 400)).norm(), 0, 1e-12);
  EXPECT_NEAR(p.distance, 25, 1e-12);
  EXPECT_NEAR(p.angle_deg, 90, 1e-12);
  EXPECT_FALSE(p.near_parallel);
  EXPECT_TRUE(
      common_perpendicular({{0, 0, 0}, {0, 0, 1}}, {{5, 0, 0}, {0, 0.01, 1}}).near_parallel);
}

TEST(Calibration, ExactSweepsGiveTheBaseAndTheOffset) {
  // The nominal KR 6 at a known base: the circles of two link points and the flange reflector.
  const RobotModel m = robot_preset("kr6-r900-sixx");
  const Eigen::Isometry3d S_T_B = pose_from_deg({2233.4, -536.3, -250.2}, {0.02, -0.01, -176.8});
  const Eigen::Isometry3d F_T_R(Eigen::Translation3d(0, 0, 36.79));
  auto sweep = [&](int joint, int link, const Eigen::Vector3d& local, double a, double b,
                   std::vector<double>& q) {
    Eigen::Matrix3Xd p(3, 0);
    for (double v = a; v <= b + 1e-9; v += 10) {
      Joints j;
      j << 0, -90, 90, 0, 0, 0;
      j[joint - 1] = v;
      p.conservativeResize(3, p.cols() + 1);
      p.col(p.cols() - 1) = S_T_B * (link ? link_frame(m, j, link) * local
                                          : (forward_kinematics(m, j) * F_T_R).translation());
      q.push_back(v);
    }
    return p;
  };
  std::vector<double> q1, q2, q5;
  const Eigen::Matrix3Xd a1 = sweep(1, 1, {150, -120, -150}, -120, 120, q1);
  const Eigen::Matrix3Xd a2 = sweep(2, 2, {250, 60, -150}, -150, -30, q2);
  const Eigen::Matrix3Xd a5 = sweep(5, 0, Eigen::Vector3d::Zero(), -90, 90, q5);
  const BaseCalibration b = calibrate_base(m, a1, q1, a2, q2, 0, "exact");
  EXPECT_TRUE(test::near_transform(b.S_T_B, S_T_B, 1e-12, 1e-9));
  EXPECT_NEAR(b.perpendicular.distance, 25, 1e-9);
  Joints home;
  home << 0, -90, 90, 0, 0, 0;
  const ReflectorCalibration r = calibrate_reflector(m, a5, home, 5, "exact");
  EXPECT_NEAR(r.axis_to_flange_mm, 80, 1e-12);
  EXPECT_NEAR(r.offset_mm, 36.79, 1e-9);
  // Angles that run the other way are noticed through the orientation, not ignored.
  EXPECT_THROW(calibrate_base(m, a1, std::vector<double>(q1.size(), 0), a2, q2, 0, "x"),
               InputError);
  const BaseCalibration flipped = calibrate_base(
      m, a1,
      [&] {
        std::vector<double> v;
        for (double x : q1) v.push_back(-x);
        return v;
      }(),
      a2, q2, 0, "flipped");
  EXPECT_GT((flipped.S_T_B.linear() - S_T_B.linear()).norm(), 1.0);  // a different frame
}

class SimulatedSweeps : public ::testing::TestWithParam<std::uint64_t> {};

TEST_P(SimulatedSweeps, CalibrateToTheTruth) {
  const Cell cell = cell_preset("paper");
  const SimulationSpec spec = simulation_from_json(cell.simulation, "paper");
  const TrueCell t = make_true_cell(cell, spec, GetParam());
  std::uint64_t stream = 10;
  Eigen::Isometry3d base[2];
  for (Role r : {Role::Tool, Role::Workpiece}) {
    const auto sweeps = calibration_sweeps();
    Eigen::Matrix3Xd p[3];
    for (int k = 0; k < 3; ++k)
      p[k] = measure_sweep(t, r, sweeps[static_cast<std::size_t>(k)], stream++);
    const BaseCalibration b = calibrate_base(cell.robot(r).model, p[0], sweeps[0].angles_deg, p[1],
                                             sweeps[1].angles_deg, 0, role_name(r));
    const Eigen::Isometry3d truth = axis_defined_base(t, cell, r);
    EXPECT_LT((b.S_T_B.translation() - truth.translation()).norm(), 0.05) << role_name(r);
    EXPECT_LT(Eigen::AngleAxisd(b.S_T_B.linear() * truth.linear().transpose()).angle() * 180 / kPi,
              0.005)
        << role_name(r);
    base[r == Role::Tool ? 0 : 1] = b.S_T_B;
    const ReflectorCalibration rc =
        calibrate_reflector(cell.robot(r).model, p[2], sweeps[2].q0, 5, "a5");
    EXPECT_NEAR(rc.offset_mm, effective_reflector_offset(t, cell, r, sweeps[2]), 0.01)
        << role_name(r);
  }
  // Eq. 7 from the calibrated bases against the true axes' base-to-base transform.
  const Eigen::Isometry3d B = base[0].inverse() * base[1];
  const Eigen::Isometry3d B_true = axis_defined_base(t, cell, Role::Tool).inverse() *
                                   axis_defined_base(t, cell, Role::Workpiece);
  EXPECT_LT((B.translation() - B_true.translation()).norm(), 0.1);
  EXPECT_LT(Eigen::AngleAxisd(B.linear() * B_true.linear().transpose()).angle() * 180 / kPi, 0.01);
}

TEST(SimulatedSweeps, PerfectRobotsCalibrateToTheirTrueBases) {
  // Robots exactly as their models (tracker noise and repeatability stay): the truth is then
  // independent of any axis construction: the tool's base as given, the workpiece's nominal x
  // T_C, the reflectors at 36.79 and 36.71 mm.
  const Cell cell = cell_preset("paper");
  SimulationSpec spec = simulation_from_json(cell.simulation, "paper");
  for (Role r : {Role::Tool, Role::Workpiece}) {
    const double rp = spec.robot(r).repeatability_mm;
    spec.robot(r) = RobotSimulation{};
    spec.robot(r).repeatability_mm = rp;
  }
  const TrueCell t = make_true_cell(cell, spec, 77);
  const auto sweeps = calibration_sweeps();
  std::uint64_t stream = 10;
  for (Role r : {Role::Tool, Role::Workpiece}) {
    Eigen::Matrix3Xd p[3];
    for (int k = 0; k < 3; ++k)
      p[k] = measure_sweep(t, r, sweeps[static_cast<std::size_t>(k)], stream++);
    const BaseCalibration b = calibrate_base(cell.robot(r).model, p[0], sweeps[0].angles_deg, p[1],
                                             sweeps[1].angles_deg, 0, role_name(r));
    const Eigen::Isometry3d truth =
        r == Role::Tool ? cell.tool.S_T_B : Eigen::Isometry3d(cell.workpiece.S_T_B * spec.T_C);
    EXPECT_LT((b.S_T_B.translation() - truth.translation()).norm(), 0.05) << role_name(r);
    EXPECT_LT(Eigen::AngleAxisd(b.S_T_B.linear() * truth.linear().transpose()).angle() * 180 / kPi,
              0.005)
        << role_name(r);
    const ReflectorCalibration rc =
        calibrate_reflector(cell.robot(r).model, p[2], sweeps[2].q0, 5, "a5");
    EXPECT_NEAR(rc.offset_mm, cell.robot(r).F_T_R.translation().z(), 0.01) << role_name(r);
  }
}

INSTANTIATE_TEST_SUITE_P(Seeds, SimulatedSweeps, ::testing::Values(472, 1, 2, 3, 4));

}  // namespace
}  // namespace coreg
