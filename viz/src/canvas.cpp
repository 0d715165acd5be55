#include "canvas.hpp"

#include <png.h>

#include <cmath>
#include <csetjmp>
#include <cstdio>
#include <fstream>
#include <opencv2/imgproc.hpp>

#include "coreg/core/error.hpp"
#include "coreg/io/output_file.hpp"

namespace coreg::viz {
namespace {

cv::Scalar bgr(const Rgb& c) {
  return cv::Scalar(c.b, c.g, c.r);
}
int ipx(double v) {
  return static_cast<int>(std::lround(v));
}

void append_png(png_structp png, png_bytep data, png_size_t n) {
  static_cast<std::string*>(png_get_io_ptr(png))->append(reinterpret_cast<const char*>(data), n);
}

// An 8-bit RGB PNG of the BGR rows (libpng), with a pHYs chunk of `ppm` pixels a metre. Only
// plain locals here: libpng reports errors by longjmp.
bool encode_png(png_bytepp rows, std::uint32_t width, std::uint32_t height, std::uint32_t ppm,
                std::string* out) {
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  if (!png) return false;
  png_infop info = png_create_info_struct(png);
  if (!info || setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return false;
  }
  png_set_write_fn(png, out, append_png, nullptr);
  png_set_IHDR(png, info, width, height, 8, PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_set_pHYs(png, info, ppm, ppm, PNG_RESOLUTION_METER);
  png_set_compression_level(png, 6);
  png_set_rows(png, info, rows);
  png_write_png(png, info, PNG_TRANSFORM_BGR, nullptr);
  png_destroy_write_struct(&png, &info);
  return true;
}

}  // namespace

Canvas::Canvas(const FigureStyle& style)
    : img_(style.height_px(), style.width_px(), CV_8UC3, cv::Scalar(255, 255, 255)),
      px_per_pt_(style.dpi / 72.0),
      dpi_(style.dpi) {
  if (!std::ifstream(style.font))
    throw InputError(style.font + ": font not found (Debian: apt-get install fonts-dejavu-core)");
  ft_ = cv::freetype::createFreeType2();
  ft_->loadFontData(style.font, 0);
  layout.width = img_.cols;
  layout.height = img_.rows;
}

cv::Size Canvas::text_size(const std::string& s, double size_pt) const {
  int baseline = 0;
  const cv::Size sz = ft_->getTextSize(s, ipx(size_pt * px_per_pt_), -1, &baseline);
  return {sz.width, sz.height + baseline};
}

PixelBox Canvas::text(const std::string& s, double x, double y, double size_pt, Anchor ax,
                      Anchor ay, const Rgb& color, bool vertical) {
  const int h = ipx(size_pt * px_per_pt_);
  int baseline = 0;
  const cv::Size sz = ft_->getTextSize(s, h, -1, &baseline);
  const int w = sz.width, th = sz.height + baseline;
  // Render into a patch with a margin, so that no glyph is clipped, then place it.
  const int pad = std::max(2, h / 4);
  cv::Mat patch(th + 2 * pad, w + 2 * pad, CV_8UC3, cv::Scalar(255, 255, 255));
  ft_->putText(patch, s, cv::Point(pad, pad + sz.height), h, bgr(color), -1, cv::LINE_AA, true);
  if (vertical) cv::rotate(patch, patch, cv::ROTATE_90_COUNTERCLOCKWISE);
  const int pw = patch.cols - 2 * pad, ph = patch.rows - 2 * pad;
  auto start = [](double v, int size, Anchor a) {
    return a == Anchor::Start ? v : a == Anchor::Middle ? v - size / 2.0 : v - size;
  };
  const int x0 = ipx(start(x, pw, ax)), y0 = ipx(start(y, ph, ay));
  // Blend the patch onto the image (min keeps what lies under the text's white background).
  for (int r = 0; r < patch.rows; ++r)
    for (int c = 0; c < patch.cols; ++c) {
      const int X = x0 - pad + c, Y = y0 - pad + r;
      if (X < 0 || Y < 0 || X >= img_.cols || Y >= img_.rows) continue;
      const cv::Vec3b p = patch.at<cv::Vec3b>(r, c);
      cv::Vec3b& q = img_.at<cv::Vec3b>(Y, X);
      for (int k = 0; k < 3; ++k) q[k] = std::min(q[k], p[k]);
    }
  const PixelBox box{x0, y0, x0 + pw, y0 + ph};
  layout.texts.push_back({s, box});
  return box;
}

void Canvas::line(cv::Point2d a, cv::Point2d b, const Rgb& c, double width_pt) {
  const int shift = 4;
  const double f = 1 << shift;
  cv::line(img_, cv::Point(ipx(a.x * f), ipx(a.y * f)), cv::Point(ipx(b.x * f), ipx(b.y * f)),
           bgr(c), std::max(1, ipx(width_pt * px_per_pt_)), cv::LINE_AA, shift);
}

void Canvas::polyline(const std::vector<cv::Point2d>& p, const Rgb& c, double width_pt) {
  for (std::size_t i = 1; i < p.size(); ++i) line(p[i - 1], p[i], c, width_pt);
}

void Canvas::dot(cv::Point2d p, double radius_pt, const Rgb& c) {
  const int shift = 4;
  const double f = 1 << shift;
  cv::circle(img_, cv::Point(ipx(p.x * f), ipx(p.y * f)),
             std::max(1, ipx(radius_pt * px_per_pt_ * f)), bgr(c), cv::FILLED, cv::LINE_AA, shift);
}

void Canvas::ring(cv::Point2d p, double radius_pt, const Rgb& c) {
  const int shift = 4;
  const double f = 1 << shift;
  cv::circle(img_, cv::Point(ipx(p.x * f), ipx(p.y * f)),
             std::max(2, ipx(radius_pt * px_per_pt_ * f)), bgr(c), 1, cv::LINE_AA, shift);
}

void Canvas::square(cv::Point2d p, double half_pt, const Rgb& c) {
  const double h = half_pt * px_per_pt_;
  fill({ipx(p.x - h), ipx(p.y - h), ipx(p.x + h), ipx(p.y + h)}, c);
}

void Canvas::rect(const PixelBox& b, const Rgb& c, double width_pt) {
  cv::rectangle(img_, cv::Point(b.x0, b.y0), cv::Point(b.x1 - 1, b.y1 - 1), bgr(c),
                std::max(1, ipx(width_pt * px_per_pt_)), cv::LINE_8);
}

void Canvas::fill(const PixelBox& b, const Rgb& c) {
  cv::rectangle(img_, cv::Point(b.x0, b.y0), cv::Point(b.x1 - 1, b.y1 - 1), bgr(c), cv::FILLED);
}

void Canvas::set(int x, int y, const Rgb& c) {
  if (x >= 0 && y >= 0 && x < img_.cols && y < img_.rows)
    img_.at<cv::Vec3b>(y, x) = cv::Vec3b(c.b, c.g, c.r);
}

void Canvas::save(const std::string& path) const {
  std::vector<png_bytep> rows(static_cast<std::size_t>(img_.rows));
  for (int y = 0; y < img_.rows; ++y)
    rows[static_cast<std::size_t>(y)] = const_cast<png_bytep>(img_.ptr<png_byte>(y));  // read only
  std::string out;
  const auto ppm = static_cast<std::uint32_t>(std::lround(dpi_ / 0.0254));
  if (!encode_png(rows.data(), static_cast<std::uint32_t>(img_.cols),
                  static_cast<std::uint32_t>(img_.rows), ppm, &out))
    throw InputError(path + ": PNG encoding failed");
  write_file_atomic(path, [&](std::ostream& f) {
    f.write(out.data(), static_cast<std::streamsize>(out.size()));
  });
}

std::vector<double> nice_ticks(double lo, double hi, int n) {
  if (!(hi > lo)) return {lo};
  const double raw = (hi - lo) / std::max(1, n);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * mag >= raw) {
      step = m * mag;
      break;
    }
  std::vector<double> t;
  for (double v = std::ceil(lo / step - 1e-9) * step; v <= hi + 1e-9 * step; v += step)
    t.push_back(std::abs(v) < 1e-12 * step ? 0.0 : v);
  return t;
}

std::string tick_label(double v, double step) {
  const int decimals = std::max(0, static_cast<int>(-std::floor(std::log10(step) + 1e-9)));
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  std::string s = buf;
  if (s[0] == '-' && s.find_first_not_of("-0.") == std::string::npos) s.erase(0, 1);
  return s;
}

}  // namespace coreg::viz
