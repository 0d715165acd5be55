#pragma once
// A drawing surface in points (1/72 inch) over an OpenCV image: text through freetype with its
// box recorded, antialiased lines and marks, PNG output with the DPI in a pHYs chunk.
#include <opencv2/core.hpp>
#include <opencv2/freetype.hpp>
#include <string>
#include <vector>

#include "coreg/viz/figures.hpp"

namespace coreg::viz {

enum class Anchor { Start, Middle, End };

class Canvas {
 public:
  explicit Canvas(const FigureStyle& style);
  int width() const { return img_.cols; }
  int height() const { return img_.rows; }
  double pt() const { return px_per_pt_; }  ///< pixels per point
  /// Text with its box's anchor at (x, y) pixels; `vertical` turns it 90 deg counter-clockwise.
  PixelBox text(const std::string& s, double x, double y, double size_pt, Anchor ax, Anchor ay,
                const Rgb& color = {0, 0, 0}, bool vertical = false);
  /// Width and height (pixels) the text would take.
  cv::Size text_size(const std::string& s, double size_pt) const;
  void line(cv::Point2d a, cv::Point2d b, const Rgb& c, double width_pt);
  void polyline(const std::vector<cv::Point2d>& p, const Rgb& c, double width_pt);
  void dot(cv::Point2d p, double radius_pt, const Rgb& c);
  /// A circle's outline, one pixel wide: what lies at its centre stays visible.
  void ring(cv::Point2d p, double radius_pt, const Rgb& c);
  void square(cv::Point2d p, double half_pt, const Rgb& c);
  void rect(const PixelBox& b, const Rgb& c, double width_pt);
  void fill(const PixelBox& b, const Rgb& c);
  void set(int x, int y, const Rgb& c);
  /// Writes the PNG atomically, with the DPI in a pHYs chunk.
  void save(const std::string& path) const;
  FigureLayout layout;

 private:
  cv::Mat img_;
  cv::Ptr<cv::freetype::FreeType2> ft_;
  double px_per_pt_ = 1;
  double dpi_ = 72;
};

/// Round ticks (1, 2, 5 x 10^k) covering [lo, hi], about `n` of them.
std::vector<double> nice_ticks(double lo, double hi, int n);
/// A tick label with as many decimals as the step needs.
std::string tick_label(double v, double step);

}  // namespace coreg::viz
