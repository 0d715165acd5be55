// Robot kinematics: the KR 6 R900 sixx's check poses, OPW inverse kinematics against forward
// kinematics, and the UR10's forward kinematics against the IPA dataset's commanded poses.
#include <filesystem>
#include <fstream>

#include "coreg/core/pose.hpp"
#include "coreg/robot/kinematics.hpp"
#include "support/support.hpp"

namespace coreg {
namespace {

Joints J(double a, double b, double c, double d, double e, double f) {
  Joints q;
  q << a, b, c, d, e, f;
  return q;
}

// The check poses of kr6-r900-sixx.md.
TEST(Kr6, ForwardKinematicsMatchesTheCheckPoses) {
  const RobotModel m = robot_preset("kr6-r900-sixx");
  auto pos = [&](const Joints& q) {
    return Eigen::Vector3d(forward_kinematics(m, q).translation());
  };
  EXPECT_LT((pos(J(0, 0, 0, 0, 0, 0)) - Eigen::Vector3d(980, 0, 435)).norm(), 1e-9);
  EXPECT_LT((pos(J(0, -90, 90, 0, 0, 0)) - Eigen::Vector3d(525, 0, 890)).norm(), 1e-9);
  const Eigen::Isometry3d down = forward_kinematics(m, J(0, -90, 90, 0, 90, 0));
  EXPECT_LT((down.translation() - Eigen::Vector3d(445, 0, 810)).norm(), 1e-9);
  EXPECT_LT((down.linear().col(2) - Eigen::Vector3d(0, 0, -1)).norm(), 1e-12);  // flange z down
  // A positive A1 turns about -z.
  const Eigen::Vector3d p = pos(J(10, 0, 0, 0, 0, 0));
  EXPECT_LT(p.y(), 0);
}

TEST(Kr6, InverseKinematicsReproducesEveryPose) {
  const RobotModel m = robot_preset("kr6-r900-sixx");
  std::mt19937_64 g(6);
  int reached = 0;
  double worst_mm = 0, worst_rot = 0;
  for (int trial = 0; trial < 10000; ++trial) {
    Joints q;
    for (int i = 0; i < 6; ++i) {
      const auto& r = m.rows[static_cast<std::size_t>(i)];
      q[i] = test::uniform(g, r.min_deg, r.max_deg);
    }
    const Eigen::Isometry3d T = forward_kinematics(m, q);
    const IkSolutions s = inverse_kinematics(m, T);
    ASSERT_FALSE(s.all.empty()) << q.transpose();
    for (const Joints& sol : s.all) {
      const Eigen::Isometry3d Ts = forward_kinematics(m, sol);
      worst_mm = std::max(worst_mm, (Ts.translation() - T.translation()).norm());
      worst_rot = std::max(worst_rot, (Ts.linear() - T.linear()).cwiseAbs().maxCoeff());
    }
    for (const Joints& sol : s.in_limits) EXPECT_TRUE(within_limits(m, sol)) << sol.transpose();
    // The configuration the pose came from is among the solutions (up to whole turns of A4, A6).
    bool found = false;
    for (const Joints& sol : s.in_limits) {
      Joints d = sol - q;
      for (int i = 0; i < 6; ++i) d[i] = std::remainder(d[i], 360.0);
      found = found || d.cwiseAbs().maxCoeff() < 1e-6;
    }
    // Except at singularities (A5 = 0 couples A4 and A6), where another solution gives the pose.
    if (std::abs(q[4]) > 1e-3) {
      EXPECT_TRUE(found) << q.transpose();
    }
    reached += s.reachable();
  }
  EXPECT_LT(worst_mm, 1e-9);
  EXPECT_LT(worst_rot, 1e-12);
  EXPECT_EQ(reached, 10000);
  // The solution nearest a reference is picked.
  const Joints home = J(0, -90, 90, 0, 45, 0);
  const auto near = nearest_solution(inverse_kinematics(m, forward_kinematics(m, home)), home);
  ASSERT_TRUE(near);
  EXPECT_LT((*near - home).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(Kr6, JointAxesAreTheDescriptionsAxes) {
  // kr6-r900-sixx.md: at q = 0 the joint origins lie at (0,0,400), (25,0,400), (480,0,400),
  // (480,0,435), (900,0,435), (980,0,435) with axes -z, +y, +y, -x, +y, -x; the DH z axis is the
  // description's axis times the joint's sign.
  const RobotModel m = robot_preset("kr6-r900-sixx");
  const JointAxes ax = joint_axes(m, Joints::Zero());
  const Eigen::Vector3d origin[6] = {{0, 0, 400},   {25, 0, 400},  {480, 0, 400},
                                     {480, 0, 435}, {900, 0, 435}, {980, 0, 435}};
  const Eigen::Vector3d axis[6] = {{0, 0, -1}, {0, 1, 0}, {0, 1, 0},
                                   {-1, 0, 0}, {0, 1, 0}, {-1, 0, 0}};
  for (std::size_t i = 0; i < 6; ++i) {
    const Eigen::Vector3d d = ax.direction[i];
    EXPECT_NEAR((d - m.rows[i].sign * axis[i]).norm(), 0, 1e-12) << "joint " << i + 1;
    const Eigen::Vector3d off = origin[i] - ax.point[i];
    EXPECT_NEAR((off - off.dot(d) * d).norm(), 0, 1e-9) << "joint " << i + 1 << " axis point";
  }
  EXPECT_NEAR((ax.flange.translation() - Eigen::Vector3d(980, 0, 435)).norm(), 0, 1e-9);
  // A link frame carries the points of its link: link 6 is the flange less the flange transform.
  Joints q;
  q << 10, -80, 70, 20, 30, 40;
  EXPECT_TRUE(link_frame(m, q, 6).isApprox(forward_kinematics(m, q) * m.flange.inverse(), 1e-12));
}

TEST(Kr6, UnreachablePosesHaveNoSolution) {
  const RobotModel m = robot_preset("kr6-r900-sixx");
  Eigen::Isometry3d far = Eigen::Isometry3d::Identity();
  far.translation() = Eigen::Vector3d(2000, 0, 400);
  const IkSolutions s = inverse_kinematics(m, far);
  EXPECT_TRUE(s.all.empty());
  EXPECT_FALSE(s.reachable());
  EXPECT_FALSE(nearest_solution(s, Joints::Zero()));
  EXPECT_THROW(inverse_kinematics(robot_preset("ur10"), far), std::exception);
}

// A joint whose limits lie whole turns away gets its value moved there by whole turns, however
// many: a robot file may give such limits (10^12 turns here took the IK a stepping loop of 10^12
// steps per solution).
TEST(Kr6, LimitsManyTurnsAwayAreReachedByWholeTurns) {
  const RobotModel m = robot_preset("kr6-r900-sixx");
  const Joints q = J(12, -80, 100, 30, 45, -60);
  const Eigen::Isometry3d T = forward_kinematics(m, q);
  for (const double turns : {10.0, 1e12}) {
    RobotModel far = m;
    far.rows[0].min_deg += 360 * turns;
    far.rows[0].max_deg += 360 * turns;
    const auto s =
        nearest_solution(inverse_kinematics(far, T), J(12 + 360 * turns, -80, 100, 30, 45, -60));
    ASSERT_TRUE(s) << turns;
    // 360e12 deg holds A1 to 0.0625 deg.
    EXPECT_NEAR((*s)[0] - 360 * turns, 12, turns > 100 ? 0.07 : 1e-9) << turns;
    EXPECT_LT(((*s).tail<5>() - q.tail<5>()).cwiseAbs().maxCoeff(), 1e-9) << turns;
  }
  // Limits as far away as a double goes: an answer all the same.
  RobotModel farthest = m;
  farthest.rows[0].min_deg = -1e300;
  farthest.rows[0].max_deg = -0.99e300;
  EXPECT_EQ(inverse_kinematics(farthest, T).all.size(), 8u);
}

// Rows with Hayati's tilt beta, in both conventions: forward kinematics is the product of the
// elementary motions that DhConvention names, and each joint axis of joint_axes moves the flange
// as a central difference of forward kinematics does.
TEST(Kinematics, TiltedRowsAreTheProductsTheyName) {
  std::mt19937_64 g(17);
  const double deg = 3.14159265358979323846 / 180;
  auto R = [](const Eigen::Vector3d& axis, double a) {
    return Eigen::Isometry3d(Eigen::AngleAxisd(a, axis));
  };
  auto T = [](double x, double y, double z) {
    return Eigen::Isometry3d(Eigen::Translation3d(x, y, z));
  };
  for (const DhConvention c : {DhConvention::Modified, DhConvention::Standard}) {
    for (int trial = 0; trial < 50; ++trial) {
      RobotModel m = robot_preset("kr6-r900-sixx");
      m.convention = c;
      for (auto& r : m.rows) {
        r = {test::uniform(g, -500, 500),
             test::uniform(g, -180, 180),
             test::uniform(g, -500, 500),
             test::uniform(g, -180, 180),
             trial % 2 ? 1.0 : -1.0,
             -170,
             170,
             trial % 3 ? test::uniform(g, -5, 5) : 0.0};
      }
      m.flange = T(1, 2, 3) * R(Eigen::Vector3d::UnitX(), 0.3);
      Joints q;
      for (int i = 0; i < 6; ++i) q[i] = test::uniform(g, -170, 170);
      Eigen::Isometry3d ref = Eigen::Isometry3d::Identity();
      for (std::size_t i = 0; i < 6; ++i) {
        const DhRow& r = m.rows[i];
        const double th = (r.sign * q[static_cast<Eigen::Index>(i)] + r.theta0_deg) * deg;
        const Eigen::Vector3d X = Eigen::Vector3d::UnitX(), Y = Eigen::Vector3d::UnitY(),
                              Z = Eigen::Vector3d::UnitZ();
        if (c == DhConvention::Modified)
          ref = ref * R(X, r.alpha_deg * deg) * T(r.a_mm, 0, 0) * R(Y, r.beta_deg * deg) *
                R(Z, th) * T(0, 0, r.d_mm);
        else
          ref = ref * R(Z, th) * T(0, 0, r.d_mm) * T(r.a_mm, 0, 0) * R(X, r.alpha_deg * deg) *
                R(Y, r.beta_deg * deg);
      }
      ref = ref * m.flange;
      ASSERT_TRUE(test::near_transform(forward_kinematics(m, q), ref, 1e-12, 1e-9)) << trial;
      const JointAxes ax = joint_axes(m, q);
      EXPECT_TRUE(test::near_transform(ax.flange, ref, 1e-12, 1e-9));
      for (std::size_t i = 0; i < 6; ++i) {
        const double h = 1e-5;  // deg
        Joints a = q, b = q;
        a[static_cast<Eigen::Index>(i)] += h;
        b[static_cast<Eigen::Index>(i)] -= h;
        const Eigen::Vector3d dp =
            (forward_kinematics(m, a).translation() - forward_kinematics(m, b).translation()) /
            (2 * h);
        const Eigen::Vector3d w = ax.direction[i] * (m.rows[i].sign * deg);
        EXPECT_LT((dp - w.cross(ax.flange.translation() - ax.point[i])).norm(), 1e-6)
            << "joint " << i + 1 << ", trial " << trial;
      }
    }
  }
}

// A calibrated model (rows a little off the OPW geometry, tilts included) keeps the nominal
// closed form as its start; the Gauss-Newton steps bring every solution onto the model's own
// forward kinematics.
TEST(Kr6, InverseKinematicsOfACalibratedModelIsItsOwn) {
  RobotModel m = robot_preset("kr6-r900-sixx");
  std::mt19937_64 g(8);
  for (auto& r : m.rows) {
    r.a_mm += test::uniform(g, -1, 1);
    r.d_mm += test::uniform(g, -1, 1);
    r.alpha_deg += test::uniform(g, -0.1, 0.1);
    r.theta0_deg += test::uniform(g, -0.1, 0.1);
    r.beta_deg = test::uniform(g, -0.1, 0.1);
  }
  double worst_mm = 0, worst_rot = 0;
  int found = 0, tried = 0;
  for (int trial = 0; trial < 1000; ++trial) {
    Joints q;
    for (int i = 0; i < 6; ++i) {
      const auto& r = m.rows[static_cast<std::size_t>(i)];
      q[i] = test::uniform(g, r.min_deg + 5, r.max_deg - 5);
    }
    if (std::abs(q[4]) < 5) continue;  // away from the wrist singularity
    const Eigen::Isometry3d T = forward_kinematics(m, q);
    // Away from the shoulder singularity too: with the wrist centre within a few mm of the A1
    // axis, the nominal closed form's A1 is anywhere (5 of 1000 poses here, all within 13 mm).
    const Eigen::Vector3d c = T.translation() - 80 * T.linear().col(2);
    if (std::hypot(c.x(), c.y()) < 25) continue;
    const IkSolutions s = inverse_kinematics(m, T);
    ASSERT_FALSE(s.in_limits.empty()) << q.transpose();
    bool same = false;  // the configuration the pose came from, up to whole turns (A4, A6)
    for (const Joints& sol : s.all) {
      const Eigen::Isometry3d Ts = forward_kinematics(m, sol);
      worst_mm = std::max(worst_mm, (Ts.translation() - T.translation()).norm());
      worst_rot = std::max(worst_rot, (Ts.linear() - T.linear()).cwiseAbs().maxCoeff());
      Joints d = sol - q;
      for (int i = 0; i < 6; ++i) d[i] = std::remainder(d[i], 360.0);
      same = same || d.cwiseAbs().maxCoeff() < 1e-6;
    }
    found += same;
    ++tried;
  }
  EXPECT_LT(worst_mm, 1e-9);
  EXPECT_LT(worst_rot, 1e-12);
  EXPECT_EQ(found, tried);
  EXPECT_GT(tried, 900);
}

TEST(Kr6, DescriptionRoundTripsThroughJson) {
  const RobotModel m = robot_preset("kr6-r900-sixx");
  const RobotModel back = robot_from_json(robot_to_json(m), "test");
  const Joints q = J(12, -80, 100, 30, 45, -60);
  EXPECT_TRUE(
      test::near_transform(forward_kinematics(back, q), forward_kinematics(m, q), 1e-15, 1e-12));
  ASSERT_TRUE(back.opw);
  EXPECT_EQ(back.opw->signs, m.opw->signs);
  // A tilt is written only where it is not zero, and read back.
  EXPECT_FALSE(robot_to_json(m)["joints"][1].contains("beta_deg"));
  RobotModel tilted = m;
  tilted.rows[2].beta_deg = 0.25;
  EXPECT_EQ(robot_from_json(robot_to_json(tilted), "test").rows[2].beta_deg, 0.25);
}

// The IPA dataset's commanded probe positions (Goal x, y, z in base_link, turned 180 deg about z
// from the DH base) from the recorded joint angles with the nominal UR10 and the flange -> probe
// transform the poses were planned with.
TEST(Ur10, ForwardKinematicsReproducesTheIpaGoals) {
  const std::string dir = std::string(COREG_SHARED_DATASETS) + "/ipa-ur10";
  if (!std::filesystem::exists(dir + "/measurements_grid.csv"))
    GTEST_SKIP() << "skipped: " << dir << " is missing (../shared/datasets not present)";
  std::ifstream tf(dir + "/Trafo_TM_F_init.txt");
  Eigen::Matrix4d M;
  for (int i = 0; i < 16; ++i) tf >> M(i / 4, i % 4);
  Eigen::Isometry3d TM_T_F;
  TM_T_F.matrix() = M;
  const Eigen::Vector3d probe_in_flange = TM_T_F.inverse().translation();
  const RobotModel m = robot_preset("ur10");
  std::ifstream in(dir + "/measurements_grid.csv");
  std::string line;
  std::getline(in, line);
  double worst = 0;
  double sum = 0;
  int n = 0;
  while (std::getline(in, line) && n < 2000) {
    std::vector<double> f;
    std::string cur;
    for (const char c : line + ";") {
      if (c == ';') {
        std::replace(cur.begin(), cur.end(), ',', '.');
        f.push_back(cur.empty() ? 0.0 : std::stod(cur));
        cur.clear();
      } else {
        cur += c;
      }
    }
    Joints q;
    for (int i = 0; i < 6; ++i) q[i] = f[static_cast<std::size_t>(7 + i)] * 180 / test::kPi;
    const Eigen::Vector3d p = Eigen::AngleAxisd(test::kPi, Eigen::Vector3d::UnitZ()) *
                              (forward_kinematics(m, q) * probe_in_flange);
    const Eigen::Vector3d goal(f[1] * 1000, f[2] * 1000, f[3] * 1000);
    worst = std::max(worst, (p - goal).norm());
    sum += (p - goal).norm();
    ++n;
  }
  EXPECT_EQ(n, 2000);
  // Measured: mean 0.10 mm, worst 0.44 mm. The joint angles are recorded to 6 digits (1e-5 rad at
  // 1.3 m reach: 0.01 mm); the rest is the robot controller's own kinematics, which reached the
  // goals, against the nominal DH table. A wrong DH row, sign or probe offset gives errors of
  // centimetres.
  EXPECT_LT(sum / n, 0.2);
  EXPECT_LT(worst, 0.5);
  std::cerr << "UR10 FK vs IPA goals, first 2000 poses: mean " << sum / n << " mm, worst " << worst
            << " mm\n";
}

}  // namespace
}  // namespace coreg
