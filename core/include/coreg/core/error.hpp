#pragma once
// Errors about what the user gave coreg. Every message names the file, and where it can the line
// (1-based) and the field, so that the user can open the file at the right place.
#include <cstddef>
#include <stdexcept>
#include <string>

namespace coreg {

/// Invalid input: a malformed file, a missing column, an inconsistent set of options.
/// The CLI maps it to exit code 2.
class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& message) : std::runtime_error(message) {}
  /// "FILE:LINE: field 'FIELD': MESSAGE"; line 0 omits the line, an empty field omits the field.
  InputError(const std::string& file, std::size_t line, const std::string& field,
             const std::string& message)
      : std::runtime_error(format(file, line, field, message)),
        file_(file),
        line_(line),
        field_(field) {}

  const std::string& file() const { return file_; }
  std::size_t line() const { return line_; }
  const std::string& field() const { return field_; }

  static std::string format(const std::string& file, std::size_t line, const std::string& field,
                            const std::string& message) {
    std::string s = file;
    if (line > 0) s += ":" + std::to_string(line);
    s += ": ";
    if (!field.empty()) s += "field '" + field + "': ";
    return s + message;
  }

 private:
  std::string file_;
  std::size_t line_ = 0;
  std::string field_;
};

/// The data were read but give no trustworthy result: too few pairs, degenerate or
/// ill-conditioned geometry, a rejection that left too little, a solver that failed.
/// The CLI maps it to exit code 3.
class NoResultError : public std::runtime_error {
 public:
  explicit NoResultError(const std::string& message) : std::runtime_error(message) {}
};

/// A result that the data do not determine to the stated tolerance (its own uncertainty says
/// so): a NoResultError unless the caller asked for it anyway.
class IllConditionedError : public NoResultError {
 public:
  explicit IllConditionedError(const std::string& message) : NoResultError(message) {}
};

/// A figure coreg computed is not finite although its inputs were: a bug or an overflow that
/// the input bounds did not catch. The CLI maps it to exit code 1 and writes nothing.
class NonFiniteResult : public std::runtime_error {
 public:
  explicit NonFiniteResult(const std::string& message) : std::runtime_error(message) {}
};

}  // namespace coreg
