#pragma once
// What the figure renderers share (private to coreg_viz): colours and sizes, a plot area's
// axes, a map's area with equal scale and a colour bar, the title.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <string>

#include "canvas.hpp"
#include "coreg/viz/figures.hpp"

namespace coreg::viz {

inline const Rgb kBlack{0, 0, 0}, kGrey{110, 110, 110}, kLight{215, 215, 215}, kAxis{60, 60, 60};
inline const Rgb kBefore{31, 119, 180}, kAfter{255, 127, 14};  // blue, orange
inline const Rgb kWhite{255, 255, 255};
constexpr double kTitlePt = 13, kLabelPt = 10, kTickPt = 8.5, kNotePt = 8;

// A plot area with data ranges mapped to it, axes, ticks and labels.
struct Axes {
  PixelBox box;
  double u0 = 0, u1 = 1, v0 = 0, v1 = 1;
  cv::Point2d px(double u, double v) const {
    return {box.x0 + (u - u0) / (u1 - u0) * (box.x1 - box.x0),
            box.y1 - (v - v0) / (v1 - v0) * (box.y1 - box.y0)};
  }
};

// Equal scale along u and w: the range [u0, u1] x [v0, v1] centred in the pixel area, as large as
// it fits; the axes and the projection pixel = P * (p, 1).
struct ViewFit {
  Axes ax;
  Eigen::Matrix<double, 2, 4> P;
  cv::Point2d px(const Eigen::Vector3d& p) const {
    const Eigen::Vector2d q = P * p.homogeneous();
    return {q.x(), q.y()};
  }
};

void draw_colorbar(Canvas& c, const PixelBox& b, ColorMapKind cm, double lo, double hi,
                   const std::string& label);

// A map's plot area below the title: equal scale along u and w, room for ticks and labels and
// the colour bar's block at the right; the axes (oblique: the points' bounding box) drawn.
struct MapArea {
  ViewFit fit;
  double bar_x0 = 0;
  cv::Point2d px(const Eigen::Vector3d& p) const { return fit.px(p); }
  /// The colour bar beside the plot area.
  void colorbar(Canvas& c, ColorMapKind cm, double lo, double hi, const std::string& label) const {
    draw_colorbar(c,
                  {static_cast<int>(std::lround(bar_x0)), fit.ax.box.y0,
                   static_cast<int>(std::lround(bar_x0 + 10 * c.pt())), fit.ax.box.y1},
                  cm, lo, hi, label);
  }
};
MapArea map_area(Canvas& c, const Eigen::Matrix3Xd& points, const Eigen::Vector3d& u,
                 const Eigen::Vector3d& w, double u0, double u1, double v0, double v1,
                 double title_bottom, bool oblique, const std::string& unit);

/// The figure's title and a grey line below it, centred; returns the bottom of what it drew.
double title(Canvas& c, const std::string& t, const std::string& sub);

}  // namespace coreg::viz
