#pragma once
// One function pair per subcommand: add_x() declares its flags, and the returned callable runs it.
#include <CLI/CLI.hpp>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>

namespace coreg::cli {
using Runner = std::function<int()>;
Runner add_analyze(CLI::App& app);
Runner add_compensate(CLI::App& app);
Runner add_apply(CLI::App& app);
Runner add_grid(CLI::App& app);
Runner add_program(CLI::App& app);
Runner add_simulate(CLI::App& app);
Runner add_map(CLI::App& app);
Runner add_report(CLI::App& app);
Runner add_calibrate(CLI::App& app);
/// `calibrate kinematics` (calibrate_kinematics.cpp): its subcommand, and its runner in `run`.
CLI::App* add_calibrate_kinematics(CLI::App& calibrate, Runner& run);
/// `calibrate validate` (calibrate_kinematics.cpp), likewise.
CLI::App* add_calibrate_validate(CLI::App& calibrate, Runner& run);
/// `calibrate validate --cell`: a calibrated cell's two robots on another paired measurement
/// (calibrate_cooperative.cpp); its flags, added to the validate subcommand, and its run.
struct CoopValidateOptions {
  std::string cell, nominal_cell = "paper", plan, tool, workpiece;
  bool allow_unpaired = false;
};
void add_cooperative_validation(CLI::App& validate, CoopValidateOptions& o);
int run_cooperative_validation(const CoopValidateOptions& o, const std::string& refit,
                               const std::string& json);
/// `calibrate cooperative` (calibrate_cooperative.cpp), likewise.
CLI::App* add_calibrate_cooperative(CLI::App& calibrate, Runner& run);
Runner add_register(CLI::App& app);
Runner add_compare(CLI::App& app);
}  // namespace coreg::cli
