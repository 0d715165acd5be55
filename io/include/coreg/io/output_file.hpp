#pragma once
// Writing results: never a half-written file, never an input overwritten.
#include <functional>
#include <ostream>
#include <string>
#include <utility>
#include <vector>

namespace coreg {

/// Writes through a temporary file in the target's folder and renames it into place only when
/// `write` returned and the stream is good, so an interrupted or failed run leaves any existing
/// file as it was. A symbolic link is followed (the file it names is replaced, the link kept); a
/// device or pipe such as /dev/stdout is written in place. Throws InputError when the folder is
/// not writable.
void write_file_atomic(const std::string& path, const std::function<void(std::ostream&)>& write);

/// Makes SIGINT, SIGTERM and SIGHUP remove the temporary files write_file_atomic is writing
/// before the process ends with the signal's status (the default action, raised again). A
/// program calls it once at its start; a library never does.
void remove_temporary_files_on_signals();

/// Throws InputError when `output` names the same file as one of `inputs`.
void check_not_an_input(const std::string& output, const std::vector<std::string>& inputs,
                        const std::string& option_name);

/// Checks every (path, name) before any work (the name, such as the flag that gave the path,
/// is for messages): not an input, its folder exists and is writable, not a folder, no two the
/// same file (after resolving links and ".."). "" and "-" (stdout) are not files.
void check_outputs(const std::vector<std::pair<std::string, std::string>>& outputs,
                   const std::vector<std::string>& inputs);

/// Checks the files a command writes into folder `dir` (by their names) against the inputs.
void check_folder_outputs(const std::string& dir, const std::vector<std::string>& names,
                          const std::vector<std::string>& inputs, const std::string& flag);

/// Checks an output path against the inputs; "" and "-" are not files.
void check_output(const std::string& path, const std::vector<std::string>& inputs,
                  const std::string& flag);

/// Creates the output folder (and its parents) when missing; InputError when it cannot.
void make_output_folder(const std::string& dir);

}  // namespace coreg
