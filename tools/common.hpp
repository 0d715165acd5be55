#pragma once
// What several subcommands share: the file-format flags (with per-file forms), the base-frame
// flags, writing results, and the text tables.
#include <CLI/CLI.hpp>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <type_traits>
#include <vector>

#include "coreg/io/output_file.hpp"
#include "coreg/io/point_file.hpp"
#include "coreg/jobs/text.hpp"
#include "coreg/registration/compensation.hpp"
#include "coreg/registration/estimation.hpp"
#include "coreg/registration/posedness.hpp"

namespace coreg::cli {

/// Exit codes: 0 done; 1 internal error; 2 bad input (usage, files, options);
/// 3 the data was read but gives no trustworthy transform (degenerate, too few pairs, failed).
enum Exit { kOk = 0, kInternal = 1, kBadInput = 2, kNoResult = 3 };

/// While it lives, the options added to `cmd` go to `group` in its help (CLI11's option
/// defaults); the group before is restored after.
class FlagGroup {
 public:
  FlagGroup(CLI::App& cmd, const std::string& group);
  ~FlagGroup();
  FlagGroup(const FlagGroup&) = delete;
  FlagGroup& operator=(const FlagGroup&) = delete;

 private:
  CLI::App& cmd_;
  std::string previous_;
};

struct FormatFlags {
  std::string columns, id_column, unit, delimiter, decimal, header;
};

/// The text format the flags name (delimiter, decimal separator, header).
TextFormat text_format(const FormatFlags& f);

/// --columns, --id-column, --unit, --delimiter, --decimal, --header, and for every file flag F
/// (e.g. "tool") the same as --F-columns, ... overriding the general form for that file.
struct FormatOptions {
  FormatFlags all;
  std::map<std::string, FormatFlags> per_file;
  /// `positional`: the files are arguments named by the flags in capitals (SOURCE, TARGET).
  void add_to(CLI::App& cmd, const std::vector<std::string>& file_flags, bool positional = false);
  PointReadOptions for_file(const std::string& file_flag) const;
};

struct PairOptions {
  std::string pair_by = "id";
  bool allow_unpaired = false;
  double max_scale_difference = 0.02;
  void add_to(CLI::App& cmd);
  PairBy by() const;
};

/// --frame, --tool-base, --workpiece-base, --base.
struct BaseOptions {
  std::string frame = "S";
  std::string tool_base, workpiece_base, base;
  void add_to(CLI::App& cmd);
  BaseInputs read() const;
  std::vector<std::string> files() const { return {tool_base, workpiece_base, base}; }
};

/// --method, --reject and the ICP and rejection parameters.
struct MethodOptions {
  EstimationSettings settings;  // the library's defaults, shown by --help
  std::string method = method_name(settings.method);
  std::string reject = "none";
  std::string robust = robust_name(settings.robust);
  RejectorOptions rejector;
  void add_to(CLI::App& cmd, const std::string& group = "Estimation");
  EstimationSettings read() const;
};

/// An option naming an input file, which must exist.
CLI::Option* add_input(CLI::App& cmd, const std::string& name, std::string& file,
                       const std::string& help);

/// A check for a finite number > 0 with a readable message (CLI11's PositiveNumber prints the
/// largest double, 309 digits, as its bound).
CLI::Validator positive_number();

/// The two numbers A and B of a flag's value A<sep>B ("5,20", "0:8", "8x6"); an InputError
/// naming `flag`, the form (A<sep>B, then `note`) and the number that is not one otherwise.
std::pair<double, double> two_numbers(const std::string& spec, char sep, const std::string& flag,
                                      const std::pair<std::string, std::string>& names,
                                      const std::string& note);

/// --min-kept: the floor under rejection (RejectionSettings::min_kept_fraction).
void add_min_kept(CLI::App& cmd, RejectionSettings& r, const std::string& group);

/// --max-rotation-uncertainty, --max-translation-uncertainty, --allow-ill-conditioned: when a
/// fit counts as determined by its data (posedness.hpp).
struct PosednessOptions {
  PosednessPolicy policy;
  void add_to(CLI::App& cmd);
};

/// InputError "FLAG: has no effect WHY" for the first of `flags` given on `cmd`'s command line:
/// a flag that would silently change nothing is a mistake the user should hear of.
void refuse_unused(const CLI::App& cmd, const std::vector<std::string>& flags,
                   const std::string& why);

/// refuse_unused for the estimation flags the chosen method and rejection do not use.
void refuse_unused_estimation(const CLI::App& cmd, const EstimationSettings& es);

/// A library message with its {name} references to parameters replaced by this command line's
/// flags (min_kept: --min-kept; output: -o).
std::string cli_text(const std::string& message);

/// The flag of parameter NAME (jobs/parameters.hpp): --name-with-dashes, -o for output.
std::string flag_name(const std::string& name);

/// The flags CLI11 declares for parameter `key` (SCOPE.NAME): "--name", "-o,--output".
std::string parameter_flags(const std::string& key);

/// The library's description of parameter `key`, in this command line's terms: its help.
std::string parameter_text(const std::string& key);

/// The library's description of job `job` ("register"), in this command line's terms.
std::string job_text(const std::string& job);

/// The option of parameter `key` (SCOPE.NAME), bound to `value`, its help the library's
/// description; a bool is a flag.
template <class T>
CLI::Option* add_parameter(CLI::App& cmd, const std::string& key, T& value) {
  if constexpr (std::is_same_v<T, bool>)
    return cmd.add_flag(parameter_flags(key), value, parameter_text(key));
  else
    return cmd.add_option(parameter_flags(key), value, parameter_text(key));
}

/// add_parameter for a parameter naming an input file, which must exist.
CLI::Option* add_input(CLI::App& cmd, const std::string& key, std::string& file);

/// A JSON result with the version and command that made it, to a file or "-" for stdout.
/// The commands check the path against their inputs (check_output) before they start work.
void write_json(const std::string& path, nlohmann::json j);

/// Writes through `write` to standard output when `path` is "-", else atomically to the file.
void write_output(const std::string& path, const std::function<void(std::ostream&)>& write);

/// Where a command's tables go: standard output, or standard error when one of `outputs` is
/// "-" (standard output then holds that output alone).
std::ostream& table_stream(const std::vector<std::string>& outputs);

/// InputError when `path` is "-": this output is a file (an image, a point cloud, a folder),
/// not a stream.
void refuse_stdout(const std::string& path, const std::string& flag, const std::string& what);

/// The command line as given, for results.
std::string& command_line();

}  // namespace coreg::cli
