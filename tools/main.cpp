// coreg: accuracy analysis and compensation for cooperating industrial robots.
#include <unistd.h>

#include <cstdio>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "common.hpp"
#include "coreg/core/error.hpp"
#include "coreg/core/progress.hpp"
#include "coreg/core/warnings.hpp"
#include "coreg/io/output_file.hpp"

namespace {

// --quiet on every subcommand (and theirs): no progress line even on a terminal.
void add_quiet(CLI::App& cmd, bool& quiet) {
  for (CLI::App* sub : cmd.get_subcommands({})) {
    if (sub->get_subcommands({}).empty())
      sub->add_flag("--quiet", quiet, "no progress line on stderr (shown only on a terminal)");
    add_quiet(*sub, quiet);
  }
}

}  // namespace

int main(int argc, char** argv) {
  using namespace coreg::cli;
  coreg::guard_standard_descriptors();
  coreg::handle_output_signals();
  // The libraries' warnings on stderr, their settings named by this command line's flags.
  // A progress line being drawn is erased first, so that the warning starts a line of its own.
  coreg::set_warning_sink([](const std::string& m) {
    std::cerr << (coreg::progress_wanted() ? "\r\033[K" : "") << "warning: " << cli_text(m) << "\n";
  });
  for (int i = 0; i < argc; ++i) {
    std::string a = argv[i];
    if (a.find_first_of(" \t\"'") != std::string::npos) a = "'" + a + "'";
    command_line() += (i ? " " : "") + a;
  }
  CLI::App app{"coreg " COREG_VERSION
               ": accuracy analysis and compensation for cooperating industrial robots.\n"
               "Lengths in mm, angles in deg at every interface; frames as in docs/frames.md.\n"
               "Exit codes: 0 done, 1 internal error, 2 bad input, 3 no trustworthy result "
               "(degenerate geometry, too few pairs, solver failure)."};
  app.set_version_flag("--version", COREG_VERSION);
  app.option_defaults()->always_capture_default();  // every option's help shows its default
  // CLI11's own errors (an unknown flag, a value out of range) in coreg's form.
  app.failure_message([](const CLI::App*, const CLI::Error& e) {
    return std::string("coreg: error: ") + e.what() +
           "\n(coreg <command> --help lists every flag)\n";
  });
  app.require_subcommand(1);
  std::map<std::string, Runner> runners;
  runners["grid"] = add_grid(app);
  runners["program"] = add_program(app);
  runners["simulate"] = add_simulate(app);
  runners["calibrate"] = add_calibrate(app);
  runners["analyze"] = add_analyze(app);
  runners["compensate"] = add_compensate(app);
  runners["apply"] = add_apply(app);
  runners["map"] = add_map(app);
  runners["report"] = add_report(app);
  runners["register"] = add_register(app);
  runners["compare"] = add_compare(app);
  bool quiet = false;
  add_quiet(app, quiet);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? kOk : kBadInput;
  }
  if (!quiet && isatty(fileno(stderr))) coreg::set_progress_sink(coreg::terminal_progress());
  try {
    // Every output is staged, and put in place only when the command has done all its work.
    coreg::OutputTransaction outputs(/*hold_stdout=*/true);
    const int code = runners.at(app.get_subcommands().front()->get_name())();
    outputs.commit();
    return code;
  } catch (const coreg::InputError& e) {
    std::cerr << "coreg: error: " << cli_text(e.what()) << "\n";
    return kBadInput;
  } catch (const coreg::NoResultError& e) {
    std::cerr << "coreg: error: " << cli_text(e.what()) << "\n";
    return kNoResult;
  } catch (const coreg::NonFiniteResult& e) {
    std::cerr << "coreg: error: internal: " << e.what() << "; nothing was written\n";
    return kInternal;
  } catch (const nlohmann::json::exception& e) {
    // A JSON input with a value of the wrong type where coreg reads it without a check of its own.
    std::cerr << "coreg: error: a JSON input holds a value of the wrong type: " << e.what() << "\n";
    return kBadInput;
  } catch (const std::exception& e) {
    std::cerr << "coreg: error: internal: " << e.what() << "\n";
    return kInternal;
  }
}
