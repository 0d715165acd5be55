#pragma once
// Writing results: every output of a run made together, never a half-written file, never an
// input overwritten.
#include <functional>
#include <memory>
#include <ostream>
#include <string>
#include <utility>
#include <vector>

namespace coreg {

/// True for the names of standard output: "-", /dev/stdout, /dev/fd/1 and /proc/self/fd/1.
bool is_stdout(const std::string& path);

/// Writes through a temporary file in the target's folder and renames it into place only when
/// `write` returned and the stream is good, so an interrupted or failed run leaves any existing
/// file as it was. A symbolic link is followed (the file it names is replaced, the link kept); a
/// device or pipe (/dev/null, a FIFO) is written in place, and /dev/stdout (not "-", which is a
/// name here) is standard output (write_stdout). In an open OutputTransaction the file is
/// staged, and put in place by its commit. Throws InputError when the folder is not writable or
/// a write fails (the message names the file and the system's reason).
void write_file_atomic(const std::string& path, const std::function<void(std::ostream&)>& write);

/// Writes through `write` to standard output: the text is made whole first, then written, and a
/// failed write (a closed pipe, a full disk) is an InputError naming the system's reason. In an
/// OutputTransaction that holds standard output it is written by the commit.
void write_stdout(const std::function<void(std::ostream&)>& write);

/// The outputs of one run, made together. While one is open on a thread, write_file_atomic on
/// that thread stages each file (a temporary beside it, or the text in memory for a device or a
/// pipe), stage_folder gives folders to build whole, remove_at_commit names earlier outputs to
/// remove, and with `hold_stdout` everything written to std::cout is held. commit() first writes
/// what is held (standard output, devices, pipes: the writes a full disk or a closed pipe can
/// fail), then renames every file and swaps every folder into place, SIGINT, SIGTERM and SIGHUP
/// held off meanwhile. Destroyed without a commit (an exception on the way), it removes every
/// temporary and staged folder and drops what it held: a failure anywhere leaves every earlier
/// file as it was. One opened while another is open on the same thread joins it: its commit()
/// does nothing, and the outer one commits.
class OutputTransaction {
 public:
  explicit OutputTransaction(bool hold_stdout = false);
  ~OutputTransaction();
  OutputTransaction(const OutputTransaction&) = delete;
  OutputTransaction& operator=(const OutputTransaction&) = delete;
  /// Puts every output in place; InputError when a write or a rename fails.
  void commit();

  struct State;

 private:
  std::unique_ptr<State> s_;  ///< null when joined to an outer transaction
};

/// A staging folder in which to build the output folder `dir` whole, in the open transaction
/// (std::logic_error without one). Files written into it go there directly. The commit swaps it
/// in for `dir` in one rename: what `dir` held before is carried over (hard links, or copies
/// where a link is refused) except the files at its top whose names match one of
/// `earlier_outputs` (patterns with '*', such as "map_*.png": what the command writes, so that
/// an earlier run's page or figures never stand beside this run's). Checks `dir` first
/// (check_output_folder with `flag`).
std::string stage_folder(const std::string& dir, const std::vector<std::string>& earlier_outputs,
                         const std::string& flag);

/// Removes the file `path` when the open transaction commits (an earlier run's output that this
/// run does not write again); std::logic_error without one.
void remove_at_commit(const std::string& path);

/// Makes SIGINT, SIGTERM and SIGHUP remove the temporary files and staging folders being written
/// before the process ends with the signal's status (the default action, raised again), and
/// ignores SIGPIPE, so that a write to a closed pipe fails with EPIPE and is reported. A program
/// calls it once at its start; a library never does.
void handle_output_signals();

/// Opens /dev/null, for reading only, on a standard descriptor (0, 1, 2) the process was started
/// without: no file coreg opens takes its number, and a write to it fails (EBADF) as a write to
/// a closed standard output should. A program calls it once at its start.
void guard_standard_descriptors();

/// Throws InputError when `output` names the same file as one of `inputs`.
void check_not_an_input(const std::string& output, const std::vector<std::string>& inputs,
                        const std::string& option_name);

/// Checks every (path, name) before any work (the name, such as the flag that gave the path,
/// is for messages): not an input, its folder exists and is writable, not a folder, no two the
/// same file (after resolving links and ".."). "" is no output; standard output ("-",
/// /dev/stdout) takes one of them at most; a device or a pipe (/dev/null, a FIFO) must be
/// writable.
void check_outputs(const std::vector<std::pair<std::string, std::string>>& outputs,
                   const std::vector<std::string>& inputs);

/// Checks the files a command writes into folder `dir` (by their names) against the inputs.
void check_folder_outputs(const std::string& dir, const std::vector<std::string>& names,
                          const std::vector<std::string>& inputs, const std::string& flag);

/// Checks an output folder that stage_folder will build: not a file, not the current folder or
/// one that holds it (it is swapped for another), not a mount point, and the folder it is made
/// in writable.
void check_output_folder(const std::string& dir, const std::string& flag);

/// Checks an output path against the inputs; "" and "-" are not files.
void check_output(const std::string& path, const std::vector<std::string>& inputs,
                  const std::string& flag);

/// Creates the output folder (and its parents) when missing; InputError when it cannot.
void make_output_folder(const std::string& dir);

}  // namespace coreg
