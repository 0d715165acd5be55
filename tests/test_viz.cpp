// The figures, decoded and checked as a person would look at them: the colour bar runs through
// its map, a known deviation draws the line of the expected length and colour at the expected
// place, before and after share one scale, no text leaves the canvas, the same input gives the
// same pixels. Never against a stored PNG.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>

#include "coreg/core/error.hpp"
#include "coreg/viz/figures.hpp"
#include "support/cli.hpp"

namespace coreg {
namespace {
namespace fs = std::filesystem;

class Figures : public test::FolderTest {
 protected:
  cv::Mat read(const std::string& name) const {
    cv::Mat m = cv::imread(path(name), cv::IMREAD_COLOR);
    EXPECT_FALSE(m.empty()) << name;
    return m;
  }
  static Rgb at(const cv::Mat& m, int x, int y) {
    const cv::Vec3b v = m.at<cv::Vec3b>(y, x);
    return {v[2], v[1], v[0]};
  }
};

int nearest_index(ColorMapKind k, const Rgb& c) {
  int best = -1, d_best = 1 << 30;
  for (int i = 0; i < 256; ++i) {
    const Rgb m = colormap(k, i / 255.0);
    const int d = (m.r - c.r) * (m.r - c.r) + (m.g - c.g) * (m.g - c.g) + (m.b - c.b) * (m.b - c.b);
    if (d < d_best) best = i, d_best = d;
  }
  return d_best <= 12 ? best : -1;  // -1: not a colour of the map
}

// A 5 x 5 grid in the plane z = 0, 100 mm apart; every deviation 0 but one.
struct Grid {
  Eigen::Matrix3Xd p = Eigen::Matrix3Xd(3, 25);
  Eigen::Matrix3Xd e = Eigen::Matrix3Xd::Zero(3, 25);
  Grid() {
    for (int i = 0; i < 25; ++i) p.col(i) = Eigen::Vector3d(100.0 * (i % 5), 100.0 * (i / 5), 0);
  }
};

TEST_F(Figures, TheColourBarRunsThroughItsMap) {
  Grid g;
  g.e(1, 7) = 2.0;
  for (const char* name : {"viridis", "turbo", "plasma", "jet"}) {
    FigureStyle st;
    st.colormap = parse_colormap(name);
    MapSettings ms;
    const FigureLayout L = render_map(g.p, g.e, ms, st, path("bar.png"));
    const cv::Mat m = read("bar.png");
    const int x = (L.colorbar.x0 + L.colorbar.x1) / 2;
    int last = -1;
    for (int y = L.colorbar.y1 - 1; y >= L.colorbar.y0; --y) {
      const int i = nearest_index(st.colormap, at(m, x, y));
      ASSERT_GE(i, 0) << name << " y " << y;
      EXPECT_GE(i, last) << name << " y " << y;  // bottom to top: the map in order
      last = i;
    }
    EXPECT_EQ(nearest_index(st.colormap, at(m, x, L.colorbar.y1 - 1)), 0) << name;
    EXPECT_EQ(last, 255) << name;
    EXPECT_EQ(L.range_lo, 0.0);
    EXPECT_EQ(L.range_hi, 2.0);
  }
}

TEST_F(Figures, AKnownDeviationDrawsItsLine) {
  Grid g;
  g.e(1, 7) = 2.0;  // point 7 at (200, 100, 0): y_e = 2 mm
  MapSettings ms;
  ms.view = MapView::XY;
  ms.component = Component::Y;
  ms.scale = 10;  // drawn 20 mm long, along +y
  ms.range = std::make_pair(0.0, 2.0);
  FigureStyle st;
  const FigureLayout L = render_map(g.p, g.e, ms, st, path("line.png"));
  const cv::Mat m = read("line.png");
  // Equal scale in x and y, y up.
  const double k = L.projection(0, 0);
  EXPECT_GT(k, 0);
  EXPECT_DOUBLE_EQ(L.projection(1, 1), -k);
  auto px = [&](const Eigen::Vector3d& p) {
    return Eigen::Vector2d(L.projection * p.homogeneous());
  };
  const Eigen::Vector2d a = px(Eigen::Vector3d(200, 100, 0)), b = px(Eigen::Vector3d(200, 120, 0));
  EXPECT_NEAR((b - a).norm(), 20 * k, 1e-9);
  const Rgb top = colormap(ColorMapKind::Viridis, 1.0);
  for (double t : {0.3, 0.5, 0.7, 0.9}) {
    const Eigen::Vector2d q = a + t * (b - a);
    EXPECT_EQ(at(m, static_cast<int>(std::lround(q.x())), static_cast<int>(std::lround(q.y()))),
              top)
        << "at " << t;
  }
  // Beyond its end and on the other side of the point: no line.
  for (double t : {1.3, -0.5}) {
    const Eigen::Vector2d q = a + t * (b - a);
    EXPECT_FALSE(
        at(m, static_cast<int>(std::lround(q.x())), static_cast<int>(std::lround(q.y()))) == top)
        << "at " << t;
  }
  EXPECT_DOUBLE_EQ(L.scale, 10.0);
  // The scale is printed on the image.
  bool printed = false;
  for (const auto& t : L.texts)
    printed = printed || t.text.find("x 10 (1 mm drawn as 10 mm)") != std::string::npos;
  EXPECT_TRUE(printed);
}

TEST_F(Figures, BeforeAndAfterShareOneScale) {
  Grid g;
  Eigen::Matrix3Xd after = g.e;
  g.e(0, 3) = 1.5;
  after(0, 3) = 0.3;
  MapSettings ms;
  ms.view = MapView::XY;
  ms.component = Component::X;
  ms.range = std::make_pair(0.0, 1.5);
  ms.scale = 20;
  FigureStyle st;
  const FigureLayout a = render_map(g.p, g.e, ms, st, path("before.png"));
  const FigureLayout b = render_map(g.p, after, ms, st, path("after.png"));
  EXPECT_EQ(a.projection, b.projection);
  EXPECT_EQ(a.colorbar.y0, b.colorbar.y0);
  const cv::Mat ma = read("before.png"), mb = read("after.png");
  // The colour bar with its tick labels: the same pixels.
  const cv::Rect bar(a.colorbar.x0 - 2, a.colorbar.y0 - 10, ma.cols - a.colorbar.x0 + 2,
                     a.colorbar.y1 - a.colorbar.y0 + 20);
  EXPECT_EQ(cv::norm(ma(bar), mb(bar), cv::NORM_INF), 0.0);
  // The after line is 0.3 / 1.5 of the before line, in the colour of 0.2 on the map.
  const Eigen::Vector2d p = a.projection * Eigen::Vector3d(300, 0, 0).homogeneous();
  const Eigen::Vector2d q =
      a.projection * Eigen::Vector3d(300 + 0.3 * 20 * 0.5, 0, 0).homogeneous();
  EXPECT_EQ(at(mb, static_cast<int>(std::lround(q.x())), static_cast<int>(std::lround(q.y()))),
            colormap(ColorMapKind::Viridis, 0.2));
  EXPECT_GT(p.x(), 0);
}

TEST_F(Figures, NoTextLeavesTheCanvas) {
  Grid g;
  g.e.setRandom();
  Eigen::Matrix3Xd path3(3, 25);
  for (int i = 0; i < 25; ++i) path3.col(i) = g.p.col(i) + Eigen::Vector3d(0, 0, 10.0 * i);
  for (auto [w, h, dpi] :
       {std::tuple{8.0, 6.0, 150.0}, std::tuple{4.0, 3.0, 100.0}, std::tuple{12.0, 5.0, 72.0}}) {
    FigureStyle st;
    st.width_in = w, st.height_in = h, st.dpi = dpi;
    std::vector<FigureLayout> all;
    for (MapView v : {MapView::XY, MapView::XZ, MapView::Oblique}) {
      MapSettings ms;
      ms.view = v;
      ms.component = Component::Eps;
      ms.title = "eps before compensation";
      all.push_back(render_map(g.p, g.e, ms, st, path("m.png")));
    }
    all.push_back(
        render_per_point(g.e, &g.e, "Deviations per point (Figure 9)", st, path("pp.png")));
    all.push_back(render_boxplot(g.e, &g.e, "Distribution (Figure 10)", st, path("bp.png")));
    all.push_back(render_path(path3, "Measurement path (Figure 7)", st, path("path.png")));
    // And in the pixels: the outermost row and column of every figure are white.
    for (const char* f : {"m.png", "pp.png", "bp.png", "path.png"}) {
      const cv::Mat img = read(f);
      for (int x = 0; x < img.cols; ++x)
        for (int y : {0, img.rows - 1})
          ASSERT_TRUE(at(img, x, y) == (Rgb{255, 255, 255})) << f << " " << x << "," << y;
      for (int y = 0; y < img.rows; ++y)
        for (int x : {0, img.cols - 1})
          ASSERT_TRUE(at(img, x, y) == (Rgb{255, 255, 255})) << f << " " << x << "," << y;
    }
    for (const auto& L : all) {
      EXPECT_EQ(L.width, static_cast<int>(std::lround(w * dpi)));
      for (const auto& t : L.texts)
        EXPECT_TRUE(t.box.inside(L.width, L.height))
            << "'" << t.text << "' at " << t.box.x0 << "," << t.box.y0 << ".." << t.box.x1 << ","
            << t.box.y1 << " in " << L.width << "x" << L.height;
    }
  }
}

TEST_F(Figures, TheSameInputGivesTheSamePixelsAndItsDpi) {
  Grid g;
  g.e(2, 4) = -0.7;
  FigureStyle st;
  st.dpi = 120;
  MapSettings ms;
  ms.view = MapView::Oblique;
  ms.component = Component::Z;
  render_map(g.p, g.e, ms, st, path("a.png"));
  render_map(g.p, g.e, ms, st, path("b.png"));
  const std::string a = test::slurp(path("a.png"));
  EXPECT_EQ(a, test::slurp(path("b.png")));
  // pHYs: pixels per metre = 120 / 0.0254 = 4724, unit 1.
  const auto at_phys = a.find("pHYs");
  ASSERT_NE(at_phys, std::string::npos);
  auto u32 = [&](std::size_t i) {
    return (static_cast<unsigned>(static_cast<unsigned char>(a[i])) << 24) |
           (static_cast<unsigned>(static_cast<unsigned char>(a[i + 1])) << 16) |
           (static_cast<unsigned>(static_cast<unsigned char>(a[i + 2])) << 8) |
           static_cast<unsigned>(static_cast<unsigned char>(a[i + 3]));
  };
  EXPECT_EQ(u32(at_phys + 4), 4724u);
  EXPECT_EQ(u32(at_phys + 8), 4724u);
  EXPECT_EQ(a[at_phys + 12], '\1');
}

// The oblique view names its frame, draws the frame's axes as a triad inside the plot area,
// and sets each axis name beyond its tick labels (the z name used to touch them).
TEST_F(Figures, TheObliqueViewHasItsTriadAndClearLabels) {
  Grid g;
  MapSettings ms;
  ms.view = MapView::Oblique;
  ms.component = Component::Eps;
  const FigureLayout L = render_map(g.p, g.e, ms, FigureStyle(), path("oblique.png"));
  const auto overlap = [](const PixelBox& a, const PixelBox& b) {
    return a.x0 < b.x1 && b.x0 < a.x1 && a.y0 < b.y1 && b.y0 < a.y1;
  };
  int triad = 0;
  bool frame_named = false;
  for (const TextItem& t : L.texts) {
    if (t.text == "x" || t.text == "y" || t.text == "z") {
      ++triad;
      EXPECT_TRUE(t.box.x0 > L.plot.x0 && t.box.x1 < L.plot.x1 && t.box.y0 > L.plot.y0 &&
                  t.box.y1 < L.plot.y1)
          << t.text;
    }
    frame_named = frame_named || t.text.find("frame B_T") != std::string::npos;
    if (t.text.size() < 4 || t.text.substr(t.text.size() - 4) != "(mm)") continue;
    for (const TextItem& o : L.texts) {
      if (&o == &t) continue;
      EXPECT_FALSE(overlap(t.box, o.box)) << "'" << t.text << "' on '" << o.text << "'";
    }
  }
  EXPECT_EQ(triad, 3);
  EXPECT_TRUE(frame_named);
}

// A method off by orders of magnitude must not flatten the others' boxes: the axis spans the
// boxes and whiskers, what lies beyond is counted at the edge.
TEST_F(Figures, OutliersBeyondTheBoxesDoNotFlattenThem) {
  std::vector<double> good, bad;
  for (int i = 0; i <= 100; ++i) good.push_back(1 + i / 100.0);  // 1 .. 2
  bad = good;
  for (int i = 0; i < 5; ++i) bad.push_back(1e6);
  const FigureLayout L = render_box_panels({{"residual (mm)", {{"good", good}, {"bad", bad}}}},
                                           "outliers", FigureStyle(), path("boxes.png"));
  const cv::Mat img = read("boxes.png");
  // The first group's whiskers (1 to 1.25 and 1.75 to 2 mm; the box between is an outline) in
  // its column: a quarter of the axis's 0 to 2 mm, over a fifth of the plot (a few pixels when
  // the axis reached 1e6 mm).
  const int x = L.plot.x0 + (L.plot.x1 - L.plot.x0) / 4;
  int rows = 0;
  for (int y = L.plot.y0; y < L.plot.y1; ++y) {
    const Rgb c = at(img, x, y);
    rows += std::abs(c.r - 31) + std::abs(c.g - 119) + std::abs(c.b - 180) < 60;
  }
  EXPECT_GT(rows, (L.plot.y1 - L.plot.y0) / 5);
  bool counted = false;
  for (const TextItem& t : L.texts) counted = counted || t.text == "5 above";
  EXPECT_TRUE(counted);
}

// ---- field maps ----

// A linear field over a triangle of grid points: linear interpolation over any triangulation
// gives it back exactly, so every pixel inside the hull has a closed-form colour.
struct LinearField {
  Eigen::Matrix3Xd p;
  Eigen::VectorXd v;
  // No point's value on a contour level (a multiple of 0.5): 1.13 to 3.07.
  static double f(double x, double y) { return 1.13 + 0.0097 * x + 0.0041 * y; }
  LinearField() {
    std::vector<Eigen::Vector3d> q;
    for (int i = 0; i <= 2; ++i)
      for (int j = 0; i + j <= 2; ++j) q.emplace_back(100.0 * i, 100.0 * j, 350.0);
    p.resize(3, static_cast<Eigen::Index>(q.size()));
    v.resize(p.cols());
    for (Eigen::Index k = 0; k < p.cols(); ++k) {
      p.col(k) = q[static_cast<std::size_t>(k)];
      v[k] = f(p(0, k), p(1, k));
    }
  }
};

// The B_T x, y a pixel (its centre) shows, from the layout's projection (seen along z).
Eigen::Vector2d shown_at(const FigureLayout& L, int x, int y) {
  const Eigen::Matrix2d A = L.projection.block<2, 2>(0, 0);
  const Eigen::Vector2d b = L.projection.col(3) + L.projection.col(2) * 350.0;
  return A.inverse() * (Eigen::Vector2d(x, y) - b);
}

TEST_F(Figures, TheFieldMapIsTheInterpolatedValuesColour) {
  const LinearField g;
  FieldMapSettings s;
  s.range = std::make_pair(0.0, 4.0);
  const FigureStyle st;
  const FigureLayout L = render_field_map(g.p, g.v, s, st, path("field.png"));
  const cv::Mat img = read("field.png");
  EXPECT_GE(L.triangles, 4u);  // 6 points, a triangle's hull: 4 triangles
  const auto index_of = [&](double value) {
    return static_cast<int>(std::lround(value / 4 * 255));
  };
  const auto pixel = [&](const Eigen::Vector2d& mm) {
    const Eigen::Vector2d q = L.projection * Eigen::Vector4d(mm.x(), mm.y(), 350, 1);
    return cv::Point(static_cast<int>(std::lround(q.x())), static_cast<int>(std::lround(q.y())));
  };
  // At every measured point (inside its ring) and at a quarter of each hull edge: the colour of
  // the linear field's value at that pixel, within one step of the map.
  std::vector<Eigen::Vector2d> probes;
  for (Eigen::Index k = 0; k < g.p.cols(); ++k) probes.emplace_back(g.p(0, k), g.p(1, k));
  probes.emplace_back(50, 0);    // bottom edge
  probes.emplace_back(0, 150);   // left edge
  probes.emplace_back(150, 50);  // the slanted edge
  for (const Eigen::Vector2d& mm : probes) {
    const cv::Point q = pixel(mm);
    const Eigen::Vector2d shown = shown_at(L, q.x, q.y);
    // On the hull's edges a pixel's centre may lie up to half a pixel outside: the field there
    // is the linear one continued.
    const double value = LinearField::f(shown.x(), shown.y());
    const int got = nearest_index(st.colormap, at(img, q.x, q.y));
    EXPECT_NEAR(got, index_of(value), 1) << "at " << mm.transpose() << " mm, pixel " << q;
  }
  // Outside the hull (inside the plot area): the background.
  const cv::Point out = pixel({160, 160});
  EXPECT_EQ(at(img, out.x, out.y), (Rgb{255, 255, 255}));
  // A contour at each tick inside the range: the field's line f = 2 is dark at y = 30 mm (x
  // from the closed form), and 6 pixels away along x the field's colour is back.
  ASSERT_NE(std::find(L.levels.begin(), L.levels.end(), 2.0), L.levels.end());
  const double y = 30, x = (2 - 1.13 - 0.0041 * y) / 0.0097;  // f(x, y) = 2
  const cv::Point on = pixel({x, y});
  bool dark = false;
  for (int dx = -1; dx <= 1; ++dx) {
    const Rgb c = at(img, on.x + dx, on.y);
    dark = dark || (c.r < 120 && c.g < 120 && c.b < 120);
  }
  EXPECT_TRUE(dark) << "no contour line at pixel " << on;
  const Eigen::Vector2d off = shown_at(L, on.x + 6, on.y);
  EXPECT_NEAR(nearest_index(st.colormap, at(img, on.x + 6, on.y)),
              index_of(LinearField::f(off.x(), off.y())), 1);
}

// 200,000 points of the same linear field, too dense to draw each: one a 2 x 2 pixel cell is
// triangulated, and linear interpolation between any of them gives the field back, so a
// wrong point behind a kept index would show as a wrong colour; the subtitle says no rings.
TEST_F(Figures, ADenseFieldIsDrawnFromOnePointACell) {
  const LinearField corners;
  std::vector<Eigen::Vector3d> q;
  for (Eigen::Index k = 0; k < corners.p.cols(); ++k) q.emplace_back(corners.p.col(k));
  std::uint64_t state = 20261222;
  const auto uniform = [&] {  // SplitMix64 to [0, 1)
    std::uint64_t z = (state += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return static_cast<double>((z ^ (z >> 31)) >> 11) * 0x1.0p-53;
  };
  while (q.size() < 200000) {
    const double x = 200 * uniform(), y = 200 * uniform();
    if (x + y <= 200) q.emplace_back(x, y, 350.0);
  }
  Eigen::Matrix3Xd p(3, static_cast<Eigen::Index>(q.size()));
  Eigen::VectorXd v(p.cols());
  for (Eigen::Index k = 0; k < p.cols(); ++k) {
    p.col(k) = q[static_cast<std::size_t>(k)];
    v[k] = LinearField::f(p(0, k), p(1, k));
  }
  FieldMapSettings s;
  s.range = std::make_pair(0.0, 4.0);
  const FigureStyle st;
  const FigureLayout L = render_field_map(p, v, s, st, path("dense.png"));
  const cv::Mat img = read("dense.png");
  EXPECT_LT(L.triangles, q.size());  // every point triangulated would give about 2 a point
  bool said = false;
  for (const TextItem& t : L.texts)
    said = said || t.text.find("too dense for rings") != std::string::npos;
  EXPECT_TRUE(said);
  for (const Eigen::Vector2d& mm : {Eigen::Vector2d(40, 40), Eigen::Vector2d(120, 20),
                                    Eigen::Vector2d(20, 140), Eigen::Vector2d(70, 90)}) {
    const Eigen::Vector2d px = L.projection * Eigen::Vector4d(mm.x(), mm.y(), 350, 1);
    const int x = static_cast<int>(std::lround(px.x())), y = static_cast<int>(std::lround(px.y()));
    const Eigen::Vector2d shown = shown_at(L, x, y);
    EXPECT_NEAR(nearest_index(st.colormap, at(img, x, y)),
                static_cast<int>(std::lround(LinearField::f(shown.x(), shown.y()) / 4 * 255)), 1)
        << "at " << mm.transpose() << " mm";
  }
}

TEST(ZLayers, AGridsLayersAndSlicesOfAGivenThickness) {
  Eigen::Matrix3Xd p(3, 7);
  p << 0, 1, 2, 3, 4, 5, 6,  //
      0, 0, 0, 0, 0, 0, 0,   //
      152, 97, 148, 103, 201, 150, 99;
  const std::vector<ZLayer> layers = z_layers(p, 10);
  ASSERT_EQ(layers.size(), 3u);
  EXPECT_EQ(layers[0].points, (std::vector<Eigen::Index>{1, 3, 6}));
  EXPECT_DOUBLE_EQ(layers[0].z_mm, (97 + 103 + 99) / 3.0);
  EXPECT_EQ(layers[1].points, (std::vector<Eigen::Index>{0, 2, 5}));
  EXPECT_EQ(layers[2].points, (std::vector<Eigen::Index>{4}));
  EXPECT_DOUBLE_EQ(layers[1].z_lo, 148);
  EXPECT_DOUBLE_EQ(layers[1].z_hi, 152);
  // Slices of 60 mm from the lowest point (97): [97, 157) and [157, 217).
  const std::vector<ZLayer> slices = z_layers(p, 10, 60);
  ASSERT_EQ(slices.size(), 2u);
  EXPECT_EQ(slices[0].points, (std::vector<Eigen::Index>{0, 1, 2, 3, 5, 6}));
  EXPECT_DOUBLE_EQ(slices[1].z_lo, 157);
  EXPECT_DOUBLE_EQ(slices[1].z_hi, 217);
}

TEST(BoxStats, QuartilesAndWhiskersByHand) {
  // 1..9: type-7 quartiles 3, 5, 7; IQR 4; fences -3 and 13; 100 lies beyond.
  const BoxStats b = box_stats({9, 1, 8, 2, 7, 3, 6, 4, 5, 100});
  // With 100 the sample is 1..9, 100 (n = 10): q1 = 3.25, median 5.5, q3 = 7.75.
  EXPECT_DOUBLE_EQ(b.q1, 3.25);
  EXPECT_DOUBLE_EQ(b.median, 5.5);
  EXPECT_DOUBLE_EQ(b.q3, 7.75);
  EXPECT_DOUBLE_EQ(b.whisker_lo, 1);
  EXPECT_DOUBLE_EQ(b.whisker_hi, 9);
  ASSERT_EQ(b.outliers.size(), 1u);
  EXPECT_EQ(b.outliers[0], 100);
}

TEST(Maps, AnInvisibleComponentIsRefused) {
  Grid g;
  MapSettings ms;
  ms.view = MapView::YZ;
  ms.component = Component::X;
  EXPECT_THROW(render_map(g.p, g.e, ms, {}, "/nonexistent/x.png"), InputError);
  EXPECT_FALSE(visible_in(Component::Z, MapView::XY));
  EXPECT_TRUE(visible_in(Component::Z, MapView::Oblique));
}

}  // namespace
}  // namespace coreg
