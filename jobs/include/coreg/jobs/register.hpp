#pragma once
// coreg register as one call: one point set onto another by a cloud method (PCL's ICP family,
// GICP, NDT), globally from no guess (global.hpp) or from known pairs, with the summary, distances and the JSON the command writes.
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>
#include <optional>
#include <ostream>
#include <string>
#include <utility>
#include <vector>

#include "coreg/core/point_set.hpp"
#include "coreg/registration/cloud.hpp"
#include "coreg/registration/global.hpp"
#include "coreg/registration/pairs.hpp"
#include "coreg/viz/figures.hpp"

namespace coreg {

struct RegisterJob {
  PointSet source, target;
  std::string source_name = "source", target_name = "target";
  /// "icp", "icp-nl", "point-to-plane", "gicp", "ndt", "global" (no initial guess), or "pairs"
  /// (known correspondences).
  std::string method = "icp";
  Method estimator = EstimationSettings{}.method;  ///< pairs: kabsch, svd, dq, lm
  PairBy pair_by = PairBy::Id;
  bool allow_unpaired = false;
  double max_scale_difference = 0.02;  ///< pairs: the sets' scales must agree
  /// The cloud method's settings (its method is taken from `method`); for pairs, its rejection,
  /// rejection floor, posedness and min_inlier_fraction.
  CloudSettings settings;
  Eigen::Isometry3d initial = Eigen::Isometry3d::Identity();  ///< clouds only, not global
  /// global: the coarse stages (their refinement is `settings`, by the method `refine`).
  GlobalSettings global;
  std::string refine = "point-to-plane";  ///< global: icp or point-to-plane
};

struct RegistrationReport {
  std::vector<std::string> inputs;  ///< the files it was made from, never written over
  bool pairs = false;
  std::string method;  ///< as asked ("icp", "pairs (svd)" for pairs)
  Eigen::Isometry3d T_target_source = Eigen::Isometry3d::Identity();  ///< target = T * source
  Termination termination = Termination::Failed;
  std::string detail;
  int iterations = 0;  ///< ICP iterations, or fit-reject rounds for pairs
  Posedness posedness;
  /// Per source point (pairs: per pair): the distance to its nearest target point (to its
  /// partner), whether it is an inlier, its id, and where T moves it.
  Eigen::VectorXd distance;
  std::vector<bool> inlier;
  IdList ids;
  Eigen::Matrix3Xd moved;
  double fitness_mm2 = 0, inlier_rmse_mm = 0, inlier_fraction = 0, seconds = 0;
  std::size_t inliers = 0, source_used = 0, target_used = 0;
  bool low_overlap = false, normals_estimated = false;
  /// The lengths' unit: "mm", or empty when an input's unit is not known (a PCD or PLY file
  /// read without one): every length is then in the files' own unit.
  std::string unit = "mm";
  nlohmann::json extra = nlohmann::json::object();
  std::string stages;  ///< global: the coarse stages' lines of the summary
  // What it ran on, for the JSON.
  RegisterJob inputs_summary;  ///< the job without its points (sizes and names kept below)
  std::size_t source_points = 0, target_points = 0, source_nonfinite = 0, target_nonfinite = 0;
  bool source_normals = false, target_normals = false;
  std::string source_file, target_file;
  /// The JSON of coreg register --json, coreg_version included.
  nlohmann::json to_json() const;
  /// The summary the command prints on stderr.
  std::string text() const;
  /// id, the moved point (mm), its distance (mm) and inlier (1/0), as CSV.
  void write_distances(std::ostream& out) const;
  /// `source` (every point, with its ids and normals) moved by T_target_source.
  PointSet moved_source(const PointSet& source) const;
  /// The moved source points coloured by their distance, seen along `view`, into `png`.
  void draw_distance_map(MapView view, const std::optional<std::pair<double, double>>& range,
                         const FigureStyle& style, const std::string& png) const;
};

/// The job. Throws InputError for bad settings or inputs, NoResultError when no transform
/// results (degenerate points, too few correspondences, a failed or diverging solver, rejection
/// below its floor), IllConditionedError when the final correspondences do not determine it
/// (unless the posedness policy allows it). The returned report's termination is converged or
/// max_iterations.
RegistrationReport run_register(RegisterJob job);

}  // namespace coreg
