#include "cloud_options.hpp"

#include "common.hpp"

namespace coreg::cli {

void CloudOptions::add_to(CLI::App& cmd, bool with_reject, const std::string& g) {
  const FlagGroup in_group(cmd, g);
  CloudSettings& s = settings;
  add_parameter(cmd, "cloud.max_iterations", s.max_iterations);
  add_parameter(cmd, "cloud.max_correspondence_distance", s.max_correspondence_distance_mm);
  add_parameter(cmd, "cloud.translation_epsilon", s.translation_epsilon_mm);
  add_parameter(cmd, "cloud.rotation_epsilon", s.rotation_epsilon_deg);
  add_parameter(cmd, "cloud.fitness_epsilon", s.fitness_epsilon);
  add_parameter(cmd, "cloud.reciprocal", s.reciprocal);
  add_parameter(cmd, "cloud.voxel", s.voxel_mm);
  add_parameter(cmd, "cloud.normal_neighbours", s.normal_neighbours);
  add_parameter(cmd, "cloud.gicp_neighbours", s.gicp_neighbours);
  add_parameter(cmd, "cloud.ndt_resolution", s.ndt_resolution_mm);
  add_parameter(cmd, "cloud.ndt_step_size", s.ndt_step_size_mm);
  add_parameter(cmd, "cloud.ndt_outlier_ratio", s.ndt_outlier_ratio);
  if (with_reject) {
    add_parameter(cmd, "cloud.reject", reject);
    add_parameter(cmd, "cloud.robust", robust);
    add_parameter(cmd, "cloud.robust_iterations", s.robust.max_iterations);
  }
  add_parameter(cmd, "cloud.ransac_iterations", rejector.ransac_iterations);
  add_parameter(cmd, "cloud.min_inlier_fraction", s.min_inlier_fraction);
  add_parameter(cmd, "cloud.min_surface_constraint", s.posedness.min_surface_constraint);
  add_parameter(cmd, "cloud.threads", s.threads);
}

CloudSettings CloudOptions::read(CloudMethod method) const {
  CloudSettings s = settings;
  s.method = method;
  s.rejection.rule = parse_rejection(reject, rejector).rule;
  // The kernel after the check: a paired fit takes gnc as well (run_register judges it).
  s.robust = RobustSettings{};
  s.validate();
  const int iterations = settings.robust.max_iterations;
  s.robust = parse_robust(robust);
  s.robust.max_iterations = iterations;
  return s;
}

void GlobalOptions::add_to(CLI::App& cmd, const std::string& g) {
  const FlagGroup in_group(cmd, g);
  GlobalSettings& s = settings;
  add_parameter(cmd, "global.refine", refine)->check(CLI::IsMember({"point-to-plane", "icp"}));
  add_parameter(cmd, "global.feature_voxel", s.voxel_mm);
  add_parameter(cmd, "global.normal_radius", s.normal_radius);
  add_parameter(cmd, "global.feature_radius", s.feature_radius);
  add_parameter(cmd, "global.match_ratio", s.match_ratio);
  add_parameter(cmd, "global.mutual", s.mutual);
  add_parameter(cmd, "global.consensus_iterations", s.max_iterations);
  add_parameter(cmd, "global.consensus_confidence", s.confidence);
  add_parameter(cmd, "global.inlier_distance", s.inlier_distance);
  add_parameter(cmd, "global.edge_similarity", s.edge_similarity);
  add_parameter(cmd, "global.min_consensus", s.min_consensus);
  add_parameter(cmd, "global.refine_voxel", s.refine_voxel);
  add_parameter(cmd, "global.seed", s.seed);
  add_parameter(cmd, "global.ambiguity", s.ambiguity);
  add_parameter(cmd, "global.no_cross_check", no_cross_check);
}

GlobalSettings GlobalOptions::read() const {
  GlobalSettings s = settings;
  s.cross_check = !no_cross_check;
  return s;
}

std::vector<std::string> GlobalOptions::flags() {
  return {"--refine",
          "--feature-voxel",
          "--normal-radius",
          "--feature-radius",
          "--match-ratio",
          "--mutual",
          "--consensus-iterations",
          "--consensus-confidence",
          "--inlier-distance",
          "--edge-similarity",
          "--min-consensus",
          "--refine-voxel",
          "--seed",
          "--ambiguity",
          "--no-cross-check"};
}

}  // namespace coreg::cli
