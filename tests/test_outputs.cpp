// Issue 37, classes 5 and 6, through the coreg binary: a run's outputs are made together (a
// failure anywhere, a full disk or a closed pipe on standard output, a signal, leaves every
// earlier file as it was, byte for byte and by its time), folders are replaced whole, pipes and
// devices are outputs, and every file coreg writes reads back, by coreg's own readers, to the
// same values in the same unit (ids holding the delimiter and quotes among them).
#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <chrono>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "coreg/core/error.hpp"
#include "coreg/grid/cell.hpp"
#include "coreg/grid/plan.hpp"
#include "coreg/io/point_file.hpp"
#include "coreg/io/text_table.hpp"
#include "coreg/io/transform_file.hpp"
#include "coreg/jobs/calibrate.hpp"
#include "coreg/jobs/maps.hpp"
#include "coreg/jobs/simulate.hpp"
#include "coreg/robot/kinematics.hpp"
#include "support/cli.hpp"

namespace coreg {
namespace {
namespace fs = std::filesystem;

const std::string kCell = std::string(COREG_SOURCE_DIR) + "/datasets/paper-cell/";

// A file's bytes and its modification time (ns), its inode: what "left as it was" means.
struct FileState {
  std::string bytes;
  std::int64_t mtime_ns = 0;
  ino_t inode = 0;
  bool operator==(const FileState& o) const {
    return bytes == o.bytes && mtime_ns == o.mtime_ns && inode == o.inode;
  }
};

class Outputs : public test::FolderTest {
 protected:
  void SetUp() override {
    FolderTest::SetUp();
    for (const char* f : {"tool.csv", "workpiece.csv", "tool_base.json", "workpiece_base.json",
                          "plan.csv", "targets.csv"})
      fs::copy_file(kCell + f, path(f));
  }

  // Every file and folder below the test's folder, hidden ones (temporaries) included.
  std::map<std::string, FileState> snapshot() const {
    std::map<std::string, FileState> m;
    for (const auto& e : fs::recursive_directory_iterator(dir_)) {
      const std::string name = fs::relative(e.path(), dir_).string();
      if (name == ".stdout" || name == ".stderr") continue;
      struct stat st {};
      ::lstat(e.path().c_str(), &st);
      // A folder by its inode alone (the tests' own runs make and remove files in it).
      if (!e.is_regular_file()) {
        m[name] = {"", 0, st.st_ino};
        continue;
      }
      m[name] = {test::slurp(e.path()),
                 std::int64_t{st.st_mtim.tv_sec} * 1000000000 + st.st_mtim.tv_nsec, st.st_ino};
    }
    return m;
  }

  // The run's exit `code`, its error one line (the last on stderr, after the summary of the
  // work done) holding `fragment`, and the folder as it was.
  void unchanged_after(const test::Run& r, const std::map<std::string, FileState>& before,
                       int code, const std::string& fragment, const std::string& what) {
    EXPECT_EQ(r.code, code) << what << "\n" << r.err;
    const std::size_t at = r.err.find("coreg: error: ");
    ASSERT_NE(at, std::string::npos) << what << "\n" << r.err;
    EXPECT_TRUE(at == 0 || r.err[at - 1] == '\n') << what << "\n" << r.err;
    const std::string error = r.err.substr(at);
    EXPECT_NE(error.find(fragment), std::string::npos) << what << "\n" << r.err;
    EXPECT_EQ(error.find('\n'), error.size() - 1) << what << ": not one line\n" << r.err;
    EXPECT_TRUE(snapshot() == before) << what << ": the folder changed";
  }

  // coreg `args` run by the shell in the folder, stdout redirected by `redirect`.
  test::Run shell(const std::string& args, const std::string& redirect) const {
    const std::string cmd = "cd '" + dir_ + "' && '" + COREG_BINARY + "' " + args +
                            " </dev/null 2>.stderr " + redirect;
    const int status = std::system(cmd.c_str());
    test::Run r;
    r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    r.err = test::slurp(path(".stderr"));
    fs::remove(path(".stderr"));
    return r;
  }

  // coreg `args` with standard output a pipe whose reader has gone, SIGPIPE at its default:
  // exit 128 + 13 if coreg let the signal end it.
  test::Run into_closed_pipe(const std::string& args) const {
    int fds[2];
    if (::pipe(fds) != 0) return {};
    ::close(fds[0]);
    const pid_t pid = ::fork();
    if (pid == 0) {
      ::signal(SIGPIPE, SIG_DFL);
      ::dup2(fds[1], STDOUT_FILENO);
      ::close(fds[1]);
      if (::chdir(dir_.c_str()) != 0) _exit(99);
      const std::string cmd = "exec '" + std::string(COREG_BINARY) + "' " + args +
                              " </dev/null 2>.stderr";
      ::execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
      _exit(98);
    }
    ::close(fds[1]);
    int status = 0;
    ::waitpid(pid, &status, 0);
    test::Run r;
    r.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    r.err = test::slurp(path(".stderr"));
    fs::remove(path(".stderr"));
    return r;
  }

  // Waits (at most 60 s) for a name starting `prefix` in `folder`.
  bool appears(const std::string& folder, const std::string& prefix) const {
    for (int i = 0; i < 6000; ++i) {
      for (const auto& e : fs::directory_iterator(folder))
        if (e.path().filename().string().rfind(prefix, 0) == 0) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return false;
  }
};

const std::string kAnalyze =
    "analyze --tool tool.csv --workpiece workpiece.csv --tool-base tool_base.json";
const std::string kCompensate =
    "compensate --tool tool.csv --workpiece workpiece.csv --tool-base tool_base.json "
    "--workpiece-base workpiece_base.json --bootstrap 0 --folds 0";
const std::string kRegister = "register tool.csv workpiece.csv --method pairs";
// Small figures: the tests are about the files, not the pictures.
const std::string kSmall = " --dpi 30 --size 3x2";

// An output that fails (a full disk) after another was made: the other's earlier file stays.
TEST_F(Outputs, AFailedOutputLeavesEveryEarlierFile) {
  write("pp.csv", "an earlier run's per-point file\n");
  write("moved.csv", "an earlier moved cloud\n");
  const auto before = snapshot();
  unchanged_after(coreg(kCompensate + " --per-point pp.csv --json /dev/full"), before, 2,
                  "/dev/full: write failed: No space left on device", "compensate");
  unchanged_after(coreg(kAnalyze + " --per-point pp.csv --json /dev/full"), before, 2,
                  "/dev/full: write failed: No space left on device", "analyze");
  unchanged_after(coreg(kRegister + " -o moved.csv --distances /dev/full"), before, 2,
                  "/dev/full: write failed: No space left on device", "register");
}

// Standard output that cannot be written (a full disk, a closed pipe, closed): exit 2 with the
// reason, and no file output of the same run put in place.
TEST_F(Outputs, AStdoutThatCannotBeWrittenIsExit2) {
  write("moved.csv", "an earlier moved cloud\n");
  const auto before = snapshot();
  const std::vector<std::string> runs = {
      kRegister + " -o moved.csv",
      kRegister + " --json - -o moved.csv",
      kAnalyze + " --json -",
      kAnalyze,
      kCompensate + " --per-point -",
      "calibrate pair --tool tool_base.json --workpiece workpiece_base.json -o -",
      "grid --cell paper --print-cell",
      "apply --compensation c.json --poses targets.csv",
  };
  ASSERT_EQ(coreg(kCompensate + " --json c.json").code, 0);
  const auto with_c = snapshot();
  for (const auto& args : runs) {
    unchanged_after(shell(args, ">/dev/full"), with_c, 2,
                    "standard output: write failed: No space left on device", args + " >/dev/full");
    unchanged_after(into_closed_pipe(args), with_c, 2, "standard output: write failed: Broken pipe",
                    args + " | (reader gone)");
    unchanged_after(shell(args, ">&-"), with_c, 2, "standard output: write failed: Bad file",
                    args + " >&-");
  }
  EXPECT_TRUE(before.count("moved.csv"));
}

// /dev/stdout, a pipe and a FIFO are outputs: checked before the work as writable, written
// whole; the tables then go to stderr.
TEST_F(Outputs, PipesAndDevicesAreOutputs) {
  ASSERT_EQ(coreg(kAnalyze + " --json a.json").code, 0);
  const auto expected = nlohmann::json::parse(test::slurp(path("a.json")));
  auto same = [&](const std::string& file, const std::string& what) {
    nlohmann::json j = nlohmann::json::parse(test::slurp(path(file)));
    EXPECT_EQ(j["before"], expected["before"]) << what;
    EXPECT_EQ(j["points"], expected["points"]) << what;
  };
  const std::string piped = "cd '" + dir_ + "' && { '" + COREG_BINARY + "' " + kAnalyze +
                            " --json /dev/stdout 2>.stderr; echo $? >rc; } | cat >got.json";
  ASSERT_EQ(std::system(piped.c_str()), 0);
  EXPECT_EQ(test::slurp(path("rc")), "0\n") << test::slurp(path(".stderr"));
  same("got.json", "--json /dev/stdout | cat");
  EXPECT_NE(test::slurp(path(".stderr")).find("eps "), std::string::npos);  // the table
  ASSERT_EQ(::mkfifo(path("fifo").c_str(), 0600), 0);
  const std::string fifo = "cd '" + dir_ + "' && { cat fifo >from_fifo.json & '" + COREG_BINARY +
                           "' " + kAnalyze + " --json fifo >/dev/null 2>.stderr; echo $? >rc; " +
                           "wait; }";
  ASSERT_EQ(std::system(fifo.c_str()), 0);
  EXPECT_EQ(test::slurp(path("rc")), "0\n") << test::slurp(path(".stderr"));
  same("from_fifo.json", "--json FIFO");
  const test::Run r = coreg(kAnalyze + " --json /dev/null --per-point /dev/null");
  EXPECT_EQ(r.code, 0) << r.err;
  const auto before = snapshot();
  unchanged_after(coreg(kAnalyze + " --json - --per-point /dev/stdout"), before, 2,
                  "--per-point /dev/stdout: --json - writes to standard output already", "two");
  unchanged_after(coreg("report --compensation a.json -o /dev/stdout"), before, 2,
                  "-o /dev/stdout: writes a folder", "a folder on stdout");
}

// report and map build their folder whole and swap it in: an earlier run's page and figures
// never stand beside this run's, and what else the folder held stays (the same files).
TEST_F(Outputs, ReportAndMapReplaceTheirFolderWhole) {
  ASSERT_EQ(coreg(kCompensate + " --json c.json").code, 0);
  ASSERT_EQ(coreg("report --compensation c.json --plan plan.csv -o rep" + kSmall).code, 0);
  ASSERT_TRUE(exists("rep/path.png"));
  fs::create_directories(path("rep/mine"));
  write("rep/mine/notes.txt", "the user's own\n");
  write("rep/notes.txt", "the user's own too\n");
  const auto before = snapshot();
  const test::Run r = coreg("report --compensation c.json -o rep --title again" + kSmall);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_FALSE(exists("rep/path.png"));  // the earlier report's, not this one's
  EXPECT_NE(test::slurp(path("rep/index.html")).find("again"), std::string::npos);
  const auto after = snapshot();
  for (const char* kept : {"rep/notes.txt", "rep/mine/notes.txt"})
    EXPECT_TRUE(after.at(kept) == before.at(kept)) << kept;
  EXPECT_EQ(after.count("rep/boxplot.png"), 1u);
  for (const auto& [name, s] : after) EXPECT_EQ(name.find("staging"), std::string::npos) << name;
  // map: the earlier views go.
  ASSERT_EQ(coreg("map --compensation c.json -o maps" + kSmall).code, 0);
  ASSERT_TRUE(exists("maps/map_eps_3d_after.png"));
  write("maps/keep.txt", "kept\n");
  ASSERT_EQ(coreg("map --compensation c.json --view xy --component eps -o maps" + kSmall).code, 0);
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(path("maps")))
    names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  EXPECT_EQ(names, (std::vector<std::string>{"keep.txt", "map_eps_xy_after.png",
                                              "map_eps_xy_before.png"}));
}

// A report stopped half way (a signal while its figures are drawn) leaves the earlier report as
// it was, and no staging folder.
TEST_F(Outputs, AReportStoppedHalfWayLeavesTheEarlierOne) {
  ASSERT_EQ(coreg(kCompensate + " --json c.json").code, 0);
  ASSERT_EQ(coreg("report --compensation c.json -o rep" + kSmall).code, 0);
  const auto before = snapshot();
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    if (::chdir(dir_.c_str()) != 0) _exit(99);
    ::execl(COREG_BINARY, COREG_BINARY, "report", "--compensation", "c.json", "--plan",
            "plan.csv", "-o", "rep", "--title", "new", static_cast<char*>(nullptr));
    _exit(98);
  }
  ASSERT_TRUE(appears(dir_, ".rep.staging."));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // some figures drawn
  ::kill(pid, SIGTERM);
  int status = 0;
  ::waitpid(pid, &status, 0);
  EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGTERM) << status;
  EXPECT_TRUE(snapshot() == before);
  // The folder to build must be one that can be swapped: not a file, not the current folder.
  write("file", "x\n");
  const auto with_file = snapshot();
  unchanged_after(coreg("report --compensation c.json -o file"), with_file, 2,
                  "-o file: is a file, not a folder", "a file");
  unchanged_after(test::run(COREG_BINARY, "report --compensation ../c.json -o .", path("rep")),
                  with_file, 2, "-o .: is the current folder or holds it", "the current folder");
}

// simulate --overwrite removes what an earlier run wrote and this one does not (its closed
// loop, its sweeps); without it, the same measurement keeps them.
TEST_F(Outputs, SimulateOverwriteRemovesTheEarlierRunsFiles) {
  ASSERT_EQ(coreg(kCompensate + " --json c.json").code, 0);
  ASSERT_EQ(coreg("simulate --cell paper --plan plan.csv --seed 1 --compensation c.json "
                  "--sweeps -o sim")
                .code,
            0);
  ASSERT_TRUE(exists("sim/closed_loop.json") && exists("sim/sweeps/tool_a1.csv"));
  write("sim/notes.txt", "the user's\n");
  test::Run r = coreg("simulate --cell paper --plan plan.csv --seed 1 -o sim");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(exists("sim/closed_loop.json"));  // the same measurement: its loop stays
  r = coreg("simulate --cell paper --plan plan.csv --seed 2 -o sim --overwrite");
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* gone : {"sim/closed_loop.json", "sim/tool_compensated.csv",
                           "sim/workpiece_compensated.csv", "sim/sweeps"})
    EXPECT_FALSE(exists(gone)) << gone;
  EXPECT_NE(test::slurp(path("sim/tool.csv")).find("seed 2"), std::string::npos);
  EXPECT_EQ(test::slurp(path("sim/notes.txt")), "the user's\n");
}

// ---- Round trips -------------------------------------------------------------------------

// A delimited text file as RFC 4180 reads it ('#' lines are comments): the test's own reading,
// which holds coreg's readers to what was printed.
struct Csv {
  std::vector<std::string> comments, header;
  std::vector<std::vector<std::string>> rows;
  std::size_t column(const std::string& name) const {
    for (std::size_t c = 0; c < header.size(); ++c)
      if (header[c] == name) return c;
    ADD_FAILURE() << "no column " << name;
    return 0;
  }
  std::string text(std::size_t row, const std::string& name) const {
    return rows[row][column(name)];
  }
  double number(std::size_t row, const std::string& name) const {
    return std::stod(text(row, name));
  }
};

std::vector<std::string> rfc4180_fields(const std::string& line) {
  std::vector<std::string> fields(1);
  bool quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted && c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
      fields.back() += '"';
      ++i;
    } else if (c == '"') {
      quoted = !quoted;
    } else if (c == ',' && !quoted) {
      fields.emplace_back();
    } else {
      fields.back() += c;
    }
  }
  return fields;
}

Csv read_csv(const std::string& file) {
  Csv t;
  std::istringstream in(test::slurp(file));
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty() && line[0] == '#') {
      t.comments.push_back(line);
    } else if (t.header.empty()) {
      t.header = rfc4180_fields(line);
    } else {
      t.rows.push_back(rfc4180_fields(line));
    }
  }
  return t;
}

// Ids that hold a delimiter, a quote, a comment's '#' and a blank at the end.
const std::vector<std::string> kOddIds = {"P,001", "say \"hi\"", "#3", "a;b", "tab\there "};

// `from` with the ids of its first rows replaced by `ids`, quoted as RFC 4180 quotes them.
std::string with_ids(const std::string& from, const std::vector<std::string>& ids) {
  std::istringstream in(test::slurp(from));
  std::ostringstream out;
  std::string line;
  std::size_t k = 0;
  bool header = false;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#' || !header || k >= ids.size()) {
      header = header || (!line.empty() && line[0] != '#');
      out << line << '\n';
      continue;
    }
    std::string q = "\"";
    for (const char c : ids[k]) q += c == '"' ? std::string("\"\"") : std::string(1, c);
    out << q << '"' << line.substr(line.find(',')) << '\n';
    ++k;
  }
  return out.str();
}

std::vector<std::string> first_ids(const IdList& ids, std::size_t n) {
  return std::vector<std::string>(ids.begin(), ids.begin() + static_cast<std::ptrdiff_t>(n));
}

PointReadOptions columns(std::vector<std::string> c) {
  PointReadOptions o;
  o.columns = std::move(c);
  return o;
}

// Every id and number of a point file as coreg reads it, against the file's text (`unit`: the
// factor its header's unit gives, mm 1).
void points_as_printed(const std::string& file, const std::vector<std::string>& xyz,
                       double unit, const PointReadOptions& o = {}) {
  const Csv t = read_csv(file);
  PointReadOptions ro = o;
  if (ro.columns.empty() && xyz[0] != "x") ro.columns = xyz;
  const PointSet p = read_points(file, ro);
  ASSERT_EQ(p.size(), t.rows.size()) << file;
  for (std::size_t i = 0; i < p.size(); ++i) {
    EXPECT_EQ(std::string(p.ids[i]), t.text(i, "id")) << file << " row " << i;
    for (int k = 0; k < 3; ++k)
      EXPECT_EQ(p.xyz(k, static_cast<Eigen::Index>(i)), t.number(i, xyz[k]) * unit)
          << file << " row " << i;
  }
}

class RoundTrips : public Outputs {
 protected:
  void SetUp() override {
    Outputs::SetUp();
    write("plan_q.csv", with_ids(kCell + "plan.csv", kOddIds));
    write("targets_q.csv", with_ids(kCell + "targets.csv", {"T,1", "T \"2\""}));
    write("s.csv", with_ids(kCell + "tool.csv", kOddIds));
    write("t.csv", with_ids(kCell + "workpiece.csv", kOddIds));
  }
  void ok(const std::string& args) const {
    const test::Run r = coreg(args);
    ASSERT_EQ(r.code, 0) << args << "\n" << r.err;
  }
};

// register's outputs: the moved cloud in the source's unit, named in the header (x [m]) or a
// PCD/PLY comment, reads back as T * source in mm; distances and matrix as the JSON says.
TEST_F(RoundTrips, PointOutputsReadBackInTheirUnit) {
  ok("register s.csv t.csv --method pairs --matrix T.txt --json r.json -o moved.csv "
     "--distances d.csv");
  ok("register s.csv t.csv --method pairs --unit m --matrix Tm.txt -o moved_m.csv "
     "--distances d_m.csv");
  ok("register s.csv t.csv --method pairs -o moved.pcd");
  ok("register s.csv t.csv --method pairs --unit m -o moved_m.pcd");
  ok("register s.csv t.csv --method pairs --unit m -o moved_m.ply");
  const PointSet src = read_points(path("s.csv"), {});
  EXPECT_EQ(first_ids(src.ids, kOddIds.size()), kOddIds);
  const Eigen::Isometry3d T = read_transform(path("T.txt"));
  EXPECT_TRUE(T.isApprox(read_transform(path("r.json"), "T_target_source"), 1e-15));
  points_as_printed(path("moved.csv"), {"x", "y", "z"}, 1);
  points_as_printed(path("moved_m.csv"), {"x [m]", "y [m]", "z [m]"}, 1000);
  points_as_printed(path("d.csv"), {"x", "y", "z"}, 1);
  points_as_printed(path("d_m.csv"), {"x", "y", "z"}, 1);  // distances: mm, as said
  const PointSet moved = read_points(path("moved.csv"), {});
  EXPECT_EQ(moved.ids, src.ids);
  EXPECT_LT((moved.xyz - T * src.xyz).cwiseAbs().maxCoeff(), 1e-9);
  // Read as metres the source is 1000 times as large: so is its moved cloud, in mm.
  const PointSet moved_m = read_points(path("moved_m.csv"), {});
  EXPECT_LT((moved_m.xyz - 1000 * moved.xyz).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_LT((read_points(path("d_m.csv"), {}).xyz - moved_m.xyz).cwiseAbs().maxCoeff(), 1e-6);
  for (const char* f : {"moved.pcd", "moved_m.pcd", "moved_m.ply"}) {
    const PointSet c = read_points(path(f), {});
    EXPECT_EQ(c.unit, "mm") << f;
    const PointSet& text = std::string(f) == "moved.pcd" ? moved : moved_m;
    EXPECT_LT((c.xyz - text.xyz).cwiseAbs().maxCoeff(), 1e-9) << f;
  }
  PointReadOptions as_mm;
  as_mm.unit_given = true;
  try {
    read_points(path("moved_m.ply"), as_mm);
    ADD_FAILURE() << "a unit other than the header's was taken";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("the header says m but {unit} says mm"),
              std::string::npos)
        << e.what();
  }
}

// A cloud of a unit nobody named stays so: its moved copy says so and reads back the same.
TEST_F(RoundTrips, AnUnknownUnitStaysUnknown) {
  std::ostringstream pcd;
  pcd << "VERSION 0.7\nFIELDS x y z\nSIZE 8 8 8\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 5\nHEIGHT 1\n"
      << "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 5\nDATA ascii\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n1 1 1\n";
  write("a.pcd", pcd.str());
  ok("register a.pcd a.pcd --method pairs --pair-by order --allow-ill-conditioned "
     "-o moved_u.pcd");
  ok("register a.pcd a.pcd --method pairs --pair-by order --allow-ill-conditioned "
     "-o moved_u.csv");
  const PointSet a = read_points(path("a.pcd"), {});
  EXPECT_EQ(a.unit, "");
  EXPECT_EQ(read_points(path("moved_u.pcd"), {}).unit, "");
  EXPECT_LT((read_points(path("moved_u.pcd"), {}).xyz - a.xyz).cwiseAbs().maxCoeff(), 1e-12);
  const Csv t = read_csv(path("moved_u.csv"));
  EXPECT_NE(t.comments.back().find("unit: not known"), std::string::npos);
  EXPECT_EQ(t.header[1], "x");
  points_as_printed(path("moved_u.csv"), {"x", "y", "z"}, 1);
}

// The tables: ids holding the delimiter and quotes go through simulate, analyze, compensate,
// apply, program, the closed loop and the corrected plan, and every number reads back as printed.
class IdTables : public RoundTrips {
 protected:
  void SetUp() override {
    RoundTrips::SetUp();
    ok("simulate --cell paper --plan plan_q.csv --seed 3 -o sim");
    const std::string pair =
        " --tool sim/tool.csv --workpiece sim/workpiece.csv --tool-base sim/tool_base.json";
    ok("analyze" + pair + " --json a.json --per-point a.csv");
    ok("compensate" + pair + " --workpiece-base sim/workpiece_base.json --bootstrap 0 " +
       "--folds 0 --json c.json --per-point c.csv");
  }
};

TEST_F(IdTables, MeasurementsAndDeviationsKeepTheirIds) {
  points_as_printed(path("sim/tool.csv"), {"x", "y", "z"}, 1);
  points_as_printed(path("sim/workpiece.csv"), {"x", "y", "z"}, 1);
  points_as_printed(path("sim/truth_points.csv"), {"tool_x", "tool_y", "tool_z"}, 1);
  EXPECT_EQ(first_ids(read_points(path("sim/tool.csv"), {}).ids, kOddIds.size()), kOddIds);
  for (const char* f : {"a", "c"}) {
    const std::string csv = path(std::string(f) + ".csv");
    points_as_printed(csv, {"e_x", "e_y", "e_z"}, 1);
    const PointResults r = read_point_results(path(std::string(f) + ".json"));
    const PointSet e = read_points(csv, columns({"e_x", "e_y", "e_z"}));
    EXPECT_EQ(std::vector<std::string>(e.ids.begin(), e.ids.end()), r.ids) << f;
    EXPECT_EQ(e.xyz, r.e) << f;  // the same doubles in both files
  }
  const PointSet after =
      read_points(path("c.csv"), columns({"e_x_after", "e_y_after", "e_z_after"}));
  EXPECT_EQ(after.xyz, read_point_results(path("c.json")).e_after);
  const CompensationFile comp = read_compensation(path("c.json"), false);
  EXPECT_TRUE(comp.B_T_T_B_W_corrected.isApprox(
      transform_from_json(comp.json["B_T_T_B_W_corrected"], "corrected"), 1e-15));
}

TEST_F(IdTables, PosesAndProgramsKeepTheirIds) {
  ok("apply --compensation c.json --poses targets_q.csv -o w.csv");
  const PoseList w = read_poses(path("w.csv"), {}, "");
  const Csv wt = read_csv(path("w.csv"));
  ASSERT_EQ(w.ids.size(), wt.rows.size());
  EXPECT_EQ(std::string(w.ids[0]), "T,1");
  EXPECT_EQ(std::string(w.ids[1]), "T \"2\"");
  for (std::size_t i = 0; i < w.ids.size(); ++i)
    for (int k = 0; k < 6; ++k)
      EXPECT_EQ(w.xyzabc[i][k], wt.number(i, std::string(1, "XYZABC"[k])));
  ok("program --plan plan_q.csv --robot tool --format csv -o prog");
  const Plan plan = read_plan(path("plan_q.csv"));
  const Csv prog = read_csv(path("prog/coreg_tool.csv"));
  const TextTable prog_table = read_text_table(path("prog/coreg_tool.csv"), {});
  ASSERT_EQ(prog_table.rows.size(), plan.points.size());
  for (std::size_t i = 0; i < plan.points.size(); ++i) {
    EXPECT_EQ(prog_table.rows[i].fields[0], plan.points[i].id);
    EXPECT_EQ(prog.rows[i], prog_table.rows[i].fields);
    for (int k = 0; k < 6; ++k)
      EXPECT_EQ(prog.number(i, "A" + std::to_string(k + 1)), plan.points[i].tool[k]);
  }
}

TEST_F(IdTables, TheClosedLoopAndTheCorrectedPlanKeepTheirIds) {
  ok("simulate --cell paper --plan plan_q.csv --seed 3 --compensation c.json --sweeps -o loop");
  points_as_printed(path("loop/tool_compensated.csv"), {"x", "y", "z"}, 1);
  EXPECT_EQ(first_ids(read_points(path("loop/workpiece_compensated.csv"), {}).ids, 2),
            first_ids(read_points(path("sim/workpiece.csv"), {}).ids, 2));
  const Sweep sweep = read_sweep(path("loop/sweeps/tool_a1.csv"), {}, "angle_deg", true);
  const Csv st = read_csv(path("loop/sweeps/tool_a1.csv"));
  ASSERT_EQ(sweep.angle.size(), st.rows.size());
  for (std::size_t i = 0; i < st.rows.size(); ++i) {
    EXPECT_EQ(sweep.angle[i], st.number(i, "angle_deg"));
    EXPECT_EQ(sweep.p(2, static_cast<Eigen::Index>(i)), st.number(i, "z"));
  }
  ok("calibrate cooperative --cell paper --plan plan_q.csv --tool sim/tool.csv --workpiece "
     "sim/workpiece.csv --folds 0 --corrected-plan cp.csv -o coop_cell.json");
  const Plan corrected = read_plan(path("cp.csv"));
  EXPECT_EQ(corrected.points[0].id, kOddIds[0]);
  EXPECT_EQ(corrected.points[1].id, kOddIds[1]);
  EXPECT_NO_THROW(load_cell(path("coop_cell.json")));
}

// A plan and a cell read back as the values that made them.
TEST_F(RoundTrips, PlansAndCellsReadBack) {
  ok("grid --cell paper -o g.csv");
  const Plan g = read_plan(path("g.csv"));
  const Csv gt = read_csv(path("g.csv"));
  ASSERT_EQ(g.points.size(), gt.rows.size());
  for (std::size_t i = 0; i < g.points.size(); ++i) {
    EXPECT_EQ(g.points[i].id, gt.text(i, "id"));
    EXPECT_EQ(g.points[i].p_b_t.x(), gt.number(i, "x"));
    EXPECT_EQ(g.points[i].workpiece[5], gt.number(i, "workpiece_A6"));
  }
  ASSERT_EQ(shell("grid --cell paper --print-cell", ">cell.json").code, 0);
  // The bases are read from their angles (read_transform), which give the matrix again to
  // the last digit or two; every other value exactly.
  const Cell printed_cell = load_cell(path("cell.json")), paper = load_cell("paper");
  nlohmann::json a = cell_to_json(printed_cell), b = cell_to_json(paper);
  for (const char* r : {"tool", "workpiece"}) {
    a["robots"][r].erase("S_T_B");
    b["robots"][r].erase("S_T_B");
  }
  EXPECT_EQ(a, b);
  EXPECT_TRUE(printed_cell.tool.S_T_B.isApprox(paper.tool.S_T_B, 1e-15));
  EXPECT_TRUE(printed_cell.workpiece.S_T_B.isApprox(paper.workpiece.S_T_B, 1e-15));
  ok("compare s.csv t.csv --methods svd,kabsch --csv cmp.csv");
  const Csv ct = read_csv(path("cmp.csv"));
  const TextTable cmp = read_text_table(path("cmp.csv"), {});
  ASSERT_EQ(cmp.rows.size(), ct.rows.size());
  for (std::size_t i = 0; i < cmp.rows.size(); ++i) EXPECT_EQ(cmp.rows[i].fields, ct.rows[i]);
}

// The calibrations' transforms, offsets, cells and robots read back as the values that made
// them (Eq. 7 from its inputs; each JSON's own matrix).
TEST_F(RoundTrips, CalibrationsReadBack) {
  ok("calibrate pair --tool tool_base.json --workpiece workpiece_base.json -o pair.json");
  const Eigen::Isometry3d expected =
      read_transform(path("tool_base.json")).inverse() * read_transform(path("workpiece_base.json"));
  EXPECT_TRUE(read_transform(path("pair.json")).isApprox(expected, 1e-12));
  ok("simulate --cell paper --plan plan.csv --seed 5 --sweeps -o sim");
  ok("calibrate base --a1 sim/sweeps/tool_a1.csv --a2 sim/sweeps/tool_a2.csv -o base.json");
  ok("calibrate reflector --sweep sim/sweeps/tool_a5.csv -o refl.json");
  const auto base = nlohmann::json::parse(test::slurp(path("base.json")));
  Eigen::Matrix4d printed;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) printed(r, c) = base["matrix"][r][c].get<double>();
  EXPECT_TRUE(read_transform(path("base.json")).matrix().isApprox(printed, 1e-15));
  const auto refl = nlohmann::json::parse(test::slurp(path("refl.json")));
  EXPECT_EQ(read_reflector_offset(path("refl.json")), refl["offset_mm"].get<double>());
  ok("calibrate cell --cell paper --tool-base base.json --tool-reflector refl.json -o cal.json");
  const Cell cal = load_cell(path("cal.json"));
  EXPECT_EQ(cell_to_json(load_cell(path("cal.json"))), cell_to_json(cal));
  EXPECT_TRUE(cal.tool.S_T_B.isApprox(read_transform(path("base.json")), 1e-12));
  const std::string samples =
      " --joints plan_q.csv --joint-columns tool_A1,tool_A2,tool_A3,tool_A4,tool_A5,tool_A6 "
      "--measured s.csv --id-column id";
  ok("calibrate kinematics --robot kr6-r900-sixx" + samples + " --model base -o robot.json");
  EXPECT_NO_THROW(load_robot(path("robot.json")));
  ok("calibrate validate --robot robot.json" + samples + " --per-point v.csv --json v.json");
  const Csv vt = read_csv(path("v.csv"));
  const TextTable v = read_text_table(path("v.csv"), {});
  ASSERT_EQ(v.rows.size(), vt.rows.size());
  double largest = 0;
  for (std::size_t i = 0; i < v.rows.size(); ++i) {
    EXPECT_EQ(v.rows[i].fields, vt.rows[i]);
    largest = std::max(largest, vt.number(i, "error_mm"));
  }
  const auto vj = nlohmann::json::parse(test::slurp(path("v.json")));
  EXPECT_EQ(largest, vj["error"]["max"].get<double>());  // the JSON's figure of the same rows
}

}  // namespace
}  // namespace coreg
