// PCL's estimators and rejectors on pairs, the backend's half of estimation.cpp (pcl_backend.hpp):
// in libcoreg_registration_pcl.so, loaded when a command first asks for one of them.
// First: it defines PCL_NO_PRECOMPILE, so that PCL's templates are instantiated for PointXYZD.
#include "pcl_point.hpp"
// clang-format off
#include "icp_termination.hpp"
// clang-format on

#include <pcl/console/print.h>
#include <pcl/registration/correspondence_rejection_distance.h>
#include <pcl/registration/correspondence_rejection_median_distance.h>
#include <pcl/registration/correspondence_rejection_sample_consensus.h>
#include <pcl/registration/correspondence_rejection_trimmed.h>
#include <pcl/registration/icp.h>
#include <pcl/registration/transformation_estimation_dual_quaternion.h>
#include <pcl/registration/transformation_estimation_lm.h>
#include <pcl/registration/transformation_estimation_svd.h>
#include <pcl/registration/warp_point_rigid.h>
#include <algorithm>
#include <cmath>
#include <sstream>

#include "coreg/io/text_table.hpp"
#include "pcl_backend.hpp"

namespace coreg {
namespace {

using detail::PairFit;

using detail::CloudD;
using detail::PointXYZD;
using Matrix4 = Eigen::Matrix4d;

constexpr double kPi = 3.14159265358979323846;
// Residuals below this count as this much when rejectors compare them: a noise-free fit leaves
// residuals of 1e-13 mm, and a median of round-off must not decide which pairs are outliers.
constexpr double kResidualFloorMm = 1e-9;
// LM is restarted until the gradient of the cost (about the distance to the minimum, mm) is
// below 1e-7 mm + 1e-4 x the RMS residual. PCL's LM differentiates |r| by forward differences:
// noise-free it gets to 1e-8 mm of the minimum (the kink of |r| at zero), on noisy data it
// stalls 1e-6 to 2e-6 mm short of it, a bias far below the fit's standard error (RMS/sqrt(N)).
constexpr double kLmGradientTolMm = 1e-7;
constexpr double kLmGradientTolRms = 1e-4;
constexpr int kLmRestarts = 5;

// PCL's ICP moves the source cloud by reading x, y, z as floats; this one keeps doubles.
class IcpD : public pcl::IterativeClosestPoint<PointXYZD, PointXYZD, double> {
 public:
  int iterations() const { return nr_iterations_; }
  Matrix4 last_step() const { return transformation_; }

 protected:
  void transformCloud(const PointCloudSource& input, PointCloudSource& output,
                      const Matrix4& T) override {
    output.resize(input.size());
    output.width = input.width;
    output.height = input.height;
    output.is_dense = input.is_dense;
    for (std::size_t i = 0; i < input.size(); ++i) {
      const Eigen::Vector4d p(input[i].x, input[i].y, input[i].z, 1.0);
      const Eigen::Vector4d q = T * p;
      output[i].x = q[0];
      output[i].y = q[1];
      output[i].z = q[2];
    }
  }
};

// PCL's 6-D rigid warp (translation, quaternion vector part) with the rotation parameters
// scaled by the cloud's radius, so that all six are in mm. PCL's LM differentiates numerically
// with the same step in every parameter; unscaled, a step in the rotation moves the points
// hundreds of times further than a step in the translation, and the solver stalls about 1e-6 mm
// short of the minimum.
class ScaledRigidWarp : public pcl::registration::WarpPointRigid<PointXYZD, PointXYZD, double> {
 public:
  explicit ScaledRigidWarp(double radius_mm)
      : pcl::registration::WarpPointRigid<PointXYZD, PointXYZD, double>(6),
        scale_(2.0 * radius_mm) {}
  void setParam(const VectorX& p) override {
    transform_matrix_.setIdentity();
    transform_matrix_.topRightCorner<3, 1>() = p.head<3>();
    Eigen::Quaterniond q(0, p[3] / scale_, p[4] / scale_, p[5] / scale_);
    q.w() = std::sqrt(std::max(0.0, 1.0 - q.vec().squaredNorm()));
    q.normalize();
    transform_matrix_.topLeftCorner<3, 3>() = q.toRotationMatrix();
  }

 private:
  double scale_;
};

Eigen::Isometry3d to_iso(const Matrix4& M) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.matrix() = M;
  return T;
}

// First-order optimality of sum |T s_i - t_i|^2 at T (centred coordinates): the gradient with
// respect to a translation and a small rotation, scaled to mm.
double stationarity_mm(const Eigen::Matrix3Xd& s, const Eigen::Matrix3Xd& t,
                       const Eigen::Isometry3d& T, double scale_mm) {
  const Eigen::Matrix3Xd q = T * s;
  const Eigen::Matrix3Xd r = q - t;
  const double n = static_cast<double>(s.cols());
  Eigen::Vector3d gr = Eigen::Vector3d::Zero();
  for (Eigen::Index i = 0; i < s.cols(); ++i) gr += q.col(i).cross(r.col(i));
  return std::max((r.rowwise().sum() / n).norm(), (gr / n).norm() / scale_mm);
}

// Fits target = T * source with PCL's estimator es.method on the given (centred) pairs.
PairFit fit_pairs(const Eigen::Matrix3Xd& s, const Eigen::Matrix3Xd& t,
                  const EstimationSettings& es) {
  PairFit f;
  Matrix4 M = Matrix4::Identity();
  switch (es.method) {
    case Method::Kabsch:  // coreg's own, in estimation.cpp
      f.detail = "kabsch is not one of PCL's estimators";
      return f;
    case Method::Svd: {
      pcl::registration::TransformationEstimationSVD<PointXYZD, PointXYZD, double> est;
      est.estimateRigidTransformation(*detail::to_cloud(s), *detail::to_cloud(t), M);
      f.T = to_iso(M);
      f.termination = Termination::Converged;
      f.detail = "closed-form solution (SVD)";
      return f;
    }
    case Method::DualQuaternion: {
      pcl::registration::TransformationEstimationDualQuaternion<PointXYZD, PointXYZD, double> est;
      est.estimateRigidTransformation(*detail::to_cloud(s), *detail::to_cloud(t), M);
      f.T = to_iso(M);
      f.termination = Termination::Converged;
      f.detail = "closed-form solution (dual quaternion)";
      return f;
    }
    case Method::Lm: {
      if (s.cols() < 6) {
        f.termination = Termination::TooFewCorrespondences;
        f.detail =
            "PCL's Levenberg-Marquardt estimator fits one distance per pair to 6 unknowns: it "
            "needs at least 6 pairs, " +
            std::to_string(s.cols()) + " given";
        return f;
      }
      // PCL keeps the solver's exit status to itself, so convergence is judged here from the
      // gradient of the cost at the solution; the solver is restarted from its own solution
      // until it is below the tolerance (see kLmGradientTolMm).
      // The translation of the least-squares optimum always maps the source centroid onto the
      // target centroid, so LM starts from the centroids aligned (s is centred already) and
      // has only the rotation left to find: that keeps it off the kink of |r| at zero.
      const Eigen::Vector3d ct = t.rowwise().mean();
      const Eigen::Matrix3Xd tc = t.colwise() - ct;
      const CloudD::Ptr tgt_c = detail::to_cloud(tc);
      pcl::registration::TransformationEstimationLM<PointXYZD, PointXYZD, double> est;
      const double scale = std::max(1.0, std::sqrt(s.colwise().squaredNorm().mean()));
      est.setWarpFunction(std::make_shared<ScaledRigidWarp>(scale));
      Eigen::Matrix3Xd moved = s;
      double g = 0;
      double tol = kLmGradientTolMm;
      for (f.iterations = 1; f.iterations <= kLmRestarts; ++f.iterations) {
        est.estimateRigidTransformation(*detail::to_cloud(moved), *tgt_c, M);
        if (!M.allFinite()) break;
        f.T = to_iso(M) * f.T;
        moved = f.T * s;
        g = stationarity_mm(s, tc, f.T, scale);
        const double rms = std::sqrt((f.T * s - tc).colwise().squaredNorm().mean());
        tol = kLmGradientTolMm + kLmGradientTolRms * rms;
        if (g <= tol) break;
      }
      f.T = Eigen::Translation3d(ct) * f.T;
      std::ostringstream d;
      d << "Levenberg-Marquardt, " << std::min(f.iterations, kLmRestarts)
        << " run(s); gradient of the cost at the solution " << g << " mm";
      f.detail = d.str();
      if (!M.allFinite()) {
        f.termination = Termination::Failed;
        f.detail = "Levenberg-Marquardt returned a non-finite transform";
      } else if (g <= tol) {
        f.termination = Termination::Converged;
      } else {
        f.termination = Termination::MaxIterations;
        f.iterations = kLmRestarts;
        f.detail += " (above the tolerance " + format_number(tol) + " mm after " +
                    std::to_string(kLmRestarts) + " runs)";
      }
      return f;
    }
    case Method::Icp: {
      IcpD icp;
      icp.setInputSource(detail::to_cloud(s));
      icp.setInputTarget(detail::to_cloud(t));
      icp.setMaximumIterations(es.icp.max_iterations);
      icp.setMaxCorrespondenceDistance(es.icp.max_correspondence_distance_mm);
      icp.setTransformationEpsilon(es.icp.translation_epsilon_mm * es.icp.translation_epsilon_mm);
      icp.setTransformationRotationEpsilon(std::cos(es.icp.rotation_epsilon_deg * kPi / 180.0));
      CloudD aligned;
      icp.align(aligned);
      f.iterations = icp.iterations();
      f.T = to_iso(icp.getFinalTransformation());
      const Matrix4 step = icp.last_step();
      const double eps_mm = es.icp.translation_epsilon_mm;
      const bool small = step.topRightCorner<3, 1>().squaredNorm() <= eps_mm * eps_mm &&
                         0.5 * (step.topLeftCorner<3, 3>().trace() - 1) >=
                             std::cos(es.icp.rotation_epsilon_deg * kPi / 180.0);
      detail::icp_termination<double>(icp.getConvergeCriteria(), "ICP", f.iterations,
                                      es.icp.max_iterations, small, f.termination, f.detail);
      return f;
    }
  }
  return f;
}

std::vector<bool> ransac_inliers(const Eigen::Matrix3Xd& s, const Eigen::Matrix3Xd& t,
                                 const PclRejection& r, bool& found) {
  // PCL's sample-consensus registration model works on float points; the data is centred, so
  // float keeps 1e-5 mm, far below any sensible inlier threshold.
  auto to_float = [](const Eigen::Matrix3Xd& m) {
    pcl::PointCloud<pcl::PointXYZ>::Ptr c(new pcl::PointCloud<pcl::PointXYZ>);
    for (Eigen::Index i = 0; i < m.cols(); ++i)
      c->push_back(pcl::PointXYZ(static_cast<float>(m(0, i)), static_cast<float>(m(1, i)),
                                 static_cast<float>(m(2, i))));
    return c;
  };
  pcl::registration::CorrespondenceRejectorSampleConsensus<pcl::PointXYZ> rej;
  rej.setInputSource(to_float(s));
  rej.setInputTarget(to_float(t));
  rej.setInlierThreshold(r.value);
  rej.setMaximumIterations(r.iterations);
  rej.setRefineModel(false);
  pcl::Correspondences all;
  for (int i = 0; i < static_cast<int>(s.cols()); ++i) all.emplace_back(i, i, 0.0f);
  pcl::Correspondences kept;
  rej.getRemainingCorrespondences(all, kept);
  // On failure PCL hands back every correspondence with an identity model.
  found = !(kept.size() == all.size() && rej.getBestTransformation().isIdentity(0.0));
  std::vector<bool> in(static_cast<std::size_t>(s.cols()), false);
  for (const auto& c : kept) in[static_cast<std::size_t>(c.index_query)] = true;
  return in;
}

std::vector<bool> residual_inliers(const Eigen::VectorXd& residual, const PclRejection& r) {
  pcl::Correspondences all;
  const bool squared = r.kind == PclRejection::Distance || r.kind == PclRejection::Trimmed;
  for (Eigen::Index i = 0; i < residual.size(); ++i) {
    const double d = std::max(residual[i], kResidualFloorMm);
    all.emplace_back(static_cast<int>(i), static_cast<int>(i),
                     static_cast<float>(squared ? d * d : d));
  }
  pcl::Correspondences kept;
  if (r.kind == PclRejection::Distance) {
    pcl::registration::CorrespondenceRejectorDistance rej;
    rej.setMaximumDistance(static_cast<float>(r.value));
    rej.getRemainingCorrespondences(all, kept);
  } else if (r.kind == PclRejection::Median) {
    pcl::registration::CorrespondenceRejectorMedianDistance rej;
    rej.setMedianFactor(r.value);
    rej.getRemainingCorrespondences(all, kept);
  } else {
    pcl::registration::CorrespondenceRejectorTrimmed rej;
    rej.setOverlapRatio(static_cast<float>(r.value));
    rej.setMinCorrespondences(3);
    rej.getRemainingCorrespondences(all, kept);
  }
  std::vector<bool> in(static_cast<std::size_t>(residual.size()), false);
  for (const auto& c : kept) in[static_cast<std::size_t>(c.index_query)] = true;
  return in;
}

}  // namespace
}  // namespace coreg

extern "C" const coreg::detail::PclBackend* coreg_pcl_backend_v2() {
  static const coreg::detail::PclBackend backend = [] {
    // PCL's own console messages stay quiet: coreg reports what its estimators did.
    pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
    coreg::detail::PclBackend b{};
    b.fit_pairs = coreg::fit_pairs;
    b.ransac_inliers = coreg::ransac_inliers;
    b.residual_inliers = coreg::residual_inliers;
    b.register_clouds = coreg::detail::register_clouds_pcl;
    return b;
  }();
  return &backend;
}
