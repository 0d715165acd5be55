#include "coreg/io/output_file.hpp"

#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>

#include "coreg/core/error.hpp"

namespace coreg {
namespace fs = std::filesystem;
namespace {

// The temporary files being written, for the signal handler: fixed slots, so that the handler
// touches no allocator. A slot is 0 free, 1 being filled or emptied, 2 holding a path.
constexpr int kSlots = 64;
constexpr std::size_t kPathBytes = 4096;
struct Slot {
  std::atomic<int> state{0};
  char path[kPathBytes];
};
Slot g_slots[kSlots];

// Holds one temporary file's path in a slot while it is written (none when every slot is
// taken or the path is too long: the file is then only not cleaned up on a signal).
class TempRegistration {
 public:
  explicit TempRegistration(const std::string& path) {
    if (path.size() >= kPathBytes) return;
    for (int i = 0; i < kSlots; ++i) {
      int free = 0;
      if (!g_slots[i].state.compare_exchange_strong(free, 1)) continue;
      std::memcpy(g_slots[i].path, path.c_str(), path.size() + 1);
      g_slots[i].state.store(2);
      slot_ = i;
      return;
    }
  }
  ~TempRegistration() {
    if (slot_ < 0) return;
    g_slots[slot_].state.store(1);
    g_slots[slot_].state.store(0);
  }
  TempRegistration(const TempRegistration&) = delete;
  TempRegistration& operator=(const TempRegistration&) = delete;

 private:
  int slot_ = -1;
};

extern "C" void remove_temporaries_and_reraise(int sig) {
  for (Slot& s : g_slots)
    if (s.state.load() == 2) ::unlink(s.path);
  std::signal(sig, SIG_DFL);
  std::raise(sig);
}

}  // namespace

void remove_temporary_files_on_signals() {
  struct sigaction sa {};
  sa.sa_handler = remove_temporaries_and_reraise;
  sigemptyset(&sa.sa_mask);
  for (const int sig : {SIGINT, SIGTERM, SIGHUP}) {
    struct sigaction old {};
    // A signal the caller's parent ignores (nohup) stays ignored.
    if (sigaction(sig, nullptr, &old) == 0 && old.sa_handler == SIG_IGN) continue;
    sigaction(sig, &sa, nullptr);
  }
}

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
  const TempRegistration registered(tmp.string());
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

void check_output(const std::string& path, const std::vector<std::string>& inputs,
                  const std::string& flag) {
  if (path.empty() || path == "-") return;
  check_not_an_input(path, inputs, flag);
}

void check_outputs(const std::vector<std::pair<std::string, std::string>>& outputs,
                   const std::vector<std::string>& inputs) {
  std::vector<std::pair<fs::path, std::string>> seen;  // resolved path, flag
  const std::string* to_stdout = nullptr;  // the flag of the output on stdout ("-")
  for (const auto& [path, flag] : outputs) {
    if (path == "-" && to_stdout)
      throw InputError(flag + " -: " + *to_stdout +
                       " - writes to standard output already; give one of them a file");
    if (path == "-") to_stdout = &flag;
    if (path.empty() || path == "-") continue;
    check_output(path, inputs, flag);
    std::error_code ec;
    const fs::path p(path);
    const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
    if (!fs::is_directory(dir))
      throw InputError(flag + " " + path + ": the folder " + dir.string() + " does not exist");
    if (::access(dir.c_str(), W_OK | X_OK) != 0)
      throw InputError(flag + " " + path + ": the folder " + dir.string() + " is not writable");
    if (fs::is_directory(p, ec)) throw InputError(flag + " " + path + ": is a folder, not a file");
    // Two names for one file (a/../b, a symbolic link) are one output.
    const fs::path resolved = fs::weakly_canonical(fs::absolute(p, ec), ec);
    for (const auto& [other, other_flag] : seen)
      if (other == resolved)
        throw InputError(flag + " " + path + ": " + other_flag +
                         " writes the same file; give each output its own name");
    seen.emplace_back(resolved, flag);
  }
}

void check_folder_outputs(const std::string& dir, const std::vector<std::string>& names,
                          const std::vector<std::string>& inputs, const std::string& flag) {
  for (const auto& name : names) check_output((fs::path(dir) / name).string(), inputs, flag);
}


void make_output_folder(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec || !std::filesystem::is_directory(dir))
    throw InputError(dir + ": cannot create the output folder" +
                     (ec ? ": " + ec.message() : std::string()));
}

}  // namespace coreg
