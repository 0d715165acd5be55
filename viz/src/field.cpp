// Heat maps of the accuracy field over a grid's layers (render_field_map, z_layers).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <functional>
#include <iomanip>
#include <map>
#include <numeric>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <sstream>
#include <unordered_map>
#include <utility>

#include "canvas.hpp"
#include "coreg/core/error.hpp"
#include "coreg/viz/figures.hpp"
#include "plot.hpp"

namespace coreg {
namespace {

using namespace viz;

const Rgb kContour{35, 35, 35};
constexpr double kContourPt = 0.7, kRingPt = 2.2;

struct Triangle {
  Eigen::Index a, b, c;
};

// A float's bits (-0 as +0), two to a key: points at one x, y share a key.
std::uint64_t xy_key(float x, float y) {
  std::uint32_t a, b;
  x += 0.0f, y += 0.0f;
  std::memcpy(&a, &x, 4);
  std::memcpy(&b, &y, 4);
  return std::uint64_t{a} << 32 | b;
}

// The points in the order of a Morton curve over their x, y box (ties in input order):
// Subdiv2D looks for each new point's triangle from the last one it made, so that points
// given near each other take a few steps each, where input order (a million points in random
// order) makes every search cross the mesh.
std::vector<Eigen::Index> insertion_order(const Eigen::Matrix3Xd& p, const Eigen::Vector3d& lo,
                                          const Eigen::Vector3d& hi) {
  const auto spread = [](std::uint64_t v) {  // bit k to bit 2k, 16 bits
    v &= 0xffff;
    v = (v | v << 8) & 0x00ff00ffULL;
    v = (v | v << 4) & 0x0f0f0f0fULL;
    v = (v | v << 2) & 0x33333333ULL;
    return (v | v << 1) & 0x55555555ULL;
  };
  const auto cell = [&](double v, int d) {
    const double span = hi[d] - lo[d];
    return static_cast<std::uint64_t>(span > 0 ? std::clamp((v - lo[d]) / span, 0.0, 1.0) * 65535
                                               : 0);
  };
  std::vector<std::pair<std::uint64_t, Eigen::Index>> keyed(static_cast<std::size_t>(p.cols()));
  for (Eigen::Index i = 0; i < p.cols(); ++i)
    keyed[static_cast<std::size_t>(i)] = {spread(cell(p(0, i), 0)) | spread(cell(p(1, i), 1)) << 1,
                                          i};
  std::sort(keyed.begin(), keyed.end());
  std::vector<Eigen::Index> order(keyed.size());
  for (std::size_t k = 0; k < keyed.size(); ++k) order[k] = keyed[k].second;
  return order;
}

// The Delaunay triangles of the points' x, y (indices into the points), from OpenCV's
// Subdiv2D, without those on the three far vertices it starts from: they cover the points'
// convex hull and nothing else. Points at one x, y count once (the first of them).
std::vector<Triangle> delaunay(const Eigen::Matrix3Xd& p) {
  const Eigen::Vector3d lo = p.rowwise().minCoeff(), hi = p.rowwise().maxCoeff();
  const cv::Rect rect(static_cast<int>(std::floor(lo.x())) - 1,
                      static_cast<int>(std::floor(lo.y())) - 1,
                      static_cast<int>(std::ceil(hi.x() - lo.x())) + 3,
                      static_cast<int>(std::ceil(hi.y() - lo.y())) + 3);
  cv::Subdiv2D subdiv(rect);
  std::unordered_map<std::uint64_t, Eigen::Index> index_at;
  index_at.reserve(static_cast<std::size_t>(p.cols()));
  for (const Eigen::Index i : insertion_order(p, lo, hi)) {
    const cv::Point2f q(static_cast<float>(p(0, i)), static_cast<float>(p(1, i)));
    if (index_at.emplace(xy_key(q.x, q.y), i).second) subdiv.insert(q);
  }
  std::vector<cv::Vec6f> list;
  subdiv.getTriangleList(list);
  std::vector<Triangle> out;
  for (const cv::Vec6f& t : list) {
    Eigen::Index v[3];
    bool ours = true;
    for (int k = 0; k < 3 && ours; ++k) {
      const auto it = index_at.find(xy_key(t[2 * k], t[2 * k + 1]));
      ours = it != index_at.end();
      if (ours) v[k] = it->second;
    }
    if (ours) out.push_back({v[0], v[1], v[2]});
  }
  return out;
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

// The field of one layer where `to_px` puts it: the triangles filled, the contours (labelled or
// not), a ring at each point; the levels go to the layout. Returns the number of triangles.
std::size_t draw_field(Canvas& c, const std::function<cv::Point2d(const Eigen::Vector3d&)>& to_px,
                       const Eigen::Matrix3Xd& points, const Eigen::VectorXd& values, double lo,
                       double hi, ColorMapKind cm, bool labels) {
  std::vector<cv::Point2d> px(static_cast<std::size_t>(points.cols()));
  for (Eigen::Index i = 0; i < points.cols(); ++i)
    px[static_cast<std::size_t>(i)] = to_px(points.col(i));
  const std::vector<Triangle> tris = delaunay(points);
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
                " interpolated linearly between the measured points (rings), contours at the "
                "colour bar's ticks; " +
                colormap_name(style.colormap));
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
