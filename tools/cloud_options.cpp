#include "cloud_options.hpp"

#include "common.hpp"

#include <utility>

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
  add_parameter(cmd, "cloud.threads", s.threads);
}

CloudSettings CloudOptions::read(CloudMethod method) const {
  CloudSettings s = settings;
  s.method = method;
  s.rejection.rule = parse_rejection(reject, rejector).rule;
  s.robust = parse_robust(robust);
  s.robust.max_iterations = settings.robust.max_iterations;
  // A paired fit takes gnc as well (run_register judges its robust settings apart).
  const RobustSettings robust_settings = std::exchange(s.robust, RobustSettings{});
  s.validate();
  s.robust = robust_settings;
  return s;
}

}  // namespace coreg::cli
