#pragma once
// The paper's figures as PNG (Figures 7 to 10): accuracy maps with a colour bar, deviations per
// point, box-and-whisker diagrams and the measurement path. Rendered with OpenCV, text with its
// freetype module and a DejaVu font; the same input gives the same pixels. Every renderer
// returns what it drew where (FigureLayout), for tests and reports.
#include <Eigen/Core>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace coreg {

enum class ColorMapKind { Viridis, Turbo, Plasma, Jet };
/// "viridis", "turbo", "plasma", "jet"; throws InputError otherwise.
ColorMapKind parse_colormap(const std::string& name);
std::string colormap_name(ColorMapKind k);

struct Rgb {
  unsigned char r = 0, g = 0, b = 0;
  bool operator==(const Rgb& o) const { return r == o.r && g == o.g && b == o.b; }
};
/// The colour map at t in [0, 1] (clamped), from OpenCV's 256-entry tables.
Rgb colormap(ColorMapKind k, double t);

struct FigureStyle {
  double width_in = 8, height_in = 6;  ///< figure size (inches)
  double dpi = 150;                    ///< pixels per inch; text and lines scale with it
  ColorMapKind colormap = ColorMapKind::Viridis;
  std::string font = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";
  int width_px() const;
  int height_px() const;
};

struct PixelBox {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;  ///< [x0, x1) x [y0, y1)
  bool inside(int w, int h) const { return x0 >= 0 && y0 >= 0 && x1 <= w && y1 <= h; }
};
struct TextItem {
  std::string text;
  PixelBox box;
};

struct FigureLayout {
  int width = 0, height = 0;
  std::vector<TextItem> texts;        ///< every text drawn, with its box
  PixelBox plot;                      ///< the (first) plot area
  PixelBox colorbar;                  ///< empty when the figure has none
  double range_lo = 0, range_hi = 0;  ///< colour scale (mm, or point index for the path)
  double scale = 0;                   ///< accuracy maps: drawn length = deviation x scale
  /// Accuracy maps: pixel = projection * (x, y, z, 1) (B_T mm -> pixels).
  Eigen::Matrix<double, 2, 4> projection = Eigen::Matrix<double, 2, 4>::Zero();
  /// Field maps: the contour levels drawn (mm) and the triangles the field was drawn over.
  std::vector<double> levels;
  std::size_t triangles = 0;
};

enum class MapView { XY, XZ, YZ, Oblique };
enum class Component { X, Y, Z, Eps };
MapView parse_view(const std::string& s);         ///< xy, xz, yz, 3d
Component parse_component(const std::string& s);  ///< x, y, z, eps
std::string view_name(MapView v);
std::string component_name(Component c);  ///< "x_e", "y_e", "z_e", "eps"
/// Whether a component's line can be seen in a view (x_e is not, looking along x in yz).
bool visible_in(Component c, MapView v);

struct MapSettings {
  MapView view = MapView::XY;
  Component component = Component::Y;
  std::string title;                               ///< e.g. "y_e before compensation"
  std::optional<std::pair<double, double>> range;  ///< colour range (mm); default 0 .. max |value|
  double scale = 0;    ///< drawn length per deviation; 0 picks a round factor
  bool after = false;  ///< residuals after compensation: labels read x'_e, ..., eps'
  /// The points' part of the whole, e.g. "layer 2 of 9, z = 350 mm, 57 points" (it then says
  /// how many points, instead of the subtitle's count).
  std::string layer;
};

/// The value a point is coloured by: |e_c| for a component, |e| for eps.
Eigen::VectorXd map_values(const Eigen::Matrix3Xd& e, Component c);
/// A round scale factor (1, 2, 5 x 10^k) that draws the largest deviation about 1/12 of the
/// points' extent in the view.
double auto_map_scale(const Eigen::Matrix3Xd& points, const Eigen::Matrix3Xd& e, Component c,
                      MapView v);

/// Figure 8: the points (B_T, mm) with a line along the deviation component e (3xN, mm),
/// length deviation x scale, coloured by the heat map of the absolute value, with a colour bar
/// in mm. Throws InputError when the component cannot be seen in the view.
FigureLayout render_map(const Eigen::Matrix3Xd& points, const Eigen::Matrix3Xd& e,
                        const MapSettings& s, const FigureStyle& style, const std::string& png);

/// The layers of a measured grid along z (B_T): sorted by z, a layer ends where the next point
/// lies more than `tolerance_mm` above the last (a grid's layers stay apart although each point
/// was measured off its planned z); with `slice_mm` > 0, slices of that thickness from the
/// lowest point instead (for points not on a grid). Empty slices are left out.
struct ZLayer {
  double z_mm = 0;                  ///< the mean z of its points
  double z_lo = 0, z_hi = 0;        ///< its points' extent (a slice: its bounds)
  std::vector<Eigen::Index> points;  ///< in the order of the input
};
std::vector<ZLayer> z_layers(const Eigen::Matrix3Xd& points, double tolerance_mm,
                             double slice_mm = 0);

struct FieldMapSettings {
  Component component = Component::Eps;
  std::string title;                               ///< e.g. "eps before compensation"
  std::string layer;                               ///< e.g. "layer z = 350 mm, 57 points"
  std::optional<std::pair<double, double>> range;  ///< colour range (mm); default 0 .. max value
  bool after = false;  ///< residuals after compensation: labels read x'_e, ..., eps'
};
/// A heat map of one layer's accuracy field (frame B_T, seen along z): the values at the
/// layer's points linearly interpolated over the Delaunay triangulation of their x, y (OpenCV's
/// Subdiv2D), nothing drawn outside their convex hull, contour lines at the colour bar's ticks
/// with their values, each measured point a ring (its centre pixel shows the field) while they
/// stand apart (at most one a 400 px² of the canvas), a colour bar in mm. Of the points in one
/// cell of a 2 x 2 pixel grid only the first given is drawn (the picture cannot show more; a
/// million points triangulate as fast as the pixels allow), the colour range over them all.
/// InputError when the points and values differ in number or are fewer than 3.
FigureLayout render_field_map(const Eigen::Matrix3Xd& points, const Eigen::VectorXd& values,
                              const FieldMapSettings& s, const FigureStyle& style,
                              const std::string& png);

/// Every layer's field as small multiples on one range (`s.range`, default 0 .. the largest
/// value), in z order, each panel seen along z on one scale and extent, its contours unlabelled,
/// one colour bar, each panel's points thinned as render_field_map's (its small panels thin
/// more). `values`: one per point of `points`, which the layers index into.
FigureLayout render_field_overview(const Eigen::Matrix3Xd& points, const Eigen::VectorXd& values,
                                   const std::vector<ZLayer>& layers, const FieldMapSettings& s,
                                   const FigureStyle& style, const std::string& png);

/// Figure 9: x_e, y_e, z_e and eps against the point index, before and (if given) after.
FigureLayout render_per_point(const Eigen::Matrix3Xd& before, const Eigen::Matrix3Xd* after,
                              const std::string& title, const FigureStyle& style,
                              const std::string& png);

/// Quartiles by linear interpolation between order statistics (Hyndman-Fan type 7).
struct BoxStats {
  double q1 = 0, median = 0, q3 = 0;
  double whisker_lo = 0, whisker_hi = 0;  ///< the extreme data within 1.5 IQR of the box
  std::vector<double> outliers;
};
BoxStats box_stats(std::vector<double> v);

/// Figure 10: one box per component (x_e, y_e, z_e, eps), before and (if given) after.
FigureLayout render_boxplot(const Eigen::Matrix3Xd& before, const Eigen::Matrix3Xd* after,
                            const std::string& title, const FigureStyle& style,
                            const std::string& png);

/// Figure 7: the plan's points (B_T, mm) in path order, an oblique view, start and end marked.
FigureLayout render_path(const Eigen::Matrix3Xd& points, const std::string& title,
                         const FigureStyle& style, const std::string& png);

struct CloudMapSettings {
  MapView view = MapView::XY;
  std::string title;                               ///< e.g. "Distance to the target after icp"
  std::string value_label = "distance (mm)";       ///< the colour bar's label
  std::optional<std::pair<double, double>> range;  ///< colour range; default 0 .. max value
};

/// A point cloud (mm) seen along a view, each point a dot coloured by its value (e.g. the
/// distance to a registration target), largest on top, equal scale, with a colour bar.
FigureLayout render_cloud_map(const Eigen::Matrix3Xd& points, const Eigen::VectorXd& values,
                              const CloudMapSettings& s, const FigureStyle& style,
                              const std::string& png);

/// Box plots of named groups of values, in panels stacked one above the other (e.g. residuals
/// and errors against truth per method). A group without values draws "n/a".
struct BoxGroup {
  std::string label;
  std::vector<double> values;
};
struct BoxPanel {
  std::string ylabel;  ///< with its unit, e.g. "held-out residual (mm)"
  std::vector<BoxGroup> groups;
};
FigureLayout render_box_panels(const std::vector<BoxPanel>& panels, const std::string& title,
                               const FigureStyle& style, const std::string& png);

}  // namespace coreg
