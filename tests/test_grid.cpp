// The cell, the plan of Figure 4 and the robot programs, against closed forms: the KR 6's reach
// sphere, the serpentine order written out by hand, and the programs read back by a parser of
// their own.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>

#include "coreg/core/error.hpp"
#include "coreg/core/pose.hpp"
#include "coreg/grid/cell.hpp"
#include "coreg/grid/plan.hpp"
#include "coreg/grid/program.hpp"
#include "support/cli.hpp"

namespace coreg {
namespace {
namespace fs = std::filesystem;

// The KR 6 reaches a wrist centre c (base frame) with A1 turned toward it when the distance from
// the A2 axis to c is at most 455 + sqrt(420^2 + 35^2) mm (kr6-r900-sixx.md). With the reflector
// facing +x of the base (flange z = +x), c = p - (80 + z_R) x.
bool kr6_reaches(const Eigen::Vector3d& p, double z_reflector) {
  const Eigen::Vector3d c = p - (80.0 + z_reflector) * Eigen::Vector3d::UnitX();
  const double phi = std::atan2(c.y(), c.x());
  const Eigen::Vector3d shoulder(25 * std::cos(phi), 25 * std::sin(phi), 400);
  return (c - shoulder).norm() <= 455.0 + std::hypot(420.0, 35.0);
}

TEST(Cell, PaperPresetIsThePapersSetup) {
  const Cell c = cell_preset("paper");
  const Eigen::Isometry3d B = c.B_T_T_B_W();
  EXPECT_NEAR((B.translation() - Eigen::Vector3d(3.18, -1319.28, 0.17)).norm(), 0, 1e-9);
  EXPECT_NEAR((rotation_to_deg(B.linear()) - Eigen::Vector3d(0.00, 0.01, 0.26)).norm(), 0, 1e-9);
  EXPECT_DOUBLE_EQ(c.tool.F_T_R.translation().z(), 36.79);
  EXPECT_DOUBLE_EQ(c.workpiece.F_T_R.translation().z(), 36.71);
  // "about 1325 mm apart in y"
  EXPECT_NEAR(std::abs(B.translation().y()), 1325, 10);
  // Both reflectors face the tracker, which stands in front (+x) of the robots.
  const Eigen::Vector3d tracker_in_b_t = c.tool.S_T_B.inverse().translation();
  EXPECT_GT(tracker_in_b_t.x(), 1500);
  EXPECT_NEAR((c.tool.B_R_R.col(2) - Eigen::Vector3d::UnitX()).norm(), 0, 1e-12);
}

TEST(Cell, RoundTripsThroughJson) {
  const Cell a = cell_preset("paper");
  const Cell b = cell_from_json(cell_to_json(a), "round trip");
  EXPECT_TRUE(a.tool.S_T_B.isApprox(b.tool.S_T_B, 1e-15));
  EXPECT_TRUE(a.workpiece.S_T_B.isApprox(b.workpiece.S_T_B, 1e-15));
  EXPECT_TRUE(a.workpiece.B_R_R.isApprox(b.workpiece.B_R_R, 1e-15));
  EXPECT_EQ(a.box.min_mm, b.box.min_mm);
  EXPECT_EQ(a.simulation, b.simulation);
  EXPECT_EQ(make_plan(a, 0).points.size(), make_plan(b, 0).points.size());
}

TEST(Cell, BadFilesNameTheKey) {
  nlohmann::json j = cell_to_json(cell_preset("paper"));
  auto message = [](const nlohmann::json& v) {
    try {
      cell_from_json(v, "cell.json");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  nlohmann::json k = j;
  k["robots"]["workpiece"].erase("F_T_R");
  EXPECT_NE(message(k).find("cell.json: robots.workpiece"), std::string::npos) << message(k);
  EXPECT_NE(message(k).find("F_T_R"), std::string::npos) << message(k);
  k = j;
  k["box"]["step_mm"] = 0;
  EXPECT_NE(message(k).find("box.step_mm: must be positive"), std::string::npos) << message(k);
  k = j;
  k["robots"]["tool"]["model"] = "ur10";  // no analytic IK
  EXPECT_NE(message(k).find("no analytic inverse kinematics"), std::string::npos) << message(k);
  k = j;
  k["robots"]["tool"]["reflector_orientation"] = {{"rotation_deg", {0, 90, 0}},
                                                  {"kuka_abc", {0, 0, 90}}};
  EXPECT_NE(message(k).find("describe different rotations"), std::string::npos) << message(k);
  k = j;
  k["simulatoin"] = k["simulation"];
  k.erase("simulation");
  EXPECT_NE(message(k).find("unknown key 'simulatoin'"), std::string::npos) << message(k);
  k = j;
  k["box"]["step_mm"] = 0.01;  // 5e7 points
  EXPECT_THROW(make_plan(cell_from_json(k, "cell.json"), 0), InputError);
  EXPECT_THROW(load_cell("no-such-cell"), InputError);
}

TEST(Grid, PaperPlanIsFigure4OverTheReachableBox) {
  const Cell c = cell_preset("paper");
  const Plan plan = make_plan(c, 0);
  // Figure 4 written out: z outer, y middle, x inner toggled per row; kept when both wrist
  // centres are within the arm's reach (the closed form above).
  const Eigen::Isometry3d W_T_T = c.B_T_T_B_W().inverse();
  std::vector<Eigen::Vector3d> expected;
  bool toggle = true;
  for (int z = 150; z <= 550; z += 50)
    for (int y = -860; y <= -460; y += 50) {
      for (int j = 0; j <= 10; ++j) {
        const int x = toggle ? 250 + 50 * j : 750 - 50 * j;
        const Eigen::Vector3d p(x, y, z);
        if (kr6_reaches(p, 36.79) && kr6_reaches(W_T_T * p, 36.71)) expected.push_back(p);
      }
      toggle = !toggle;
    }
  EXPECT_EQ(plan.counts.candidates, 891u);
  ASSERT_EQ(plan.points.size(), expected.size());
  for (std::size_t i = 0; i < expected.size(); ++i)
    ASSERT_EQ(plan.points[i].p_b_t, expected[i]) << "point " << i;
  EXPECT_GE(plan.points.size(), 420u);
  EXPECT_LE(plan.points.size(), 520u);
  EXPECT_EQ(plan.points.front().id, "P001");
}

TEST(Grid, JointsPutTheReflectorOnThePoint) {
  const Cell c = cell_preset("paper");
  const Plan plan = make_plan(c, 0);
  const Eigen::Isometry3d W_T_T = c.B_T_T_B_W().inverse();
  double worst = 0;
  for (const auto& p : plan.points) {
    for (Role r : {Role::Tool, Role::Workpiece}) {
      const CellRobot& robot = c.robot(r);
      const Eigen::Isometry3d R = forward_kinematics(robot.model, p.joints(r)) * robot.F_T_R;
      const Eigen::Vector3d want = r == Role::Tool ? p.p_b_t : Eigen::Vector3d(W_T_T * p.p_b_t);
      worst = std::max(worst, (R.translation() - want).norm());
      // The reflector in its measuring orientation, to the joints' 1e-4 deg.
      EXPECT_LT(Eigen::AngleAxisd(R.linear().transpose() * robot.B_R_R).angle(), 1e-5);
      EXPECT_TRUE(within_limits(robot.model, p.joints(r)));
      EXPECT_EQ(round_joints(p.joints(r)), p.joints(r));
    }
  }
  // Joints rounded to 1e-4 deg move a reflector about 1 m out by at most ~6 x 1.7 um.
  EXPECT_LT(worst, 0.01);
  EXPECT_NO_THROW(check_plan_against_cell(plan, c));
}

TEST(Grid, PathMovesEachJointLittleAlongARow) {
  // Nearest-solution continuity: within a row (same y and z) no joint jumps by more than the
  // change a 50 mm step can need; a branch flip (elbow or wrist) would move a joint by ~180 deg.
  const Plan plan = make_plan(cell_preset("paper"), 0);
  for (std::size_t i = 1; i < plan.points.size(); ++i) {
    const auto& a = plan.points[i - 1];
    const auto& b = plan.points[i];
    if (a.p_b_t.y() != b.p_b_t.y() || a.p_b_t.z() != b.p_b_t.z()) continue;
    EXPECT_LT((a.tool - b.tool).cwiseAbs().maxCoeff(), 30.0) << b.id;
    EXPECT_LT((a.workpiece - b.workpiece).cwiseAbs().maxCoeff(), 30.0) << b.id;
  }
}

TEST(Grid, MarginKeepsEveryJointInsideItsLimits) {
  Cell c = cell_preset("paper");
  const double margin = 40;
  const Plan plan = make_plan(c, margin);
  const Plan full = make_plan(c, 0);
  EXPECT_LT(plan.points.size(), full.points.size());
  EXPECT_GT(plan.points.size(), 0u);
  for (const auto& p : plan.points)
    for (Role r : {Role::Tool, Role::Workpiece})
      for (int k = 0; k < 6; ++k) {
        const DhRow& row = c.robot(r).model.rows[static_cast<std::size_t>(k)];
        EXPECT_GE(p.joints(r)[k], row.min_deg + margin);
        EXPECT_LE(p.joints(r)[k], row.max_deg - margin);
      }
  // Every point of the margin plan is in the full plan (a margin only removes points).
  std::set<std::array<double, 3>> all;
  for (const auto& p : full.points) all.insert({p.p_b_t.x(), p.p_b_t.y(), p.p_b_t.z()});
  for (const auto& p : plan.points)
    EXPECT_TRUE(all.count({p.p_b_t.x(), p.p_b_t.y(), p.p_b_t.z()})) << p.id;
}

class PlanFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = (fs::temp_directory_path() /
            ("coreg_grid_" +
             std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" +
             std::to_string(::getpid())))
               .string();
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const std::string& f) const { return dir_ + "/" + f; }
  std::string dir_;
};

TEST_F(PlanFiles, RoundTripExactly) {
  const Plan a = make_plan(cell_preset("paper"), 0);
  write_plan(path("plan.csv"), a, {"a comment"});
  const Plan b = read_plan(path("plan.csv"));
  ASSERT_EQ(a.points.size(), b.points.size());
  for (std::size_t i = 0; i < a.points.size(); ++i) {
    EXPECT_EQ(a.points[i].id, b.points[i].id);
    EXPECT_EQ(a.points[i].p_b_t, b.points[i].p_b_t);
    EXPECT_EQ(a.points[i].tool, b.points[i].tool);
    EXPECT_EQ(a.points[i].workpiece, b.points[i].workpiece);
  }
}

TEST_F(PlanFiles, APlanOfAnotherCellIsRefusedWithItsLine) {
  const Plan a = make_plan(cell_preset("paper"), 0);
  write_plan(path("plan.csv"), a, {});
  Cell moved = cell_preset("paper");
  moved.workpiece.S_T_B = moved.workpiece.S_T_B * Eigen::Translation3d(0, 5, 0);
  try {
    check_plan_against_cell(read_plan(path("plan.csv")), moved);
    FAIL() << "no error";
  } catch (const InputError& e) {
    // The first data row is line 2 (header on line 1) and its workpiece joints miss by 5 mm.
    EXPECT_EQ(e.line(), 2u);
    EXPECT_EQ(e.field(), "workpiece_A1..A6");
    EXPECT_NE(std::string(e.what()).find("another cell"), std::string::npos) << e.what();
  }
}

TEST_F(PlanFiles, BadPlansNameFileLineAndField) {
  std::ofstream(path("bad.csv")) << "id,x,y,z,tool_A1,tool_A2,tool_A3,tool_A4,tool_A5,tool_A6,"
                                    "workpiece_A1,workpiece_A2,workpiece_A3,workpiece_A4,"
                                    "workpiece_A5,workpiece_A6\n"
                                    "P1,1,2,3,0,0,0,0,0,0,0,0,0,0,0,0\n"
                                    "P2,1,2,3,0,0,x,0,0,0,0,0,0,0,0,0\n";
  try {
    read_plan(path("bad.csv"));
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.line(), 3u);
    EXPECT_EQ(e.field(), "tool_A3");
  }
  std::ofstream(path("short.csv")) << "id,x,y,z\nP1,1,2,3\n";
  try {
    read_plan(path("short.csv"));
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "tool_A1");
  }
}

// A KRL reader of its own: the .dat's E6AXIS declarations by name, the .src's PTP and WAIT
// statements in order.
struct KrlReadBack {
  std::map<std::string, std::array<std::string, 6>> points;
  std::vector<std::string> motions;  // point names in PTP order
  std::vector<std::string> statements;
};

KrlReadBack read_krl(const std::string& src, const std::string& dat) {
  KrlReadBack k;
  const std::regex decl(
      R"(^DECL E6AXIS (\w+)=\{A1 ([-0-9.]+),A2 ([-0-9.]+),A3 ([-0-9.]+),A4 ([-0-9.]+),)"
      R"(A5 ([-0-9.]+),A6 ([-0-9.]+),E1 0\.0,E2 0\.0,E3 0\.0,E4 0\.0,E5 0\.0,E6 0\.0\}.*$)");
  std::istringstream d(dat);
  for (std::string line; std::getline(d, line);) {
    std::smatch m;
    if (std::regex_match(line, m, decl)) k.points[m[1]] = {m[2], m[3], m[4], m[5], m[6], m[7]};
  }
  std::istringstream s(src);
  for (std::string line; std::getline(s, line);) {
    if (line.rfind("PTP ", 0) == 0) k.motions.push_back(line.substr(4));
    if (line.rfind("PTP ", 0) == 0 || line.rfind("WAIT SEC", 0) == 0) k.statements.push_back(line);
  }
  return k;
}

TEST(Program, KrlReadBackEqualsThePlan) {
  const Plan plan = make_plan(cell_preset("paper"), 0);
  for (Role r : {Role::Tool, Role::Workpiece}) {
    ProgramSettings s;
    s.robot = r;
    s.wait_s = 1.5;
    const KrlProgram p = make_krl(plan, s);
    EXPECT_EQ(p.name, "coreg_" + role_name(r));
    EXPECT_NE(p.src.find("DEF coreg_" + role_name(r) + "( )"), std::string::npos);
    EXPECT_NE(p.dat.find("DECL REAL WAIT_S=1.500"), std::string::npos);
    EXPECT_EQ(p.src.substr(p.src.size() - 4), "END\n");
    const KrlReadBack k = read_krl(p.src, p.dat);
    ASSERT_EQ(k.motions.size(), plan.points.size());
    ASSERT_EQ(k.points.size(), plan.points.size());
    for (std::size_t i = 0; i < plan.points.size(); ++i) {
      // Every motion is followed by its wait.
      EXPECT_EQ(k.statements[2 * i], "PTP " + k.motions[i]);
      EXPECT_EQ(k.statements[2 * i + 1], "WAIT SEC WAIT_S");
      const auto& axes = k.points.at(k.motions[i]);
      for (int j = 0; j < 6; ++j)
        EXPECT_EQ(std::stod(axes[static_cast<std::size_t>(j)]), plan.points[i].joints(r)[j])
            << role_name(r) << " " << plan.points[i].id << " A" << j + 1;
    }
  }
}

TEST(Program, CsvHoldsTheJoints) {
  const Plan plan = make_plan(cell_preset("paper"), 0);
  const std::string csv = make_joint_csv(plan, Role::Workpiece);
  std::istringstream in(csv);
  std::string line;
  std::getline(in, line);  // comment
  std::getline(in, line);
  EXPECT_EQ(line, "id,A1,A2,A3,A4,A5,A6");
  std::size_t i = 0;
  while (std::getline(in, line)) {
    std::istringstream f(line);
    std::string id, v;
    std::getline(f, id, ',');
    EXPECT_EQ(id, plan.points[i].id);
    for (int j = 0; j < 6; ++j) {
      std::getline(f, v, ',');
      EXPECT_EQ(std::stod(v), plan.points[i].workpiece[j]);
    }
    ++i;
  }
  EXPECT_EQ(i, plan.points.size());
}

TEST(Program, NamesMustBeKrlNames) {
  EXPECT_NO_THROW(check_krl_name("coreg_tool"));
  EXPECT_THROW(check_krl_name("1abc"), InputError);
  EXPECT_THROW(check_krl_name("a-b"), InputError);
  EXPECT_THROW(check_krl_name(std::string(25, 'a')), InputError);
}

}  // namespace
}  // namespace coreg
