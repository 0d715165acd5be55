// coreg-make-paper-cell: writes the paper-like test cell into a folder (see paper_cell.hpp).
#include <CLI/CLI.hpp>
#include <filesystem>
#include <iostream>

#include "coreg/io/error.hpp"
#include "paper_cell.hpp"

int main(int argc, char** argv) {
  CLI::App app{
      "Writes the paper-like test cell (472 points, the paper's t_B, r_B, t_C, r_C) into a "
      "folder."};
  coreg::testcell::Settings s;
  s.tracker_noise_mm = 0.015;
  s.robot_error_scale = 1.0;
  std::string out;
  app.add_option("-o,--output", out, "folder to write into (created if missing)")->required();
  app.add_option("--seed", s.seed, "seed of the std::mt19937_64 behind every random number")
      ->capture_default_str();
  app.add_option("--noise", s.tracker_noise_mm, "tracker noise, standard deviation per axis (mm)")
      ->capture_default_str();
  app.add_option("--robot-error", s.robot_error_scale,
                 "scale of the robots' own (non-rigid) position errors; 0 makes the cell rigid")
      ->capture_default_str();
  app.add_option("--outliers", s.outlier_fraction,
                 "share of workpiece measurements moved by 3 to 10 mm")
      ->capture_default_str();
  app.add_option("--decimals", s.decimals,
                 "decimals of the written coordinates (mm); -1 writes every digit")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  try {
    std::filesystem::create_directories(out);
    const auto cell = coreg::testcell::make_cell(s);
    coreg::testcell::write_cell(cell, out);
    std::cerr << "wrote " << cell.ids.size() << " paired points (seed " << s.seed << ") to " << out
              << "\n";
  } catch (const std::exception& e) {
    std::cerr << "coreg-make-paper-cell: " << e.what() << "\n";
    return 2;
  }
  return 0;
}
