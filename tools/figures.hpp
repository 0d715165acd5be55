#pragma once
// What coreg map and coreg report share: the per-point results of analyze or compensate, the
// figure style flags, and drawing the accuracy maps.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "coreg/viz/figures.hpp"

namespace coreg::cli {

/// The "points" of an analyze or compensate JSON: positions p_T (B_T, mm), e, and e' when the
/// file is a compensation.
struct PointResults {
  std::string source;
  nlohmann::json json;
  std::vector<std::string> ids;
  Eigen::Matrix3Xd p, e, e_after;
  bool has_after = false;
  std::vector<bool> inlier;
};
PointResults read_point_results(const std::string& path);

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
};

struct MapFile {
  std::string file;  ///< name in the output folder
  std::string title;
  FigureLayout layout;
};

/// The accuracy maps for every view x component asked ("all" skips the lines a view cannot
/// show), before and (for a compensation) after, each pair on one colour range.
/// With draw false, only the list of files it would write (their layouts empty).
std::vector<MapFile> draw_maps(const PointResults& r, const std::string& views,
                               const std::string& components, const StyleOptions& st,
                               const std::string& dir, bool draw = true);

}  // namespace coreg::cli
