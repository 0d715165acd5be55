// Global registration (global.hpp) against the known truth of issue 28's crop trials: two
// overlapping crops (70 %) of a real Kinect frame, the source turned by a uniform random
// rotation and shifted 1 m, 1 mm noise (support/kinect_crops.hpp).
#include <gtest/gtest.h>

#include <array>
#include <filesystem>
#include <iostream>
#include <string>

#include "coreg/core/error.hpp"
#include "coreg/io/point_file.hpp"
#include "coreg/registration/global.hpp"
#include "coreg/registration/validation.hpp"
#include "support/kinect_crops.hpp"
#include "support/shapes.hpp"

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

// A run's verdict against the truth: right (within 0.5 deg and 10 mm), refused (no transform,
// or one the run itself does not trust: exit 3 from the command), or wrong: a confident wrong
// answer, which must never happen.
enum class Verdict { Right, Refused, Wrong };

Verdict verdict(const GlobalResult& r, const Eigen::Isometry3d& truth, std::string& why) {
  const TransformError e = transform_error(r.T_target_source, truth);
  const bool refused = !r.usable() || r.posedness.ill_conditioned;
  why = termination_name(r.termination) + " (" + r.detail + "): " + r.posedness.message +
        "; rotation " + std::to_string(e.rotation_deg) + " deg, translation " +
        std::to_string(e.translation_mm) + " mm";
  if (refused) return Verdict::Refused;
  return e.rotation_deg < 0.5 && e.translation_mm < 10 ? Verdict::Right : Verdict::Wrong;
}

// The 20 seeded trials at one overlap: how many right, refused and wrong.
std::array<int, 3> crop_trials(double overlap) {
  std::array<int, 3> count{0, 0, 0};
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    const test::CropTrial c = test::crop_trial(frame(), overlap, seed);
    const GlobalResult r = register_global(c.source, c.target, GlobalSettings{});
    std::string why;
    const Verdict v = verdict(r, c.T_target_source, why);
    ++count[static_cast<std::size_t>(v)];
    if (v != Verdict::Right)
      std::cout << "overlap " << overlap << ", seed " << seed
                << (v == Verdict::Wrong ? " WRONG: " : " refused: ") << why << "\n";
    if (v == Verdict::Right) {  // a landed trial's stages say what they found
      EXPECT_NE(r.consensus.termination, Termination::Failed) << "seed " << seed;
      EXPECT_GE(r.consensus.inliers, 8u) << "seed " << seed;
      EXPECT_GT(r.overlap_fraction, 0.5 * overlap) << "seed " << seed;
      // The other way round lands within the refinement's voxel (measured: 0.2 to 0.6 mm at
      // 70 %, 3.5 to 6.5 mm at 50 %, against a voxel of about 17 mm).
      EXPECT_LT(r.cross_check_mm, GlobalSettings{}.refine_voxel * r.voxel_mm) << "seed " << seed;
    }
  }
  return count;
}

// Issue 28's bar: within 0.5 deg and 10 mm of the truth in at least 19 of 20 seeded trials at
// 70 % overlap, and none wrong (measured: 20 right).
TEST(Global, FindsTheCropTrialsTruthFromNoGuess) {
  REQUIRE_FRAME();
  const std::array<int, 3> n = crop_trials(0.7);
  EXPECT_GE(n[0], 19) << n[0] << " of 20 trials within 0.5 deg and 10 mm";
  EXPECT_EQ(n[2], 0) << n[2] << " of 20 trials confidently wrong";
}

// At less overlap every run is right or refused, never a confident wrong answer. Measured: 50 %
// 20 right; 30 % and 15 % 20 refused each (the overlap's surfaces leave the slide along the
// crop undetermined: a wrong alignment that slides along the room's planes overlaps more
// points than the truth does, and registering the other way round lands elsewhere).
TEST(Global, EveryLowOverlapRunIsRightOrRefused) {
  REQUIRE_FRAME();
  for (const double overlap : {0.5, 0.3, 0.15}) {
    const std::array<int, 3> n = crop_trials(overlap);
    EXPECT_EQ(n[2], 0) << "overlap " << overlap << ": " << n[2] << " of 20 confidently wrong";
    if (overlap == 0.5) {
      EXPECT_GE(n[0], 19) << n[0] << " of 20 right at 50 % overlap";
    }
  }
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

// An exact copy turned by 50 deg: found, converged and trusted (a refinement that ends a hair
// off an exact start is not divergence: the test has the target's point spacing as its floor).
TEST(Global, AnExactTurnedCopyIsFound) {
  std::mt19937_64 g(11);
  const Eigen::Matrix3Xd target = test::bumpy_surface(20000, g);
  const Eigen::Isometry3d T = test::motion({1, 2, 3}, 50, {40, -30, 20});
  const GlobalResult r = register_global(T.inverse() * target, target, GlobalSettings{});
  ASSERT_TRUE(r.usable()) << r.detail;
  EXPECT_FALSE(r.posedness.ill_conditioned) << r.posedness.message;
  const TransformError e = transform_error(r.T_target_source, T);
  EXPECT_LT(e.rotation_deg, 0.05);
  EXPECT_LT(e.translation_mm, 0.5);
}

// The source once, the target holding it twice (two scans of one part side by side): two
// alignments explain the data equally; the run must not pick one with confidence.
TEST(Global, TwoCopiesInTheTargetAreRefused) {
  std::mt19937_64 g(13);
  const Eigen::Matrix3Xd part = test::with_noise(test::bumpy_surface(8000, g), 0.3, g);
  Eigen::Matrix3Xd target(3, 2 * part.cols());
  target << test::with_noise(part, 0.3, g),
      test::motion({0, 0, 1}, 90, {600, 0, 0}) * test::with_noise(part, 0.3, g);
  const GlobalResult r =
      register_global(test::motion({1, 0, 0}, 30).inverse() * part, target, GlobalSettings{});
  EXPECT_TRUE(!r.usable() || r.posedness.ill_conditioned)
      << "trusted: " << r.detail << "; " << r.posedness.message << " winner " << r.winner_support
      << " runner-up " << r.runner_up_support << " (" << r.runner_up.detail << ") overlap "
      << r.overlap_fraction << " cross " << r.cross_check_mm << " matches " << r.matching.detail;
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
