// Global registration (global.hpp) against the known truth of issue 28's crop trials: two
// overlapping crops (70 %) of a real Kinect frame, the source turned by a uniform random
// rotation and shifted 1 m, 1 mm noise (support/kinect_crops.hpp).
#include <gtest/gtest.h>

#include <filesystem>
#include <iostream>
#include <string>

#include "coreg/core/error.hpp"
#include "coreg/io/point_file.hpp"
#include "coreg/registration/global.hpp"
#include "coreg/registration/validation.hpp"
#include "support/kinect_crops.hpp"

namespace coreg {
namespace {

const std::string kFrame =
    std::string(COREG_SHARED_DATASETS) + "/pcl/kinect_frame_20121214T142255.814212.pcd";

// The frame in mm, read once for every test.
const Eigen::Matrix3Xd& frame() {
  static const Eigen::Matrix3Xd f = [] {
    PointReadOptions ro;
    ro.unit_to_mm = 1000;  // PCL's clouds are in metres
    ro.unit_given = true;
    ro.drop_nonfinite = true;  // an organised frame marks missing depth by NaN
    return read_points(kFrame, ro).xyz;
  }();
  return f;
}

#define REQUIRE_FRAME()                                                                       \
  if (!std::filesystem::exists(kFrame))                                                      \
  GTEST_SKIP() << "skipped: " << kFrame << " is missing (../shared/datasets not present)"

// Issue 28's bar: within 0.5 deg and 10 mm of the truth in at least 19 of 20 seeded trials.
TEST(Global, FindsTheCropTrialsTruthFromNoGuess) {
  REQUIRE_FRAME();
  int good = 0;
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    const test::CropTrial c = test::crop_trial(frame(), 0.7, seed);
    const GlobalResult r = register_global(c.source, c.target, GlobalSettings{});
    const TransformError e = transform_error(r.T_target_source, c.T_target_source);
    const bool ok = r.usable() && e.rotation_deg < 0.5 && e.translation_mm < 10;
    good += ok;
    if (!ok)  // a miss is allowed once in 20: the count below decides
      std::cout << "seed " << seed << " missed: " << termination_name(r.termination) << " ("
                << r.detail << "), rotation " << e.rotation_deg << " deg, translation "
                << e.translation_mm << " mm\n";
    // A landed trial's stages say what they found: a consensus, most matches inliers or not.
    if (ok) {
      EXPECT_NE(r.consensus.termination, Termination::Failed) << "seed " << seed;
      EXPECT_GE(r.consensus.inliers, 8u) << "seed " << seed;
      EXPECT_GT(r.refinement.inlier_fraction, 0.5) << "seed " << seed;
    }
  }
  EXPECT_GE(good, 19) << good << " of 20 trials within 0.5 deg and 10 mm";
}

// The draws are functions of (seed, index) and blocks are reduced in order: any thread count
// gives the same transform, to the last bit.
TEST(Global, TheResultDoesNotDependOnThreads) {
  REQUIRE_FRAME();
  const test::CropTrial c = test::crop_trial(frame(), 0.7, 3, 1000, 1, 4);
  GlobalSettings one, two;
  one.threads = 1;
  two.threads = 2;
  const GlobalResult a = register_global(c.source, c.target, one);
  const GlobalResult b = register_global(c.source, c.target, two);
  ASSERT_TRUE(a.usable()) << a.detail;
  EXPECT_EQ(a.consensus.iterations, b.consensus.iterations);
  EXPECT_EQ(a.consensus.inliers, b.consensus.inliers);
  EXPECT_TRUE(a.T_coarse.matrix() == b.T_coarse.matrix()) << a.T_coarse.matrix() << "\n vs\n"
                                                          << b.T_coarse.matrix();
  EXPECT_TRUE(a.T_target_source.matrix() == b.T_target_source.matrix());
}

// A RANSAC that runs out of draws without the consensus asked for says so, and hands back no
// transform; the job makes that exit 3 (NoResultError).
TEST(Global, NoConsensusIsAnOutcomeNotATransform) {
  REQUIRE_FRAME();
  const test::CropTrial c = test::crop_trial(frame(), 0.7, 1, 1000, 1, 8);
  GlobalSettings s;
  s.max_iterations = 1;
  s.min_consensus = 100000;
  const GlobalResult r = register_global(c.source, c.target, s);
  EXPECT_EQ(r.termination, Termination::Failed);
  EXPECT_FALSE(r.usable());
  EXPECT_NE(r.detail.find("no consensus"), std::string::npos) << r.detail;
  EXPECT_EQ(r.consensus.iterations, 1);
  EXPECT_EQ(r.refinement.iterations, 0);  // never refined
}

// Synthetic inputs for the refusals: a sphere-like blob.
Eigen::Matrix3Xd blob(int n) {
  test::CropRng rng(5);
  Eigen::Matrix3Xd p(3, n);
  for (int i = 0; i < n; ++i) p.col(i) = 100 * rng.normal3();
  return p;
}

TEST(Global, BadInputIsAnInputError) {
  const Eigen::Matrix3Xd p = blob(500);
  EXPECT_THROW(register_global(Eigen::Matrix3Xd(3, 0), p, GlobalSettings{}), InputError);
  Eigen::Matrix3Xd q = p;
  q(1, 7) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(register_global(p, q, GlobalSettings{}), InputError);
  GlobalSettings huge;
  huge.voxel_mm = 1e5;  // one voxel holds the whole cloud
  try {
    register_global(p, p, huge);
    ADD_FAILURE() << "a voxel larger than the cloud was taken";
  } catch (const InputError& e) {
    // The grid's cells meet at the centroid, so a huge voxel leaves one point an octant.
    EXPECT_NE(std::string(e.what()).find("features need at least 20"), std::string::npos)
        << e.what();
  }
  GlobalSettings bad;
  bad.match_ratio = 0;
  EXPECT_THROW(register_global(p, p, bad), InputError);
  bad = GlobalSettings{};
  bad.refine.method = CloudMethod::Ndt;
  EXPECT_THROW(register_global(p, p, bad), InputError);
}

}  // namespace
}  // namespace coreg
