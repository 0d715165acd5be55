#pragma once
// What output_file.cpp (single files, checks, signals) and output_transaction.cpp (a run's
// outputs made together) share.
#include <filesystem>
#include <functional>
#include <memory>
#include <ostream>
#include <string>
#include <string_view>

#include "coreg/io/output_file.hpp"

namespace coreg::detail {
namespace fs = std::filesystem;

/// Holds a temporary file's or a staging folder's path in a fixed slot while it lives, so that
/// the signal handler of handle_output_signals removes it (none when every slot is taken or the
/// path is too long: it is then only not cleaned up on a signal).
class TempRegistration {
 public:
  TempRegistration(const std::string& path, bool folder);
  ~TempRegistration();
  TempRegistration(const TempRegistration&) = delete;
  TempRegistration& operator=(const TempRegistration&) = delete;

 private:
  int slot_ = -1;
};

/// Writes all of `text` to the open file `fd`; InputError "NAME: write failed: REASON".
void write_all(int fd, std::string_view text, const std::string& name);

/// Makes the file `path` (created or emptied) with `write`'s text; InputError naming `name` when
/// it cannot be made or written, the part written removed.
void write_new_file(const fs::path& path, const std::string& name,
                    const std::function<void(std::ostream&)>& write);

/// The descriptor a name such as /dev/stdout, /dev/stderr, /dev/fd/3 or /proc/self/fd/3 stands
/// for, or -1.
int descriptor_of(const std::string& path);

/// Writes `text` to the existing device or pipe `target` (opened for writing, not truncated), or
/// to the descriptor it names (descriptor_of).
void write_in_place(const fs::path& target, const std::string& name, std::string_view text);

/// The open transaction on this thread (the outermost), or null.
OutputTransaction::State* open_transaction();

/// Whether `file` is in a folder the transaction builds (stage_folder): written directly there.
bool in_staged_folder(const OutputTransaction::State& t, const fs::path& file);

/// Hands the finished temporary `tmp` of `target` to the transaction, to rename at the commit.
void stage_file(OutputTransaction::State& t, const fs::path& tmp, const fs::path& target,
                const std::string& name, std::unique_ptr<TempRegistration> registration);

/// Holds the text of a device or pipe output (`target`), to write at the commit.
void hold_text(OutputTransaction::State& t, const fs::path& target, const std::string& name,
               std::string text);

/// Whether the transaction holds std::cout's text.
bool holds_stdout(const OutputTransaction::State& t);

}  // namespace coreg::detail
