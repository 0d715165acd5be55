#pragma once
// What coreg map and coreg report share: the per-point results of analyze or compensate, the
// figure style flags, and drawing the accuracy maps.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <string>

#include "coreg/jobs/maps.hpp"
#include "coreg/viz/figures.hpp"

namespace coreg::cli {

/// --size, --dpi, --colormap, --range, --scale.
struct StyleOptions {
  std::string size = "8x6", colormap = "viridis", range;
  double dpi = 150, scale = 0;
  /// Which flags: all (accuracy maps), no --scale (colour but no deviation lines), or only
  /// --size and --dpi (no colour scale).
  enum class Flags { Maps, Colour, Size };
  void add_to(CLI::App& cmd, Flags which = Flags::Maps);
  FigureStyle style() const;
  /// The --range LO:HI, if given (mm).
  std::optional<std::pair<double, double>> colour_range() const;
  /// The maps' options for these views and components.
  MapOptions map_options(const std::string& views, const std::string& components) const;
};

}  // namespace coreg::cli
