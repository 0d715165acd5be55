#pragma once
// The accuracy maps of the paper's Figure 8 (coreg map, and the report's) from the per-point
// results of analyze or compensate.
#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "coreg/viz/figures.hpp"

namespace coreg {

/// The "points" of an analyze or compensate JSON: positions p_T (B_T, mm), e, and e' when the
/// result is a compensation.
struct PointResults {
  std::string source;
  nlohmann::json json;
  std::vector<std::string> ids;
  Eigen::Matrix3Xd p, e, e_after;
  bool has_after = false;
  std::vector<bool> inlier;
};
/// From a JSON result in memory (`where` names it in messages), or from its file.
PointResults point_results(nlohmann::json json, const std::string& where);
PointResults read_point_results(const std::string& path);

struct MapOptions {
  std::string views = "all";       ///< "xy,xz,yz,3d" or some of them
  std::string components = "all";  ///< "x,y,z,eps" or some of them
  FigureStyle style;
  std::optional<std::pair<double, double>> range;  ///< mm; default 0 to the largest value
  double scale = 0;  ///< drawn mm per mm of deviation; 0: a round factor from the data
  /// "lines" (Figure 8: a line a point) or "field" (a heat map of each z layer's field).
  std::string kind = "lines";
  double layer_tolerance_mm = 10;  ///< field: a gap in z above this starts a new layer
  double slice_mm = 0;             ///< field: > 0, slices this thick instead of layers
  bool field_layers = true;        ///< field: each layer's maps, not only the overview
  /// lines: one map a z layer (found as for field) in each view, not every point at once.
  bool per_layer = false;
};

struct MapFile {
  std::string file;  ///< name in the output folder
  std::string title;
  FigureLayout layout;
};

/// The accuracy maps for every view x component asked ("all" skips the lines a view cannot
/// show), before and (for a compensation) after, each pair on one colour range, into `dir`:
/// map_<component>_<view>_<before|after>.png, or with per_layer one pair a z layer on the same
/// range and line scale, map_<component>_<view>_layer<k>_z<z>_<before|after>.png.
/// Field maps (kind "field"): for every component and z layer (z_layers), before and after on
/// one range per component (over every layer, before and after), and after on the after
/// values' own range, field_<component>_layer<k>_z<z>_<before|after|after_own-range>.png, and
/// every layer on one page, field_<component>_overview_<before|after>.png (the shared range).
/// With draw false, only the list of files it would write (their layouts empty).
std::vector<MapFile> draw_maps(const PointResults& r, const MapOptions& options,
                               const std::string& dir, bool draw = true);

/// The names (patterns) of what draw_maps writes: an earlier run's maps.
std::vector<std::string> map_outputs();

/// coreg map: draw_maps into a staging folder that then replaces `dir` whole (stage_folder: what
/// else `dir` held is kept, earlier maps are not), in the caller's OutputTransaction when one is
/// open; `flag` names `dir` in messages.
std::vector<MapFile> write_maps(const PointResults& r, const MapOptions& options,
                                const std::string& dir, const std::string& flag = "folder");

}  // namespace coreg
