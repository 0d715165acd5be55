#pragma once
// coreg simulate as one call: a laser tracker measuring two simulated robots along a plan (and
// their calibration sweeps), and the closed loop with a compensation: every file the command
// writes, as text, with the summary it prints.
#include <Eigen/Geometry>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "coreg/grid/cell.hpp"
#include "coreg/grid/plan.hpp"
#include "coreg/sim/simulate.hpp"

namespace coreg {

/// A usable compensation (the JSON of compensate): the base transform it was made with and the
/// corrected one (Eq. 5).
struct CompensationFile {
  std::string path;
  nlohmann::json json;
  Eigen::Isometry3d B_T_T_B_W = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d B_T_T_B_W_corrected = Eigen::Isometry3d::Identity();
};

/// Reads one; InputError naming the file and key when one is missing or the fit ended without a
/// usable transform, IllConditionedError when it is marked ill-conditioned (unless allowed).
CompensationFile read_compensation(const std::string& path, bool allow_ill_conditioned);

/// The caller's changes to a cell's simulation section.
struct SimulationOverrides {
  bool perfect_robots = false;  ///< robots as their nominal models; T_C, RP, noise stay
  std::optional<double> tracker_noise_mm, repeatability_mm, outlier_fraction;
  std::optional<Eigen::Isometry3d> T_C;  ///< the true T_C (frame B_W)
};

/// The simulation the cell describes, with the changes. Throws InputError for a bad section.
SimulationSpec simulation_spec(const Cell& cell, const SimulationOverrides& changes);

struct SimulateJob {
  Cell cell;                       ///< the truth that is measured
  std::optional<Cell> plan_cell;   ///< the cell the controllers believe (default: `cell`)
  Plan plan;
  std::string plan_name;  ///< for the files' comments ("plan.csv")
  SimulationSpec spec;    ///< the cell's simulation with the caller's changes
  std::uint64_t seed = 1;
  bool sweeps = false;  ///< also the calibration sweeps of both robots
  std::optional<CompensationFile> compensation;  ///< the closed loop
  std::string command;  ///< recorded in closed_loop.json
};

struct SimulationReport {
  /// Every file, by its path under the output folder ("tool.csv", "sweeps/tool_a1.csv", ...),
  /// with its text.
  std::vector<std::pair<std::string, std::string>> files;
  std::string text;  ///< the summary the command prints
  /// The files the job read (cell, plan, plan cell, compensation): never written over.
  std::vector<std::string> inputs;
};

/// The job. Throws InputError for a plan the cell does not reach, a compensation made for
/// another cell or one that leaves fewer than 3 reachable points.
SimulationReport run_simulate(const SimulateJob& job);

/// Writes the report's files into `dir` (created, with its sweeps folder, when missing), all of
/// them or none (in the caller's OutputTransaction when one is open), after checking every one:
/// a file of an earlier measurement that differs from this run's is an InputError before
/// anything is written unless `overwrite`; one with the same bytes (the same seed and plan) is
/// left as it is. With `overwrite`, an earlier run's files that this run does not write (its
/// closed loop, its sweeps) are removed too. None may be one of the report's inputs or of
/// `inputs`.
void write_simulation(const SimulationReport& report, const std::string& dir, bool overwrite,
                      const std::vector<std::string>& inputs);

/// The names of the files a simulation may write into its folder, its sweeps among them (for
/// the checks before the work, and the earlier files --overwrite removes).
std::vector<std::string> simulation_files();

}  // namespace coreg
