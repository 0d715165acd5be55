// Heat maps of the accuracy field over a grid's layers (render_field_map, z_layers).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <iomanip>
#include <limits>
#include <list>
#include <map>
#include <mutex>
#include <numeric>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <sstream>
#include <utility>

#include "canvas.hpp"
#include "coreg/core/error.hpp"
#include "coreg/core/morton.hpp"
#include "coreg/viz/figures.hpp"
#include "plot.hpp"

namespace coreg {
namespace {

using namespace viz;

const Rgb kContour{35, 35, 35};
constexpr double kContourPt = 0.7, kRingPt = 2.2;

constexpr std::uint32_t kNoPoint = 0xffffffffu;

struct Triangle {
  std::uint32_t a, b, c;  // indices into the layer's points
};

// The points in the order of a Morton curve over their x, y (ties in input order): Subdiv2D
// looks for each new point's triangle from the last one it made, so that points given near
// each other take a few steps each, where input order (a million points in random order) makes
// every search cross the mesh.
std::vector<std::uint32_t> insertion_order(const std::vector<cv::Point2f>& xy) {
  std::vector<float> xyz(3 * xy.size(), 0.0f);  // z flat: the order of x, y alone
  for (std::size_t i = 0; i < xy.size(); ++i) {
    xyz[3 * i] = xy[i].x;
    xyz[3 * i + 1] = xy[i].y;
  }
  return morton_order(xyz);
}

// OpenCV's Delaunay subdivision, its triangles read by vertex (getTriangleList gives only
// coordinates, which a lookup would have to map back to the points).
class Subdivision : public cv::Subdiv2D {
 public:
  // Room for n points (about 3 n edges) at once: growing by doubling held up to three times
  // the edges' memory while it copied.
  Subdivision(const cv::Rect& rect, std::size_t n) : cv::Subdiv2D(rect) {
    vtx.reserve(n + 4);
    qedges.reserve(3 * n + 8);
  }
  // Each triangle once, as vertex ids, except those on the three far vertices (ids 1 to 3)
  // the subdivision starts from; OpenCV's getTriangleList walks the edges the same way.
  template <typename F>
  void triangles(const F& each) const {
    const int total = static_cast<int>(qedges.size() * 4);
    std::vector<bool> seen(static_cast<std::size_t>(total), false);
    for (int e = 4; e < total; e += 2) {
      if (seen[static_cast<std::size_t>(e)]) continue;
      const int e2 = getEdge(e, NEXT_AROUND_LEFT), e3 = getEdge(e2, NEXT_AROUND_LEFT);
      const int v[3] = {edgeOrg(e), edgeOrg(e2), edgeOrg(e3)};
      if (std::min({v[0], v[1], v[2]}) < 4) continue;
      seen[static_cast<std::size_t>(e)] = seen[static_cast<std::size_t>(e2)] =
          seen[static_cast<std::size_t>(e3)] = true;
      each(v);
    }
  }
};

// The Delaunay triangles of the points' x, y (indices into the points), from OpenCV's
// Subdiv2D, without those on the three far vertices it starts from: they cover the points'
// convex hull and nothing else. Points at one x, y count once (the first of them).
std::vector<Triangle> triangulate(const std::vector<cv::Point2f>& xy) {
  cv::Point2f lo(std::numeric_limits<float>::max(), std::numeric_limits<float>::max());
  cv::Point2f hi(std::numeric_limits<float>::lowest(), std::numeric_limits<float>::lowest());
  for (const cv::Point2f& q : xy) {
    lo = {std::min(lo.x, q.x), std::min(lo.y, q.y)};
    hi = {std::max(hi.x, q.x), std::max(hi.y, q.y)};
  }
  const cv::Rect rect(
      static_cast<int>(std::floor(lo.x)) - 1, static_cast<int>(std::floor(lo.y)) - 1,
      static_cast<int>(std::ceil(hi.x - lo.x)) + 3, static_cast<int>(std::ceil(hi.y - lo.y)) + 3);
  Subdivision subdiv(rect, xy.size());
  std::vector<std::uint32_t> point_of;  // vertex id -> point (the first at its place)
  for (const std::uint32_t i : insertion_order(xy)) {
    const auto id = static_cast<std::size_t>(subdiv.insert(xy[i]));
    if (id >= point_of.size()) point_of.resize(id + 1, kNoPoint), point_of[id] = i;
  }
  std::vector<Triangle> out;
  subdiv.triangles([&](const int(&v)[3]) {
    const Triangle t{point_of.at(static_cast<std::size_t>(v[0])),
                     point_of.at(static_cast<std::size_t>(v[1])),
                     point_of.at(static_cast<std::size_t>(v[2]))};
    if (std::max({t.a, t.b, t.c}) != kNoPoint) out.push_back(t);
  });
  return out;
}

// The triangles of the layers drawn last (a report draws each layer's field about twenty
// times: every component, before and after, alone and on the overview), up to kCachedPoints
// points' worth, found by their x, y.
std::vector<Triangle> delaunay(std::vector<cv::Point2f> xy) {
  struct Entry {
    std::vector<cv::Point2f> xy;
    std::vector<Triangle> triangles;
  };
  static std::mutex mutex;
  static std::list<Entry> cache;  // the latest first
  // 2^18 points (about 8 MB, held while the process lives): more than a drawn layer keeps
  // (one point a 2 x 2 pixel square) at the default size.
  constexpr std::size_t kCachedPoints = std::size_t{1} << 18;
  const auto same = [&](const Entry& e) {
    return e.xy.size() == xy.size() &&
           std::equal(xy.begin(), xy.end(), e.xy.begin(),
                      [](const auto& a, const auto& b) { return a.x == b.x && a.y == b.y; });
  };
  {
    const std::lock_guard<std::mutex> lock(mutex);
    for (auto it = cache.begin(); it != cache.end(); ++it)
      if (same(*it)) {
        cache.splice(cache.begin(), cache, it);
        return cache.front().triangles;
      }
  }
  std::vector<Triangle> triangles = triangulate(xy);
  if (xy.size() > kCachedPoints) return triangles;
  const std::lock_guard<std::mutex> lock(mutex);
  cache.push_front({std::move(xy), triangles});
  std::size_t held = 0;
  for (auto it = cache.begin(); it != cache.end(); ++it)
    if ((held += it->xy.size()) > kCachedPoints) {
      cache.erase(it, cache.end());
      break;
    }
  return triangles;
}

// One triangle of the field: every pixel whose centre lies in it, or within half a pixel of
// it (so that the hull's edges and the measured points on them are drawn), takes the linear
// interpolation of the corners' values, in the colour map's colour.
void fill_triangle(Canvas& c, const cv::Point2d q[3], const double v[3], double lo, double hi,
                   ColorMapKind cm) {
  const double area = (q[1].x - q[0].x) * (q[2].y - q[0].y) - (q[2].x - q[0].x) * (q[1].y - q[0].y);
  if (area == 0) return;
  double reach[3];  // half a pixel from the edge opposite corner k, in barycentric units
  for (int k = 0; k < 3; ++k)
    reach[k] = -0.5 * cv::norm(q[(k + 2) % 3] - q[(k + 1) % 3]) / std::abs(area);
  const int x0 = static_cast<int>(std::floor(std::min({q[0].x, q[1].x, q[2].x}))) - 1;
  const int x1 = static_cast<int>(std::ceil(std::max({q[0].x, q[1].x, q[2].x}))) + 1;
  const int y0 = static_cast<int>(std::floor(std::min({q[0].y, q[1].y, q[2].y}))) - 1;
  const int y1 = static_cast<int>(std::ceil(std::max({q[0].y, q[1].y, q[2].y}))) + 1;
  for (int y = std::max(0, y0); y <= std::min(c.height() - 1, y1); ++y)
    for (int x = std::max(0, x0); x <= std::min(c.width() - 1, x1); ++x) {
      double l[3];
      for (int k = 0; k < 3; ++k) {
        const cv::Point2d& a = q[(k + 1) % 3];
        const cv::Point2d& b = q[(k + 2) % 3];
        l[k] = ((b.x - a.x) * (y - a.y) - (x - a.x) * (b.y - a.y)) / area;
      }
      if (l[0] < reach[0] || l[1] < reach[1] || l[2] < reach[2]) continue;
      const double value = l[0] * v[0] + l[1] * v[1] + l[2] * v[2];
      c.set(x, y, colormap(cm, (value - lo) / (hi - lo)));
    }
}

// The segment where a triangle's linear field equals `level`: a corner counts as below or not,
// so a triangle is crossed on two edges or none.
std::optional<std::pair<cv::Point2d, cv::Point2d>> crossing(const cv::Point2d q[3],
                                                            const double v[3], double level) {
  cv::Point2d at[2];
  int n = 0;
  for (int k = 0; k < 3; ++k) {
    const int j = (k + 1) % 3;
    if ((v[k] < level) == (v[j] < level)) continue;
    const double t = (level - v[k]) / (v[j] - v[k]);
    at[n++] = q[k] + t * (q[j] - q[k]);
  }
  if (n != 2) return std::nullopt;
  return std::make_pair(at[0], at[1]);
}

// One level's contour line over the triangles; its longest segment, if it has one.
std::optional<std::pair<cv::Point2d, cv::Point2d>> draw_contour_lines(
    Canvas& c, const std::vector<Triangle>& tris, const std::vector<cv::Point2d>& px,
    const Eigen::VectorXd& values, double level) {
  std::optional<std::pair<cv::Point2d, cv::Point2d>> longest;
  double length = 0;
  for (const Triangle& t : tris) {
    const cv::Point2d q[3] = {px[t.a], px[t.b], px[t.c]};
    const double v[3] = {values[t.a], values[t.b], values[t.c]};
    const auto seg = crossing(q, v, level);
    if (!seg) continue;
    c.line(seg->first, seg->second, kContour, kContourPt);
    const double l = cv::norm(seg->second - seg->first);
    if (l > length) length = l, longest = seg;
  }
  return longest;
}

// Each level's contour line over the triangles, its value written on a white box at the middle
// of its longest segment.
void draw_contours(Canvas& c, const std::vector<Triangle>& tris, const std::vector<cv::Point2d>& px,
                   const Eigen::VectorXd& values, const std::vector<double>& levels, double step) {
  for (const double level : levels) {
    const auto longest = draw_contour_lines(c, tris, px, values, level);
    if (!longest) continue;
    const std::string label = tick_label(level, step);
    const cv::Point2d mid = 0.5 * (longest->first + longest->second);
    const cv::Size size = c.text_size(label, kNotePt);
    const int pad = static_cast<int>(std::lround(c.pt()));
    c.fill({static_cast<int>(mid.x - size.width / 2.0) - pad,
            static_cast<int>(mid.y - size.height / 2.0) - pad,
            static_cast<int>(mid.x + size.width / 2.0) + pad + 1,
            static_cast<int>(mid.y + size.height / 2.0) + pad + 1},
           kWhite);
    c.text(label, mid.x, mid.y, kNotePt, Anchor::Middle, Anchor::Middle, kContour);
  }
}

// The contour levels: the colour bar's ticks strictly inside the range.
std::vector<double> contour_levels(double lo, double hi, double& step) {
  const std::vector<double> ticks = nice_ticks(lo, hi, 6);
  step = ticks.size() > 1 ? ticks[1] - ticks[0] : 1;
  std::vector<double> levels;
  for (const double t : ticks)
    if (t > lo + 1e-9 * step && t < hi - 1e-9 * step) levels.push_back(t);
  return levels;
}

// Whether n points are marked by rings: while they stand apart (a grid's points, at most one a
// 400 px² of the canvas); past that they would hide the field.
bool rings_drawn(const Canvas& c, std::size_t n) {
  return static_cast<double>(n) <= static_cast<double>(c.width()) * c.height() / 400;
}

// The points drawn: one a square of kCellPx pixels, the first given (finer than that the picture
// cannot show it, and a million points would cost the triangulation many times what the
// pixels do); every point of a grid's layer.
constexpr int kCellPx = 2;
std::vector<std::size_t> drawn_points(const std::vector<cv::Point2d>& px, int w, int h) {
  const int cw = w / kCellPx + 1, ch = h / kCellPx + 1;
  std::vector<bool> taken(static_cast<std::size_t>(cw) * static_cast<std::size_t>(ch), false);
  std::vector<std::size_t> kept;
  for (std::size_t i = 0; i < px.size(); ++i) {
    const int x = std::clamp(static_cast<int>(std::floor(px[i].x / kCellPx)), 0, cw - 1);
    const int y = std::clamp(static_cast<int>(std::floor(px[i].y / kCellPx)), 0, ch - 1);
    const std::size_t cell =
        static_cast<std::size_t>(y) * static_cast<std::size_t>(cw) + static_cast<std::size_t>(x);
    if (!taken[cell]) taken[cell] = true, kept.push_back(i);
  }
  return kept;
}

// The field of one layer where `to_px` puts it: the triangles filled, the contours (labelled or
// not), a ring at each point while they stand apart; the levels go to the layout. Returns the
// number of triangles.
std::size_t draw_field(Canvas& c, const std::function<cv::Point2d(const Eigen::Vector3d&)>& to_px,
                       const Eigen::Matrix3Xd& points, const Eigen::VectorXd& all_values, double lo,
                       double hi, ColorMapKind cm, bool labels) {
  std::vector<cv::Point2d> all_px(static_cast<std::size_t>(points.cols()));
  for (Eigen::Index i = 0; i < points.cols(); ++i)
    all_px[static_cast<std::size_t>(i)] = to_px(points.col(i));
  const std::vector<std::size_t> kept = drawn_points(all_px, c.width(), c.height());
  std::vector<cv::Point2d> px(kept.size());
  std::vector<cv::Point2f> xy(kept.size());
  Eigen::VectorXd values(static_cast<Eigen::Index>(kept.size()));
  for (std::size_t k = 0; k < kept.size(); ++k) {
    const auto i = static_cast<Eigen::Index>(kept[k]);
    px[k] = all_px[kept[k]];
    xy[k] = {static_cast<float>(points(0, i)), static_cast<float>(points(1, i))};
    values[static_cast<Eigen::Index>(k)] = all_values[i];
  }
  std::vector<cv::Point2d>().swap(all_px);
  const std::vector<Triangle> tris = delaunay(std::move(xy));
  for (const Triangle& t : tris) {
    const cv::Point2d q[3] = {px[t.a], px[t.b], px[t.c]};
    const double v[3] = {values[t.a], values[t.b], values[t.c]};
    fill_triangle(c, q, v, lo, hi, cm);
  }
  double step = 1;
  c.layout.levels = contour_levels(lo, hi, step);
  draw_contours(c, tris, px, values, labels ? c.layout.levels : std::vector<double>{}, step);
  if (!labels)  // lines only
    for (const double level : c.layout.levels) draw_contour_lines(c, tris, px, values, level);
  if (rings_drawn(c, static_cast<std::size_t>(points.cols())))
    for (const cv::Point2d& q : px) c.ring(q, labels ? kRingPt : kRingPt / 2, kContour);
  return tris.size();
}

// A field figure's colour range (default 0 .. the largest value) and the component's names:
// as labelled (x'_e after compensation) and as the colour shows it (|x_e|, or eps).
struct FieldScale {
  double lo = 0, hi = 1;
  std::string comp, coloured;
};

FieldScale field_scale(const Eigen::VectorXd& values, const FieldMapSettings& s) {
  FieldScale f;
  f.hi = values.size() ? values.maxCoeff() : 1.0;
  if (s.range) std::tie(f.lo, f.hi) = *s.range;
  if (!(f.hi > f.lo)) f.hi = f.lo + 1e-3;
  f.comp = component_name(s.component);
  if (s.after) f.comp.insert(s.component == Component::Eps ? f.comp.size() : 1, "'");
  f.coloured = s.component == Component::Eps ? f.comp : "|" + f.comp + "|";
  return f;
}

}  // namespace

std::vector<ZLayer> z_layers(const Eigen::Matrix3Xd& points, double tolerance_mm, double slice_mm) {
  std::vector<Eigen::Index> order(static_cast<std::size_t>(points.cols()));
  std::iota(order.begin(), order.end(), Eigen::Index{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](Eigen::Index a, Eigen::Index b) { return points(2, a) < points(2, b); });
  std::vector<ZLayer> layers;
  const double z_min = order.empty() ? 0 : points(2, order.front());
  double slice_of_last = -1;
  for (const Eigen::Index i : order) {
    const double z = points(2, i);
    const double slice = slice_mm > 0 ? std::floor((z - z_min) / slice_mm) : 0;
    const bool next = layers.empty() || (slice_mm > 0 ? slice != slice_of_last
                                                      : z - layers.back().z_hi > tolerance_mm);
    if (next) {
      layers.emplace_back();
      layers.back().z_lo = slice_mm > 0 ? z_min + slice * slice_mm : z;
      slice_of_last = slice;
    }
    ZLayer& l = layers.back();
    l.points.push_back(i);
    l.z_hi = slice_mm > 0 ? l.z_lo + slice_mm : z;
  }
  for (ZLayer& l : layers) {
    std::sort(l.points.begin(), l.points.end());
    double sum = 0;
    for (const Eigen::Index i : l.points) sum += points(2, i);
    l.z_mm = sum / static_cast<double>(l.points.size());
  }
  return layers;
}

FigureLayout render_field_map(const Eigen::Matrix3Xd& points, const Eigen::VectorXd& values,
                              const FieldMapSettings& s, const FigureStyle& style,
                              const std::string& png) {
  if (points.cols() < 3 || points.cols() != values.size())
    throw InputError("a field map needs at least 3 points and one value per point");
  Canvas c(style);
  const FieldScale f = field_scale(values, s);
  const double lo = f.lo, hi = f.hi;
  const std::string &comp = f.comp, &coloured = f.coloured;
  const double title_bottom =
      title(c, (s.title.empty() ? comp : s.title) + ", frame B_T, seen along z",
            s.layer + (s.layer.empty() ? "" : "; ") + "colour = " + coloured +
                " interpolated linearly between the measured points" +
                (rings_drawn(c, static_cast<std::size_t>(points.cols()))
                     ? " (rings)"
                     : " (too dense for rings; one a 2 x 2 pixel cell drawn)") +
                ", contours at the colour bar's ticks; " + colormap_name(style.colormap));
  const Eigen::Vector3d u(1, 0, 0), w(0, 1, 0);
  double u0 = points.row(0).minCoeff(), u1 = points.row(0).maxCoeff();
  double v0 = points.row(1).minCoeff(), v1 = points.row(1).maxCoeff();
  const double pad = 0.05 * std::max({u1 - u0, v1 - v0, 1.0});
  u0 -= pad, u1 += pad, v0 -= pad, v1 += pad;
  const MapArea area = map_area(c, points, u, w, u0, u1, v0, v1, title_bottom, false, "mm, B_T");
  c.layout.triangles = draw_field(
      c, [&](const Eigen::Vector3d& q) { return area.px(q); }, points, values, lo, hi,
      style.colormap, true);
  area.colorbar(c, style.colormap, lo, hi, coloured + " (mm)");
  c.save(png);
  return c.layout;
}

namespace {

// The panels' grid below the title and left of the colour bar: `n` cells, as square as it goes.
struct PanelGrid {
  int cols = 1, rows = 1;
  double left = 0, top = 0, w = 0, h = 0, label_h = 0;
  PixelBox plot(int k) const {  // a panel's plot area, below its label
    const double x = left + (k % cols) * w, y = top + (k / cols) * h + label_h;
    return {static_cast<int>(x + 4), static_cast<int>(y), static_cast<int>(x + w - 4),
            static_cast<int>(y + h - label_h - 6)};
  }
};

PanelGrid panel_grid(const Canvas& c, std::size_t n, double top, double right) {
  PanelGrid g;
  g.cols = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(n))));
  g.rows = static_cast<int>((n + static_cast<std::size_t>(g.cols) - 1) /
                            static_cast<std::size_t>(g.cols));
  g.left = 8 * c.pt(), g.top = top;
  g.w = (right - g.left) / g.cols, g.h = (c.height() - 8 * c.pt() - top) / g.rows;
  g.label_h = c.text_size("z = 0 mm", kNotePt).height + 3 * c.pt();
  return g;
}

}  // namespace

FigureLayout render_field_overview(const Eigen::Matrix3Xd& points, const Eigen::VectorXd& values,
                                   const std::vector<ZLayer>& layers, const FieldMapSettings& s,
                                   const FigureStyle& style, const std::string& png) {
  if (points.cols() != values.size() || layers.empty())
    throw InputError("a field overview needs layers and one value per point");
  Canvas c(style);
  const FieldScale f = field_scale(values, s);
  const double lo = f.lo, hi = f.hi;
  const std::string &comp = f.comp, &coloured = f.coloured;
  const double title_bottom =
      title(c, (s.title.empty() ? comp : s.title) + ", frame B_T, every layer seen along z",
            "one colour range for every layer; colour = " + coloured +
                " interpolated linearly between the measured points, contours at the colour bar's "
                "ticks; x to the right, y up; " +
                colormap_name(style.colormap));
  const double bar_w = 10 * c.pt();
  const double bar_x0 = c.width() - bar_w - 16 * c.pt() - c.text_size("00.00", kTickPt).width -
                        c.text_size("x (mm)", kLabelPt).height;
  const PanelGrid g = panel_grid(c, layers.size(), title_bottom + 8 * c.pt(), bar_x0 - 10 * c.pt());
  // One scale and extent for every panel, so that a place is at the same spot in each.
  double u0 = points.row(0).minCoeff(), u1 = points.row(0).maxCoeff();
  double v0 = points.row(1).minCoeff(), v1 = points.row(1).maxCoeff();
  const double pad = 0.04 * std::max({u1 - u0, v1 - v0, 1.0});
  u0 -= pad, u1 += pad, v0 -= pad, v1 += pad;
  const PixelBox first = g.plot(0);
  const double k = std::min((first.x1 - first.x0) / (u1 - u0), (first.y1 - first.y0) / (v1 - v0));
  for (std::size_t n = 0; n < layers.size(); ++n) {
    const PixelBox b = g.plot(static_cast<int>(n));
    const double cx = (b.x0 + b.x1) / 2.0, cy = (b.y0 + b.y1) / 2.0;
    const auto px = [&](const Eigen::Vector3d& q) {
      return cv::Point2d(cx + k * (q.x() - (u0 + u1) / 2), cy - k * (q.y() - (v0 + v1) / 2));
    };
    const cv::Point2d a = px({u0, v1, 0}), z = px({u1, v0, 0});
    const PixelBox frame{static_cast<int>(a.x), static_cast<int>(a.y), static_cast<int>(z.x) + 1,
                         static_cast<int>(z.y) + 1};
    if (n == 0) c.layout.plot = frame;
    c.rect(frame, kLight, 0.6);
    std::ostringstream label;
    label << "z = " << std::fixed << std::setprecision(0) << layers[n].z_mm << " mm ("
          << layers[n].points.size() << ")";
    c.text(label.str(), (frame.x0 + frame.x1) / 2.0, frame.y0 - 2 * c.pt(), kNotePt, Anchor::Middle,
           Anchor::End);
    if (layers[n].points.size() < 3) continue;
    c.layout.triangles += draw_field(c, px, points(Eigen::all, layers[n].points),
                                     values(layers[n].points), lo, hi, style.colormap, false);
  }
  draw_colorbar(c,
                {static_cast<int>(bar_x0), static_cast<int>(g.top),
                 static_cast<int>(bar_x0 + bar_w), static_cast<int>(c.height() - 10 * c.pt())},
                style.colormap, lo, hi, coloured + " (mm)");
  c.save(png);
  return c.layout;
}

}  // namespace coreg
