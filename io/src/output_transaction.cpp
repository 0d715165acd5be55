// A run's outputs made together (OutputTransaction): staged files, held text, folders built whole
// and swapped in.
#include <fcntl.h>
#include <fnmatch.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <iterator>
#include <sstream>

#include "coreg/core/error.hpp"
#include "coreg/core/warnings.hpp"
#include "output_staging.hpp"

namespace coreg {
namespace fs = std::filesystem;

namespace {

struct StagedFile {
  fs::path tmp, target;
  std::string name;
  std::unique_ptr<detail::TempRegistration> registration;
};

struct HeldText {
  fs::path target;
  std::string name, text;
};

struct StagedFolder {
  fs::path staging, target;
  std::vector<std::string> earlier_outputs;
  std::unique_ptr<detail::TempRegistration> registration;
};

}  // namespace

struct OutputTransaction::State {
  bool hold_stdout = false;
  std::stringbuf held_stdout;
  std::streambuf* cout_before = nullptr;  ///< std::cout's own buffer while it is held
  std::vector<StagedFile> files;
  std::vector<HeldText> texts;
  std::vector<StagedFolder> folders;
  std::vector<fs::path> removals;
  bool committed = false;
};

namespace {

thread_local OutputTransaction::State* t_open = nullptr;

// SIGINT, SIGTERM and SIGHUP wait while it lives: the renames of a commit are done together.
class SignalsHeld {
 public:
  SignalsHeld() {
    sigset_t s;
    sigemptyset(&s);
    for (const int sig : {SIGINT, SIGTERM, SIGHUP}) sigaddset(&s, sig);
    pthread_sigmask(SIG_BLOCK, &s, &before_);
  }
  ~SignalsHeld() { pthread_sigmask(SIG_SETMASK, &before_, nullptr); }
  SignalsHeld(const SignalsHeld&) = delete;
  SignalsHeld& operator=(const SignalsHeld&) = delete;

 private:
  sigset_t before_;
};

void release_stdout(OutputTransaction::State& s) {
  if (!s.cout_before) return;
  std::cout.rdbuf(s.cout_before);
  s.cout_before = nullptr;
}

void discard(OutputTransaction::State& s) {
  std::error_code ec;
  for (const StagedFile& f : s.files) fs::remove(f.tmp, ec);
  for (const StagedFolder& f : s.folders)
    if (!f.staging.empty()) fs::remove_all(f.staging, ec);
}

// The folder an output folder name stands for: absolute, its links resolved.
fs::path folder_target(const std::string& dir) {
  std::error_code ec;
  fs::path p = fs::weakly_canonical(fs::absolute(dir, ec), ec);
  if (p.filename().empty()) p = p.parent_path();  // "out/report/"
  return p;
}

fs::path nearest_existing(fs::path p) {
  std::error_code ec;
  while (!p.empty() && !fs::exists(p, ec) && p != p.parent_path()) p = p.parent_path();
  return p.empty() ? fs::path(".") : p;
}

// Whether `inner` is `outer` or lies within it (both absolute and normal).
bool is_within(const fs::path& inner, const fs::path& outer) {
  auto i = inner.begin();
  for (auto o = outer.begin(); o != outer.end(); ++o, ++i)
    if (i == inner.end() || *i != *o) return o->empty() && std::next(o) == outer.end();
  return true;
}

bool is_earlier_output(const std::string& name, const std::vector<std::string>& patterns) {
  for (const auto& p : patterns)
    if (::fnmatch(p.c_str(), name.c_str(), 0) == 0) return true;
  return false;
}

void rename_staged(const StagedFile& f) {
  std::error_code ec;
  fs::rename(f.tmp, f.target, ec);
  if (ec) throw InputError(f.name + ": cannot rename the finished file into place: " + ec.message());
}

void remove_earlier(const fs::path& p) {
  std::error_code ec;
  fs::remove(p, ec);
  if (ec) warn(p.string() + ": an earlier run's file that could not be removed: " + ec.message());
}

// A file of the folder being replaced, into the new one: the same file (a hard link), or a copy
// where the file system refuses the link.
void carry_file(const fs::path& from, const fs::path& to) {
  if (::link(from.c_str(), to.c_str()) == 0) return;
  std::error_code ec;
  fs::copy(from, to, fs::copy_options::copy_symlinks, ec);
  if (ec) throw InputError(from.string() + ": cannot carry it into the new folder: " + ec.message());
}

// Everything in `from` into `to` but what `to` holds already (this run's own files) and, at
// the top (`earlier` given), an earlier run's outputs.
void carry_over(const fs::path& from, const fs::path& to, const std::vector<std::string>* earlier) {
  std::error_code ec;
  for (const fs::directory_entry& e : fs::directory_iterator(from)) {
    const std::string name = e.path().filename().string();
    if (earlier && is_earlier_output(name, *earlier)) continue;
    const fs::path dest = to / name;
    if (fs::exists(fs::symlink_status(dest, ec))) continue;
    if (e.is_directory(ec) && !e.is_symlink(ec)) {
      fs::create_directory(dest, e.path(), ec);
      if (ec) throw InputError(dest.string() + ": cannot make the folder: " + ec.message());
      carry_over(e.path(), dest, nullptr);
    } else {
      carry_file(e.path(), dest);
    }
  }
}

// What came into the replaced folder `from` after it was carried over (another program's file,
// a file replaced meanwhile), moved into `to`; false when something could not be.
bool move_late_arrivals(const fs::path& from, const fs::path& to,
                        const std::vector<std::string>* earlier,
                        const std::vector<std::string>& own) {
  bool all = true;
  std::error_code ec;
  for (const fs::directory_entry& e : fs::directory_iterator(from, ec)) {
    const std::string name = e.path().filename().string();
    if (earlier && is_earlier_output(name, *earlier)) continue;
    if (std::find(own.begin(), own.end(), name) != own.end()) continue;
    const fs::path dest = to / name;
    const bool folder = e.is_directory(ec) && !e.is_symlink(ec);
    if (folder && fs::is_directory(fs::symlink_status(dest, ec))) {
      all &= move_late_arrivals(e.path(), dest, nullptr, {});
      continue;
    }
    if (fs::exists(fs::symlink_status(dest, ec)) && !folder && fs::equivalent(e.path(), dest, ec))
      continue;
    fs::rename(e.path(), dest, ec);
    all &= !ec;
  }
  return all;
}

std::vector<std::string> names_in(const fs::path& dir) {
  std::vector<std::string> names;
  for (const fs::directory_entry& e : fs::directory_iterator(dir))
    names.push_back(e.path().filename().string());
  return names;
}

// `a` and `b` swapped in one step, or (a file system that cannot) `b` set aside and `a` put in
// its place; returns where `b`'s folder is now.
fs::path exchange(const fs::path& a, const fs::path& b) {
  if (::renameat2(AT_FDCWD, a.c_str(), AT_FDCWD, b.c_str(), RENAME_EXCHANGE) == 0) return a;
  if (errno != EINVAL && errno != ENOSYS)
    throw InputError(b.string() + ": cannot swap the finished folder in: " + std::strerror(errno));
  const fs::path aside = a.string() + ".earlier";
  std::error_code ec;
  fs::rename(b, aside, ec);
  if (ec) throw InputError(b.string() + ": cannot set the earlier folder aside: " + ec.message());
  fs::rename(a, b, ec);
  if (ec) {
    fs::rename(aside, b);
    throw InputError(b.string() + ": cannot put the finished folder in place: " + ec.message());
  }
  return aside;
}

// The staging folder in place of its target: what the target held carried over (but an
// earlier run's outputs), the two swapped, and the earlier folder removed.
void swap_in(StagedFolder& f) {
  std::error_code ec;
  fs::create_directories(f.target.parent_path(), ec);
  if (!fs::exists(fs::symlink_status(f.target, ec))) {
    fs::rename(f.staging, f.target, ec);
    if (ec) throw InputError(f.target.string() + ": cannot put the folder in place: " + ec.message());
    f.staging.clear();
    return;
  }
  fs::permissions(f.staging, fs::status(f.target, ec).permissions(), ec);
  const std::vector<std::string> own = names_in(f.staging);
  carry_over(f.target, f.staging, &f.earlier_outputs);
  const fs::path earlier = exchange(f.staging, f.target);
  f.staging.clear();
  if (move_late_arrivals(earlier, f.target, &f.earlier_outputs, own))
    fs::remove_all(earlier, ec);
  else
    warn(f.target.string() + ": files that came into it while it was replaced are left in " +
         earlier.string());
}

}  // namespace

namespace detail {

OutputTransaction::State* open_transaction() {
  return t_open;
}

bool in_staged_folder(const OutputTransaction::State& t, const fs::path& file) {
  if (t.folders.empty()) return false;
  std::error_code ec;
  const fs::path dir = fs::weakly_canonical(fs::absolute(file, ec), ec).parent_path();
  for (const StagedFolder& f : t.folders)
    if (!f.staging.empty() && is_within(dir, f.staging)) return true;
  return false;
}

void stage_file(OutputTransaction::State& t, const fs::path& tmp, const fs::path& target,
                const std::string& name, std::unique_ptr<TempRegistration> registration) {
  t.files.push_back({tmp, target, name, std::move(registration)});
}

void hold_text(OutputTransaction::State& t, const fs::path& target, const std::string& name,
               std::string text) {
  t.texts.push_back({target, name, std::move(text)});
}

bool holds_stdout(const OutputTransaction::State& t) {
  return t.hold_stdout;
}

}  // namespace detail

OutputTransaction::OutputTransaction(bool hold_stdout) {
  if (t_open) return;  // joins the open one
  s_ = std::make_unique<State>();
  s_->hold_stdout = hold_stdout;
  if (hold_stdout) s_->cout_before = std::cout.rdbuf(&s_->held_stdout);
  t_open = s_.get();
}

OutputTransaction::~OutputTransaction() {
  if (!s_) return;
  release_stdout(*s_);
  if (t_open == s_.get()) t_open = nullptr;
  if (!s_->committed) discard(*s_);
}

void OutputTransaction::commit() {
  if (!s_ || s_->committed) return;
  State& s = *s_;
  t_open = nullptr;  // what is written from here on goes straight to its place
  release_stdout(s);
  for (const HeldText& h : s.texts) detail::write_in_place(h.target, h.name, h.text);
  if (s.hold_stdout) {
    std::cout.flush();
    detail::write_all(STDOUT_FILENO, s.held_stdout.str(), "standard output");
  }
  const SignalsHeld held;
  for (const StagedFile& f : s.files) rename_staged(f);
  for (const fs::path& p : s.removals) remove_earlier(p);
  for (StagedFolder& f : s.folders) swap_in(f);
  s.committed = true;
}

std::string stage_folder(const std::string& dir, const std::vector<std::string>& earlier_outputs,
                         const std::string& flag) {
  OutputTransaction::State* t = t_open;
  if (!t) throw std::logic_error("stage_folder: no OutputTransaction is open");
  check_output_folder(dir, flag);
  static std::atomic<unsigned> counter{0};
  const fs::path target = folder_target(dir);
  const fs::path staging = nearest_existing(target.parent_path()) /
                           ("." + target.filename().string() + ".staging." +
                            std::to_string(::getpid()) + "." + std::to_string(counter++));
  auto registration = std::make_unique<detail::TempRegistration>(staging.string(), true);
  std::error_code ec;
  fs::create_directory(staging, ec);
  if (ec)
    throw InputError(flag + " " + dir + ": cannot make its staging folder " + staging.string() +
                     ": " + ec.message());
  t->folders.push_back({staging, target, earlier_outputs, std::move(registration)});
  return staging.string();
}

void remove_at_commit(const std::string& path) {
  if (!t_open) throw std::logic_error("remove_at_commit: no OutputTransaction is open");
  t_open->removals.emplace_back(path);
}

void check_output_folder(const std::string& dir, const std::string& flag) {
  std::error_code ec;
  const fs::path target = folder_target(dir);
  const fs::file_status st = fs::status(target, ec);
  if (fs::exists(st) && !fs::is_directory(st))
    throw InputError(flag + " " + dir + ": is a file, not a folder");
  if (is_within(fs::current_path(ec), target))
    throw InputError(flag + " " + dir +
                     ": is the current folder or holds it; coreg builds the folder whole and "
                     "swaps it in: name it from outside it (cd ..)");
  const fs::path base = nearest_existing(target.parent_path());
  if (!fs::is_directory(base, ec))
    throw InputError(flag + " " + dir + ": " + base.string() + " is a file, not a folder");
  if (::access(base.c_str(), W_OK | X_OK) != 0)
    throw InputError(flag + " " + dir + ": the folder " + base.string() + " is not writable");
  struct stat own {}, parent {};
  if (fs::exists(st) && ::stat(target.c_str(), &own) == 0 &&
      ::stat(target.parent_path().c_str(), &parent) == 0 && own.st_dev != parent.st_dev)
    throw InputError(flag + " " + dir +
                     ": is a mount point; coreg swaps a finished folder in for it, which a mount "
                     "point cannot be: name a folder inside it");
}

}  // namespace coreg
