#pragma once
// A seeded RANSAC over putative correspondences (source_i, target_i): 3-match samples whose
// edge lengths agree, a rigid fit of each, the one most correspondences support. Private to
// register_global (global.cpp).
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

namespace coreg::detail {

struct ConsensusSettings {
  int max_iterations = 100000;
  double confidence = 0.999;
  double inlier_distance_mm = 1;
  double edge_similarity = 0.9;
  /// Two hypotheses are distinct when they put the matched source points this far apart (RMS).
  double distinct_mm = 1;
  std::uint64_t seed = 1;
  int threads = 1;
};

struct Consensus {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();  ///< refitted on its inliers
  std::vector<bool> inlier;
  std::size_t inliers = 0;
  std::size_t support = 0;     ///< the winning hypothesis' support as drawn (before the refit)
  int iterations = 0;          ///< hypotheses drawn (rejected samples included)
  bool confident = false;      ///< stopped because the confidence was reached
  double fitness_mm2 = 0;      ///< mean squared distance of the inliers under T
  /// The best hypothesis distinct from T (moving the matched source points by more than
  /// `distinct_mm` RMS from where T puts them), as drawn (not refitted); 0 support: none.
  std::size_t runner_up_support = 0;
  Eigen::Isometry3d runner_up = Eigen::Isometry3d::Identity();
};

/// The best hypothesis over the draws, and the best distinct from it, in blocks whose size does
/// not depend on `threads`: each draw is a function of (seed, its index) and a block's
/// hypotheses are taken in index order, so any thread count gives the same result.
Consensus find_consensus(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                         const ConsensusSettings& s);

}  // namespace coreg::detail
