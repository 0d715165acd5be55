#include "figures.hpp"

#include <algorithm>
#include <filesystem>
#include <iostream>

#include "common.hpp"
#include "coreg/io/bounds.hpp"
#include "coreg/io/error.hpp"
#include "coreg/io/json_fields.hpp"
#include "coreg/io/transform_file.hpp"

namespace coreg::cli {
namespace {}  // namespace

PointResults read_point_results(const std::string& path) {
  PointResults r;
  r.source = path;
  r.json = read_json_file(path);
  if (!r.json.is_object() || !r.json.contains("points") || !r.json["points"].is_array())
    throw InputError(path, 0, "points",
                     "missing: expected the JSON of coreg analyze --json (two robots) or coreg "
                     "compensate --json (without --no-json-points), version 0.1.0 or later");
  const auto& pts = r.json["points"];
  const auto n = static_cast<Eigen::Index>(pts.size());
  if (n == 0) throw InputError(path, 0, "points", "empty");
  r.has_after = pts[0].contains("e_after_mm");
  r.p.resize(3, n);
  r.e.resize(3, n);
  if (r.has_after) r.e_after.resize(3, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto& q = pts[static_cast<std::size_t>(i)];
    const std::string where = path + ": points[" + std::to_string(i) + "]";
    if (!q.is_object() || !q.contains("id") || !q.contains("p_T_mm") || !q.contains("e_mm"))
      throw InputError(where + ": expected id, p_T_mm and e_mm");
    r.ids.push_back(q["id"].is_string() ? q["id"].get<std::string>() : q["id"].dump());
    r.p.col(i) = json_vec3(q["p_T_mm"], where + ".p_T_mm");
    r.e.col(i) = json_vec3(q["e_mm"], where + ".e_mm");
    if (r.has_after)
      r.e_after.col(i) = json_vec3(q.value("e_after_mm", nlohmann::json()), where + ".e_after_mm");
    const double largest = std::max(r.p.col(i).cwiseAbs().maxCoeff(),
                                    r.e.col(i).cwiseAbs().maxCoeff());
    if (!(largest <= kMaxCoordinateMm) ||
        (r.has_after && !(r.e_after.col(i).cwiseAbs().maxCoeff() <= kMaxCoordinateMm)))
      throw InputError(where + ": a position or deviation beyond 1e10 mm: not a measurement");
    if (q.contains("inlier") && !q["inlier"].is_boolean())
      throw InputError(where + ".inlier: expected true or false");
    r.inlier.push_back(q.value("inlier", true));
  }
  return r;
}

void StyleOptions::add_to(CLI::App& cmd, Flags which) {
  cmd.add_option("--size", size, "figure size WxH (inches), e.g. 8x6")->capture_default_str();
  cmd.add_option("--dpi", dpi, "pixels per inch; text and lines scale with it")
      ->check(CLI::Range(30.0, 1200.0))
      ->capture_default_str();
  if (which == Flags::Size) return;
  cmd.add_option("--colormap", colormap, "heat map: viridis, turbo, plasma or jet")
      ->check(CLI::IsMember({"viridis", "turbo", "plasma", "jet"}))
      ->capture_default_str();
  if (which == Flags::Colour) {
    cmd.add_option("--range", range,
                   "LO:HI: the colour scale (mm), e.g. 0:2 (default: 0 to the largest value)");
    return;
  }
  cmd.add_option("--range", range,
                 "LO:HI: the colour scale of every accuracy map (mm), e.g. 0:8 (default: 0 to "
                 "the largest value, shared by the before and after maps)");
  cmd.add_option("--scale", scale,
                 "drawn line length per mm of deviation (default: a round factor that draws the "
                 "largest deviation about 1/12 of the workspace)")
      ->check(positive_number());
}

FigureStyle StyleOptions::style() const {
  FigureStyle s;
  const auto x = size.find('x');
  try {
    if (x == std::string::npos) throw std::invalid_argument("no x");
    std::size_t used = 0;
    s.width_in = std::stod(size.substr(0, x), &used);
    s.height_in = std::stod(size.substr(x + 1));
  } catch (const std::exception&) {
    throw InputError("--size '" + size + "': expected WxH in inches, e.g. 8x6");
  }
  if (!(s.width_in >= 2 && s.height_in >= 2 && s.width_in * dpi <= 20000 &&
        s.height_in * dpi <= 20000))
    throw InputError("--size '" + size + "': at least 2x2 inches and at most 20000 pixels a side");
  s.dpi = dpi;
  s.colormap = parse_colormap(colormap);
  return s;
}

std::optional<std::pair<double, double>> StyleOptions::colour_range() const {
  if (range.empty()) return std::nullopt;
  const auto c = range.find(':');
  try {
    if (c == std::string::npos) throw std::invalid_argument("no colon");
    const double lo = std::stod(range.substr(0, c)), hi = std::stod(range.substr(c + 1));
    if (!(hi > lo)) throw std::invalid_argument("empty");
    return std::make_pair(lo, hi);
  } catch (const std::exception&) {
    throw InputError("--range '" + range + "': expected LO:HI in mm with LO < HI, e.g. 0:8");
  }
}

std::vector<MapFile> draw_maps(const PointResults& r, const std::string& views,
                               const std::string& components, const StyleOptions& st,
                               const std::string& dir, bool draw) {
  std::vector<MapView> vs;
  std::vector<Component> cs;
  for (const auto& v : split_list(views == "all" ? "xy,xz,yz,3d" : views))
    vs.push_back(parse_view(v));
  for (const auto& c : split_list(components == "all" ? "x,y,z,eps" : components))
    cs.push_back(parse_component(c));
  const bool pick = views != "all" && components != "all";
  if (pick)  // every pair named must be drawable before the first file is written
    for (Component c : cs)
      for (MapView v : vs)
        if (!visible_in(c, v))
          throw InputError("--view " + view_name(v) + " --component " + components + ": the " +
                           component_name(c) + " lines are perpendicular to that view");
  const FigureStyle style = st.style();
  std::vector<MapFile> out;
  for (Component c : cs)
    for (MapView v : vs) {
      if (!visible_in(c, v)) {
        if (pick)
          throw InputError("--view " + view_name(v) + " --component " + components + ": the " +
                           component_name(c) + " lines are perpendicular to that view");
        continue;
      }
      MapSettings ms;
      ms.view = v;
      ms.component = c;
      ms.range = st.colour_range();
      if (!ms.range) {
        double hi = map_values(r.e, c).maxCoeff();
        if (r.has_after) hi = std::max(hi, map_values(r.e_after, c).maxCoeff());
        ms.range = std::make_pair(0.0, hi);
      }
      // One line scale for before and after, from the larger deviations.
      ms.scale = st.scale > 0 ? st.scale : auto_map_scale(r.p, r.e, c, v);
      for (int after = 0; after < (r.has_after ? 2 : 1); ++after) {
        MapFile f;
        f.file = "map_" + component_name(c) + "_" + view_name(v) + (after ? "_after" : "_before") +
                 ".png";
        ms.after = after != 0;
        std::string name = component_name(c);
        if (after) name.insert(c == Component::Eps ? name.size() : 1, "'");
        ms.title = name + (after ? " after compensation" : " before compensation");
        f.title = ms.title;
        if (draw)
          f.layout = render_map(r.p, after ? r.e_after : r.e, ms, style,
                                (std::filesystem::path(dir) / f.file).string());
        out.push_back(f);
      }
    }
  return out;
}

}  // namespace coreg::cli
