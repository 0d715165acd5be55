#pragma once
// Running the coreg binary from tests: exit code, stdout and stderr.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace coreg::test {

struct Run {
  int code = -1;
  std::string out;
  std::string err;
};

inline std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// Runs `program args` in `dir` with stdin closed.
inline Run run(const std::string& program, const std::string& args, const std::string& dir) {
  const std::string out = dir + "/.stdout";
  const std::string err = dir + "/.stderr";
  const std::string cmd = "cd '" + dir + "' && '" + program + "' " + args + " </dev/null >'" + out +
                          "' 2>'" + err + "'";
  const int status = std::system(cmd.c_str());
  Run r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = slurp(out);
  r.err = slurp(err);
  std::filesystem::remove(out);
  std::filesystem::remove(err);
  return r;
}

/// A test with its own empty folder under the temporary directory, removed afterwards; the
/// process id in its name keeps two test runs (a plain and a sanitized tree) apart.
class FolderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const ::testing::TestInfo* t = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = (std::filesystem::temp_directory_path() /
            ("coreg_" + std::string(t->test_suite_name()) + "_" + t->name() + "_" +
             std::to_string(::getpid())))
               .string();
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  test::Run coreg(const std::string& args) const { return test::run(COREG_BINARY, args, dir_); }
  std::string path(const std::string& name) const { return dir_ + "/" + name; }
  void write(const std::string& name, const std::string& text) const {
    std::ofstream(path(name), std::ios::binary) << text;
  }
  bool exists(const std::string& name) const { return std::filesystem::exists(path(name)); }
  std::string dir_;
};

}  // namespace coreg::test
