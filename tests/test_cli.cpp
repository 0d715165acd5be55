// The coreg command line, end to end: every subcommand on the paper cell, its outputs against
// the cell's truth, and every kind of bad input with the exact message it prints.
#include <nlohmann/json.hpp>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "coreg/core/pose.hpp"
#include "coreg/io/transform_file.hpp"
#include "support/cli.hpp"
#include "support/support.hpp"
#include "support/synthetic_cell.hpp"

namespace coreg {
namespace {
namespace fs = std::filesystem;

class Cli : public test::FolderTest {
 protected:
  testcell::Cell cell(testcell::Settings s = {}) {
    s.decimals = -1;  // every digit, so that files carry the cell exactly
    testcell::Cell c = testcell::make_cell(s);
    testcell::write_cell(c, dir_);
    return c;
  }
  nlohmann::json json(const std::string& name) {
    return nlohmann::json::parse(test::slurp(dir_ + "/" + name));
  }
};

const std::string kBases = " --tool-base S_T_B_T.json --workpiece-base S_T_B_W.json";

TEST_F(Cli, AnalyzeGivesTable1OfTheCell) {
  const auto c = cell();
  const auto r = coreg(
      "analyze --tool tool.csv --workpiece workpiece.csv --tool-base S_T_B_T.json "
      "--json a.json --per-point pp.csv");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("Relative positional deviations e = p_T - p_W, frame B_T (472 pairs"),
            std::string::npos)
      << r.out;
  // Reference: in a rigid cell p_W = C p_T, so e_i = g_i - C g_i at the grid points.
  const Eigen::Matrix3Xd e = c.grid_b_t - c.C() * c.grid_b_t;
  const auto j = json("a.json");
  EXPECT_EQ(j["n_pairs"], 472);
  EXPECT_NEAR(j["before"]["x"]["mean"].get<double>(), e.row(0).mean(), 1e-9);
  EXPECT_NEAR(j["before"]["y"]["min"].get<double>(), e.row(1).minCoeff(), 1e-9);
  EXPECT_NEAR(j["before"]["eps"]["max"].get<double>(), e.colwise().norm().maxCoeff(), 1e-9);
  const double m = e.row(2).mean();
  const double sd = std::sqrt((e.row(2).array() - m).square().sum() / 471.0);
  EXPECT_NEAR(j["before"]["z"]["std"].get<double>(), sd, 1e-9);
  const std::string pp = test::slurp(dir_ + "/pp.csv");
  EXPECT_EQ(pp.substr(0, pp.find('\n')), "id,e_x,e_y,e_z,eps");
  EXPECT_EQ(std::count(pp.begin(), pp.end(), '\n'), 473);
}

TEST_F(Cli, CompensateRecoversTcWithEveryMethodAndWritesTheDocumentedKeys) {
  const auto c = cell();
  for (const std::string m : {"svd", "dq", "lm", "icp"}) {
    const auto r = coreg("compensate --tool tool.csv --workpiece workpiece.csv" + kBases +
                         " --method " + m + " --json c.json");
    ASSERT_EQ(r.code, 0) << r.err;
    const auto j = json("c.json");
    for (const char* k :
         {"method", "n_pairs", "n_inliers", "rejected", "termination", "T_C", "B_T_T_B_W_corrected",
          "before", "after", "reduction", "coreg_version", "command"})
      EXPECT_TRUE(j.contains(k)) << k;
    for (const char* t : {"T_C", "B_T_T_B_W_corrected"})
      for (const char* f : {"translation_mm", "rotation_deg", "matrix"})
        EXPECT_TRUE(j[t].contains(f)) << t << f;
    for (const char* s : {"before", "after"})
      for (const char* comp : {"x", "y", "z", "eps"})
        for (const char* f : {"mean", "min", "max", "std"}) EXPECT_TRUE(j[s][comp].contains(f));
    EXPECT_EQ(j["method"], m);
    EXPECT_EQ(j["termination"], "converged");
    EXPECT_EQ(j["n_pairs"], 472);
    EXPECT_EQ(j["n_inliers"], 472);
    const Eigen::Isometry3d T_C = transform_from_json(j["T_C"], "T_C");
    EXPECT_LT((T_C.translation() - c.T_C.translation()).norm(), 1e-6) << m;
    EXPECT_LT(test::angle_between_deg(T_C, c.T_C), 1e-6) << m;
    const Eigen::Vector3d t = Eigen::Map<const Eigen::Vector3d>(
        j["T_C"]["translation_mm"].get<std::vector<double>>().data());
    EXPECT_LT((t - Eigen::Vector3d(-1.81, 6.96, 1.41)).norm(), 1e-6);
    const Eigen::Vector3d rot = Eigen::Map<const Eigen::Vector3d>(
        j["T_C"]["rotation_deg"].get<std::vector<double>>().data());
    EXPECT_LT((rot - Eigen::Vector3d(0.16, 0.00, 0.12)).cwiseAbs().maxCoeff(), 1e-6);
    EXPECT_GT(j["reduction"].get<double>(), 0.999999);
  }
}

#ifdef COREG_PCL_MODULE
// PCL is opened when a command first asks for one of its estimators or rejectors, not at
// start-up (the dynamic loader's own list of the files it opens, LD_DEBUG=files).
TEST_F(Cli, PclIsLoadedOnlyWhenAskedFor) {
  cell();
  ASSERT_EQ(setenv("LD_DEBUG", "files", 1), 0);
  const auto kabsch = coreg("compensate --tool tool.csv --workpiece workpiece.csv" + kBases +
                            " --method kabsch --reject distance:0.5 --json k.json");
  const auto svd = coreg("compensate --tool tool.csv --workpiece workpiece.csv" + kBases +
                         " --method svd --json s.json");
  const auto version = coreg("--version");
  unsetenv("LD_DEBUG");
  ASSERT_EQ(kabsch.code, 0) << kabsch.err;
  ASSERT_EQ(svd.code, 0) << svd.err;
  ASSERT_EQ(version.code, 0) << version.err;
  ASSERT_NE(version.err.find("libcoreg_registration.so"), std::string::npos) << version.err;
  EXPECT_EQ(version.err.find("libpcl_"), std::string::npos) << version.err;
  // coreg's Kabsch runs without PCL; PCL's distance rejector opens it.
  EXPECT_NE(kabsch.err.find("libcoreg_registration_pcl.so"), std::string::npos);
  EXPECT_NE(kabsch.err.find("libpcl_registration"), std::string::npos);
  EXPECT_NE(svd.err.find("libcoreg_registration_pcl.so"), std::string::npos);
  ASSERT_EQ(setenv("LD_DEBUG", "files", 1), 0);
  const auto plain = coreg("compensate --tool tool.csv --workpiece workpiece.csv" + kBases +
                           " --method kabsch --json p.json");
  unsetenv("LD_DEBUG");
  ASSERT_EQ(plain.code, 0) << plain.err;
  EXPECT_EQ(plain.err.find("libpcl_"), std::string::npos) << plain.err;
  EXPECT_EQ(json("p.json")["T_C"], json("k.json")["T_C"]);  // nothing rejected in the cell
}
#endif

TEST_F(Cli, CompensateRejectsTheMovedPairsAndListsThem) {
  testcell::Settings s;
  s.tracker_noise_mm = 0.02;
  s.outlier_fraction = 0.05;
  const auto c = cell(s);
  const auto r = coreg("compensate --tool tool.csv --workpiece workpiece.csv" + kBases +
                       " --reject ransac:0.5 --json c.json");
  ASSERT_EQ(r.code, 0) << r.err;
  auto rejected = json("c.json")["rejected"].get<std::vector<std::string>>();
  auto moved = c.outlier_ids;
  std::sort(rejected.begin(), rejected.end());
  std::sort(moved.begin(), moved.end());
  EXPECT_EQ(rejected, moved);
  EXPECT_EQ(json("c.json")["rejected_detail"].size(), moved.size());
  EXPECT_NE(r.out.find("rejected " + moved.front() + ": outside the RANSAC consensus"),
            std::string::npos)
      << r.out;
}

TEST_F(Cli, ApplyMakesTheWorkpieceRobotMeetTheTarget) {
  const auto c = cell();
  ASSERT_EQ(
      coreg("compensate --tool tool.csv --workpiece workpiece.csv" + kBases + " --json c.json")
          .code,
      0);
  const auto r = coreg("apply --compensation c.json --poses targets.csv -o w.csv");
  ASSERT_EQ(r.code, 0) << r.err;
  std::istringstream in(test::slurp(dir_ + "/w.csv"));
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "id,X,Y,Z,A,B,C");
  std::ifstream targets(dir_ + "/targets.csv");
  std::string tline;
  std::getline(targets, tline);  // comment
  std::getline(targets, tline);  // header
  int n = 0;
  const Eigen::Isometry3d B_true = c.B_T_T_B_W * c.T_C;
  while (std::getline(in, line) && std::getline(targets, tline)) {
    auto parse = [](const std::string& l, std::string& id) {
      std::istringstream ls(l);
      std::getline(ls, id, ',');
      Eigen::Matrix<double, 6, 1> v;
      std::string f;
      for (int k = 0; k < 6; ++k) {
        std::getline(ls, f, ',');
        v[k] = std::stod(f);
      }
      return v;
    };
    std::string id_w, id_t;
    const auto w = parse(line, id_w);
    const auto t = parse(tline, id_t);
    EXPECT_EQ(id_w, id_t);
    const Eigen::Isometry3d reached = B_true * pose_from_kuka(w);
    const Eigen::Isometry3d P = pose_from_kuka(t);
    EXPECT_LT((reached.translation() - P.translation()).norm(), 1e-6) << id_w;
    EXPECT_LT(test::angle_between_deg(reached, P), 1e-6) << id_w;
    ++n;
  }
  EXPECT_EQ(n, 5);
}

TEST_F(Cli, SingleRobotModeFitsTheDesiredPointsIntoTheTrackerFrame) {
  const auto c = cell();
  // Desired = the commanded grid in metres, measured = the tool robot's (rigid, noise-free) points.
  std::ofstream d(dir_ + "/desired.txt");
  d.precision(17);
  for (Eigen::Index i = 0; i < c.grid_b_t.cols(); ++i)
    d << c.ids[static_cast<std::size_t>(i)] << ' ' << c.grid_b_t(0, i) / 1000 << ' '
      << c.grid_b_t(1, i) / 1000 << ' ' << c.grid_b_t(2, i) / 1000 << '\n';
  d.close();
  const auto r =
      coreg("analyze --measured tool.csv --desired desired.txt --desired-unit m --json s.json");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = json("s.json");
  EXPECT_EQ(j["mode"], "single");
  EXPECT_LT(j["residual"]["eps"]["max"].get<double>(), 1e-6);
  EXPECT_TRUE(test::near_transform(transform_from_json(j["T_measured_desired"], "fit"), c.S_T_B_T,
                                   1e-12, 1e-6));
}

TEST_F(Cli, PerFileFormatOptionsOverrideTheGeneralOnes) {
  cell();
  ASSERT_EQ(coreg("analyze --tool tool.csv --workpiece workpiece.csv --tool-base S_T_B_T.json "
                  "--json mm.json")
                .code,
            0);
  // The tool file again, in metres with decimal commas and semicolons.
  std::ifstream in(dir_ + "/tool.csv");
  std::ofstream out(dir_ + "/tool_m.csv");
  std::string line;
  std::getline(in, line);
  std::getline(in, line);
  out << "point;X [m];Y [m];Z [m]\r\n";
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    std::string id, f;
    std::getline(ls, id, ',');
    out << id;
    for (int k = 0; k < 3; ++k) {
      std::getline(ls, f, ',');
      std::ostringstream v;
      v.precision(17);
      v << std::stod(f) / 1000;
      std::string s = v.str();
      std::replace(s.begin(), s.end(), '.', ',');
      out << ';' << s;
    }
    out << "\r\n";
  }
  out.close();
  const auto r = coreg(
      "analyze --tool tool_m.csv --workpiece workpiece.csv --tool-base S_T_B_T.json "
      "--tool-unit m --tool-columns 'X [m],Y [m],Z [m]' --json m.json");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NEAR(json("m.json")["before"]["eps"]["mean"].get<double>(),
              json("mm.json")["before"]["eps"]["mean"].get<double>(), 1e-9);
}

// Bad input: exit code 2, the exact message, and no output file.
TEST_F(Cli, MalformedFilesGiveExactErrors) {
  cell();
  write("bad.csv", "id,x,y,z\nP001,1,2,3\nP002,1,2,oops\n");
  write("nocol.csv", "id,x,y\nP001,1,2\n");
  write("nan.csv", "id,x,y,z\nP001,1,NaN,3\n");
  write("empty.csv", "");
  write("other.csv", "id,x,y,z\nQ1,1,2,3\nQ2,4,5,6\nQ3,7,8,10\n");
  struct Case {
    std::string file, message;
  };
  const Case cases[] = {
      {"bad.csv", "coreg: error: bad.csv:3: field 'z': 'oops' is not a number\n"},
      {"nocol.csv",
       "coreg: error: nocol.csv: no column named z in the header; choose with --columns\n"},
      {"nan.csv", "coreg: error: nan.csv:2: field 'y': 'NaN' is not a finite number\n"},
      {"empty.csv", "coreg: error: empty.csv: the file is empty\n"},
  };
  for (const auto& k : cases) {
    for (const std::string cmd : {"analyze", "compensate"}) {
      const auto r =
          coreg(cmd + " --tool tool.csv --workpiece " + k.file + kBases + " --json out.json");
      EXPECT_EQ(r.code, 2) << cmd << " " << k.file;
      EXPECT_EQ(r.err, k.message) << cmd;
      EXPECT_FALSE(exists("out.json"));
    }
  }
  const auto r =
      coreg("compensate --tool other.csv --workpiece workpiece.csv" + kBases + " --json out.json");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err.substr(0, 125),
            "coreg: error: points without a partner (pair them, or skip them with "
            "--allow-unpaired): only "
            "in --tool other.csv: Q1, Q2, Q3;");
  EXPECT_NE(r.err.find("only in --workpiece workpiece.csv: P001, P002"), std::string::npos)
      << r.err;
  EXPECT_FALSE(exists("out.json"));
}

TEST_F(Cli, UnpairedIdsCanBeSkippedAndAreListed) {
  cell();
  std::string w = test::slurp(dir_ + "/workpiece.csv");
  const auto p = w.find("P007,");
  w.erase(p, w.find('\n', p) - p + 1);
  write("w6.csv", w);
  const auto r = coreg(
      "analyze --tool tool.csv --workpiece w6.csv --tool-base S_T_B_T.json --allow-unpaired --json "
      "a.json");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err, "warning: skipped: P007 only in --tool\n");  // a pair left out is warned of
  EXPECT_EQ(json("a.json")["n_pairs"], 471);
  EXPECT_EQ(json("a.json")["unpaired"]["only_in_tool"], nlohmann::json::array({"P007"}));
}

TEST_F(Cli, DegenerateGeometryEndsWithoutATransform) {
  cell();
  write("t.csv", "id,x,y,z\nA,0,0,0\nB,10,10,10\nC,20,20,20\nD,30,30,30\n");
  write("w.csv", "id,x,y,z\nA,1,0,0\nB,11,10,10\nC,21,20,20\nD,31,30,30\n");
  const auto r = coreg(
      "compensate --tool t.csv --workpiece w.csv --frame B_T --base B_T_T_B_W.json --json c.json");
  EXPECT_EQ(r.code, 3);
  const std::string head =
      "coreg: error: no compensation: degenerate: source: the 4 points lie on one line (RMS "
      "spread across it ";
  EXPECT_EQ(r.err.substr(0, head.size()), head);
  EXPECT_NE(r.err.find(" mm, along it 19.36491673103708"), std::string::npos)
      << r.err;  // sqrt(375)
  EXPECT_EQ(r.err.substr(r.err.size() - 51),
            " mm); the rotation about that line is undetermined\n");
  EXPECT_FALSE(exists("c.json"));
  write("t2.csv", "id,x,y,z\nA,0,0,0\nB,10,0,0\n");
  write("w2.csv", "id,x,y,z\nA,1,0,0\nB,11,0,0\n");
  const auto r2 =
      coreg("compensate --tool t2.csv --workpiece w2.csv --frame B_T --base B_T_T_B_W.json");
  EXPECT_EQ(r2.code, 3);
  EXPECT_EQ(
      r2.err,
      "coreg: error: no compensation: degenerate: source: the 2 points lie on one line (RMS "
      "spread across it 0 mm, along it 5 mm); the rotation about that line is undetermined\n");
}

TEST_F(Cli, FrameAndOutputMistakesAreCaught) {
  cell();
  const std::string before = test::slurp(dir_ + "/tool.csv");
  auto r =
      coreg("compensate --tool tool.csv --workpiece workpiece.csv" + kBases + " --json tool.csv");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err,
            "coreg: error: --json tool.csv: is an input file; coreg never overwrites an input\n");
  EXPECT_EQ(test::slurp(dir_ + "/tool.csv"), before);
  r = coreg("analyze --tool tool.csv --workpiece workpiece.csv");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(
      r.err,
      "coreg: error: the measured positions are in the tracker frame S: give the tool robot's "
      "base with --tool-base S_T_B_T, or say --frame B_T if they are already in its base frame\n");
  r = coreg("compensate --tool tool.csv --workpiece workpiece.csv --tool-base S_T_B_T.json");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(
      r.err,
      "coreg: error: the compensation needs the base-to-base transform: give --base B_T_T_B_W, "
      "or --tool-base S_T_B_T and --workpiece-base S_T_B_W\n");
  r = coreg("compensate --tool tool.csv --workpiece workpiece.csv" + kBases +
            " --base B_T_T_B_W.json");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(
      r.err,
      "coreg: error: give either --base B_T_T_B_W or --workpiece-base S_T_B_W (Eq. 7), not both\n");
  r = coreg("compensate --tool tool.csv --workpiece workpiece.csv" + kBases + " --reject ransac");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, "coreg: error: --reject ransac: needs a value, e.g. ransac:0.5\n");
  r = coreg("apply --compensation S_T_B_T.json --poses targets.csv");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err,
            "coreg: error: S_T_B_T.json: field 'B_T_T_B_W_corrected': missing: expected the JSON "
            "written by coreg compensate --json\n");
  r = coreg("frobnicate");
  EXPECT_EQ(r.code, 2);
}

// '-' is standard output for every output that is a stream; the tables then go to stderr, two
// outputs on stdout are refused, and an output that is a file or folder refuses '-' (never a
// file named "-").
TEST_F(Cli, DashIsStandardOutputForEveryStreamOutput) {
  cell();
  const std::string both = "compensate --tool tool.csv --workpiece workpiece.csv" + kBases;
  auto r = coreg(both + " --bootstrap 0 --folds 0 --per-point pp.csv");
  ASSERT_EQ(r.code, 0) << r.err;
  r = coreg(both + " --bootstrap 0 --folds 0 --per-point -");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out, test::slurp(dir_ + "/pp.csv"));  // the CSV alone on stdout
  EXPECT_NE(r.err.find("After compensation"), std::string::npos) << r.err;
  r = coreg("analyze --tool tool.csv --workpiece workpiece.csv --tool-base S_T_B_T.json "
            "--per-point -");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out.substr(0, r.out.find('\n')), "id,e_x,e_y,e_z,eps");
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 473);
  r = coreg(both + " --per-point - --json -");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err,
            "coreg: error: --per-point -: --json - writes to standard output already; give one "
            "of them a file\n");
  r = coreg("register tool.csv workpiece.csv --method pairs -o -");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, "coreg: error: -o -: writes a point file, not to standard output\n");
  ASSERT_EQ(coreg("analyze --tool tool.csv --workpiece workpiece.csv --tool-base S_T_B_T.json "
                  "--json a.json").code, 0);
  r = coreg("map --analysis a.json -o -");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, "coreg: error: -o -: writes a folder of PNG images, not to standard output\n");
  EXPECT_FALSE(fs::exists(dir_ + "/-"));
}

TEST_F(Cli, ASolverAtItsIterationCapSaysSo) {
  cell();
  const auto r = coreg("compensate --tool tool.csv --workpiece workpiece.csv" + kBases +
                       " --method icp --max-iterations 1 --json c.json");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err, "warning: ICP stopped at its iteration cap (1) before it converged\n");
  const auto j = json("c.json");
  EXPECT_EQ(j["termination"], "max_iterations");
  EXPECT_EQ(j["iterations"], 1);
}

TEST_F(Cli, ApplyRejectsMalformedPoses) {
  cell();
  ASSERT_EQ(
      coreg("compensate --tool tool.csv --workpiece workpiece.csv" + kBases + " --json c.json")
          .code,
      0);
  write("p.csv", "id,X,Y,Z,A,B,C\nT1,1,2,3,0,90,0\nT2,1,2,3,0,ninety,0\n");
  auto r = coreg("apply --compensation c.json --poses p.csv -o w.csv");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, "coreg: error: p.csv:3: field 'B': 'ninety' is not a number\n");
  EXPECT_FALSE(exists("w.csv"));
  write("q.csv", "id,X,Y,Z,A,B\nT1,1,2,3,0,90\n");
  r = coreg("apply --compensation c.json --poses q.csv -o w.csv");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(
      r.err,
      "coreg: error: q.csv: pose columns: no column named 'C'; the header has 'id', 'X', 'Y', "
      "'Z', 'A', 'B'\n");
  // Stdout by default, ids kept in their order.
  r = coreg("apply --compensation c.json --poses targets.csv");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out.substr(0, r.out.find('\n')), "id,X,Y,Z,A,B,C");
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 6);
}

TEST_F(Cli, EveryFlagIsExplainedWithUnits) {
  for (const std::string cmd : {"analyze", "compensate", "apply"}) {
    const auto r = coreg(cmd + " --help");
    EXPECT_EQ(r.code, 0) << cmd;
    EXPECT_NE(r.out.find("mm"), std::string::npos) << cmd;
  }
  const auto r = coreg("compensate --help");
  for (const char* flag :
       {"--tool-unit", "--workpiece-columns", "--reject", "--max-correspondence-distance",
        "--translation-epsilon", "--rotation-epsilon", "--pair-by", "--frame"})
    EXPECT_NE(r.out.find(flag), std::string::npos) << flag;
}

}  // namespace
}  // namespace coreg
