#pragma once
// Running the coreg binary from tests: exit code, stdout and stderr.
#include <sys/wait.h>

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

}  // namespace coreg::test
