// assess_surface_determinacy (determinacy.hpp): the target's surface, thinned and given normals
// through PCL (pcl_plugin.hpp), the overlap found on coreg's k-d tree (nearest.hpp), the motions
// the surface leaves free by a generalised eigenproblem.
#include "coreg/registration/determinacy.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>

#include "coreg/io/text_table.hpp"
#include "nearest.hpp"
#include "pcl_plugin.hpp"
#include "spacing.hpp"

namespace coreg {
namespace {

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;
constexpr double kDeg = 180.0 / 3.14159265358979323846;
constexpr int kNormalNeighbours = 20;
constexpr std::size_t kMinCovered = 6;  // fewer thinned points say nothing of a surface

// The target's surface: thinned points (about `origin`, in floats as PCL sees them) with their
// normals, the points in double.
struct Surface {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  double voxel = 0;
  std::vector<float> xyz;
  Eigen::Matrix3Xd points, normals;
};

double diagonal(const Eigen::Matrix3Xd& p) {
  return (p.rowwise().maxCoeff() - p.rowwise().minCoeff()).norm();
}

Surface surface_of(const Eigen::Matrix3Xd& target, int threads) {
  Surface s;
  s.origin = target.rowwise().mean();
  s.voxel = std::max(diagonal(target) / 100, detail::point_spacing(target));
  std::vector<float> all(3 * static_cast<std::size_t>(target.cols()));
  for (Eigen::Index i = 0; i < target.cols(); ++i)
    for (int k = 0; k < 3; ++k)
      all[3 * static_cast<std::size_t>(i) + k] = static_cast<float>(target(k, i) - s.origin[k]);
  s.xyz.resize(all.size());
  const std::size_t m = pcl_plugin::voxel_grid(all.data(), static_cast<std::size_t>(target.cols()),
                                               static_cast<float>(s.voxel), s.xyz.data());
  s.xyz.resize(3 * m);
  std::vector<float> n(3 * m);
  if (m > 3)
    pcl_plugin::normals(s.xyz.data(), m, std::min<int>(kNormalNeighbours, static_cast<int>(m) - 1),
                        threads, n.data());
  s.points.resize(3, static_cast<Eigen::Index>(m));
  s.normals.resize(3, static_cast<Eigen::Index>(m));
  for (std::size_t i = 0; i < m; ++i)
    for (int k = 0; k < 3; ++k) {
      s.points(k, static_cast<Eigen::Index>(i)) = static_cast<double>(s.xyz[3 * i + k]) + s.origin[k];
      s.normals(k, static_cast<Eigen::Index>(i)) = m > 3 ? n[3 * i + k] : NAN;
    }
  return s;
}

// Which thinned target points the overlap's source points lie on (within two voxels), and the
// sum of the squared distances of those source points from the surface along its normals: the
// point-to-plane residuals, free of the sampling's offsets along the surface.
struct Coverage {
  std::vector<Eigen::Index> covered;
  std::size_t on = 0;  // source points on a covered point
  double ssr = 0;
};

Coverage coverage_of(const Eigen::Matrix3Xd& moved, const std::vector<bool>& overlap,
                     const Surface& s, int threads) {
  const detail::NearestIndex index(s.xyz);
  std::vector<std::size_t> query;
  for (Eigen::Index i = 0; i < moved.cols(); ++i)
    if (overlap.empty() || overlap[static_cast<std::size_t>(i)])
      query.push_back(static_cast<std::size_t>(i));
  ThreadTeam team(threads);
  std::vector<std::int64_t> nn;
  std::vector<float> d2;
  index.nearest_all(
      query.size(),
      [&](std::size_t k, float q[3]) {
        for (int c = 0; c < 3; ++c)
          q[c] = static_cast<float>(moved(c, static_cast<Eigen::Index>(query[k])) - s.origin[c]);
      },
      {}, detail::search_bound(4 * s.voxel * s.voxel), team, nn, d2);
  Coverage cov;
  std::vector<bool> hit(static_cast<std::size_t>(s.points.cols()), false);
  for (std::size_t k = 0; k < query.size(); ++k) {
    const std::int64_t j = nn[k];
    if (j < 0 || !s.normals.col(static_cast<Eigen::Index>(j)).allFinite()) continue;
    hit[static_cast<std::size_t>(j)] = true;
    const Eigen::Vector3d d = moved.col(static_cast<Eigen::Index>(query[k])) -
                              s.points.col(static_cast<Eigen::Index>(j));
    const double e = s.normals.col(static_cast<Eigen::Index>(j)).dot(d);
    cov.ssr += e * e;
    ++cov.on;
  }
  for (std::size_t j = 0; j < hit.size(); ++j)
    if (hit[j]) cov.covered.push_back(static_cast<Eigen::Index>(j));
  return cov;
}

// The sums H (normal part of a motion) and M (the whole motion) over the covered points, about
// their centroid c, both divided by their count: x^T M x is a motion's mean square.
struct Moments {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  Matrix6d H = Matrix6d::Zero(), M = Matrix6d::Zero();
  double extent = 0;  // RMS extent along the principal axis
};

Moments moments_of(const Surface& s, const std::vector<Eigen::Index>& covered) {
  Moments m;
  const double n = static_cast<double>(covered.size());
  for (const Eigen::Index j : covered) m.c += s.points.col(j) / n;
  Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
  for (const Eigen::Index j : covered) {
    const Eigen::Vector3d p = s.points.col(j) - m.c;
    Eigen::Matrix<double, 3, 6> J;
    J << 0, p.z(), -p.y(), 1, 0, 0,  // -[p]x: the turn w moves p by w x p = -[p]x w
        -p.z(), 0, p.x(), 0, 1, 0,   //
        p.y(), -p.x(), 0, 0, 0, 1;
    const Eigen::Matrix<double, 1, 6> a = s.normals.col(j).transpose() * J;
    m.H.noalias() += a.transpose() * a / n;
    m.M.noalias() += J.transpose() * J / n;
    S.noalias() += p * p.transpose() / n;
  }
  m.extent = std::sqrt(std::max(0.0, Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(S)
                                         .eigenvalues()
                                         .maxCoeff()));
  return m;
}

// One eigen-motion x = (w, v) (x^T M x = 1) described: its axis, a point on it, its share.
SurfaceMotion motion_of(const Vector6d& x, double s, const Moments& m, double sigma,
                        std::size_t covered, double min_constraint) {
  SurfaceMotion mo;
  const Eigen::Vector3d w = x.head<3>(), v = x.tail<3>();
  mo.constraint = std::sqrt(std::clamp(s, 0.0, 1.0));
  mo.rotation_share = std::clamp(w.dot(m.M.topLeftCorner<3, 3>() * w), 0.0, 1.0);
  if (mo.rotation_share >= 0.5 && w.norm() > 0) {
    mo.axis = w.normalized();
    mo.point = m.c + w.cross(v) / w.squaredNorm();
  } else if (v.norm() > 0) {
    mo.axis = v.normalized();
    mo.point = m.c;
  }
  const double info = static_cast<double>(covered) * std::max(s, 0.0);
  mo.std_displacement =
      info > 0 ? sigma / std::sqrt(info) : std::numeric_limits<double>::infinity();
  mo.std_rotation_deg = mo.std_displacement * w.norm() * kDeg;
  // The residuals' uncertainty is the pairs' posedness to judge (posedness.hpp); here only
  // what the shape leaves free.
  mo.determined = mo.constraint >= min_constraint;
  return mo;
}

std::string vec(const Eigen::Vector3d& a, int decimals) {
  return "(" + format_fixed(a.x(), decimals) + ", " + format_fixed(a.y(), decimals) + ", " +
         format_fixed(a.z(), decimals) + ")";
}

// The free motions split into turns and slides (the span of the undetermined eigen-motions:
// combinations with no turn are slides), named, with the shape they suggest.
std::string name_free_motions(const std::vector<Vector6d>& free, const Moments& m, int decimals) {
  const auto k = static_cast<Eigen::Index>(free.size());
  Eigen::Matrix<double, 6, Eigen::Dynamic> X(6, k);
  for (Eigen::Index i = 0; i < k; ++i) X.col(i) = free[static_cast<std::size_t>(i)];
  // The turn parts in the metric of the mean square: singular values are each combination's
  // share of turn (the columns of X are M-orthonormal).
  const Eigen::LLT<Eigen::Matrix3d> llt(m.M.topLeftCorner<3, 3>());
  const Eigen::MatrixXd W = llt.matrixU() * X.topRows<3>();
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(W, Eigen::ComputeFullV);
  std::vector<Vector6d> turns, slides;
  for (Eigen::Index j = 0; j < k; ++j) {
    const double share = j < svd.singularValues().size() ? svd.singularValues()[j] : 0.0;
    (share * share >= 0.5 ? turns : slides).push_back(X * svd.matrixV().col(j));
  }
  Eigen::Matrix3Xd T(3, static_cast<Eigen::Index>(slides.size()));
  for (std::size_t i = 0; i < slides.size(); ++i)
    T.col(static_cast<Eigen::Index>(i)) = slides[i].tail<3>().normalized();
  std::vector<std::string> parts;
  for (const Vector6d& x : turns) {
    const Eigen::Vector3d w = x.head<3>();
    Eigen::Vector3d v = x.tail<3>();
    if (T.cols() > 0) v -= T * Eigen::MatrixXd(T).completeOrthogonalDecomposition().solve(v);
    const Eigen::Vector3d through = m.c + w.cross(v) / w.squaredNorm();
    parts.push_back(turns.size() == 3 ? "every rotation about " + vec(through, decimals)
                                      : "the rotation about " + vec(w.normalized(), 3) +
                                            " through " + vec(through, decimals));
    if (turns.size() == 3) break;
  }
  const Eigen::Vector3d normal =
      slides.size() == 2 ? Eigen::Vector3d(T.col(0)).cross(Eigen::Vector3d(T.col(1))).normalized()
                         : Eigen::Vector3d::Zero();
  if (slides.size() == 3)
    parts.push_back("every translation");
  else if (slides.size() == 2)
    parts.push_back("every translation normal to " + vec(normal, 3));
  else if (slides.size() == 1)
    parts.push_back("the translation along " + vec(T.col(0), 3));
  std::string text;
  for (std::size_t i = 0; i < parts.size(); ++i)
    text += (i == 0 ? "" : i + 1 == parts.size() ? " and " : ", ") + parts[i];
  const bool along = turns.size() == 1 && slides.size() == 1 &&
                     std::abs(turns[0].head<3>().normalized().dot(T.col(0))) > 0.9;
  const bool across = turns.size() == 1 && slides.size() == 2 &&
                      std::abs(turns[0].head<3>().normalized().dot(normal)) > 0.9;
  if (turns.size() == 3)
    text += ": a sphere";
  else if (turns.size() == 1 && slides.empty()) text += ": a surface of revolution";
  else if (along) text += ": a cylinder";
  else if (across) text += ": a plane, or parallel planes";
  else if (turns.empty() && slides.size() == 1)
    text += ": a surface extruded along it (parallel planes, a corridor)";
  return text;
}

std::string describe(const SurfaceDeterminacy& d, const std::vector<Vector6d>& free,
                     const Moments& m) {
  const int decimals = std::clamp(3 - static_cast<int>(std::floor(std::log10(m.extent))), 0, 6);
  double worst = 0;
  for (const SurfaceMotion& mo : d.motions)
    if (!mo.determined) worst = std::max(worst, mo.constraint);
  return "undetermined by the surfaces: " + name_free_motions(free, m, decimals) +
         "; such a motion moves the " + std::to_string(d.overlap) +
         " overlapping points off the target's surface by at most " +
         format_fixed(100 * worst, 1) + " % of its size ({min_surface_constraint} " +
         format_number(100 * d.min_constraint) + " %)";
}

}  // namespace

SurfaceDeterminacy assess_surface_determinacy(const Eigen::Matrix3Xd& moved,
                                              const std::vector<bool>& overlap,
                                              const Eigen::Matrix3Xd& target,
                                              const PosednessPolicy& policy, int threads) {
  SurfaceDeterminacy d;
  d.min_constraint = policy.min_surface_constraint;
  d.overlap = overlap.empty() ? static_cast<std::size_t>(moved.cols())
                              : static_cast<std::size_t>(
                                    std::count(overlap.begin(), overlap.end(), true));
  if (d.overlap < kMinCovered || target.cols() < static_cast<Eigen::Index>(kMinCovered)) return d;
  const Surface s = surface_of(target, threads);
  d.voxel = s.voxel;
  const Coverage cov = coverage_of(moved, overlap, s, threads);
  const std::vector<Eigen::Index>& covered = cov.covered;
  d.covered = covered.size();
  if (covered.size() < kMinCovered) return d;
  const Moments m = moments_of(s, covered);
  d.sigma = std::max(std::sqrt(cov.ssr / static_cast<double>(cov.on)),
                     policy.noise_floor_share * m.extent);
  d.assessed = true;
  // M is positive definite unless the covered points are collinear (which the geometry checks
  // before any fit refuse); its smallest eigenvalue is the points' least RMS turn lever.
  const Eigen::GeneralizedSelfAdjointEigenSolver<Matrix6d> es(m.H, m.M);
  std::vector<Vector6d> free;
  for (int k = 0; k < 6; ++k) {
    const Vector6d x = es.eigenvectors().col(k);
    d.motions.push_back(
        motion_of(x, es.eigenvalues()[k], m, d.sigma, covered.size(), d.min_constraint));
    if (!d.motions.back().determined) free.push_back(x);
  }
  d.undetermined = !free.empty();
  if (d.undetermined) d.message = describe(d, free, m);
  return d;
}

}  // namespace coreg
