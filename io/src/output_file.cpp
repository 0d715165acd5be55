#include "coreg/io/output_file.hpp"

#include <unistd.h>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>

#include "coreg/io/error.hpp"

namespace coreg {
namespace fs = std::filesystem;

void write_file_atomic(const std::string& path, const std::function<void(std::ostream&)>& write) {
  std::error_code ec0;
  fs::path target(path);
  // A symbolic link stays a link: the file it names is replaced.
  if (fs::is_symlink(target, ec0)) target = fs::weakly_canonical(target, ec0);
  const fs::file_status st = fs::status(target, ec0);
  if (fs::exists(st) && !fs::is_regular_file(st) && !fs::is_directory(st)) {
    // A device or a pipe (/dev/stdout, /dev/null, a FIFO) cannot be renamed over: write to it.
    std::ofstream out(target, std::ios::binary);
    if (!out) throw InputError(path + ": cannot write: " + std::strerror(errno));
    write(out);
    out.flush();
    if (!out) throw InputError(path + ": write failed: " + std::strerror(errno));
    return;
  }
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  if (!fs::is_directory(dir))
    throw InputError(path + ": the folder " + dir.string() + " does not exist");
  if (fs::is_directory(target)) throw InputError(path + ": is a folder, expected a file name");
  const fs::path tmp =
      dir / ("." + target.filename().string() + ".tmp." + std::to_string(::getpid()));
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out)
      throw InputError(path + ": cannot write in " + dir.string() + ": " + std::strerror(errno));
    try {
      write(out);
      out.flush();
    } catch (...) {
      out.close();
      fs::remove(tmp);
      throw;
    }
    if (!out) {
      out.close();
      fs::remove(tmp);
      throw InputError(path + ": write failed: " + std::strerror(errno));
    }
  }
  std::error_code ec;
  fs::rename(tmp, target, ec);
  if (ec) {
    fs::remove(tmp);
    throw InputError(path + ": cannot rename the finished file into place: " + ec.message());
  }
}

void check_not_an_input(const std::string& output, const std::vector<std::string>& inputs,
                        const std::string& option_name) {
  std::error_code ec;
  for (const auto& in : inputs)
    if (!in.empty() && fs::exists(output, ec) && fs::equivalent(output, in, ec))
      throw InputError(option_name + " " + output +
                       ": is an input file; coreg never overwrites an input");
}

}  // namespace coreg
