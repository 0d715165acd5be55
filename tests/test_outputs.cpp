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

#include <chrono>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <thread>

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

}  // namespace
}  // namespace coreg
