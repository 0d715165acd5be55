#include "coreg/viz/figures.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <functional>
#include <numeric>
#include <opencv2/imgproc.hpp>

#include "canvas.hpp"
#include "coreg/core/error.hpp"
#include "coreg/core/progress.hpp"
#include "plot.hpp"

namespace coreg {
namespace {

using namespace viz;

constexpr double kPi = 3.14159265358979323846;

// Oblique view: azimuth -60 deg from x toward y, elevation 25 deg.
const double kAz = -60 * kPi / 180, kEl = 25 * kPi / 180;

void view_basis(MapView v, Eigen::Vector3d& u, Eigen::Vector3d& w) {
  switch (v) {
    case MapView::XY:
      u = {1, 0, 0}, w = {0, 1, 0};
      return;
    case MapView::XZ:
      u = {1, 0, 0}, w = {0, 0, 1};
      return;
    case MapView::YZ:
      u = {0, 1, 0}, w = {0, 0, 1};
      return;
    case MapView::Oblique:
      u = {-std::sin(kAz), std::cos(kAz), 0};
      w = {-std::sin(kEl) * std::cos(kAz), -std::sin(kEl) * std::sin(kAz), std::cos(kEl)};
      return;
  }
}

const char* axis_name(const Eigen::Vector3d& a) {
  return a.x() == 1 ? "x" : a.y() == 1 ? "y" : "z";
}

Eigen::Matrix3Xd line_vectors(const Eigen::Matrix3Xd& e, Component c) {
  if (c == Component::Eps) return e;
  Eigen::Matrix3Xd l = Eigen::Matrix3Xd::Zero(3, e.cols());
  const int k = static_cast<int>(c);
  l.row(k) = e.row(k);
  return l;
}

// The bounding box of a(min) .. b(max) in an oblique view, with ticks in mm on three of its
// edges: the lowest x and y edges on screen and the leftmost z edge, labels outward.
void draw_box_axes(Canvas& c, const std::function<cv::Point2d(const Eigen::Vector3d&)>& px,
                   const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  auto corner = [&](int m) {
    return Eigen::Vector3d((m & 1) ? b.x() : a.x(), (m & 2) ? b.y() : a.y(),
                           (m & 4) ? b.z() : a.z());
  };
  cv::Point2d centre(0, 0);
  for (int m = 0; m < 8; ++m) centre += px(corner(m)) * 0.125;
  for (int d = 0; d < 3; ++d) {
    int best = -1;
    double best_key = -1e300;
    for (int m = 0; m < 8; ++m) {
      if (m & (1 << d)) continue;
      Eigen::Vector3d p = corner(m), q = p;
      q[d] = b[d];
      c.line(px(p), px(q), kLight, 0.6);
      const cv::Point2d mid = 0.5 * (px(p) + px(q));
      const double key = d == 2 ? -mid.x : mid.y;  // z: leftmost; x, y: lowest
      if (key > best_key) best_key = key, best = m;
    }
    if (!(b[d] > a[d])) continue;
    const Eigen::Vector3d p = corner(best);
    Eigen::Vector3d q = p;
    q[d] = b[d];
    const cv::Point2d mid = 0.5 * (px(p) + px(q));
    cv::Point2d out = mid - centre;
    const double len = std::hypot(out.x, out.y);
    out = len > 0 ? out * (1.0 / len) : cv::Point2d(0, 1);
    const Anchor ax = out.x > 0.3 ? Anchor::Start : out.x < -0.3 ? Anchor::End : Anchor::Middle;
    const Anchor ay = out.y > 0.3 ? Anchor::Start : out.y < -0.3 ? Anchor::End : Anchor::Middle;
    const auto ticks = viz::nice_ticks(a[d], b[d], 4);
    const double step = ticks.size() > 1 ? ticks[1] - ticks[0] : 1;
    double reach = 0;  // how far the tick labels stand out from the edge, along `out`
    for (double v : ticks) {
      Eigen::Vector3d t = p;
      t[d] = v;
      const cv::Point2d tp = px(t);
      c.line(tp, tp + out * (3 * c.pt()), kAxis, 0.8);
      const PixelBox tb = c.text(viz::tick_label(v, step), tp.x + out.x * 5 * c.pt(),
                                 tp.y + out.y * 5 * c.pt(), kTickPt, ax, ay);
      reach = std::max(reach, 5 * c.pt() + std::abs(out.x) * (tb.x1 - tb.x0) +
                                  std::abs(out.y) * (tb.y1 - tb.y0));
    }
    // The axis name beyond its tick labels, so that neither touches the other nor the edge.
    const char* names[3] = {"x (mm)", "y (mm)", "z (mm)"};
    const double at = reach + 6 * c.pt();
    c.text(names[d], mid.x + out.x * at, mid.y + out.y * at, kLabelPt, ax, ay);
  }
}

// The frame's axes as three short arrows from one corner of the plot area (x red, y green,
// z blue, as is usual), each the projection of its unit vector, with its name at the tip.
void draw_triad(Canvas& c, const std::function<cv::Point2d(const Eigen::Vector3d&)>& px,
                const PixelBox& plot, const Eigen::Vector3d& at) {
  const Rgb colour[3] = {{214, 39, 40}, {44, 160, 44}, {31, 119, 180}};
  const char* name[3] = {"x", "y", "z"};
  const cv::Point2d o(plot.x0 + 34 * c.pt(), plot.y1 - 34 * c.pt());
  for (int d = 0; d < 3; ++d) {
    cv::Point2d dir = px(at + Eigen::Vector3d::Unit(d)) - px(at);
    const double len = std::hypot(dir.x, dir.y);
    if (!(len > 0)) continue;
    dir *= 22 * c.pt() / len;
    c.line(o, o + dir, colour[d], 1.4);
    const cv::Point2d tip = o + dir * 1.25;
    c.text(name[d], tip.x, tip.y, kTickPt, Anchor::Middle, Anchor::Middle, colour[d]);
  }
}

// The range of the points (and, for an oblique view, of their bounding box's corners, which it
// draws) along the view's directions u and w.
void view_bounds(const Eigen::Matrix3Xd& points, const Eigen::Vector3d& u, const Eigen::Vector3d& w,
                 bool box, double& u0, double& u1, double& v0, double& v1) {
  u0 = v0 = 1e300, u1 = v1 = -1e300;
  auto take = [&](const Eigen::Vector3d& q) {
    u0 = std::min(u0, u.dot(q)), u1 = std::max(u1, u.dot(q));
    v0 = std::min(v0, w.dot(q)), v1 = std::max(v1, w.dot(q));
  };
  for (Eigen::Index i = 0; i < points.cols(); ++i) take(points.col(i));
  if (!box) return;
  const Eigen::Vector3d a = points.rowwise().minCoeff(), b = points.rowwise().maxCoeff();
  for (int m = 0; m < 8; ++m)
    take({(m & 1) ? b.x() : a.x(), (m & 2) ? b.y() : a.y(), (m & 4) ? b.z() : a.z()});
}

ViewFit fit_view(const Eigen::Vector3d& u, const Eigen::Vector3d& w, double u0, double u1,
                 double v0, double v1, double left, double right, double top, double bottom) {
  const double k = std::min((right - left) / (u1 - u0), (bottom - top) / (v1 - v0));
  const double cx = (left + right) / 2, cy = (top + bottom) / 2;
  const double um = (u0 + u1) / 2, vm = (v0 + v1) / 2;
  ViewFit f;
  f.ax.box = {static_cast<int>(std::lround(cx - k * (um - u0))),
              static_cast<int>(std::lround(cy - k * (v1 - vm))),
              static_cast<int>(std::lround(cx + k * (u1 - um))),
              static_cast<int>(std::lround(cy + k * (vm - v0)))};
  f.ax.u0 = um - (cx - f.ax.box.x0) / k, f.ax.u1 = um + (f.ax.box.x1 - cx) / k;
  f.ax.v0 = vm - (f.ax.box.y1 - cy) / k, f.ax.v1 = vm + (cy - f.ax.box.y0) / k;
  f.P.block<1, 3>(0, 0) = k * u.transpose();
  f.P(0, 3) = cx - k * um;
  f.P.block<1, 3>(1, 0) = -k * w.transpose();
  f.P(1, 3) = cy + k * vm;
  return f;
}

void draw_axes(Canvas& c, const Axes& a, const std::string& ulabel, const std::string& vlabel,
               bool uticks = true, int vticks = 6) {
  c.rect(a.box, kAxis, 0.8);
  const double tick = 3 * c.pt();
  if (uticks) {
    const auto tu = viz::nice_ticks(a.u0, a.u1, 7);
    const double su = tu.size() > 1 ? tu[1] - tu[0] : 1;
    for (double u : tu) {
      const cv::Point2d p = a.px(u, a.v0);
      c.line(p, {p.x, p.y - tick}, kAxis, 0.8);
      c.text(viz::tick_label(u, su), p.x, p.y + 2 * c.pt(), kTickPt, Anchor::Middle, Anchor::Start);
    }
  }
  const auto tv = viz::nice_ticks(a.v0, a.v1, vticks);
  const double sv = tv.size() > 1 ? tv[1] - tv[0] : 1;
  int widest = 0;
  for (double v : tv) {
    const cv::Point2d p = a.px(a.u0, v);
    c.line(p, {p.x + tick, p.y}, kAxis, 0.8);
    const PixelBox b =
        c.text(viz::tick_label(v, sv), p.x - 3 * c.pt(), p.y, kTickPt, Anchor::End, Anchor::Middle);
    widest = std::max(widest, b.x1 - b.x0);
  }
  if (!ulabel.empty())
    c.text(ulabel, (a.box.x0 + a.box.x1) / 2.0,
           a.box.y1 + 4 * c.pt() + c.text_size("0", kTickPt).height, kLabelPt, Anchor::Middle,
           Anchor::Start);
  if (!vlabel.empty())
    c.text(vlabel, a.box.x0 - 6 * c.pt() - widest, (a.box.y0 + a.box.y1) / 2.0, kLabelPt,
           Anchor::End, Anchor::Middle, kBlack, true);
}

}  // namespace

void viz::draw_colorbar(Canvas& c, const PixelBox& b, ColorMapKind cm, double lo, double hi,
                        const std::string& label) {
  for (int y = b.y0; y < b.y1; ++y) {
    const double t = b.y1 - 1 == b.y0 ? 0.0 : static_cast<double>(b.y1 - 1 - y) / (b.y1 - 1 - b.y0);
    const Rgb col = colormap(cm, t);
    for (int x = b.x0; x < b.x1; ++x) c.set(x, y, col);
  }
  c.rect({b.x0 - 1, b.y0 - 1, b.x1 + 1, b.y1 + 1}, kAxis, 0.6);
  const auto ticks = viz::nice_ticks(lo, hi, 6);
  const double step = ticks.size() > 1 ? ticks[1] - ticks[0] : 1;
  int widest = 0;
  for (double v : ticks) {
    const double y = b.y1 - 1 - (hi > lo ? (v - lo) / (hi - lo) : 0) * (b.y1 - 1 - b.y0);
    c.line({static_cast<double>(b.x1), y}, {b.x1 + 3 * c.pt(), y}, kAxis, 0.8);
    const PixelBox tb = c.text(viz::tick_label(v, step), b.x1 + 5 * c.pt(), y, kTickPt,
                               Anchor::Start, Anchor::Middle);
    widest = std::max(widest, tb.x1 - tb.x0);
  }
  c.text(label, b.x1 + 8 * c.pt() + widest, (b.y0 + b.y1) / 2.0, kLabelPt, Anchor::Start,
         Anchor::Middle, kBlack, true);
  c.layout.colorbar = b;
  c.layout.range_lo = lo;
  c.layout.range_hi = hi;
}

namespace {

double nice_round(double v) {  // 1, 2, 5 x 10^k nearest below v
  if (!(v > 0)) return 1;
  const double mag = std::pow(10.0, std::floor(std::log10(v)));
  for (double m : {5.0, 2.0, 1.0})
    if (m * mag <= v) return m * mag;
  return mag;
}

// "before" and "after" side by side, right-aligned just above a plot area's top edge.
void legend(Canvas& c, int right, int top, bool after, double width_pt) {
  const double y = top - 7 * c.pt();
  double x = right - (after ? 110 : 52) * c.pt();
  c.line({x, y}, {x + 14 * c.pt(), y}, kBefore, width_pt);
  c.text("before", x + 18 * c.pt(), y, kTickPt, Anchor::Start, Anchor::Middle);
  if (!after) return;
  x += 60 * c.pt();
  c.line({x, y}, {x + 14 * c.pt(), y}, kAfter, width_pt);
  c.text("after", x + 18 * c.pt(), y, kTickPt, Anchor::Start, Anchor::Middle);
}

// Centred lines that fit the canvas width: the font shrinks down to 70 % of its size, then the
// text wraps at blanks. Returns the bottom of the last line.
double centred(Canvas& c, const std::string& t, double y, double size_pt, const Rgb& col) {
  const double room = c.width() - 12 * c.pt();
  double size = size_pt;
  while (size > 0.7 * size_pt && c.text_size(t, size).width > room) size -= 0.25;
  std::vector<std::string> lines;
  std::string cur;
  std::size_t i = 0;
  while (i <= t.size()) {
    const std::size_t j = std::min(t.find(' ', i), t.size());
    const std::string word = t.substr(i, j - i);
    const std::string next = cur.empty() ? word : cur + " " + word;
    if (!cur.empty() && c.text_size(next, size).width > room) {
      lines.push_back(cur);
      cur = word;
    } else {
      cur = next;
    }
    i = j + 1;
  }
  if (!cur.empty()) lines.push_back(cur);
  for (const auto& l : lines)
    y = c.text(l, c.width() / 2.0, y, size, Anchor::Middle, Anchor::Start, col).y1 + 1.5 * c.pt();
  return y;
}

}  // namespace

double viz::title(Canvas& c, const std::string& t, const std::string& sub) {
  double y = centred(c, t, 6 * c.pt(), kTitlePt, kBlack);
  if (!sub.empty()) y = centred(c, sub, y + 1.5 * c.pt(), kNotePt, kGrey);
  return y;
}

namespace {

// Room for tick labels and axis labels, in pixels.
struct Room {
  double tick_h, tick_w, label_h;
  explicit Room(const Canvas& c)
      : tick_h(c.text_size("0", kTickPt).height),
        tick_w(c.text_size("-0000", kTickPt).width),
        label_h(c.text_size("x (mm)", kLabelPt).height) {}
  double left(const Canvas& c) const { return tick_w + label_h + 14 * c.pt(); }
  double below(const Canvas& c, bool label) const {
    return tick_h + (label ? label_h + 4 * c.pt() : 0) + 10 * c.pt();
  }
  /// The colour bar's block at the right: the bar, its tick labels and its label.
  double bar_block(const Canvas& c) const {
    return 10 * c.pt() + 8 * c.pt() + c.text_size("00.00", kTickPt).width + label_h + 8 * c.pt();
  }
};

}  // namespace

viz::MapArea viz::map_area(Canvas& c, const Eigen::Matrix3Xd& points, const Eigen::Vector3d& u,
                           const Eigen::Vector3d& w, double u0, double u1, double v0, double v1,
                           double title_bottom, bool oblique, const std::string& unit) {
  const Room room(c);
  MapArea a;
  a.bar_x0 = c.width() - room.bar_block(c);
  const double top = title_bottom + 10 * c.pt(), bottom = c.height() - room.below(c, !oblique),
               left = room.left(c), right = a.bar_x0 - 14 * c.pt();
  a.fit = fit_view(u, w, u0, u1, v0, v1, left, right, top, bottom);
  c.layout.plot = a.fit.ax.box;
  c.layout.projection = a.fit.P;
  if (oblique) {
    c.rect(a.fit.ax.box, kAxis, 0.8);
    const auto px = [&](const Eigen::Vector3d& p) { return a.fit.px(p); };
    draw_box_axes(c, px, points.rowwise().minCoeff(), points.rowwise().maxCoeff());
    draw_triad(c, px, a.fit.ax.box, points.rowwise().mean());
  } else {
    draw_axes(c, a.fit.ax, std::string(axis_name(u)) + " (" + unit + ")",
              std::string(axis_name(w)) + " (" + unit + ")");
  }
  return a;
}

namespace {

// Indices in the order of increasing value (ties in index order): what is drawn last is on top.
std::vector<Eigen::Index> ascending(const Eigen::VectorXd& v) {
  std::vector<Eigen::Index> order(static_cast<std::size_t>(v.size()));
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](Eigen::Index a, Eigen::Index b) { return v[a] < v[b]; });
  return order;
}

// One box-and-whisker at xc (half width hw, data units) on the axes.
void draw_box(Canvas& c, const Axes& ax, double xc, double hw, const BoxStats& b, const Rgb& col,
              const Rgb& median, double dot_pt) {
  const cv::Point2d p1 = ax.px(xc - hw, b.q3), p2 = ax.px(xc + hw, b.q1);
  c.rect({static_cast<int>(p1.x), static_cast<int>(p1.y), static_cast<int>(p2.x) + 1,
          static_cast<int>(p2.y) + 1},
         col, 1.2);
  c.line(ax.px(xc - hw, b.median), ax.px(xc + hw, b.median), median, 1.8);
  c.line(ax.px(xc, b.q3), ax.px(xc, b.whisker_hi), col, 1.0);
  c.line(ax.px(xc, b.q1), ax.px(xc, b.whisker_lo), col, 1.0);
  c.line(ax.px(xc - hw / 2, b.whisker_hi), ax.px(xc + hw / 2, b.whisker_hi), col, 1.0);
  c.line(ax.px(xc - hw / 2, b.whisker_lo), ax.px(xc + hw / 2, b.whisker_lo), col, 1.0);
  // Outliers within the axis as dots; those beyond it (the range is the boxes', see
  // box_range) as one open marker at the edge with their count.
  int above = 0, below = 0;
  for (double o : b.outliers) {
    if (o > ax.v1) {
      ++above;
    } else if (o < ax.v0) {
      ++below;
    } else {
      c.dot(ax.px(xc, o), dot_pt, col);
    }
  }
  for (const int side : {1, -1}) {
    const int n = side > 0 ? above : below;
    if (n == 0) continue;
    const cv::Point2d edge = ax.px(xc, side > 0 ? ax.v1 : ax.v0);
    const cv::Point2d mark(edge.x, edge.y + side * 5 * c.pt());
    c.ring(mark, 2.5, col);
    c.text(std::to_string(n) + (side > 0 ? " above" : " below"), mark.x, mark.y + side * 4 * c.pt(),
           kNotePt, Anchor::Middle, side > 0 ? Anchor::Start : Anchor::End, col);
  }
}

// A panel's value range: every group's box and whiskers and 0, not its outliers, so that a
// method off by orders of magnitude does not flatten the others' boxes (its outliers are
// marked at the edge with their count).
std::pair<double, double> box_range(const BoxPanel& p) {
  double lo = 0, hi = -1e300;
  for (const auto& g : p.groups) {
    std::vector<double> v;
    for (double x : g.values)
      if (std::isfinite(x)) v.push_back(x);
    if (v.empty()) continue;
    const BoxStats b = box_stats(v);
    lo = std::min(lo, b.whisker_lo), hi = std::max(hi, b.whisker_hi);
  }
  if (!(hi > lo)) hi = lo + 1;
  return {lo, hi};
}

}  // namespace

int FigureStyle::width_px() const {
  return static_cast<int>(std::lround(width_in * dpi));
}
int FigureStyle::height_px() const {
  return static_cast<int>(std::lround(height_in * dpi));
}

ColorMapKind parse_colormap(const std::string& n) {
  if (n == "viridis") return ColorMapKind::Viridis;
  if (n == "turbo") return ColorMapKind::Turbo;
  if (n == "plasma") return ColorMapKind::Plasma;
  if (n == "jet") return ColorMapKind::Jet;
  throw InputError("colour map '" + n + "': expected viridis, turbo, plasma or jet");
}

std::string colormap_name(ColorMapKind k) {
  switch (k) {
    case ColorMapKind::Viridis:
      return "viridis";
    case ColorMapKind::Turbo:
      return "turbo";
    case ColorMapKind::Plasma:
      return "plasma";
    case ColorMapKind::Jet:
      return "jet";
  }
  return "?";
}

Rgb colormap(ColorMapKind k, double t) {
  static cv::Mat tables[4];
  const int i = static_cast<int>(k);
  if (tables[i].empty()) {
    cv::Mat ramp(256, 1, CV_8UC1);
    for (int r = 0; r < 256; ++r) ramp.at<unsigned char>(r) = static_cast<unsigned char>(r);
    const int cvmap[4] = {cv::COLORMAP_VIRIDIS, cv::COLORMAP_TURBO, cv::COLORMAP_PLASMA,
                          cv::COLORMAP_JET};
    cv::applyColorMap(ramp, tables[i], cvmap[i]);
  }
  const double c = std::isfinite(t) ? std::clamp(t, 0.0, 1.0) : 0.0;
  const cv::Vec3b v = tables[i].at<cv::Vec3b>(static_cast<int>(std::lround(c * 255)));
  return {v[2], v[1], v[0]};
}

MapView parse_view(const std::string& s) {
  if (s == "xy") return MapView::XY;
  if (s == "xz") return MapView::XZ;
  if (s == "yz") return MapView::YZ;
  if (s == "3d") return MapView::Oblique;
  throw InputError("view '" + s + "': expected xy, xz, yz or 3d");
}
Component parse_component(const std::string& s) {
  if (s == "x") return Component::X;
  if (s == "y") return Component::Y;
  if (s == "z") return Component::Z;
  if (s == "eps") return Component::Eps;
  throw InputError("component '" + s + "': expected x, y, z or eps");
}
std::string view_name(MapView v) {
  const char* n[] = {"xy", "xz", "yz", "3d"};
  return n[static_cast<int>(v)];
}
std::string component_name(Component c) {
  const char* n[] = {"x_e", "y_e", "z_e", "eps"};
  return n[static_cast<int>(c)];
}

bool visible_in(Component c, MapView v) {
  if (c == Component::Eps || v == MapView::Oblique) return true;
  Eigen::Vector3d u, w;
  view_basis(v, u, w);
  const int k = static_cast<int>(c);
  return u[k] != 0 || w[k] != 0;
}

Eigen::VectorXd map_values(const Eigen::Matrix3Xd& e, Component c) {
  if (c == Component::Eps) return e.colwise().norm().transpose();
  return e.row(static_cast<int>(c)).cwiseAbs().transpose();
}

double auto_map_scale(const Eigen::Matrix3Xd& points, const Eigen::Matrix3Xd& e, Component c,
                      MapView v) {
  Eigen::Vector3d u, w;
  view_basis(v, u, w);
  if (points.cols() == 0) return 1;
  const Eigen::VectorXd pu = points.transpose() * u, pw = points.transpose() * w;
  const double extent = std::max(pu.maxCoeff() - pu.minCoeff(), pw.maxCoeff() - pw.minCoeff());
  const double vmax = map_values(e, c).maxCoeff();
  if (!(vmax > 0) || !(extent > 0)) return 1;
  const double want = extent / 10.0 / vmax;
  double best = 1, err = 1e300;
  const double mag = std::pow(10.0, std::floor(std::log10(want)));
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    const double e2 = std::abs(std::log(m * mag / want));
    if (e2 < err) best = m * mag, err = e2;
  }
  return best;
}

FigureLayout render_map(const Eigen::Matrix3Xd& points, const Eigen::Matrix3Xd& e,
                        const MapSettings& s, const FigureStyle& style, const std::string& png) {
  if (!visible_in(s.component, s.view))
    throw InputError("the " + component_name(s.component) + " lines are perpendicular to the " +
                     view_name(s.view) + " view: pick another view");
  if (points.cols() == 0 || points.cols() != e.cols())
    throw InputError("a map needs points and one deviation per point");
  Canvas c(style);
  Eigen::Vector3d u, w;
  view_basis(s.view, u, w);
  const double scale = s.scale > 0 ? s.scale : auto_map_scale(points, e, s.component, s.view);
  const Eigen::VectorXd val = map_values(e, s.component);
  double lo = 0, hi = val.maxCoeff();
  if (s.range) std::tie(lo, hi) = *s.range;
  if (!(hi > lo)) hi = lo + 1e-3;
  const Eigen::Matrix3Xd L = line_vectors(e, s.component) * scale;
  // Bounds in the view: the points, widened by the longest line the colour range allows, so
  // that maps with the same points, scale and range have the same geometry (before | after).
  const Eigen::Matrix3Xd ends = points + L;
  double u0, u1, v0, v1;
  view_bounds(points, u, w, s.view == MapView::Oblique, u0, u1, v0, v1);
  const double reach = scale * std::max({std::abs(hi), std::abs(lo), val.maxCoeff()});
  u0 -= reach, u1 += reach, v0 -= reach, v1 += reach;
  const double pad = (s.view == MapView::Oblique ? 0.12 : 0.05) * std::max({u1 - u0, v1 - v0, 1.0});
  u0 -= pad, u1 += pad, v0 -= pad, v1 += pad;
  // Title first: the plot area starts below it.
  std::string comp = component_name(s.component);
  if (s.after) comp.insert(s.component == Component::Eps ? comp.size() : 1, "'");
  const bool oblique = s.view == MapView::Oblique;
  const std::string view = oblique ? "frame B_T, oblique view (azimuth -60 deg, elevation 25 deg)"
                                   : "view " + view_name(s.view) + " (frame B_T)";
  const std::string factor = viz::tick_label(scale, nice_round(scale) < 1 ? scale : 1);
  const std::string what =
      s.component == Component::Eps
          ? std::string("the deviation vector")
          : comp + " along " + std::string(1, "xyz"[static_cast<int>(s.component)]);
  const std::string coloured = s.component == Component::Eps ? comp : "|" + comp + "|";
  const double title_bottom =
      title(c, (s.title.empty() ? comp : s.title) + ", " + view,
            s.layer + (s.layer.empty() ? "" : "; ") + "line = " + what + " x " + factor +
                " (1 mm drawn as " + factor + " mm); colour = " + coloured + ", " +
                colormap_name(style.colormap) +
                (s.layer.empty() ? "; " + std::to_string(points.cols()) + " points" : ""));
  // Plot area: equal scale in both directions, room for ticks, labels and the colour bar.
  const MapArea area = map_area(c, points, u, w, u0, u1, v0, v1, title_bottom, oblique, "mm, B_T");
  c.layout.scale = scale;
  auto px = [&](const Eigen::Vector3d& p) { return area.px(p); };
  // Points, then lines from the smallest value up, so that the largest stay on top.
  const auto n = static_cast<std::size_t>(points.cols());
  ProgressStep progress("drawing " + std::filesystem::path(png).filename().string(), 2 * n);
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    c.dot(px(points.col(i)), 1.3, kGrey);
    progress(static_cast<std::size_t>(i) + 1);
  }
  const std::vector<Eigen::Index> order = ascending(val);
  for (std::size_t k = 0; k < n; ++k) {
    const Eigen::Index i = order[k];
    c.line(px(points.col(i)), px(ends.col(i)), colormap(style.colormap, (val[i] - lo) / (hi - lo)),
           1.4);
    progress(n + k + 1);
  }
  area.colorbar(c, style.colormap, lo, hi, coloured + " (mm)");
  c.save(png);
  return c.layout;
}

FigureLayout render_per_point(const Eigen::Matrix3Xd& before, const Eigen::Matrix3Xd* after,
                              const std::string& t, const FigureStyle& style,
                              const std::string& png) {
  const Eigen::Index n = before.cols();
  if (n == 0) throw InputError("no points to plot");
  Canvas c(style);
  const int W = c.width(), H = c.height();
  const double title_bottom = title(
      c, t,
      std::string("per point in path order") + (after ? "; before and after compensation" : ""));
  const Room room(c);
  const double top = title_bottom + 14 * c.pt(), bottom = H - room.below(c, true),
               left = room.left(c), right = W - 8 * c.pt();
  const double gap = 0.035 * H, ph = (bottom - top - 3 * gap) / 4;
  for (int k = 0; k < 4; ++k) {
    const auto comp = static_cast<Component>(k);
    auto series = [&](const Eigen::Matrix3Xd& e) {
      Eigen::VectorXd v = comp == Component::Eps ? Eigen::VectorXd(e.colwise().norm().transpose())
                                                 : Eigen::VectorXd(e.row(k).transpose());
      return v;
    };
    const Eigen::VectorXd b = series(before);
    double lo = b.minCoeff(), hi = b.maxCoeff();
    Eigen::VectorXd a;
    if (after) {
      a = series(*after);
      lo = std::min(lo, a.minCoeff()), hi = std::max(hi, a.maxCoeff());
    }
    const double pad = 0.08 * std::max(hi - lo, 1e-3);
    Axes ax;
    ax.box = {static_cast<int>(left), static_cast<int>(top + k * (ph + gap)),
              static_cast<int>(right), static_cast<int>(top + k * (ph + gap) + ph)};
    ax.u0 = 0.5, ax.u1 = static_cast<double>(n) + 0.5, ax.v0 = lo - pad, ax.v1 = hi + pad;
    if (k == 0) c.layout.plot = ax.box;
    draw_axes(c, ax, k == 3 ? "point index" : "", component_name(comp) + " (mm)");
    if (ax.v0 < 0 && ax.v1 > 0) c.line(ax.px(ax.u0, 0), ax.px(ax.u1, 0), kLight, 0.6);
    auto plot = [&](const Eigen::VectorXd& v, const Rgb& col) {
      std::vector<cv::Point2d> p;
      for (Eigen::Index i = 0; i < n; ++i) p.push_back(ax.px(static_cast<double>(i + 1), v[i]));
      c.polyline(p, col, 0.8);
    };
    plot(b, kBefore);
    if (after) plot(a, kAfter);
    if (k == 0) legend(c, ax.box.x1, ax.box.y0, after != nullptr, 1.5);
  }
  c.save(png);
  return c.layout;
}

BoxStats box_stats(std::vector<double> v) {
  BoxStats b;
  if (v.empty()) return b;
  std::sort(v.begin(), v.end());
  auto q = [&](double p) {
    const double h = (static_cast<double>(v.size()) - 1) * p;
    const auto i = static_cast<std::size_t>(std::floor(h));
    const double f = h - static_cast<double>(i);
    return i + 1 < v.size() ? v[i] + f * (v[i + 1] - v[i]) : v[i];
  };
  b.q1 = q(0.25), b.median = q(0.5), b.q3 = q(0.75);
  const double iqr = b.q3 - b.q1, lo = b.q1 - 1.5 * iqr, hi = b.q3 + 1.5 * iqr;
  b.whisker_lo = b.q1, b.whisker_hi = b.q3;
  bool first = true;
  for (double x : v) {
    if (x < lo || x > hi) {
      b.outliers.push_back(x);
      continue;
    }
    if (first) b.whisker_lo = x, first = false;
    b.whisker_hi = x;
  }
  return b;
}

FigureLayout render_boxplot(const Eigen::Matrix3Xd& before, const Eigen::Matrix3Xd* after,
                            const std::string& t, const FigureStyle& style,
                            const std::string& png) {
  if (before.cols() == 0) throw InputError("no points to plot");
  Canvas c(style);
  const int W = c.width(), H = c.height();
  const double title_bottom = title(
      c, t,
      "boxes: quartiles (linear interpolation), median; whiskers: the extreme data within 1.5 "
      "IQR; dots: beyond");
  auto values = [](const Eigen::Matrix3Xd& e, int k) {
    std::vector<double> v;
    for (Eigen::Index i = 0; i < e.cols(); ++i) v.push_back(k == 3 ? e.col(i).norm() : e(k, i));
    return v;
  };
  double lo = 1e300, hi = -1e300;
  for (const Eigen::Matrix3Xd* e : {&before, after})
    if (e) {
      lo = std::min({lo, e->minCoeff(), 0.0});
      hi = std::max({hi, e->maxCoeff(), e->colwise().norm().maxCoeff()});
    }
  const double pad = 0.06 * (hi - lo + 1e-3);
  Axes ax;
  const Room room(c);
  ax.box = {static_cast<int>(room.left(c)), static_cast<int>(title_bottom + 14 * c.pt()),
            static_cast<int>(W - 8 * c.pt()), static_cast<int>(H - room.label_h - 12 * c.pt())};
  ax.u0 = 0, ax.u1 = 4, ax.v0 = lo - pad, ax.v1 = hi + pad;
  c.layout.plot = ax.box;
  draw_axes(c, ax, "", "deviation (mm)", false, 10);
  if (ax.v0 < 0 && ax.v1 > 0) c.line(ax.px(0, 0), ax.px(4, 0), kLight, 0.6);
  for (int k = 0; k < 4; ++k) {
    c.text(component_name(static_cast<Component>(k)), ax.px(k + 0.5, ax.v0).x,
           ax.box.y1 + 4 * c.pt(), kLabelPt, Anchor::Middle, Anchor::Start);
    for (int which = 0; which < (after ? 2 : 1); ++which) {
      const double xc = k + (after ? (which ? 0.68 : 0.32) : 0.5), hw = after ? 0.13 : 0.2;
      const Rgb col = which ? kAfter : kBefore;
      draw_box(c, ax, xc, hw, box_stats(values(which ? *after : before, k)), col, col, 1.6);
    }
  }
  legend(c, ax.box.x1, ax.box.y0, after != nullptr, 3);
  c.save(png);
  return c.layout;
}

FigureLayout render_path(const Eigen::Matrix3Xd& points, const std::string& t,
                         const FigureStyle& style, const std::string& png) {
  if (points.cols() < 2) throw InputError("a path needs at least 2 points");
  Canvas c(style);
  Eigen::Vector3d u, w;
  view_basis(MapView::Oblique, u, w);
  const int W = c.width(), H = c.height();
  const double title_bottom =
      title(c, t,
            std::to_string(points.cols()) +
                " points, oblique view (azimuth -60 deg, elevation 25 deg), frame B_T");
  const Room room(c);
  const double bar_x0 = W - room.bar_block(c);
  double u0, u1, v0, v1;
  view_bounds(points, u, w, true, u0, u1, v0, v1);
  const double pad = 0.12 * std::max({u1 - u0, v1 - v0, 1.0});
  u0 -= pad, u1 += pad, v0 -= pad, v1 += pad;
  const double top = title_bottom + 10 * c.pt(), bottom = H - 8 * c.pt(), left = Room(c).left(c),
               right = bar_x0 - 14 * c.pt();
  const ViewFit fit = fit_view(u, w, u0, u1, v0, v1, left, right, top, bottom);
  auto px = [&](const Eigen::Vector3d& p) { return fit.px(p); };
  c.layout.plot = fit.ax.box;
  c.layout.projection = fit.P;
  c.rect(c.layout.plot, kAxis, 0.8);
  draw_box_axes(c, px, points.rowwise().minCoeff(), points.rowwise().maxCoeff());
  const auto n = points.cols();
  for (Eigen::Index i = 1; i < n; ++i)
    c.line(px(points.col(i - 1)), px(points.col(i)),
           colormap(style.colormap, static_cast<double>(i) / static_cast<double>(n - 1)), 0.9);
  for (Eigen::Index i = 0; i < n; ++i) c.dot(px(points.col(i)), 1.1, kGrey);
  const cv::Point2d s = px(points.col(0)), e = px(points.col(n - 1));
  c.dot(s, 4, {0, 150, 60});
  c.square(e, 3.5, {200, 30, 30});
  c.text("start", s.x + 6 * c.pt(), s.y, kLabelPt, Anchor::Start, Anchor::Middle, {0, 110, 40});
  c.text("end", e.x + 6 * c.pt(), e.y, kLabelPt, Anchor::Start, Anchor::Middle, {170, 20, 20});
  draw_colorbar(c,
                {static_cast<int>(std::lround(bar_x0)), c.layout.plot.y0,
                 static_cast<int>(std::lround(bar_x0 + 10 * c.pt())), c.layout.plot.y1},
                style.colormap, 1, static_cast<double>(n), "point index (path order)");
  c.save(png);
  return c.layout;
}

FigureLayout render_cloud_map(const Eigen::Matrix3Xd& points, const Eigen::VectorXd& values,
                              const CloudMapSettings& s, const FigureStyle& style,
                              const std::string& png) {
  if (points.cols() == 0 || points.cols() != values.size())
    throw InputError("a cloud map needs points and one value per point");
  if (!values.allFinite()) throw InputError("a cloud map needs finite values");
  Canvas c(style);
  Eigen::Vector3d u, w;
  view_basis(s.view, u, w);
  double lo = 0, hi = values.maxCoeff();
  if (s.range) std::tie(lo, hi) = *s.range;
  if (!(hi > lo)) hi = lo + 1e-3;
  const bool oblique = s.view == MapView::Oblique;
  double u0, u1, v0, v1;
  view_bounds(points, u, w, oblique, u0, u1, v0, v1);
  const double pad = (oblique ? 0.12 : 0.04) * std::max({u1 - u0, v1 - v0, 1e-9});
  u0 -= pad, u1 += pad, v0 -= pad, v1 += pad;
  const std::string view =
      oblique ? "oblique view (azimuth -60 deg, elevation 25 deg)" : "view " + view_name(s.view);
  const double title_bottom =
      title(c, (s.title.empty() ? std::string("Point cloud") : s.title) + ", " + view,
            std::to_string(points.cols()) + " points; colour = " + s.value_label + ", " +
                colormap_name(style.colormap) + (s.range ? "" : ", 0 to the largest value"));
  const MapArea area = map_area(c, points, u, w, u0, u1, v0, v1, title_bottom, oblique, "mm");
  auto px = [&](const Eigen::Vector3d& p) { return area.px(p); };
  const std::vector<Eigen::Index> order = ascending(values);
  // Dots shrink for dense clouds so that the colours stay apart.
  const double r = points.cols() > 20000 ? 0.45 : points.cols() > 2000 ? 0.8 : 1.4;
  for (Eigen::Index i : order)
    c.dot(px(points.col(i)), r, colormap(style.colormap, (values[i] - lo) / (hi - lo)));
  area.colorbar(c, style.colormap, lo, hi, s.value_label);
  c.save(png);
  return c.layout;
}

FigureLayout render_box_panels(const std::vector<BoxPanel>& panels, const std::string& t,
                               const FigureStyle& style, const std::string& png) {
  if (panels.empty() || panels.front().groups.empty()) throw InputError("no groups to plot");
  Canvas c(style);
  const int W = c.width(), H = c.height();
  const double title_bottom = title(
      c, t,
      "boxes: quartiles (linear interpolation), median; whiskers: the extreme data within 1.5 "
      "IQR; dots: beyond; rings at an edge: how many lie beyond the axis");
  const Room room(c);
  const double label_h = c.text_size("Ag", kTickPt).height + 6 * c.pt();
  const double top = title_bottom + 8 * c.pt(), bottom = H - 6 * c.pt();
  const double gap = 10 * c.pt();
  const auto np = static_cast<double>(panels.size());
  const double ph = (bottom - top - (np - 1) * gap) / np - label_h;
  for (std::size_t k = 0; k < panels.size(); ++k) {
    const BoxPanel& p = panels[k];
    const auto [lo, hi] = box_range(p);
    const double pad = 0.06 * (hi - lo + 1e-9);
    Axes ax;
    const double y0 = top + static_cast<double>(k) * (ph + label_h + gap);
    ax.box = {static_cast<int>(room.left(c)), static_cast<int>(y0),
              static_cast<int>(W - 8 * c.pt()), static_cast<int>(y0 + ph)};
    const auto ng = static_cast<double>(p.groups.size());
    ax.u0 = 0, ax.u1 = ng, ax.v0 = lo - pad, ax.v1 = hi + pad;
    if (k == 0) c.layout.plot = ax.box;
    draw_axes(c, ax, "", p.ylabel, false, 6);
    for (std::size_t g = 0; g < p.groups.size(); ++g) {
      const double xc = static_cast<double>(g) + 0.5, hw = 0.25;
      c.text(p.groups[g].label, ax.px(xc, ax.v0).x, ax.box.y1 + 3 * c.pt(), kTickPt, Anchor::Middle,
             Anchor::Start);
      std::vector<double> v;
      for (double x : p.groups[g].values)
        if (std::isfinite(x)) v.push_back(x);
      if (v.empty()) {
        c.text("n/a", ax.px(xc, 0).x, (ax.box.y0 + ax.box.y1) / 2.0, kTickPt, Anchor::Middle,
               Anchor::Middle, kGrey);
        continue;
      }
      draw_box(c, ax, xc, hw, box_stats(v), kBefore, kAfter, 1.4);
    }
  }
  c.save(png);
  return c.layout;
}

}  // namespace coreg
