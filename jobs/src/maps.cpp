#include "coreg/jobs/maps.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <sstream>

#include "coreg/core/error.hpp"
#include "coreg/io/bounds.hpp"
#include "coreg/io/json_fields.hpp"
#include "coreg/io/output_file.hpp"
#include "coreg/io/transform_file.hpp"

namespace coreg {
namespace {

std::vector<std::string> split_list(const std::string& s) {
  std::vector<std::string> out(1);
  for (const char c : s) {
    if (c == ',')
      out.emplace_back();
    else
      out.back() += c;
  }
  return out;
}

}  // namespace

namespace {

constexpr const char* kNoPoints =
    "missing: expected the JSON of coreg analyze --json (two robots) or coreg compensate --json "
    "(without --no-json-points), version 0.1.0 or later";

// The elements of "points" checked and gathered one at a time (the file's are read as they are
// parsed), then moved into the result's matrices.
class PointCollector {
 public:
  explicit PointCollector(PointResults& r) : r_(r) {}

  void add(std::size_t i, const nlohmann::json& q) {
    const std::string where = r_.source + ": points[" + std::to_string(i) + "]";
    if (!q.is_object() || !q.contains("id") || !q.contains("p_T_mm") || !q.contains("e_mm"))
      throw InputError(where + ": expected id, p_T_mm and e_mm");
    if (i == 0) r_.has_after = q.contains("e_after_mm");
    r_.ids.push_back(q["id"].is_string() ? q["id"].get<std::string>() : q["id"].dump());
    const Eigen::Vector3d p = json_vec3(q["p_T_mm"], where + ".p_T_mm");
    const Eigen::Vector3d e = json_vec3(q["e_mm"], where + ".e_mm");
    const Eigen::Vector3d a =
        r_.has_after ? json_vec3(q.value("e_after_mm", nlohmann::json()), where + ".e_after_mm")
                     : Eigen::Vector3d::Zero();
    const double largest =
        std::max({p.cwiseAbs().maxCoeff(), e.cwiseAbs().maxCoeff(), a.cwiseAbs().maxCoeff()});
    if (!(largest <= kMaxCoordinateMm))
      throw InputError(where + ": a position or deviation beyond 1e10 mm: not a measurement");
    if (q.contains("inlier") && !q["inlier"].is_boolean())
      throw InputError(where + ".inlier: expected true or false");
    r_.inlier.push_back(q.value("inlier", true));
    p_.insert(p_.end(), p.data(), p.data() + 3);
    e_.insert(e_.end(), e.data(), e.data() + 3);
    if (r_.has_after) a_.insert(a_.end(), a.data(), a.data() + 3);
  }

  // One matrix at a time, each buffer freed as it is copied.
  void finish() {
    if (r_.ids.empty()) throw InputError(r_.source, 0, "points", "empty");
    move_into(p_, r_.p);
    move_into(e_, r_.e);
    if (r_.has_after) move_into(a_, r_.e_after);
  }

 private:
  static void move_into(std::vector<double>& v, Eigen::Matrix3Xd& m) {
    m = Eigen::Map<const Eigen::Matrix3Xd>(v.data(), 3, static_cast<Eigen::Index>(v.size() / 3));
    std::vector<double>().swap(v);
  }
  PointResults& r_;
  std::vector<double> p_, e_, a_;
};

}  // namespace

PointResults point_results(nlohmann::json json, const std::string& path) {
  PointResults r;
  r.source = path;
  r.json = std::move(json);
  if (!r.json.is_object() || !r.json.contains("points") || !r.json["points"].is_array())
    throw InputError(path, 0, "points", kNoPoints);
  PointCollector collect(r);
  const auto& points = r.json["points"];
  for (std::size_t i = 0; i < points.size(); ++i) collect.add(i, points[i]);
  collect.finish();
  return r;
}

PointResults read_point_results(const std::string& path) {
  PointResults r;
  r.source = path;
  PointCollector collect(r);
  r.json = read_json_file(path, "points",
                          [&](std::size_t i, const nlohmann::json& q) { collect.add(i, q); });
  if (!r.json.is_object() || !r.json.contains("points") || !r.json["points"].is_array())
    throw InputError(path, 0, "points", kNoPoints);
  collect.finish();
  return r;
}

namespace {

std::vector<Component> components_of(const std::string& list) {
  std::vector<Component> cs;
  for (const auto& c : split_list(list == "all" ? "x,y,z,eps" : list))
    cs.push_back(parse_component(c));
  return cs;
}

// A layer's part of the points and of a component's values.
Eigen::Matrix3Xd layer_points(const Eigen::Matrix3Xd& p, const ZLayer& l) {
  return p(Eigen::all, l.points);
}
Eigen::VectorXd layer_values(const Eigen::VectorXd& v, const ZLayer& l) {
  return v(l.points);
}

std::string z_text(double z) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(z == std::round(z) ? 0 : 1) << z;
  return s.str();
}

// "y_e before compensation", "y'_e after compensation", "eps' after compensation".
std::string map_title(Component c, bool after) {
  std::string name = component_name(c);
  if (after) name.insert(c == Component::Eps ? name.size() : 1, "'");
  return name + (after ? " after compensation" : " before compensation");
}

// "layer3_z350": a layer's part of its maps' file names.
std::string layer_stem(std::size_t k, const std::vector<ZLayer>& layers) {
  return "layer" + std::to_string(k + 1) + "_z" + z_text(layers[k].z_mm);
}

// "layer 3 of 9, z = 350 mm (348.2 to 351.7), 57 points".
std::string layer_text(std::size_t k, const std::vector<ZLayer>& layers) {
  const ZLayer& l = layers[k];
  return "layer " + std::to_string(k + 1) + " of " + std::to_string(layers.size()) +
         ", z = " + z_text(l.z_mm) + " mm (" + z_text(l.z_lo) + " to " + z_text(l.z_hi) + "), " +
         std::to_string(l.points.size()) + " points";
}

// The z layers of the results' points (or slices of them), the settings checked.
std::vector<ZLayer> layers_of(const PointResults& r, const MapOptions& st) {
  if (!(st.layer_tolerance_mm > 0) || !(st.slice_mm >= 0))
    throw InputError("{layer_tolerance} must be > 0 mm and {slice} >= 0 mm");
  return z_layers(r.p, st.layer_tolerance_mm, st.slice_mm);
}

// One component's field maps of every layer: before and after on one range, after on its own.
void field_maps_of(const PointResults& r, const MapOptions& st, Component c,
                   const std::vector<ZLayer>& layers, const std::string& dir, bool draw,
                   std::vector<MapFile>& out) {
  const Eigen::VectorXd before = map_values(r.e, c);
  const Eigen::VectorXd after = r.has_after ? map_values(r.e_after, c) : Eigen::VectorXd();
  const double top = std::max(before.maxCoeff(), r.has_after ? after.maxCoeff() : 0.0);
  const std::pair<double, double> shared = st.range.value_or(std::make_pair(0.0, top));
  const std::pair<double, double> own(0.0, r.has_after ? after.maxCoeff() : 0.0);
  // Every layer on one page first, on the shared range.
  for (int a = 0; a < (r.has_after ? 2 : 1); ++a) {
    MapFile f;
    f.file = "field_" + component_name(c) + "_overview_" + (a ? "after" : "before") + ".png";
    FieldMapSettings fs;
    fs.component = c;
    fs.after = a != 0;
    fs.title = map_title(c, fs.after);
    f.title = fs.title + ", every layer";
    fs.range = shared;
    if (draw)
      f.layout = render_field_overview(r.p, a ? after : before, layers, fs, st.style,
                                       (std::filesystem::path(dir) / f.file).string());
    out.push_back(f);
  }
  for (std::size_t k = 0; st.field_layers && k < layers.size(); ++k) {
    const ZLayer& l = layers[k];
    if (l.points.size() < 3) continue;  // no field to interpolate
    const std::string stem = "field_" + component_name(c) + "_" + layer_stem(k, layers);
    struct Kind {
      const char* suffix;
      bool after;
      std::pair<double, double> range;
    };
    std::vector<Kind> kinds = {{"before", false, shared}};
    if (r.has_after) kinds.push_back({"after", true, shared});
    if (r.has_after) kinds.push_back({"after_own-range", true, own});
    for (const Kind& kind : kinds) {
      MapFile f;
      f.file = stem + "_" + kind.suffix + ".png";
      f.title = map_title(c, kind.after) + (kind.range == own && kind.after ? " (own range)" : "");
      FieldMapSettings fs;
      fs.component = c;
      fs.after = kind.after;
      fs.title = f.title;
      fs.range = kind.range;
      fs.layer = layer_text(k, layers);
      f.title += ", " + fs.layer;
      if (draw)
        f.layout =
            render_field_map(layer_points(r.p, l), layer_values(kind.after ? after : before, l), fs,
                             st.style, (std::filesystem::path(dir) / f.file).string());
      out.push_back(f);
    }
  }
}

std::vector<MapFile> draw_field_maps(const PointResults& r, const MapOptions& st,
                                     const std::string& dir, bool draw) {
  if (st.views != "all")
    throw InputError("{view}: field maps are seen along z, layer by layer; {view} is for lines");
  if (st.per_layer)
    throw InputError(
        "{per_layer}: field maps are drawn a layer at a time already; it is for lines");
  const std::vector<ZLayer> layers = layers_of(r, st);
  std::vector<MapFile> out;
  for (Component c : components_of(st.components)) field_maps_of(r, st, c, layers, dir, draw, out);
  if (out.empty())
    throw InputError("no z layer holds 3 points: nothing to interpolate (try {slice})");
  return out;
}

}  // namespace

namespace {

// The lines maps of one view and component, before and after: of every point, or with
// per_layer of each z layer on its own (the same colour range and line scale throughout).
void lines_maps_of(const PointResults& r, const MapOptions& st, Component c, MapView v,
                   const std::vector<ZLayer>& layers, const std::string& dir, bool draw,
                   std::vector<MapFile>& out) {
  MapSettings ms;
  ms.view = v;
  ms.component = c;
  ms.range = st.range;
  if (!ms.range) {
    double hi = map_values(r.e, c).maxCoeff();
    if (r.has_after) hi = std::max(hi, map_values(r.e_after, c).maxCoeff());
    ms.range = std::make_pair(0.0, hi);
  }
  // One line scale for before and after, from the larger deviations.
  ms.scale = st.scale > 0 ? st.scale : auto_map_scale(r.p, r.e, c, v);
  const std::string stem = "map_" + component_name(c) + "_" + view_name(v);
  for (std::size_t k = 0; k < (st.per_layer ? layers.size() : 1); ++k) {
    const ZLayer* l = st.per_layer ? &layers[k] : nullptr;
    ms.layer = l ? layer_text(k, layers) : "";
    for (int after = 0; after < (r.has_after ? 2 : 1); ++after) {
      MapFile f;
      f.file =
          stem + (l ? "_" + layer_stem(k, layers) : "") + (after ? "_after" : "_before") + ".png";
      ms.after = after != 0;
      ms.title = map_title(c, ms.after);
      f.title = ms.title + (l ? ", " + ms.layer : "");
      const Eigen::Matrix3Xd& e = after ? r.e_after : r.e;
      if (draw)
        f.layout =
            l ? render_map(layer_points(r.p, *l), layer_points(e, *l), ms, st.style,
                           (std::filesystem::path(dir) / f.file).string())
              : render_map(r.p, e, ms, st.style, (std::filesystem::path(dir) / f.file).string());
      out.push_back(f);
    }
  }
}

}  // namespace

std::vector<MapFile> draw_maps(const PointResults& r, const MapOptions& st, const std::string& dir,
                               bool draw) {
  if (st.kind == "field") return draw_field_maps(r, st, dir, draw);
  if (st.kind != "lines") throw InputError("{kind}: '" + st.kind + "' is not lines or field");
  const std::string& views = st.views;
  const std::string& components = st.components;
  std::vector<MapView> vs;
  for (const auto& v : split_list(views == "all" ? "xy,xz,yz,3d" : views))
    vs.push_back(parse_view(v));
  const std::vector<Component> cs = components_of(components);
  const bool pick = views != "all" && components != "all";
  if (pick)  // every pair named must be drawable before the first file is written
    for (Component c : cs)
      for (MapView v : vs)
        if (!visible_in(c, v))
          throw InputError("{view} " + view_name(v) + " {component} " + components + ": the " +
                           component_name(c) + " lines are perpendicular to that view");
  const std::vector<ZLayer> layers = st.per_layer ? layers_of(r, st) : std::vector<ZLayer>();
  std::vector<MapFile> out;
  for (Component c : cs)
    for (MapView v : vs)
      if (visible_in(c, v)) lines_maps_of(r, st, c, v, layers, dir, draw, out);
  return out;
}

std::vector<std::string> map_outputs() {
  return {"map_*.png", "field_*.png"};
}

std::vector<MapFile> write_maps(const PointResults& r, const MapOptions& options,
                                const std::string& dir, const std::string& flag) {
  OutputTransaction outputs;  // the caller's, or the maps' own
  std::vector<MapFile> maps = draw_maps(r, options, stage_folder(dir, map_outputs(), flag));
  outputs.commit();
  return maps;
}

}  // namespace coreg
