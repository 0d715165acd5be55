// coreg grid, program and simulate end to end: the shipped paper cell is exactly what the
// commands write, a seed gives the same bytes, the closed loop measures what compensate
// predicted, and bad input names its file, line and field.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <Eigen/Geometry>
#include <filesystem>
#include <sstream>

#include "support/cli.hpp"

namespace coreg {
namespace {
namespace fs = std::filesystem;

class CellCli : public test::FolderTest {
 protected:
  nlohmann::json json(const std::string& name) const { return json_at(path(name)); }
  static nlohmann::json json_at(const std::string& file) {
    return nlohmann::json::parse(test::slurp(file));
  }
  void make_plan() {
    const auto r = coreg("grid --cell paper -o plan.csv");
    ASSERT_EQ(r.code, 0) << r.err;
  }
};

TEST_F(CellCli, TheShippedCellIsWhatTheCommandsWrite) {
  const std::string script = std::string(COREG_SOURCE_DIR) + "/scripts/make-datasets.sh";
  const auto r = test::run(
      "/usr/bin/env", "COREG='" + std::string(COREG_BINARY) + "' bash '" + script + "' gen", dir_);
  ASSERT_EQ(r.code, 0) << r.err;
  const fs::path shipped = fs::path(COREG_SOURCE_DIR) / "datasets" / "paper-cell";
  std::size_t compared = 0;
  for (const auto& e : fs::recursive_directory_iterator(path("gen"))) {
    if (!e.is_regular_file()) continue;
    const fs::path rel = fs::relative(e.path(), path("gen"));
    EXPECT_EQ(test::slurp(e.path().string()), test::slurp((shipped / rel).string()))
        << rel << " differs: run scripts/make-datasets.sh";
    ++compared;
  }
  // plan, 2 x (src, dat), tool, workpiece, two bases, truth.json, truth_points.csv, and the
  // sweeps: 2 robots x (a1, a2, a5) and their truth.json
  EXPECT_EQ(compared, 18u);
}

TEST_F(CellCli, ASeedGivesTheSameBytes) {
  make_plan();
  for (const char* args : {"--seed 5 -o a", "--seed 5 -o b", "--seed 6 -o c"}) {
    const auto r = coreg(std::string("simulate --cell paper --plan plan.csv ") + args);
    ASSERT_EQ(r.code, 0) << r.err;
  }
  for (const char* f : {"tool.csv", "workpiece.csv", "truth.json", "truth_points.csv"})
    EXPECT_EQ(test::slurp(path(std::string("a/") + f)), test::slurp(path(std::string("b/") + f)))
        << f;
  EXPECT_NE(test::slurp(path("a/tool.csv")), test::slurp(path("c/tool.csv")));
  EXPECT_EQ(json("a/truth.json")["seed"], 5);
  EXPECT_EQ(json("a/truth.json")["n_points"], 511);
}

TEST_F(CellCli, TheClosedLoopMeasuresWhatCompensatePredicted) {
  make_plan();
  auto r = coreg("simulate --cell paper --plan plan.csv --seed 472 -o sim");
  ASSERT_EQ(r.code, 0) << r.err;
  r = coreg(
      "compensate --tool sim/tool.csv --workpiece sim/workpiece.csv --tool-base sim/tool_base.json"
      " --workpiece-base sim/workpiece_base.json --method icp --json comp.json");
  ASSERT_EQ(r.code, 0) << r.err;
  r = coreg("simulate --cell paper --plan plan.csv --seed 472 -o sim --compensation comp.json");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto cl = json("sim/closed_loop.json");
  const double predicted = cl["after_predicted"]["eps"]["mean"];
  const double measured = cl["after_measured"]["eps"]["mean"];
  // The second measurement has its own scatter (about 0.024 mm per axis of e, over 511 points
  // a few um on the mean eps) and joints rounded anew: measured 0.4050 against 0.4082 predicted.
  EXPECT_NEAR(measured, predicted, 0.015);
  EXPECT_NEAR(cl["after_measured"]["y"]["mean"].get<double>(), 0.0, 0.05);
  EXPECT_GE(cl["reduction_measured"].get<double>(), 0.85);
  EXPECT_LE(cl["reduction_measured"].get<double>(), 0.95);
  EXPECT_EQ(cl["skipped_unreachable"].size(), 0u);
  EXPECT_TRUE(exists("sim/workpiece_compensated.csv"));
  // The closed loop leaves the first measurement's files as they were.
  const auto again = coreg("simulate --cell paper --plan plan.csv --seed 472 -o again");
  ASSERT_EQ(again.code, 0);
  EXPECT_EQ(test::slurp(path("sim/workpiece.csv")), test::slurp(path("again/workpiece.csv")));
}

TEST_F(CellCli, APrintedCellGivesThePresetsPlan) {
  auto r = coreg("grid --cell paper --print-cell");
  ASSERT_EQ(r.code, 0) << r.err;
  write("cell.json", r.out);
  make_plan();
  r = coreg("grid --cell cell.json -o plan2.csv");
  ASSERT_EQ(r.code, 0) << r.err;
  auto rows = [&](const std::string& f) {  // without the comment that names the cell's source
    std::string s = test::slurp(path(f));
    return s.substr(s.find("\nid,"));
  };
  EXPECT_EQ(rows("plan.csv"), rows("plan2.csv"));
  EXPECT_NE(r.err.find("511 of 891 grid points"), std::string::npos) << r.err;
}

TEST_F(CellCli, ProgramsWalkThePlan) {
  make_plan();
  auto r = coreg(
      "program --plan plan.csv --robot workpiece -o krl --wait 0.5 --name MEAS_W --cell paper");
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string src = test::slurp(path("krl/MEAS_W.src"));
  const std::string dat = test::slurp(path("krl/MEAS_W.dat"));
  EXPECT_NE(src.find("DEF MEAS_W( )"), std::string::npos);
  EXPECT_NE(dat.find("DECL REAL WAIT_S=0.500"), std::string::npos);
  std::size_t ptp = 0;
  for (std::size_t at = src.find("\nPTP XP"); at != std::string::npos;
       at = src.find("\nPTP XP", at + 1))
    ++ptp;
  EXPECT_EQ(ptp, 511u);
  r = coreg("program --plan plan.csv --robot tool --format csv -o joints");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(exists("joints/coreg_tool.csv"));
}

TEST_F(CellCli, BadInputIsNamed) {
  make_plan();
  auto r = coreg("grid --cell no-such-cell -o x.csv");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("cell 'no-such-cell' is neither a file nor a preset (paper)"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(exists("x.csv"));

  r = coreg("program --plan plan.csv --robot tool -o p --name 9lives");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("'9lives' is not a KRL name"), std::string::npos) << r.err;
  EXPECT_FALSE(exists("p/9lives.src"));

  // A plan whose line 7 was edited (tool A2 off by 1 deg) does not belong to the cell.
  std::string plan = test::slurp(path("plan.csv"));
  std::vector<std::string> lines;
  for (std::size_t a = 0, b; (b = plan.find('\n', a)) != std::string::npos; a = b + 1)
    lines.push_back(plan.substr(a, b - a));
  ASSERT_EQ(lines[4].substr(0, 3), "id,");
  std::vector<std::string> f;
  for (std::size_t a = 0, b = 0; b != std::string::npos; a = b + 1) {
    b = lines[6].find(',', a);
    f.push_back(lines[6].substr(a, b == std::string::npos ? b : b - a));
  }
  f[5] = std::to_string(std::stod(f[5]) + 1.0);
  std::string edited;
  for (std::size_t k = 0; k < f.size(); ++k) edited += (k ? "," : "") + f[k];
  lines[6] = edited;
  std::string text;
  for (const auto& l : lines) text += l + "\n";
  write("edited.csv", text);
  r = coreg("simulate --cell paper --plan edited.csv -o out");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("edited.csv:7: field 'tool_A1..A6': point " + f[0]), std::string::npos)
      << r.err;
  EXPECT_FALSE(exists("out/tool.csv"));

  // A compensation made for another base transform.
  write("comp.json", R"({"B_T_T_B_W": {"translation_mm": [0, -1000, 0], "rotation_deg": [0, 0, 0]},
    "B_T_T_B_W_corrected": {"translation_mm": [0, -1000, 0], "rotation_deg": [0, 0, 0]}})");
  r = coreg("simulate --cell paper --plan plan.csv -o out --compensation comp.json");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("comp.json: field 'B_T_T_B_W': differs from the nominal base transform"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(exists("out/tool.csv"));

  // An output that would overwrite an input: nothing is written, the input stays.
  const std::string T_C = R"({"translation_mm": [1, 2, 3], "rotation_deg": [0, 0, 0.1]})";
  write("truth.json", T_C);
  r = coreg("simulate --cell paper --plan plan.csv -o . --true-compensation truth.json");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("truth.json"), std::string::npos) << r.err;
  EXPECT_EQ(test::slurp(path("truth.json")), T_C);
  EXPECT_FALSE(exists("tool.csv"));
}

TEST_F(CellCli, TheWholePaperFromTheSweeps) {
  // Calibrate both robots from the shipped sweeps, Eq. 7, plan and measure with the calibrated
  // cell, compensate: every step against the simulator's truth.
  const std::string d = std::string(COREG_SOURCE_DIR) + "/datasets/paper-cell/";
  for (const char* r : {"tool", "workpiece"}) {
    const std::string R(r);
    auto run = coreg("calibrate base --a1 " + d + "sweeps/" + R + "_a1.csv --a2 " + d + "sweeps/" +
                     R + "_a2.csv -o " + R + "_base.json");
    ASSERT_EQ(run.code, 0) << run.err;
    run = coreg("calibrate reflector --sweep " + d + "sweeps/" + R + "_a5.csv -o " + R +
                "_refl.json");
    ASSERT_EQ(run.code, 0) << run.err;
  }
  const auto truth = json_at(d + "sweeps/truth.json");
  auto pose = [](const nlohmann::json& j) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) T.matrix()(r, c) = j["matrix"][r][c].get<double>();
    return T;
  };
  auto close = [](const Eigen::Isometry3d& a, const Eigen::Isometry3d& b, double mm, double deg) {
    return (a.translation() - b.translation()).norm() <= mm &&
           Eigen::AngleAxisd(a.linear() * b.linear().transpose()).angle() * 180 /
                   3.14159265358979 <=
               deg;
  };
  for (const char* r : {"tool", "workpiece"}) {
    EXPECT_TRUE(
        close(pose(json(std::string(r) + "_base.json")), pose(truth[r]["S_T_B_axes"]), 0.05, 0.005))
        << r;
    EXPECT_NEAR(json(std::string(r) + "_refl.json")["offset_mm"].get<double>(),
                truth[r]["reflector_offset_effective_mm"].get<double>(), 0.01)
        << r;
  }
  auto run =
      coreg("calibrate pair --tool tool_base.json --workpiece workpiece_base.json -o B.json");
  ASSERT_EQ(run.code, 0) << run.err;
  EXPECT_TRUE(close(pose(json("B.json")), pose(truth["B_T_T_B_W_axes"]), 0.1, 0.01));
  run = coreg(
      "calibrate cell --cell paper --tool-base tool_base.json --workpiece-base workpiece_base.json "
      "--tool-reflector tool_refl.json --workpiece-reflector workpiece_refl.json -o cell.json");
  ASSERT_EQ(run.code, 0) << run.err;
  ASSERT_EQ(coreg("grid --cell cell.json -o plan.csv").code, 0);
  run = coreg("simulate --cell paper --plan-cell cell.json --plan plan.csv --seed 9 -o m");
  ASSERT_EQ(run.code, 0) << run.err;
  run = coreg(
      "compensate --tool m/tool.csv --workpiece m/workpiece.csv --tool-base tool_base.json "
      "--workpiece-base workpiece_base.json --method icp --json comp.json");
  ASSERT_EQ(run.code, 0) << run.err;
  // The T_C found equals what an ideal estimator finds from the true positions, with the
  // calibrated base transform.
  EXPECT_TRUE(
      close(pose(json("comp.json")["T_C"]), pose(json("m/truth.json")["T_C_ideal"]), 0.05, 0.002));
  // With the calibration the base error is mostly gone: the mean eps drops from the
  // uncalibrated cell's 5.9 mm to the robots' own errors.
  EXPECT_LT(json("comp.json")["before"]["eps"]["mean"].get<double>(), 2.5);
}

TEST_F(CellCli, BadSweepsAreNamed) {
  write("two.csv", "id,x,y,z,angle_deg\na,1,2,3,0\nb,2,3,4,5\n");
  auto r = coreg("calibrate reflector --sweep two.csv -o out.json");
  EXPECT_EQ(r.code, 3);  // read, but no circle: no trustworthy result
  EXPECT_NE(r.err.find("two.csv: 2 points: a circle needs at least 3"), std::string::npos) << r.err;
  write("line.csv", "id,x,y,z,angle_deg\na,0,0,0,0\nb,1,1,1,5\nc,2,2,2,10\nd,3,3,3,15\n");
  r = coreg("calibrate base --a1 line.csv --a2 line.csv -o out.json");
  EXPECT_EQ(r.code, 3);
  EXPECT_NE(r.err.find("A1 sweep: the points lie on a line: no circle"), std::string::npos)
      << r.err;
  write("noangle.csv", "id,x,y,z\na,100,0,0\nb,0,100,0\nc,-100,0,0\n");
  r = coreg("calibrate base --a1 noangle.csv --a2 noangle.csv -o out.json");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("angle_deg"), std::string::npos) << r.err;
  write("bad.csv", "id,x,y,z,angle_deg\na,100,0,0,0\nb,0,1x0,0,90\nc,-100,0,0,180\n");
  r = coreg("calibrate reflector --sweep bad.csv -o out.json");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("bad.csv:3: field 'y'"), std::string::npos) << r.err;
  EXPECT_FALSE(exists("out.json"));
}

// A sweep as a real export writes it: blank-separated, no header, more columns than x, y, z and
// the angle. Read with the common format flags it gives what the shipped CSV gives; a plain
// circle fit of it the same radius; the wrong robot model and the wrong joint are warned of.
TEST_F(CellCli, SweepsInAnyFormat) {
  const std::string d = std::string(COREG_SOURCE_DIR) + "/datasets/paper-cell/sweeps/";
  std::istringstream in(test::slurp(d + "tool_a5.csv"));
  std::ostringstream out;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#' || line[0] == 'i') continue;
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream f(line);
    std::string id, x, y, z, angle;
    f >> id >> x >> y >> z >> angle;
    out << "r1 " << angle << "  " << x << " " << y << " " << z << " 0 0 0 1 2 3\n";
  }
  write("a5.txt", out.str());
  auto r = coreg("calibrate reflector --sweep " + d + "tool_a5.csv -o csv.json");
  ASSERT_EQ(r.code, 0) << r.err;
  r = coreg("calibrate reflector --sweep a5.txt --columns 3,4,5 -o txt.json");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto a = nlohmann::json::parse(test::slurp(path("csv.json")));
  const auto b = nlohmann::json::parse(test::slurp(path("txt.json")));
  EXPECT_NEAR(a["offset_mm"].get<double>(), b["offset_mm"].get<double>(), 1e-9);
  r = coreg("calibrate circle --points a5.txt --columns 3,4,5 -o circle.json");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto c = nlohmann::json::parse(test::slurp(path("circle.json")));
  EXPECT_NEAR(c["radius_mm"].get<double>(), a["radius_mm"].get<double>(), 1e-9);
  EXPECT_NEAR(c["arc_deg"].get<double>(), 180, 0.01);
  // The swept joint's angle from a column without a header: the base from the A1/A2 sweeps.
  for (const char* axis : {"a1", "a2"}) {
    std::istringstream s(test::slurp(d + "tool_" + axis + ".csv"));
    std::ostringstream o;
    while (std::getline(s, line)) {
      if (line.empty() || line[0] == '#' || line[0] == 'i') continue;
      std::replace(line.begin(), line.end(), ',', '\t');
      o << line << "\t0\n";
    }
    write(std::string(axis) + ".tsv", o.str());
  }
  r = coreg("calibrate base --a1 " + d + "tool_a1.csv --a2 " + d + "tool_a2.csv -o csv_base.json");
  ASSERT_EQ(r.code, 0) << r.err;
  r = coreg("calibrate base --a1 a1.tsv --a2 a2.tsv --columns 2,3,4 --angle-column 5 -o tsv_base.json");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(test::slurp(path("csv_base.json")))["matrix"],
            nlohmann::json::parse(test::slurp(path("tsv_base.json")))["matrix"]);
  // Headerless without --angle-column: the default names a header column, and the message says
  // the file has none (not that its first row is the header).
  r = coreg("calibrate base --a1 a1.tsv --a2 a2.tsv --columns 2,3,4 -o x.json");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("the file has no header row"), std::string::npos) << r.err;
  r = coreg("calibrate base --robot ur10 --a1 " + d + "tool_a1.csv --a2 " + d +
            "tool_a2.csv -o ur10.json");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("warning: the measured A1-A2 axes (common perpendicular 25.1166 mm"),
            std::string::npos)
      << r.err;
  r = coreg("calibrate reflector --sweep " + d + "tool_a1.csv --joint 1 -o j1.json");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("is no reflector on the flange"), std::string::npos) << r.err;
}

TEST_F(CellCli, EveryFlagIsInTheHelp) {
  for (const char* cmd : {"grid", "program", "simulate"}) {
    const auto r = coreg(std::string(cmd) + " --help");
    EXPECT_EQ(r.code, 0);
    EXPECT_NE(r.out.find("--cell"), std::string::npos) << cmd;
  }
  const auto r = coreg("simulate --help");
  for (const char* flag : {"--seed", "--compensation", "--tracker-noise", "--repeatability",
                           "--outliers", "--perfect-robots", "--true-compensation"})
    EXPECT_NE(r.out.find(flag), std::string::npos) << flag;
}

}  // namespace
}  // namespace coreg
