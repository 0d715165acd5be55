#include "cloud_options.hpp"

#include "common.hpp"

namespace coreg::cli {

void CloudOptions::add_to(CLI::App& cmd, bool with_reject, const std::string& g) {
  const FlagGroup in_group(cmd, g);
  CloudSettings& s = settings;
  cmd.add_option("--max-iterations", s.max_iterations,
                 "iteration cap (PCL's setMaximumIterations); a run that reaches it is reported "
                 "as max_iterations, not as converged");
  cmd.add_option("--max-correspondence-distance", s.max_correspondence_distance_mm,
                 "source points farther than this (mm) from their nearest target point are not "
                 "correspondences, and not inliers in the fitness (PCL's "
                 "setMaxCorrespondenceDistance; default: no limit, which lets far points pull)");
  cmd.add_option("--translation-epsilon", s.translation_epsilon_mm,
                 "converged when the last step moved the points by at most this (mm) and turned "
                 "them by at most --rotation-epsilon (0: PCL's default, 1e-3 mm for the icp "
                 "family and ndt, 1e-6 mm a transform entry for gicp)");
  cmd.add_option("--rotation-epsilon", s.rotation_epsilon_deg,
                 "the largest turn of a converged last step (deg; 0: 0.0081 deg for the icp "
                 "family, none for ndt, 1e-6 a rotation entry for gicp). The icp family also "
                 "stops when the mean squared error changes by less than 1e-12 mm^2 (PCL's "
                 "absolute MSE criterion)");
  cmd.add_option("--fitness-epsilon", s.fitness_epsilon,
                 "PCL's setEuclideanFitnessEpsilon (icp family): converged when the mean squared "
                 "error changes by less than this share of itself (0: not used)");
  cmd.add_flag("--reciprocal", s.reciprocal,
               "icp family: only mutual nearest neighbours are correspondences (PCL's "
               "setUseReciprocalCorrespondences)");
  cmd.add_option("--voxel", s.voxel_mm,
                 "thin both clouds with PCL's VoxelGrid of this leaf size (mm) before "
                 "registering; fitness, distances and the registered cloud use every point (0: "
                 "no thinning)");
  cmd.add_option("--normal-neighbours", s.normal_neighbours,
                 "point-to-plane: neighbours per normal (PCL's NormalEstimationOMP, k search) "
                 "where a file has no normals or --voxel moved the points");
  cmd.add_option("--gicp-neighbours", s.gicp_neighbours,
                 "gicp: neighbours per local covariance (PCL's setCorrespondenceRandomness)");
  cmd.add_option("--ndt-resolution", s.ndt_resolution_mm,
                 "ndt: voxel size of the target's Gaussians (mm; 0: a tenth of the target's "
                 "bounding-box diagonal)");
  cmd.add_option(
      "--ndt-step-size", s.ndt_step_size_mm,
      "ndt: largest Newton step of the More-Thuente line search (mm; 0: the resolution)");
  cmd.add_option("--ndt-outlier-ratio", s.ndt_outlier_ratio,
                 "ndt: share of the points taken to be outliers in the score (PCL's "
                 "setOulierRatio)");
  if (with_reject)
    cmd.add_option(
        "--reject", reject,
        "correspondence rejection through PCL's rejectors: icp, icp-nl and point-to-plane "
        "in each iteration; pairs in fit-reject rounds (at most 20) as coreg compensate: "
        "none; distance:<mm> (CorrespondenceRejectorDistance); "
        "median:<factor> (above factor x the median distance, "
        "CorrespondenceRejectorMedianDistance); ransac:<mm> (outside the RANSAC consensus, "
        "CorrespondenceRejectorSampleConsensus); trimmed:<ratio> (keep the closest ratio, "
        "CorrespondenceRejectorTrimmed)");
  cmd.add_option("--ransac-iterations", rejector.ransac_iterations,
                 "ransac: random 3-point samples per rejection");
  cmd.add_option("--min-inlier-fraction", s.min_inlier_fraction,
                 "flag (warning, 'low_overlap' in the JSON) a result with fewer source points "
                 "within the maximum correspondence distance than this share");
  cmd.add_option(
      "--threads", s.threads,
      "threads for the nearest-neighbour queries and normal estimation (0: every core; the "
      "result does not depend on it)");
}

CloudSettings CloudOptions::read(CloudMethod method) const {
  CloudSettings s = settings;
  s.method = method;
  s.rejection.rule = parse_rejection(reject, rejector).rule;
  s.validate();
  return s;
}

}  // namespace coreg::cli
