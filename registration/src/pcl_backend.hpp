#pragma once
// PCL's estimators, rejectors and cloud registration (libpcl_registration and what it loads:
// filters, sample consensus, search, kd-tree), behind one table of functions, loaded on first
// use. Linked in, their 45,000 symbol relocations cost every coreg process about 30 ms of
// start-up (`coreg compensate --method kabsch` on a million pairs takes 0.4 s in all), though
// only PCL's estimators, its rejectors and `register` use them. Shared builds keep them in
// libcoreg_registration_pcl.so beside libcoreg_registration and open it with dlopen; static
// builds link them in. Private to coreg_registration.
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "coreg/registration/cloud.hpp"
#include "coreg/registration/estimation.hpp"
#include "coreg/registration/rejection.hpp"

namespace coreg::detail {

/// One estimator's fit of target = T * source.
struct PairFit {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  Termination termination = Termination::Failed;
  std::string detail;
  int iterations = 0;
};

struct PclBackend {
  /// PCL's estimator es.method (svd, dq, lm, icp; not kabsch) on centred pairs.
  PairFit (*fit_pairs)(const Eigen::Matrix3Xd& s, const Eigen::Matrix3Xd& t,
                       const EstimationSettings& es);
  /// PCL's sample-consensus rejector on the pairs: which are inliers; `found` false when it
  /// found no model.
  std::vector<bool> (*ransac_inliers)(const Eigen::Matrix3Xd& s, const Eigen::Matrix3Xd& t,
                                      const PclRejection& r, bool& found);
  /// PCL's distance, median or trimmed rejector on residuals (mm): which are inliers.
  std::vector<bool> (*residual_inliers)(const Eigen::VectorXd& residual, const PclRejection& r);
  /// register_clouds() (cloud.hpp).
  CloudResult (*register_clouds)(const Eigen::Matrix3Xd& source,
                                 const Eigen::Matrix3Xd& source_normals,
                                 const Eigen::Matrix3Xd& target,
                                 const Eigen::Matrix3Xd& target_normals,
                                 const Eigen::Isometry3d& initial, const CloudSettings& s);
};

/// The backend, opened on the first call (std::runtime_error naming every place tried when it
/// cannot be).
const PclBackend& pcl_backend();

/// dlopen of module `name` (RTLD_NOW | RTLD_LOCAL): beside libcoreg_registration, then in the
/// installed and the built library folders, then wherever the loader finds it; throws
/// std::runtime_error naming `what` and every place tried.
void* open_module(const std::string& name, const std::string& what);

/// The cloud registration, in cloud.cpp (the backend's).
CloudResult register_clouds_pcl(const Eigen::Matrix3Xd& source,
                                const Eigen::Matrix3Xd& source_normals,
                                const Eigen::Matrix3Xd& target,
                                const Eigen::Matrix3Xd& target_normals,
                                const Eigen::Isometry3d& initial, const CloudSettings& s);

}  // namespace coreg::detail

/// The backend's table; versioned so that a stale module is never taken for this one.
extern "C" const coreg::detail::PclBackend* coreg_pcl_backend_v2();
