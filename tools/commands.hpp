#pragma once
// One function pair per subcommand: add_x() declares its flags, and the returned callable runs it.
#include <CLI/CLI.hpp>
#include <functional>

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
Runner add_register(CLI::App& app);
Runner add_compare(CLI::App& app);
}  // namespace coreg::cli
