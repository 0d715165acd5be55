#include "coreg/registration/estimation.hpp"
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

#include "coreg/io/error.hpp"
#include "coreg/io/memory.hpp"
#include "coreg/io/pose.hpp"
#include "coreg/io/text_table.hpp"
#include "coreg/registration/pairs.hpp"
#include "coreg/registration/statistics.hpp"

namespace coreg {
namespace {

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

struct Fit {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  Termination termination = Termination::Failed;
  std::string detail;
  int iterations = 0;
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

// Fits target = T * source with the chosen estimator on the given (centred) pairs.
Fit fit_pairs(const Eigen::Matrix3Xd& s, const Eigen::Matrix3Xd& t, const EstimationSettings& es) {
  Fit f;
  Matrix4 M = Matrix4::Identity();
  switch (es.method) {
    case Method::Kabsch: {
      f.T = kabsch(s, t);
      f.termination = Termination::Converged;
      f.detail = "closed-form solution (one pass in double precision, 3x3 SVD)";
      return f;
    }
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
                                 const RejectionSettings& r, bool& found) {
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
  rej.setMaximumIterations(r.ransac_iterations);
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

std::vector<bool> residual_inliers(const Eigen::VectorXd& residual, const RejectionSettings& r) {
  pcl::Correspondences all;
  const bool squared = r.kind == RejectKind::Distance || r.kind == RejectKind::Trimmed;
  for (Eigen::Index i = 0; i < residual.size(); ++i) {
    const double d = std::max(residual[i], kResidualFloorMm);
    all.emplace_back(static_cast<int>(i), static_cast<int>(i),
                     static_cast<float>(squared ? d * d : d));
  }
  pcl::Correspondences kept;
  if (r.kind == RejectKind::Distance) {
    pcl::registration::CorrespondenceRejectorDistance rej;
    rej.setMaximumDistance(static_cast<float>(r.value));
    rej.getRemainingCorrespondences(all, kept);
  } else if (r.kind == RejectKind::Median) {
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

std::size_t RegistrationResult::n_inliers() const {
  return static_cast<std::size_t>(std::count(inlier.begin(), inlier.end(), true));
}

Method parse_method(const std::string& name) {
  if (name == "kabsch") return Method::Kabsch;
  if (name == "svd") return Method::Svd;
  if (name == "dq") return Method::DualQuaternion;
  if (name == "lm") return Method::Lm;
  if (name == "icp") return Method::Icp;
  throw InputError("--method: '" + name + "' is not one of kabsch, svd, dq, lm, icp");
}

std::string method_name(Method m) {
  switch (m) {
    case Method::Kabsch:
      return "kabsch";
    case Method::Svd:
      return "svd";
    case Method::DualQuaternion:
      return "dq";
    case Method::Lm:
      return "lm";
    case Method::Icp:
      return "icp";
  }
  return "?";
}

std::string termination_name(Termination t) {
  switch (t) {
    case Termination::Converged:
      return "converged";
    case Termination::MaxIterations:
      return "max_iterations";
    case Termination::Degenerate:
      return "degenerate";
    case Termination::TooFewCorrespondences:
      return "too_few_correspondences";
    case Termination::Failed:
      return "failed";
  }
  return "?";
}

void IcpSettings::validate() const {
  if (max_iterations < 1) throw InputError("--max-iterations must be at least 1");
  if (!(max_correspondence_distance_mm > 0))
    throw InputError("--max-correspondence-distance must be > 0 mm");
  if (!(translation_epsilon_mm > 0) || !std::isfinite(translation_epsilon_mm))
    throw InputError("--translation-epsilon must be a positive number of mm");
  if (!(rotation_epsilon_deg > 0) || !(rotation_epsilon_deg < 90))
    throw InputError("--rotation-epsilon must be between 0 and 90 deg");
}

void RejectionSettings::validate() const {
  const std::string name = rejection_name(*this);
  switch (kind) {
    case RejectKind::None:
      return;
    case RejectKind::Distance:
    case RejectKind::Ransac:
      if (!(value > 0) || !std::isfinite(value))
        throw InputError("--reject " + name + ": the threshold must be a positive number of mm");
      break;
    case RejectKind::Median:
      if (!(value >= 1) || !std::isfinite(value))
        throw InputError("--reject " + name + ": the factor must be at least 1");
      break;
    case RejectKind::Trimmed:
      if (!(value > 0 && value <= 1))
        throw InputError("--reject " + name + ": the ratio kept must be in (0, 1]");
      break;
  }
  if (ransac_iterations < 1) throw InputError("--ransac-iterations must be at least 1");
  if (max_rounds < 1) throw InputError("--max-rounds must be at least 1");
}

RejectionSettings parse_rejection(const std::string& spec) {
  RejectionSettings r;
  if (spec.empty() || spec == "none") return r;
  const auto colon = spec.find(':');
  const std::string kind = spec.substr(0, colon);
  if (kind == "distance")
    r.kind = RejectKind::Distance;
  else if (kind == "median")
    r.kind = RejectKind::Median;
  else if (kind == "ransac")
    r.kind = RejectKind::Ransac;
  else if (kind == "trimmed")
    r.kind = RejectKind::Trimmed;
  else
    throw InputError(
        "--reject: '" + spec +
        "' is not one of none, distance:<mm>, median:<factor>, ransac:<mm>, trimmed:<ratio>");
  if (colon == std::string::npos)
    throw InputError("--reject " + spec + ": needs a value, e.g. " + kind + ":" +
                     (r.kind == RejectKind::Trimmed  ? "0.95"
                      : r.kind == RejectKind::Median ? "3"
                                                     : "0.5"));
  TextFormat f;
  f.decimal = Decimal::Point;
  r.value = parse_number(spec.substr(colon + 1), f, "--reject", 0, "");
  r.validate();
  return r;
}

std::string rejection_name(const RejectionSettings& r) {
  switch (r.kind) {
    case RejectKind::None:
      return "none";
    case RejectKind::Distance:
      return "distance:" + format_number(r.value);
    case RejectKind::Median:
      return "median:" + format_number(r.value);
    case RejectKind::Ransac:
      return "ransac:" + format_number(r.value);
    case RejectKind::Trimmed:
      return "trimmed:" + format_number(r.value);
  }
  return "?";
}

RegistrationResult estimate_rigid(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                                  const EstimationSettings& settings) {
  settings.icp.validate();
  settings.rejection.validate();
  if (source.cols() != target.cols())
    throw std::invalid_argument("estimate_rigid: source and target differ in size");
  pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
  RegistrationResult res;
  res.method = settings.method;
  const auto n = static_cast<std::size_t>(source.cols());
  res.inlier.assign(n, true);
  res.residual_mm.resize(static_cast<Eigen::Index>(n));
  prefer_huge_pages(res.residual_mm.data(), n * sizeof(double));
  res.residual_mm.setConstant(std::nan(""));

  res.geometry = check_geometry(source, "source");
  if (res.geometry.ok()) res.geometry = check_geometry(target, "target");
  if (!res.geometry.ok()) {
    res.termination = res.geometry.kind == GeometryKind::TooFew ? Termination::TooFewCorrespondences
                                                                : Termination::Degenerate;
    res.detail = res.geometry.message;
    return res;
  }

  // PCL's estimators compute in float: they work in coordinates shifted by the source centroid
  // (the same shift for both sets, so that the iterative methods still start from the
  // identity), numbers of the size of the workspace, not of the distance to the tracker.
  // coreg's kabsch accumulates in double about its first pair: no shifted copies of its pairs.
  const bool shift = settings.method != Method::Kabsch;
  const Eigen::Vector3d c =
      shift ? Eigen::Vector3d(source.rowwise().mean()) : Eigen::Vector3d::Zero();
  Eigen::Matrix3Xd shifted_source, shifted_target;
  if (shift) {
    shifted_source = source.colwise() - c;
    shifted_target = target.colwise() - c;
  }
  const Eigen::Matrix3Xd& s = shift ? shifted_source : source;
  const Eigen::Matrix3Xd& t = shift ? shifted_target : target;
  auto uncentre = [&](const Eigen::Isometry3d& Tc) {
    return Eigen::Translation3d(c) * Tc * Eigen::Translation3d(-c);
  };
  auto residuals = [&](const Eigen::Isometry3d& Tc) -> Eigen::VectorXd {
    const Eigen::Matrix3d R = Tc.linear();
    const Eigen::Vector3d d = Tc.translation();
    Eigen::VectorXd r(s.cols());
    prefer_huge_pages(r.data(), static_cast<std::size_t>(r.size()) * sizeof(double));
    for (Eigen::Index i = 0; i < s.cols(); ++i) r[i] = (R * s.col(i) + d - t.col(i)).norm();
    return r;
  };

  const RejectionSettings& rj = settings.rejection;
  Fit fit;
  auto fit_inliers = [&]() -> bool {
    const std::size_t k =
        static_cast<std::size_t>(std::count(res.inlier.begin(), res.inlier.end(), true));
    if (k == n) {
      // Every pair: checked above already, and no copy of a million pairs.
      fit = fit_pairs(s, t, settings);
    } else {
      const Eigen::Matrix3Xd si = select_columns(s, res.inlier);
      const Eigen::Matrix3Xd ti = select_columns(t, res.inlier);
      const GeometryCheck g = check_geometry(si, "the pairs kept after rejection");
      if (!g.ok()) {
        fit = Fit{};
        fit.termination = k < 3 ? Termination::TooFewCorrespondences : Termination::Degenerate;
        fit.detail = g.message;
        return false;
      }
      fit = fit_pairs(si, ti, settings);
    }
    return fit.termination == Termination::Converged ||
           fit.termination == Termination::MaxIterations;
  };

  bool ok = true;
  if (rj.kind == RejectKind::None) {
    ok = fit_inliers();
  } else if (rj.kind == RejectKind::Ransac) {
    bool found = false;
    res.inlier = ransac_inliers(s, t, rj, found);
    res.rounds = 1;
    if (!found) {
      res.termination = Termination::Failed;
      res.detail =
          "RANSAC found no model with 3 or more inliers within " + format_number(rj.value) + " mm";
      return res;
    }
    ok = fit_inliers();
  } else {
    bool stable = false;
    for (res.rounds = 1; res.rounds <= rj.max_rounds; ++res.rounds) {
      ok = fit_inliers();
      if (!ok) break;
      std::vector<bool> next = residual_inliers(residuals(fit.T), rj);
      if (next == res.inlier) {
        stable = true;
        break;
      }
      res.inlier = std::move(next);
    }
    if (ok && !stable) {
      res.rounds = rj.max_rounds;
      fit.termination = Termination::MaxIterations;
      fit.detail = "the set of rejected pairs still changed after " +
                   std::to_string(rj.max_rounds) + " fit-reject rounds; " + fit.detail;
    }
  }
  res.termination = fit.termination;
  res.detail = fit.detail;
  res.iterations = fit.iterations;
  if (!ok) return res;

  const Eigen::Isometry3d T = uncentre(fit.T);
  if (!T.matrix().allFinite() || rotation_defect(T.linear()) > 1e-9) {
    res.termination = Termination::Failed;
    res.detail = "the estimator returned a transform that is not rigid (" + res.detail + ")";
    return res;
  }
  res.T_target_source = T;
  res.residual_mm = residuals(fit.T);
  double ss = 0;
  std::size_t k = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (res.inlier[i]) {
      ss += res.residual_mm[static_cast<Eigen::Index>(i)] *
            res.residual_mm[static_cast<Eigen::Index>(i)];
      ++k;
    }
  res.rms_inliers_mm = std::sqrt(ss / static_cast<double>(k));
  // Why each pair was left out, in the terms of its rejector.
  const double med =
      rj.kind == RejectKind::Median
          ? median(std::vector<double>(res.residual_mm.data(), res.residual_mm.data() + n))
          : 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    if (res.inlier[i]) continue;
    RejectedPair rp;
    rp.index = i;
    rp.residual_mm = res.residual_mm[static_cast<Eigen::Index>(i)];
    const std::string r = format_number(std::round(rp.residual_mm * 1e4) / 1e4);
    switch (rj.kind) {
      case RejectKind::Distance:
        rp.reason = "residual " + r + " mm > " + format_number(rj.value) + " mm";
        break;
      case RejectKind::Median:
        rp.reason = "residual " + r + " mm > " + format_number(rj.value) + " x median residual " +
                    format_number(std::round(med * 1e4) / 1e4) + " mm";
        break;
      case RejectKind::Ransac:
        rp.reason = "outside the RANSAC consensus (inlier threshold " + format_number(rj.value) +
                    " mm); residual " + r + " mm";
        break;
      case RejectKind::Trimmed:
        rp.reason = "among the worst " + format_number(std::round((1 - rj.value) * 1e4) / 1e2) +
                    " % of pairs; residual " + r + " mm";
        break;
      case RejectKind::None:
        break;
    }
    res.rejected.push_back(rp);
  }
  return res;
}

}  // namespace coreg
