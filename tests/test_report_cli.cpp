// coreg map and coreg report end to end on the shipped paper cell: the files they promise, an
// HTML page that refers only to files that exist and holds the numbers of both tables.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <array>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <regex>
#include <set>
#include <sstream>

#include "coreg/core/error.hpp"
#include "coreg/io/transform_file.hpp"
#include "coreg/jobs/maps.hpp"
#include "support/cli.hpp"

namespace coreg {
namespace {
namespace fs = std::filesystem;

class ReportCli : public test::FolderTest {
 protected:
  void SetUp() override {
    test::FolderTest::SetUp();
    const std::string d = std::string(COREG_SOURCE_DIR) + "/datasets/paper-cell/";
    const auto r = coreg("compensate --tool " + d + "tool.csv --workpiece " + d +
                         "workpiece.csv --tool-base " + d + "tool_base.json --workpiece-base " + d +
                         "workpiece_base.json --method icp --reject median:3 --json comp.json");
    ASSERT_EQ(r.code, 0) << r.err;
    plan_ = d + "plan.csv";
  }
  std::string plan_;
};

std::string fixed4(double v) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(4) << v;
  return o.str();
}

TEST_F(ReportCli, TheReportHoldsBothTablesAndOnlyExistingFiles) {
  const auto r = coreg("report --compensation comp.json --plan '" + plan_ + "' -o rep");
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string html = test::slurp(path("rep/index.html"));
  const std::regex ref("(src|href)='([^']+)'");
  std::size_t refs = 0;
  for (auto it = std::sregex_iterator(html.begin(), html.end(), ref); it != std::sregex_iterator();
       ++it) {
    const std::string f = (*it)[2];
    if (f[0] == '#') {  // the navigation: every link has its section
      EXPECT_NE(html.find("id=" + f.substr(1) + ">"), std::string::npos) << f;
      continue;
    }
    EXPECT_EQ(f.find("://"), std::string::npos) << f;  // nothing from the network
    EXPECT_TRUE(exists("rep/" + f)) << f;
    ++refs;
  }
  // 26 lines maps; per component the field's overview before and after and 9 layers x 3; per
  // point, box plot, path.
  EXPECT_EQ(refs, 26u + 4u * (2u + 27u) + 3u);
  std::size_t folded = 0;
  for (std::size_t at = html.find("<details>"); at != std::string::npos;
       at = html.find("<details>", at + 1))
    ++folded;
  EXPECT_EQ(folded, 4u);  // each component's layers folded under its overview
  const auto j = nlohmann::json::parse(test::slurp(path("comp.json")));
  for (const char* table : {"before", "after"})
    for (const char* c : {"x", "y", "z", "eps"})
      for (const char* k : {"mean", "min", "max", "std"})
        EXPECT_NE(html.find(">" + fixed4(j[table][c][k].get<double>()) + "<"), std::string::npos)
            << table << " " << c << " " << k;
  // The paper's values beside them, T_C in all its forms, and how it was made.
  EXPECT_NE(html.find("-5.8465"), std::string::npos);
  EXPECT_NE(html.find("0.3905"), std::string::npos);
  EXPECT_NE(html.find(fixed4(j["T_C"]["translation_mm"][0].get<double>())), std::string::npos);
  // T_C's uncertainty as the compensation JSON gives it.
  EXPECT_NE(html.find("the rotation is within " +
                      fixed4(j["T_C_uncertainty"]["bootstrap"]["rotation_deg"].get<double>())),
            std::string::npos);
  EXPECT_NE(
      html.find("translation (" + fixed4(j["T_C_uncertainty"]["std_deg_mm"][3].get<double>())),
      std::string::npos);
  // Fitting and held-out figures, each said to be what it is.
  EXPECT_NE(html.find("These are figures on the fitting points."), std::string::npos);
  EXPECT_NE(html.find("Held-out points: e' of each pair with C fitted without its fold (5 folds"),
            std::string::npos);
  EXPECT_NE(html.find(">" + fixed4(j["held_out"]["stats"]["eps"]["mean"].get<double>()) + "<"),
            std::string::npos);
  // The held-out table stands beside coreg's fitting points, not beside the paper's Table 2.
  const std::string held = html.substr(html.find("id=held-out"));
  EXPECT_EQ(held.find("Wagner et al., Table 2"), std::string::npos);
  EXPECT_NE(held.find("fitting points (Table 2)"), std::string::npos);
  EXPECT_NE(html.find("KUKA X, Y, Z, A, B, C"), std::string::npos);
  EXPECT_NE(html.find("coreg report --compensation comp.json"), std::string::npos);
  EXPECT_NE(html.find("coreg compensate"), std::string::npos);
}

std::string text_of(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// map and report read the per-pair array as it is parsed, never as a tree; the reference is the
// whole document parsed into one tree.
TEST_F(ReportCli, PointsReadAsParsedAreThoseOfTheWholeTree) {
  const nlohmann::json whole = nlohmann::json::parse(text_of(path("comp.json")));
  const PointResults tree = point_results(whole, path("comp.json"));
  const PointResults streamed = read_point_results(path("comp.json"));
  ASSERT_EQ(streamed.ids.size(), whole["points"].size());
  EXPECT_EQ(streamed.ids, tree.ids);
  EXPECT_EQ(streamed.p, tree.p);
  EXPECT_EQ(streamed.e, tree.e);
  EXPECT_EQ(streamed.e_after, tree.e_after);
  EXPECT_EQ(streamed.inlier, tree.inlier);
  EXPECT_TRUE(streamed.has_after);
  nlohmann::json rest = whole;
  rest["points"] = nlohmann::json::array();
  EXPECT_EQ(streamed.json, rest);
  EXPECT_EQ(read_transform(path("comp.json"), "C_B_T").matrix(),
            transform_from_json(whole["C_B_T"], "C_B_T").matrix());
  // A bad element is named by its index, as the tree's reader names it.
  nlohmann::json bad = whole;
  bad["points"][3]["e_mm"][1] = "0.5";
  write("bad.json", bad.dump(1));
  try {
    read_point_results(path("bad.json"));
    FAIL() << "a string as a deviation was read";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(path("bad.json") + ": points[3].e_mm"), std::string::npos)
        << e.what();
  }
}

// The field maps of the shipped cell: its 9 layers, each before, after and after on its own
// range; the plot area mostly the field (not dots on white); after on its own range spreads
// e' over the colour map (its structure), after on the shared range crowds it at the bottom.
TEST_F(ReportCli, FieldMapsShowEveryLayerFilledAndTheAfterStructure) {
  const auto r = coreg("map --compensation comp.json --kind field --component eps -o field");
  ASSERT_EQ(r.code, 0) << r.err;
  MapOptions o;
  o.kind = "field";
  o.components = "eps";
  fs::create_directories(path("again"));  // the library's run, for the layouts of the same maps
  const std::vector<MapFile> maps =
      draw_maps(read_point_results(path("comp.json")), o, path("again"));
  ASSERT_EQ(maps.size(), 29u);  // the overview before and after, 9 layers x (before, after, own)
  EXPECT_EQ(maps[0].file, "field_eps_overview_before.png");
  EXPECT_EQ(maps[0].layout.triangles, [&] {  // every layer's triangles, on one page
    std::size_t n = 0;
    for (std::size_t k = 2; k < maps.size(); k += 3) n += maps[k].layout.triangles;
    return n;
  }());
  std::set<std::string> layers;
  for (const MapFile& m : maps) {
    ASSERT_TRUE(fs::exists(path("field/" + m.file))) << m.file;
    EXPECT_NE(m.file.find("field"), std::string::npos);
    if (m.file.find("_layer") != std::string::npos)
      layers.insert(m.file.substr(0, m.file.find("_z")));
  }
  EXPECT_EQ(layers.size(), 9u);
  // The share of the plot area in colours of the map, and how many of its 256 steps appear.
  std::map<std::array<unsigned char, 3>, int> step_of;  // BGR -> the step, the first one
  for (int i = 255; i >= 0; --i) {
    const Rgb c = colormap(ColorMapKind::Viridis, i / 255.0);
    step_of[{c.b, c.g, c.r}] = i;
  }
  const auto look = [&](const MapFile& m, double& filled, std::size_t& steps) {
    const cv::Mat img = cv::imread(path("field/" + m.file), cv::IMREAD_COLOR);
    const PixelBox& b = m.layout.plot;
    std::set<int> seen;
    std::size_t in_map = 0, all = 0;
    for (int y = b.y0 + 2; y < b.y1 - 2; ++y)
      for (int x = b.x0 + 2; x < b.x1 - 2; ++x, ++all) {
        const cv::Vec3b v = img.at<cv::Vec3b>(y, x);
        if (const auto it = step_of.find({v[0], v[1], v[2]}); it != step_of.end())
          ++in_map, seen.insert(it->second);
      }
    filled = static_cast<double>(in_map) / static_cast<double>(all);
    steps = seen.size();
  };
  for (std::size_t k = 2; k < maps.size(); k += 3) {
    double filled_before, filled_after, filled_own;
    std::size_t steps_before, steps_after, steps_own;
    look(maps[k], filled_before, steps_before);
    look(maps[k + 1], filled_after, steps_after);
    look(maps[k + 2], filled_own, steps_own);
    EXPECT_GT(filled_before, 0.5) << maps[k].file;
    EXPECT_GT(filled_own, 0.5) << maps[k + 2].file;
    EXPECT_GE(steps_own, 3 * steps_after)
        << maps[k + 2].file << ": " << steps_own << " vs " << steps_after << " colour steps";
  }
}

// The page as a browser lays it out, at 1,400 and 800 px: no horizontal overflow, every image
// loaded, nothing past the window (scripts/check-report-layout.py, headless Chromium).
TEST_F(ReportCli, ThePageFitsTheWindowInABrowser) {
  if (std::system("command -v chromium >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "chromium is not installed (apt-get install -y chromium): layout not checked";
  const auto r = coreg("report --compensation comp.json --plan '" + plan_ + "' -o rep");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto check =
      test::run("/usr/bin/python3",
                std::string(COREG_SOURCE_DIR) + "/scripts/check-report-layout.py rep", dir_);
  EXPECT_EQ(check.code, 0) << check.out << check.err;
  EXPECT_NE(check.out.find("1400 px: ok"), std::string::npos) << check.out;
  EXPECT_NE(check.out.find("800 px: ok"), std::string::npos) << check.out;
}

TEST_F(ReportCli, MapsComeInBeforeAfterPairs) {
  auto r = coreg("map --compensation comp.json --view xy,3d --component y,eps -o maps");
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* f : {"map_y_e_xy_before.png", "map_y_e_xy_after.png", "map_eps_3d_before.png",
                        "map_eps_3d_after.png", "map_y_e_3d_after.png", "map_eps_xy_after.png"})
    EXPECT_TRUE(exists(std::string("maps/") + f)) << f;
  // An analysis has no after.
  const std::string d = std::string(COREG_SOURCE_DIR) + "/datasets/paper-cell/";
  r = coreg("analyze --tool " + d + "tool.csv --workpiece " + d + "workpiece.csv --tool-base " + d +
            "tool_base.json --json an.json");
  ASSERT_EQ(r.code, 0) << r.err;
  r = coreg("map --analysis an.json --view yz --component z -o amaps");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(exists("amaps/map_z_e_yz_before.png"));
  EXPECT_FALSE(exists("amaps/map_z_e_yz_after.png"));
}

// Lines maps a layer at a time: two layers on the same xy square, their points apart. The
// stacked xy map has ink at both layers' points; each layer's own map at its points only, on
// the whole's colour range and line scale, its layer named.
class LinesMaps : public test::FolderTest {};

TEST_F(LinesMaps, EachLayerAloneShowsOnlyItsPoints) {
  nlohmann::json points = nlohmann::json::array();
  const double layer1[5][2] = {{0, 0}, {100, 0}, {0, 100}, {100, 100}, {50, 50}};
  const double layer2[4][2] = {{50, 0}, {0, 50}, {100, 50}, {50, 100}};
  int id = 0;
  const auto add = [&](const double(&xy)[2], double z, double ey) {
    points.push_back({{"id", std::to_string(++id)},
                      {"p_T_mm", {xy[0], xy[1], z}},
                      {"e_mm", {0.0, ey, 0.0}},
                      {"e_after_mm", {0.0, ey / 4, 0.0}}});
  };
  for (const auto& xy : layer1) add(xy, 0.0, 1.0);
  for (const auto& xy : layer2) add(xy, 200.0, 3.0);
  const PointResults r = point_results({{"points", points}}, "two-layers");
  MapOptions o;
  o.views = "xy";
  o.components = "y";
  const std::vector<MapFile> whole = draw_maps(r, o, dir_);
  o.per_layer = true;
  const std::vector<MapFile> layers = draw_maps(r, o, dir_);
  ASSERT_EQ(whole.size(), 2u);
  ASSERT_EQ(layers.size(), 4u);
  EXPECT_EQ(layers[0].file, "map_y_e_xy_layer1_z0_before.png");
  EXPECT_EQ(layers[3].file, "map_y_e_xy_layer2_z200_after.png");
  EXPECT_NE(layers[2].title.find("layer 2 of 2, z = 200 mm"), std::string::npos) << layers[2].title;
  for (const MapFile& m : layers) {
    EXPECT_EQ(m.layout.scale, whole[0].layout.scale) << m.file;
    EXPECT_EQ(m.layout.range_hi, 3.0) << m.file;
  }
  // Ink (anything but white) within 1 px of where a point is drawn.
  const auto ink_at = [&](const MapFile& m, const double(&xy)[2], double z) {
    const cv::Mat img = cv::imread(path(m.file), cv::IMREAD_COLOR);
    const Eigen::Vector2d px = m.layout.projection * Eigen::Vector4d(xy[0], xy[1], z, 1);
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const cv::Vec3b v = img.at<cv::Vec3b>(static_cast<int>(std::lround(px.y())) + dy,
                                              static_cast<int>(std::lround(px.x())) + dx);
        if (v[0] < 250 || v[1] < 250 || v[2] < 250) return true;
      }
    return false;
  };
  for (const auto& xy : layer1) {
    EXPECT_TRUE(ink_at(whole[0], xy, 0));
    EXPECT_TRUE(ink_at(layers[0], xy, 0));
  }
  for (const auto& xy : layer2) {
    EXPECT_TRUE(ink_at(whole[0], xy, 200));
    EXPECT_FALSE(ink_at(layers[0], xy, 200)) << "layer 2's point at " << xy[0] << ", " << xy[1];
    EXPECT_TRUE(ink_at(layers[2], xy, 200));
  }
  for (const auto& xy : layer1) EXPECT_FALSE(ink_at(layers[2], xy, 0));
}

TEST_F(ReportCli, LinesMapsOneLayerAtATimeOnTheShippedCell) {
  const auto r = coreg("map --compensation comp.json --view xy --component eps --per-layer -o l");
  ASSERT_EQ(r.code, 0) << r.err;
  MapOptions o;
  o.views = "xy";
  o.components = "eps";
  o.per_layer = true;
  const std::vector<MapFile> maps = draw_maps(read_point_results(path("comp.json")), o, "l", false);
  ASSERT_EQ(maps.size(), 18u);  // 9 layers, before and after
  std::size_t points = 0;
  const std::regex count(", ([0-9]+) points$");
  for (std::size_t k = 0; k < maps.size(); ++k) {
    EXPECT_TRUE(exists("l/" + maps[k].file)) << maps[k].file;
    std::smatch m;
    ASSERT_TRUE(std::regex_search(maps[k].title, m, count)) << maps[k].title;
    if (k % 2 == 0) points += std::stoul(m[1]);
  }
  EXPECT_EQ(points, nlohmann::json::parse(test::slurp(path("comp.json")))["points"].size());
  const auto field = coreg("map --compensation comp.json --kind field --per-layer -o f");
  EXPECT_EQ(field.code, 2);
  EXPECT_NE(field.err.find("--per-layer: field maps are drawn a layer at a time"),
            std::string::npos)
      << field.err;
}

TEST_F(ReportCli, BadRequestsAreNamed) {
  auto r = coreg("map --compensation comp.json --view yz --component x -o m");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("the x_e lines are perpendicular to that view"), std::string::npos) << r.err;
  r = coreg("map --compensation comp.json --view xz,xy --component z -o m2");
  EXPECT_EQ(r.code, 2);
  EXPECT_FALSE(fs::exists(path("m2/map_z_e_xz_before.png")));  // nothing drawn before the error
  r = coreg("map --compensation comp.json --range 5:1 -o m");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--range '5:1'"), std::string::npos) << r.err;
  r = coreg("map --compensation comp.json --size 8 -o m");
  EXPECT_EQ(r.code, 2);
  write("old.json", R"({"T_C": {}})");
  r = coreg("report --compensation old.json -o rep");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("old.json: field 'points': missing"), std::string::npos) << r.err;
  EXPECT_FALSE(exists("rep/index.html"));
}

}  // namespace
}  // namespace coreg
