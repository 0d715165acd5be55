// The cloud registration's settings and method names (cloud.hpp); the registration itself is
// PCL's, in cloud.cpp, behind pcl_backend.hpp.
#include <cmath>
#include <string>

#include "coreg/core/error.hpp"
#include "coreg/registration/cloud.hpp"

namespace coreg {

CloudMethod parse_cloud_method(const std::string& name) {
  if (name == "icp") return CloudMethod::Icp;
  if (name == "icp-nl") return CloudMethod::IcpNonLinear;
  if (name == "point-to-plane") return CloudMethod::PointToPlane;
  if (name == "gicp") return CloudMethod::Gicp;
  if (name == "ndt") return CloudMethod::Ndt;
  throw InputError("--method: '" + name +
                   "' is not one of icp, icp-nl, point-to-plane, gicp, ndt, pairs");
}

std::string cloud_method_name(CloudMethod m) {
  switch (m) {
    case CloudMethod::Icp:
      return "icp";
    case CloudMethod::IcpNonLinear:
      return "icp-nl";
    case CloudMethod::PointToPlane:
      return "point-to-plane";
    case CloudMethod::Gicp:
      return "gicp";
    case CloudMethod::Ndt:
      return "ndt";
  }
  return "?";
}

bool cloud_method_rejects(CloudMethod m) {
  return m == CloudMethod::Icp || m == CloudMethod::IcpNonLinear || m == CloudMethod::PointToPlane;
}

void CloudSettings::validate() const {
  if (max_iterations < 1) throw InputError("--max-iterations: must be at least 1");
  if (!(max_correspondence_distance_mm > 0))
    throw InputError("--max-correspondence-distance: must be positive (mm)");
  if (!(translation_epsilon_mm >= 0) || !std::isfinite(translation_epsilon_mm))
    throw InputError("{translation_epsilon}: must be finite and not negative (mm)");
  if (!(rotation_epsilon_deg >= 0 && rotation_epsilon_deg < 90))
    throw InputError("{rotation_epsilon}: must lie in [0, 90) (deg)");
  if (!(fitness_epsilon >= 0) || !std::isfinite(fitness_epsilon))
    throw InputError("--fitness-epsilon: must be finite and not negative");
  if (!(voxel_mm >= 0) || !std::isfinite(voxel_mm))
    throw InputError("--voxel: must be finite and not negative (mm)");
  if (normal_neighbours < 3) throw InputError("--normal-neighbours: must be at least 3");
  if (gicp_neighbours < 3) throw InputError("--gicp-neighbours: must be at least 3");
  if (!(ndt_resolution_mm >= 0) || !std::isfinite(ndt_resolution_mm))
    throw InputError("--ndt-resolution: must be finite and not negative (mm)");
  if (!(ndt_step_size_mm >= 0) || !std::isfinite(ndt_step_size_mm))
    throw InputError("--ndt-step-size: must be finite and not negative (mm)");
  if (!(ndt_outlier_ratio > 0 && ndt_outlier_ratio < 1))
    throw InputError("--ndt-outlier-ratio: must lie in (0, 1)");
  if (!(min_inlier_fraction >= 0 && min_inlier_fraction <= 1))
    throw InputError("--min-inlier-fraction: must lie in [0, 1]");
  if (threads < 0 || threads > 1024) throw InputError("--threads: must lie in 0 .. 1024");
  if (rejection.rule && !cloud_method_rejects(method))
    throw InputError("--reject: " + cloud_method_name(method) +
                     " has no correspondence step PCL's rejectors can thin out; use icp, "
                     "icp-nl or point-to-plane");
  rejection.validate();
  robust.validate();
  if (robust.active()) {
    if (method != CloudMethod::Icp)
      throw InputError("--robust: " + cloud_method_name(method) +
                       " takes no kernel; icp weighs its correspondences by one");
    if (robust.kernel == RobustKernel::Gnc)
      throw InputError("--robust gnc: a paired fit's schedule (register --method pairs); icp "
                       "takes huber, cauchy, geman-mcclure or tukey with K in mm");
    if (rejection.active())
      throw InputError("--robust " + robust_name(robust) + " weighs the correspondences that "
                       "--reject " + rejection_name(rejection) + " would drop: give one of them");
  }
  posedness.validate();
}

}  // namespace coreg
