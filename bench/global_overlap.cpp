// The success rule of coreg's global registration on issue 28's crop trials at several
// overlaps (tests/support/kinect_crops.hpp): every run is either within 0.5 deg and 10 mm of
// the truth or refused (no usable transform, or an ill-conditioned one: exit 3 from the
// command); none is a confident wrong answer. One line per trial, then a line per overlap.
//
//     global_overlap FRAME.pcd TRIALS [OVERLAP ...]      (default overlaps 0.7 0.5 0.3 0.15)
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_types.h>

#include "coreg/io/point_file.hpp"
#include "coreg/registration/determinacy.hpp"
#include "coreg/registration/global.hpp"
#include "coreg/registration/validation.hpp"
#include "support/kinect_crops.hpp"

namespace {

// The share of the source points moved by T within `d` mm of the target, for each d.
std::vector<double> shares_within(const Eigen::Matrix3Xd& s, const Eigen::Matrix3Xd& t,
                                  const Eigen::Isometry3d& T, const std::vector<double>& ds) {
  const Eigen::Vector3d c = t.rowwise().mean();
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  for (Eigen::Index i = 0; i < t.cols(); ++i) {
    const Eigen::Vector3f p = (t.col(i) - c).cast<float>();
    cloud->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
  }
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(cloud);
  std::vector<double> n(ds.size(), 0);
  pcl::Indices k(1);
  std::vector<float> d2(1);
  for (Eigen::Index i = 0; i < s.cols(); i += 4) {
    const Eigen::Vector3f p = (T * s.col(i) - c).cast<float>();
    tree.nearestKSearch(pcl::PointXYZ(p.x(), p.y(), p.z()), 1, k, d2);
    for (std::size_t j = 0; j < ds.size(); ++j) n[j] += std::sqrt(d2[0]) <= ds[j];
  }
  for (double& v : n) v /= std::ceil(static_cast<double>(s.cols()) / 4);
  return n;
}

struct Tally {
  int right = 0, refused = 0, wrong = 0;
};

// One trial's line: right, refused or wrong, the error, and what the run said of itself.
void run_trial(const Eigen::Matrix3Xd& frame, double overlap, std::uint64_t seed, Tally& t) {
  const coreg::test::CropTrial c = coreg::test::crop_trial(frame, overlap, seed);
  const auto t0 = std::chrono::steady_clock::now();
  const coreg::GlobalResult r = coreg::register_global(c.source, c.target, coreg::GlobalSettings{});
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const coreg::TransformError e = coreg::transform_error(r.T_target_source, c.T_target_source);
  const bool refused = !r.usable() || r.posedness.ill_conditioned;
  const bool right = e.rotation_deg < 0.5 && e.translation_mm < 10;
  const char* verdict = refused ? "refused" : right ? "right" : "WRONG";
  (refused ? t.refused : right ? t.right : t.wrong)++;
  double weakest = 1;
  for (const auto& m : r.posedness.surfaces.motions) weakest = std::min(weakest, m.constraint);
  const coreg::TransformError ec = coreg::transform_error(r.T_coarse, c.T_target_source);
  const auto truth = shares_within(c.source, c.target, c.T_target_source, {3});
  // What the truth's own overlap leaves free: the surfaces there, whatever was found.
  const auto at_truth = coreg::assess_surface_determinacy(c.T_target_source * c.source, {},
                                                          c.target, coreg::PosednessPolicy{}, 0);
  const double truth_weakest = at_truth.motions.empty() ? -1 : at_truth.motions[0].constraint;
  std::printf("%.2f %2llu %-7s rot %7.3f deg trans %7.2f mm | coarse %6.2f deg %6.1f mm | "
              "overlap %.3f (truth within 3 mm %.3f) | weakest %.3f (at the truth %.3f) | "
              "support %zu, runner-up %zu | cross-check %.1f mm | %.2f s %s\n",
              overlap, static_cast<unsigned long long>(seed), verdict, e.rotation_deg,
              e.translation_mm, ec.rotation_deg, ec.translation_mm, r.overlap_fraction,
              truth[0], weakest, truth_weakest, r.winner_support, r.runner_up_support,
              r.cross_check_mm, seconds,
              refused ? (r.usable() ? r.posedness.message : r.detail).substr(0, 100).c_str() : "");
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: global_overlap FRAME.pcd TRIALS [OVERLAP ...]\n");
    return 2;
  }
  coreg::PointReadOptions ro;
  ro.unit_to_mm = 1000;
  ro.unit_given = true;
  ro.drop_nonfinite = true;
  const Eigen::Matrix3Xd frame = coreg::read_points(argv[1], ro).xyz;
  const int trials = std::stoi(argv[2]);
  std::vector<double> overlaps;
  for (int i = 3; i < argc; ++i) overlaps.push_back(std::stod(argv[i]));
  if (overlaps.empty()) overlaps = {0.7, 0.5, 0.3, 0.15};
  for (const double overlap : overlaps) {
    Tally t;
    for (int seed = 1; seed <= trials; ++seed)
      run_trial(frame, overlap, static_cast<std::uint64_t>(seed), t);
    std::printf("overlap %.2f: %d right, %d refused, %d wrong of %d\n", overlap, t.right,
                t.refused, t.wrong, trials);
  }
  return 0;
}
