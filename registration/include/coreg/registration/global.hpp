#pragma once
// Registration without an initial guess: local features (PCL's FPFH on a voxel-thinned copy of
// each cloud), correspondences by matching them, a seeded RANSAC over those correspondences for
// a coarse transform, then register_clouds (icp or point-to-plane) on every point from it. Each
// stage reports what it found and how it ended; a RANSAC that found no consensus ends the run
// with no transform rather than with its best guess.
#include <Eigen/Geometry>
#include <cstdint>
#include <string>

#include "coreg/registration/cloud.hpp"

namespace coreg {

/// Lengths are multiples of the feature voxel, so that one number scales the whole coarse
/// stage to a cloud's size. Defaults measured on crops of a Kinect frame (docs/cli.md).
struct GlobalSettings {
  /// Voxel-grid leaf (mm) of the copies the features are computed on; 0: the larger of 1/50 of
  /// the smaller cloud's bounding-box diagonal and twice its point spacing (GlobalResult says
  /// which).
  double voxel_mm = 0;
  double normal_radius = 2;   ///< normals from the neighbours within this x voxel
  double feature_radius = 5;  ///< FPFH histograms over this x voxel
  /// Keep a match when its nearest feature is nearer than this share of the second nearest
  /// (Lowe's ratio test); 1: every nearest match.
  double match_ratio = 0.95;
  bool mutual = false;  ///< keep only matches that are each other's nearest both ways
  int max_iterations = 100000;  ///< RANSAC hypotheses at most
  double confidence = 0.999;    ///< stop when a better consensus is this unlikely to be missed
  double inlier_distance = 1.5;  ///< a correspondence within this x voxel supports a hypothesis
  /// A 3-match sample is tried only when each of its edges in one cloud is at least this share
  /// of the same edge in the other (a rigid motion keeps lengths).
  double edge_similarity = 0.9;
  int min_consensus = 8;  ///< fewer supporting correspondences than this is no consensus
  std::uint64_t seed = 1;  ///< the RANSAC's draws; the result does not depend on threads
  int threads = 0;         ///< 0: every core
  /// The refinement runs on copies thinned to this x voxel (0: every point), its fitness and
  /// distances on every point. Point-to-plane needs it: 20-neighbour normals of a raw scan with
  /// 1 mm noise at 2 mm spacing are noise (measured: 0.8 deg off on every point, 0.04 deg at
  /// 0.25, and 10x faster).
  double refine_voxel = 0.25;
  /// The refinement (method point-to-plane, the default, or icp, which slides along the planes
  /// of a room scan: measured 0 of 20 crop trials within 0.5 deg after 50 iterations; its
  /// voxel_mm is set from refine_voxel). An infinite maximum correspondence distance (the
  /// default) becomes the inlier distance.
  CloudSettings refine = [] {
    CloudSettings c;
    c.method = CloudMethod::PointToPlane;
    return c;
  }();
  /// The best hypothesis distinct from the winner (2 inlier distances apart, RMS over the
  /// matched points; at least min_consensus matches) is refined too; when it lands elsewhere
  /// with at least this share of the winner's overlap, the result is ambiguous.
  double ambiguity = 0.8;
  /// Register the target onto the source as well (from the same features) and refuse a result
  /// the other way does not land on: a wrong answer found by chance does not repeat. About
  /// doubles the matching, consensus and refinement time.
  bool cross_check = true;
  void validate() const;
};

/// One stage's account: how it ended, what it counted.
struct GlobalStage {
  Termination termination = Termination::Failed;
  std::string detail;
  int iterations = 0;          ///< RANSAC hypotheses drawn, refinement iterations
  std::size_t candidates = 0;  ///< what the stage chose from (points, matches, source points)
  std::size_t inliers = 0;     ///< what it kept (features, correspondences, inliers)
  double inlier_fraction = 0;  ///< inliers / candidates
  double fitness_mm2 = 0;      ///< mean squared distance of the inliers (consensus, refinement)
  double seconds = 0;
};

/// The refined cloud result (its T, termination and distances are the refinement's; when an
/// earlier stage fails, that stage's termination and no transform) and each stage. A result
/// the checks do not trust (too little overlap at the noise scale, an ambiguous runner-up, a
/// cross-check that lands elsewhere) is marked in posedness (ill_conditioned, the message), as
/// a fit its data do not determine is.
struct GlobalResult : CloudResult {
  double voxel_mm = 0, normal_radius_mm = 0, feature_radius_mm = 0, inlier_distance_mm = 0;
  double spacing_mm = 0;        ///< estimated point spacing of the smaller cloud
  bool voxel_automatic = true;  ///< voxel_mm chosen from the clouds
  GlobalStage features_source, features_target, matching, consensus, refinement;
  Eigen::Isometry3d T_coarse = Eigen::Isometry3d::Identity();  ///< the consensus' transform
  /// The overlap at the noise scale: the source points within overlap_distance_mm (3 x the
  /// robust sigma of the refined distances, at least the point spacing) of the target.
  double overlap_distance_mm = 0, overlap_fraction = 0;
  /// The consensus' winner and the best hypothesis distinct from it, their supports as drawn;
  /// runner_up is its refinement when it was close enough to be refined.
  std::size_t winner_support = 0, runner_up_support = 0;
  Eigen::Isometry3d T_runner_up = Eigen::Isometry3d::Identity();
  GlobalStage runner_up;
  /// The target registered onto the source (cross_check), inverted, and how far from this
  /// result it puts the overlap's source points (RMS).
  GlobalStage cross_check;
  Eigen::Isometry3d T_reverse = Eigen::Isometry3d::Identity();
  double cross_check_mm = 0;
};

/// Registers `source` onto `target` (3xN, mm) from no guess. Empty or non-finite clouds, a voxel
/// that leaves too few points and bad settings throw InputError; no consensus, too few features
/// or matches and a failed refinement are outcomes (termination and detail).
GlobalResult register_global(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                             const GlobalSettings& settings);

}  // namespace coreg
