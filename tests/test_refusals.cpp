// The regression corpus of issue 23, "never a confident wrong answer": every input that once gave
// a wrong answer with exit 0 (an ill-posed fit, a rejection that left almost nothing, a number
// that overflowed, a row read with shifted columns, pairs in different units, an ignored flag,
// an output over an input, runaway work) is run through the coreg binary. Each case states its
// exit code (2 bad input, 3 no trustworthy result), a fragment of its message, and that the
// folder holds exactly what it held before, byte for byte: nothing written, nothing changed.
// Then the overrides that give such a result anyway, marked, and the signals that interrupt a
// large write.
#include <nlohmann/json.hpp>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <random>
#include <sstream>
#include <thread>

#include "support/cli.hpp"

namespace coreg {
namespace {
namespace fs = std::filesystem;

const std::string kCell = std::string(COREG_SOURCE_DIR) + "/datasets/paper-cell/";

class Refusals : public test::FolderTest {
 protected:
  void SetUp() override {
    FolderTest::SetUp();
    for (const char* f : {"tool.csv", "workpiece.csv", "tool_base.json", "workpiece_base.json",
                          "plan.csv", "targets.csv", "truth.json"})
      fs::copy_file(kCell + f, path(f));
  }

  // Every file below the folder with its bytes.
  std::map<std::string, std::string> snapshot() const {
    std::map<std::string, std::string> m;
    for (const auto& e : fs::recursive_directory_iterator(dir_))
      if (e.is_regular_file()) m[fs::relative(e.path(), dir_).string()] = test::slurp(e.path());
    return m;
  }

  // The first `n` data rows of a shipped file (with its header).
  void head(const std::string& from, const std::string& to, int n) const {
    std::istringstream in(test::slurp(kCell + from));
    std::ostringstream out;
    std::string line;
    int rows = -1;  // the header
    while (std::getline(in, line) && rows < n) {
      out << line << '\n';
      if (!line.empty() && line[0] != '#') ++rows;
    }
    write(to, out.str());
  }

  // Runs `args`: exit `code`, `fragment` in a message that starts "coreg: error: ", nothing on
  // stdout, and the folder as it was.
  void refused(const std::string& args, int code, const std::string& fragment) {
    const auto before = snapshot();
    const test::Run r = coreg(args);
    EXPECT_EQ(r.code, code) << args << "\n" << r.err;
    EXPECT_NE(r.err.find(fragment), std::string::npos) << args << "\n" << r.err;
    EXPECT_EQ(r.err.rfind("coreg: error: ", 0), 0u) << r.err;
    EXPECT_EQ(r.out, "") << args;
    EXPECT_TRUE(snapshot() == before) << args << ": the folder changed";
  }
};

const std::string kCompensate =
    "compensate --tool tool.csv --workpiece workpiece.csv --tool-base tool_base.json "
    "--workpiece-base workpiece_base.json";

// 1. Near-collinear pairs: one grid row of the cell, and four points on a 30 mm line.
TEST_F(Refusals, IllPosedFitsGiveNoResult) {
  head("tool.csv", "t3.csv", 3);
  head("workpiece.csv", "w3.csv", 3);
  refused(
      "compensate --tool t3.csv --workpiece w3.csv --tool-base tool_base.json "
      "--workpiece-base workpiece_base.json --json c.json",
      3, "ill-conditioned: the rotation about (1.000, 0.001, -0.002) is determined only to +-224.5 deg");
  std::mt19937_64 g(1);
  std::normal_distribution<double> N(0, 0.002);
  std::ostringstream a, b;
  a << "id,x,y,z\n";
  b << "id,x,y,z\n";
  for (int i = 0; i < 4; ++i) {
    a << "P" << i << ',' << 10 * i + N(g) << ',' << N(g) << ',' << N(g) << '\n';
    b << "P" << i << ',' << 10 * i + N(g) << ',' << N(g) << ',' << N(g) << '\n';
  }
  write("la.csv", a.str());
  write("lb.csv", b.str());
  refused("register la.csv lb.csv --method pairs --json r.json", 3, "ill-conditioned: the rotation");
  refused("analyze --measured lb.csv --desired la.csv --json a.json", 3,
          "analyze: the fit of the desired points: ill-conditioned");
  refused("compare la.csv lb.csv --methods svd,kabsch --folds 2 --csv c.csv", 3,
          "compare: no method gave a well-posed transform");
}

// 2. A rejection that keeps 3 of 511 pairs.
TEST_F(Refusals, RejectionBelowItsFloorGivesNoResult) {
  refused(kCompensate + " --reject trimmed:0.001 --json c.json", 3,
          "too_many_rejected: the rejection (trimmed:0.001) kept 3 of 511 pairs (0.6 %), fewer "
          "than its floor of 256");
  refused("register tool.csv workpiece.csv --method pairs --reject trimmed:0.1", 3,
          "kept 51 of 511 pairs");
}

// 3. Finite numbers beyond anything measurable.
TEST_F(Refusals, ImplausibleNumbersAreRefusedWhereTheyAreRead) {
  std::string t = test::slurp(path("tool.csv"));
  t.replace(t.find("1788.1066"), 9, "1e308");
  write("big.csv", t);
  refused("analyze --tool big.csv --workpiece workpiece.csv --tool-base tool_base.json --json a.json",
          2, "big.csv:3: field 'x': 1e+308 mm is not a plausible coordinate (|coordinate| <= 1e+10 mm)");
  std::string p = test::slurp(path("plan.csv"));
  p.replace(p.find("70.7282"), 7, "1e308");
  write("bigplan.csv", p);
  refused("program --plan bigplan.csv --robot tool --format csv -o prog", 2,
          "bigplan.csv:6: field 'tool_A1': 1e+308 deg is not a plausible joint value");
  refused("calibrate kinematics --robot kr6-r900-sixx --joints bigplan.csv "
          "--joint-columns tool_A1,tool_A2,tool_A3,tool_A4,tool_A5,tool_A6 --measured tool.csv "
          "--id-column id -o robot.json",
          2, "bigplan.csv:6: field 'tool_A1': 1e+308 deg is not a plausible joint value");
  ASSERT_EQ(coreg("grid --cell paper --print-cell").code, 0);
  nlohmann::json cell = nlohmann::json::parse(coreg("grid --cell paper --print-cell").out);
  cell["simulation"]["tracker_noise_mm"] = 1e308;
  write("cell.json", cell.dump());
  refused("simulate --cell cell.json --plan plan.csv -o sim", 2,
          "tracker_noise_mm: 1e+308 is not plausible: expected 0 .. 100 mm");
  write("poses.csv", "id,X,Y,Z,A,B,C\nT1,450,-610,300,0,1e308,0\n");
  ASSERT_EQ(coreg(kCompensate + " --json c.json --bootstrap 0 --folds 0").code, 0);
  refused("apply --compensation c.json --poses poses.csv -o out.csv", 2,
          "poses.csv:2: field 'B': 1e+308 deg is not a plausible angle (|angle| <= 360 deg)");
  // A result file edited by hand: a null where map needs a number.
  nlohmann::json j = nlohmann::json::parse(test::slurp(path("c.json")));
  j["points"][5]["e_mm"][1] = nullptr;
  write("null.json", j.dump());
  refused("map --compensation null.json -o maps", 2, "null.json: points[5].e_mm[1]: not a number");
  refused("grid --cell paper --step 0.01 -o g.csv", 2, "grid points; at most 10^6");
}

// 4. Rows read wrong, pairs that do not belong together, flags that change nothing.
TEST_F(Refusals, InconsistentInputsAreErrors) {
  std::string w = test::slurp(path("workpiece.csv"));
  const auto at = w.find("\nP010,") + 1;
  w.insert(w.find(',', at) + 1, "0,");
  write("wide.csv", w);
  refused("analyze --tool tool.csv --workpiece wide.csv --tool-base tool_base.json", 2,
          "wide.csv:12: the row has 5 fields, the header 4");
  // The same points in another order, paired by row.
  std::istringstream in(test::slurp(path("workpiece.csv")));
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  std::swap(lines[4], lines[5]);
  std::ostringstream shuffled;
  for (const auto& l : lines) shuffled << l << '\n';
  write("shuffled.csv", shuffled.str());
  refused("analyze --tool tool.csv --workpiece shuffled.csv --tool-base tool_base.json "
          "--pair-by order",
          2, "--workpiece shuffled.csv:5: field 'id': pairing by order, point 3 has id 'P004'");
  // A workpiece file in metres read as mm.
  std::ostringstream metres;
  metres << "id,x,y,z\n";
  std::istringstream win(test::slurp(path("workpiece.csv")));
  for (std::string l; std::getline(win, l);) {
    if (l.empty() || l[0] == '#' || l[0] == 'i') continue;
    std::stringstream row(l);
    std::string id, x, y, z;
    std::getline(row, id, ',');
    std::getline(row, x, ',');
    std::getline(row, y, ',');
    std::getline(row, z, ',');
    metres << id << ',' << std::stod(x) / 1000 << ',' << std::stod(y) / 1000 << ','
           << std::stod(z) / 1000 << '\n';
  }
  write("metres.csv", metres.str());
  refused("compensate --tool tool.csv --workpiece metres.csv --tool-base tool_base.json "
          "--workpiece-base workpiece_base.json --json c.json",
          2,
          "times the scale of --workpiece (a similarity fit of the 511 pairs gives scale 0.000999");
  refused("compensate --tool tool.csv --workpiece metres.csv --tool-base tool_base.json "
          "--workpiece-base workpiece_base.json",
          2, "is --workpiece in metres? Read it so with --workpiece-unit m");
  refused("analyze --tool tool.csv --workpiece workpiece.csv --frame B_T --tool-base tool_base.json",
          2, "--tool-base: has no effect with --frame B_T");
  refused("analyze --tool tool.csv --workpiece workpiece.csv --tool-base tool_base.json "
          "--reject median:3",
          2, "--reject: has no effect with two robots");
  refused(kCompensate + " --max-iterations 10", 2,
          "--max-iterations: has no effect with --method kabsch: it sets --method icp");
  refused(kCompensate + " --bootstrap 0 --seed 5", 2, "--seed: has no effect with --bootstrap 0");
  refused("register tool.csv workpiece.csv --method icp --estimator dq", 2,
          "--estimator: has no effect with --method icp");
}

// 5. Outputs that collide with each other or with an input, or would replace a measurement.
TEST_F(Refusals, OutputsAreCheckedBeforeAnyWork) {
  refused(kCompensate + " --json x.out --per-point x.out", 2,
          "--per-point x.out: --json writes the same file");
  fs::create_directories(path("sub"));
  refused(kCompensate + " --json ./sub/../x.out --per-point x.out", 2, "writes the same file");
  refused(kCompensate + " --json nowhere/c.json", 2, "the folder nowhere does not exist");
  ASSERT_EQ(coreg(kCompensate + " --json c.json --bootstrap 0 --folds 0").code, 0);
  fs::create_directories(path("maps"));
  fs::copy_file(path("c.json"), path("maps/map_eps_xy_before.png"));
  refused("map --compensation maps/map_eps_xy_before.png -o maps", 2,
          "maps/map_eps_xy_before.png: is an input file");
  fs::create_directories(path("rep"));
  fs::copy_file(path("c.json"), path("rep/boxplot.png"));
  refused("report --compensation rep/boxplot.png -o rep", 2, "rep/boxplot.png: is an input file");
  // An earlier measurement in the folder: another seed would replace it.
  ASSERT_EQ(coreg("simulate --cell paper --plan plan.csv --seed 1 -o sim").code, 0);
  refused("simulate --cell paper --plan plan.csv --seed 2 -o sim", 2,
          "sim/tool.csv: holds an earlier measurement that this run would replace");
  // The same seed writes the same bytes: nothing to replace.
  EXPECT_EQ(coreg("simulate --cell paper --plan plan.csv --seed 1 -o sim").code, 0);
  const auto r = coreg("simulate --cell paper --plan plan.csv --seed 2 -o sim --overwrite");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(test::slurp(path("sim/tool.csv")).find("seed 2"), std::string::npos);
}

// 6. Work and messages without bound.
TEST_F(Refusals, WorkAndMessagesAreBounded) {
  refused("compare tool.csv workpiece.csv --seeds 10000000", 2, "--seeds: Value 10000000 not in range 1 to 1000");
  refused("compare tool.csv workpiece.csv --problem clouds --initial-error 1000,0", 2,
          "--initial-error: DEG must lie in 0 .. 180");
  const test::Run step = coreg("grid --cell paper --step -5 -o g.csv");
  EXPECT_EQ(step.code, 2);
  EXPECT_NE(step.err.find("--step: must be a finite number > 0, got '-5'"), std::string::npos)
      << step.err;
  EXPECT_LT(step.err.size(), 200u) << step.err;
  std::string t = test::slurp(path("tool.csv"));
  t.replace(t.find("1788.1066"), 9, std::string(10 << 20, '7') + "x");
  write("long.csv", t);
  const test::Run big = coreg("analyze --tool long.csv --workpiece workpiece.csv --tool-base tool_base.json");
  EXPECT_EQ(big.code, 2);
  EXPECT_LT(big.err.size(), 400u);
  EXPECT_NE(big.err.find("...' (10485761 characters) is not a number"), std::string::npos)
      << big.err.substr(0, 400);
}

// 7. One exit-code policy: a sweep that gives no circle is no result (3), like any fit; CLI11's
// own errors carry coreg's prefix.
TEST_F(Refusals, OneExitCodePolicy) {
  write("line.csv", "id,x,y,z,angle_deg\na,0,0,0,0\nb,1,1,1,5\nc,2,2,2,10\nd,3,3,3,15\n");
  refused("calibrate reflector --sweep line.csv -o r.json", 3, "the points lie on a line: no circle");
  refused("compensate --tool tool.csv --workpiece workpiece.csv --bogus", 2, "coreg: error: The following argument was not expected: --bogus");
}

// The overrides: the result anyway, marked, and refused downstream unless asked again.
TEST_F(Refusals, AnIllConditionedCompensationIsMarkedAndKeptFromTheRobots) {
  head("tool.csv", "t3.csv", 3);
  head("workpiece.csv", "w3.csv", 3);
  const std::string ill =
      "compensate --tool t3.csv --workpiece w3.csv --tool-base tool_base.json "
      "--workpiece-base workpiece_base.json --folds 0 --allow-ill-conditioned --json ill.json";
  const test::Run r = coreg(ill);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("warning: compensate: ill-conditioned"), std::string::npos) << r.err;
  const auto j = nlohmann::json::parse(test::slurp(path("ill.json")));
  EXPECT_TRUE(j["ill_conditioned"].get<bool>());
  EXPECT_GT(j["posedness"]["rotation_std_deg"].get<double>(), 100);
  refused("apply --compensation ill.json --poses targets.csv -o w.csv", 3,
          "ill.json: this compensation is marked ill-conditioned");
  refused("simulate --cell paper --plan plan.csv --seed 472 -o loop --compensation ill.json", 3,
          "ill.json: this compensation is marked ill-conditioned");
  EXPECT_EQ(coreg("apply --compensation ill.json --poses targets.csv -o w.csv "
                  "--allow-ill-conditioned")
                .code,
            0);
  // The shipped cell with every default: not refused, and judged far inside the tolerances.
  const test::Run ok = coreg(kCompensate + " --json good.json --bootstrap 20");
  ASSERT_EQ(ok.code, 0) << ok.err;
  const auto g = nlohmann::json::parse(test::slurp(path("good.json")));
  EXPECT_FALSE(g["ill_conditioned"].get<bool>());
  EXPECT_LT(g["posedness"]["rotation_std_deg"].get<double>(), 0.01);
}

// A signal during a large write: the temporary file goes, nothing else is left, and the process
// ends with the signal.
TEST_F(Refusals, SignalsDuringAWriteLeaveNoFile) {
  std::ostringstream t, w;
  t << "id,x,y,z\n";
  w << "id,x,y,z\n";
  std::mt19937_64 g(3);
  std::uniform_real_distribution<double> U(-500, 500);
  for (int i = 0; i < 200000; ++i) {
    const double x = U(g), y = U(g), z = U(g);
    t << i << ',' << x << ',' << y << ',' << z << '\n';
    w << i << ',' << x + 1 << ',' << y << ',' << z << '\n';
  }
  write("t.csv", t.str());
  write("w.csv", w.str());
  write("base.txt", "1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
  for (const int sig : {SIGTERM, SIGINT, SIGHUP}) {
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      if (chdir(dir_.c_str()) != 0) _exit(99);
      execl(COREG_BINARY, COREG_BINARY, "compensate", "--tool", "t.csv", "--workpiece", "w.csv",
            "--frame", "B_T", "--base", "base.txt", "--bootstrap", "0", "--folds", "0", "--json",
            "c.json", static_cast<char*>(nullptr));
      _exit(98);
    }
    // Wait for the temporary file, then interrupt.
    bool seen = false;
    for (int i = 0; i < 6000 && !seen; ++i) {
      for (const auto& e : fs::directory_iterator(dir_))
        seen = seen || e.path().filename().string().rfind(".c.json.tmp.", 0) == 0;
      if (!seen) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    ASSERT_TRUE(seen) << "no temporary file appeared";
    kill(pid, sig);
    int status = 0;
    waitpid(pid, &status, 0);
    EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == sig) << status;
    for (const auto& e : fs::directory_iterator(dir_)) {
      const std::string name = e.path().filename().string();
      EXPECT_TRUE(name != "c.json" && name.find(".tmp.") == std::string::npos) << name;
    }
  }
}

}  // namespace
}  // namespace coreg
