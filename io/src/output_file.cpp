#include "coreg/io/output_file.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include "coreg/core/error.hpp"
#include "output_staging.hpp"

namespace coreg {
namespace fs = std::filesystem;
namespace detail {
namespace {

// The temporary files and staging folders being written, for the signal handler: fixed slots,
// so that the handler touches no allocator. A slot is kFree, kBusy (being filled or emptied),
// kFile or kFolder (holding a path).
enum SlotState : int { kFree = 0, kBusy = 1, kFile = 2, kFolder = 3 };
constexpr int kSlots = 128;
constexpr std::size_t kPathBytes = 4096;
struct Slot {
  std::atomic<int> state{kFree};
  char path[kPathBytes];
};
Slot g_slots[kSlots];

// A staging folder's entries and then the folder, by system calls alone (async-signal-safe):
// it holds only the files this run wrote into it (the commit, which adds more, runs with the
// signals held).
void remove_flat_folder(const char* path) {
  const int fd = ::open(path, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;
  struct Entry {  // linux_dirent64
    ino64_t ino;
    off64_t off;
    unsigned short reclen;
    unsigned char type;
    char name[1];
  };
  alignas(8) static char buf[8192];
  for (int pass = 0; pass < 1000; ++pass) {  // entries removed while listed may be skipped
    ::lseek(fd, 0, SEEK_SET);
    bool removed = false;
    for (;;) {
      const long n = ::syscall(SYS_getdents64, fd, buf, sizeof buf);
      if (n <= 0) break;
      for (long at = 0; at < n;) {
        const auto* e = reinterpret_cast<const Entry*>(buf + at);
        at += e->reclen;
        if (std::strcmp(e->name, ".") == 0 || std::strcmp(e->name, "..") == 0) continue;
        removed |= ::unlinkat(fd, e->name, 0) == 0;
      }
    }
    if (!removed) break;
  }
  ::close(fd);
  ::rmdir(path);
}

extern "C" void remove_temporaries_and_reraise(int sig) {
  for (Slot& s : g_slots) {
    const int state = s.state.load();
    if (state == kFile) ::unlink(s.path);
    if (state == kFolder) remove_flat_folder(s.path);
  }
  std::signal(sig, SIG_DFL);
  std::raise(sig);
}

}  // namespace

TempRegistration::TempRegistration(const std::string& path, bool folder) {
  if (path.size() >= kPathBytes) return;
  for (int i = 0; i < kSlots; ++i) {
    int free = kFree;
    if (!g_slots[i].state.compare_exchange_strong(free, kBusy)) continue;
    std::memcpy(g_slots[i].path, path.c_str(), path.size() + 1);
    g_slots[i].state.store(folder ? kFolder : kFile);
    slot_ = i;
    return;
  }
}

TempRegistration::~TempRegistration() {
  if (slot_ < 0) return;
  g_slots[slot_].state.store(kBusy);
  g_slots[slot_].state.store(kFree);
}

void write_all(int fd, std::string_view text, const std::string& name) {
  while (!text.empty()) {
    const ssize_t n = ::write(fd, text.data(), text.size());
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) throw InputError(name + ": write failed: " + std::strerror(n < 0 ? errno : EIO));
    text.remove_prefix(static_cast<std::size_t>(n));
  }
}

void write_new_file(const fs::path& path, const std::string& name,
                    const std::function<void(std::ostream&)>& write) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out)
    throw InputError(name + ": cannot write in " + path.parent_path().string() + ": " +
                     std::strerror(errno));
  try {
    write(out);
    out.flush();
  } catch (...) {
    out.close();
    fs::remove(path);
    throw;
  }
  if (!out) {
    const int err = errno;
    out.close();
    fs::remove(path);
    throw InputError(name + ": write failed: " + std::strerror(err));
  }
}

int descriptor_of(const std::string& path) {
  if (path == "/dev/stdout") return STDOUT_FILENO;
  if (path == "/dev/stderr") return STDERR_FILENO;
  for (const char* prefix : {"/dev/fd/", "/proc/self/fd/"}) {
    const std::string p(prefix);
    if (path.size() <= p.size() || path.compare(0, p.size(), p) != 0 || path.size() > p.size() + 6)
      continue;
    if (path.find_first_not_of("0123456789", p.size()) != std::string::npos) return -1;
    return std::stoi(path.substr(p.size()));
  }
  return -1;
}

void write_in_place(const fs::path& target, const std::string& name, std::string_view text) {
  // An open descriptor's name is written through the descriptor: opened again, a file behind
  // it (2>file) would be written from its start.
  if (const int own = descriptor_of(target.string()); own >= 0) return write_all(own, text, name);
  const int fd = ::open(target.c_str(), O_WRONLY | O_CLOEXEC);
  if (fd < 0) throw InputError(name + ": cannot write: " + std::strerror(errno));
  try {
    write_all(fd, text, name);
  } catch (...) {
    ::close(fd);
    throw;
  }
  if (::close(fd) != 0) throw InputError(name + ": write failed: " + std::strerror(errno));
}

}  // namespace detail

namespace {

// The file a path names: a symbolic link's target (the link stays a link).
fs::path followed(const std::string& path) {
  std::error_code ec;
  const fs::path p(path);
  return fs::is_symlink(p, ec) ? fs::weakly_canonical(p, ec) : p;
}

fs::path folder_of(const fs::path& file) {
  return file.has_parent_path() ? file.parent_path() : fs::path(".");
}

// A unique temporary name beside `target`: another output of the same run may share its name.
fs::path temporary_beside(const fs::path& target) {
  static std::atomic<unsigned> counter{0};
  return folder_of(target) / ("." + target.filename().string() + ".tmp." +
                              std::to_string(::getpid()) + "." + std::to_string(counter++));
}

void rename_into_place(const fs::path& tmp, const fs::path& target, const std::string& name) {
  std::error_code ec;
  fs::rename(tmp, target, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw InputError(name + ": cannot rename the finished file into place: " + ec.message());
  }
}

}  // namespace

bool is_stdout(const std::string& path) {
  return path == "-" || detail::descriptor_of(path) == STDOUT_FILENO;
}

void write_stdout(const std::function<void(std::ostream&)>& write) {
  std::ostringstream text;
  write(text);
  const OutputTransaction::State* t = detail::open_transaction();
  if (t && detail::holds_stdout(*t)) {
    std::cout << text.str();
    return;
  }
  std::cout.flush();
  detail::write_all(STDOUT_FILENO, text.str(), "standard output");
}

void write_file_atomic(const std::string& path, const std::function<void(std::ostream&)>& write) {
  if (path != "-" && is_stdout(path)) return write_stdout(write);
  const bool descriptor = detail::descriptor_of(path) >= 0;
  const fs::path target = descriptor ? fs::path(path) : followed(path);
  std::error_code ec;
  const fs::file_status st = fs::status(target, ec);
  if (fs::is_directory(st)) throw InputError(path + ": is a folder, expected a file name");
  OutputTransaction::State* t = detail::open_transaction();
  if (descriptor || (fs::exists(st) && !fs::is_regular_file(st))) {
    // A device or a pipe (/dev/null, a FIFO) cannot be renamed over: it is written in place.
    std::ostringstream text;
    write(text);
    if (t) return detail::hold_text(*t, target, path, text.str());
    return detail::write_in_place(target, path, text.str());
  }
  if (t && detail::in_staged_folder(*t, target)) return detail::write_new_file(target, path, write);
  const fs::path dir = folder_of(target);
  if (!fs::is_directory(dir))
    throw InputError(path + ": the folder " + dir.string() + " does not exist");
  const fs::path tmp = temporary_beside(target);
  auto registered = std::make_unique<detail::TempRegistration>(tmp.string(), false);
  detail::write_new_file(tmp, path, write);
  if (t) return detail::stage_file(*t, tmp, target, path, std::move(registered));
  rename_into_place(tmp, target, path);
}

void handle_output_signals() {
  struct sigaction sa {};
  sa.sa_handler = detail::remove_temporaries_and_reraise;
  sigemptyset(&sa.sa_mask);
  for (const int sig : {SIGINT, SIGTERM, SIGHUP}) {
    struct sigaction old {};
    // A signal the caller's parent ignores (nohup) stays ignored.
    if (sigaction(sig, nullptr, &old) == 0 && old.sa_handler == SIG_IGN) continue;
    sigaction(sig, &sa, nullptr);
  }
  std::signal(SIGPIPE, SIG_IGN);
}

void guard_standard_descriptors() {
  for (int fd = 0; fd <= 2; ++fd)
    if (::fcntl(fd, F_GETFD) < 0 && errno == EBADF) {
      const int null = ::open("/dev/null", O_RDONLY);
      if (null >= 0 && null != fd) {
        ::dup2(null, fd);
        ::close(null);
      }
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

namespace {

// A device or a pipe given as an output (/dev/null, a FIFO): written in place, so it must be
// writable; its folder (/dev) need not be.
bool check_device_output(const std::string& path, const std::string& flag) {
  if (const int fd = detail::descriptor_of(path); fd >= 0) {
    const int mode = ::fcntl(fd, F_GETFL);
    if (mode < 0 || (mode & O_ACCMODE) == O_RDONLY)
      throw InputError(flag + " " + path + ": cannot write: " +
                       std::strerror(mode < 0 ? errno : EBADF));
    return true;
  }
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (!fs::exists(st) || fs::is_regular_file(st) || fs::is_directory(st)) return false;
  if (::access(path.c_str(), W_OK) != 0)
    throw InputError(flag + " " + path + ": cannot write: " + std::strerror(errno));
  return true;
}

// A file output: its folder exists and is writable, and it is no folder.
void check_file_output(const std::string& path, const std::string& flag) {
  std::error_code ec;
  const fs::path p(path);
  const fs::path dir = folder_of(followed(path));
  if (!fs::is_directory(dir))
    throw InputError(flag + " " + path + ": the folder " + dir.string() + " does not exist");
  if (::access(dir.c_str(), W_OK | X_OK) != 0)
    throw InputError(flag + " " + path + ": the folder " + dir.string() + " is not writable");
  if (fs::is_directory(p, ec)) throw InputError(flag + " " + path + ": is a folder, not a file");
}

}  // namespace

void check_outputs(const std::vector<std::pair<std::string, std::string>>& outputs,
                   const std::vector<std::string>& inputs) {
  std::vector<std::pair<fs::path, std::string>> seen;  // resolved path, flag
  std::string to_stdout;  // the flag and name of the output on standard output
  for (const auto& [path, flag] : outputs) {
    if (path.empty()) continue;
    if (is_stdout(path)) {
      if (!to_stdout.empty())
        throw InputError(flag + " " + path + ": " + to_stdout +
                         " writes to standard output already; give one of them a file");
      to_stdout = flag + " " + path;
      continue;
    }
    check_output(path, inputs, flag);
    if (check_device_output(path, flag)) continue;
    check_file_output(path, flag);
    // Two names for one file (a/../b, a symbolic link) are one output.
    std::error_code ec;
    const fs::path resolved = fs::weakly_canonical(fs::absolute(path, ec), ec);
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
