// coreg's global registration on issue 28's crop trials (tests/support/kinect_crops.hpp): writes
// each trial's clouds (PCD, metres) and truth into DIR for bench/open3d_global.py, then times
// coreg on the same files, reading included, and prints one line per trial.
//
//     global_vs_open3d FRAME.pcd DIR TRIALS
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <string>

#include "coreg/io/point_file.hpp"
#include "coreg/registration/global.hpp"
#include "coreg/registration/validation.hpp"
#include "support/kinect_crops.hpp"

namespace {

coreg::PointReadOptions metres() {
  coreg::PointReadOptions ro;
  ro.unit_to_mm = 1000;
  ro.unit_given = true;
  ro.drop_nonfinite = true;
  return ro;
}

// The trial's files: source, target (metres) and the truth's 16 entries (mm).
void write_trial(const coreg::test::CropTrial& c, const std::string& stem) {
  coreg::PointSet s, t;
  s.xyz = c.source;
  t.xyz = c.target;
  coreg::write_points(stem + "_source.pcd", s, coreg::PointFileFormat::Pcd, 1000, "crop trial");
  coreg::write_points(stem + "_target.pcd", t, coreg::PointFileFormat::Pcd, 1000, "crop trial");
  std::ofstream f(stem + "_truth.txt");
  f << std::setprecision(17) << c.T_target_source.matrix() << '\n';
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: global_vs_open3d FRAME.pcd DIR TRIALS\n");
    return 2;
  }
  const std::string dir = argv[2];
  const int trials = std::stoi(argv[3]);
  const Eigen::Matrix3Xd frame = coreg::read_points(argv[1], metres()).xyz;
  for (int seed = 1; seed <= trials; ++seed)
    write_trial(coreg::test::crop_trial(frame, 0.7, static_cast<std::uint64_t>(seed)),
                dir + "/trial" + std::to_string(seed));
  for (int seed = 1; seed <= trials; ++seed) {
    const std::string stem = dir + "/trial" + std::to_string(seed);
    const auto t0 = std::chrono::steady_clock::now();
    const Eigen::Matrix3Xd s = coreg::read_points(stem + "_source.pcd", metres()).xyz;
    const Eigen::Matrix3Xd t = coreg::read_points(stem + "_target.pcd", metres()).xyz;
    const coreg::GlobalResult r = coreg::register_global(s, t, coreg::GlobalSettings{});
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const coreg::test::CropTrial truth = coreg::test::crop_trial(frame, 0.7, static_cast<std::uint64_t>(seed));
    const coreg::TransformError e = coreg::transform_error(r.T_target_source, truth.T_target_source);
    const bool ok = r.usable() && e.rotation_deg < 0.5 && e.translation_mm < 10;
    std::printf("coreg %d %d %.4f %.3f %.3f\n", seed, ok ? 1 : 0, e.rotation_deg, e.translation_mm,
                seconds);
  }
  return 0;
}
