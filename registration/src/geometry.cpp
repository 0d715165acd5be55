#include "coreg/registration/geometry.hpp"

#include <algorithm>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <limits>
#include <cmath>

#include "coreg/io/text_table.hpp"

namespace coreg {

GeometryCheck check_geometry(const Eigen::Matrix3Xd& points, const std::string& what) {
  GeometryCheck g;
  g.n = static_cast<std::size_t>(points.cols());
  if (!points.allFinite()) {
    g.kind = GeometryKind::Coincident;
    g.message = what + ": non-finite coordinates";
    return g;
  }
  if (g.n == 0) {
    g.kind = GeometryKind::TooFew;
    g.message = what + ": no points; a rigid transform needs at least 3 not on one line";
    return g;
  }
  const Eigen::Vector3d c = points.rowwise().mean();
  // The centred scatter, a block of columns at a time: no centred copy of a million points.
  Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
  constexpr Eigen::Index kBlock = 4096;
  for (Eigen::Index b = 0; b < points.cols(); b += kBlock) {
    const Eigen::Matrix3Xd d =
        points.middleCols(b, std::min(kBlock, points.cols() - b)).colwise() - c;
    sum.noalias() += d * d.transpose();
  }
  const Eigen::Matrix3d scatter = sum / static_cast<double>(g.n);
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(scatter, Eigen::EigenvaluesOnly);
  const Eigen::Vector3d ev = es.eigenvalues().cwiseMax(0.0);  // ascending
  g.spread_mm = Eigen::Vector3d(std::sqrt(ev[2]), std::sqrt(ev[1]), std::sqrt(ev[0]));
  if (g.spread_mm[0] <= 1e-9) {
    g.kind = GeometryKind::Coincident;
    g.message =
        what + ": " +
        (g.n == 1 ? std::string("the one point") : "all " + std::to_string(g.n) + " points") +
        " coincide (RMS spread " + format_number(g.spread_mm[0]) + " mm)";
  } else if (g.n < 3 || g.spread_mm[1] <= 1e-6 * g.spread_mm[0]) {
    g.kind = GeometryKind::Collinear;
    g.message = what + ": the " + std::to_string(g.n) +
                " points lie on one line (RMS spread across it " + format_number(g.spread_mm[1]) +
                " mm, along it " + format_number(g.spread_mm[0]) +
                " mm); the rotation about that line is undetermined";
  }
  g.nearly_collinear = g.ok() && g.spread_mm[1] < 1e-3 * g.spread_mm[0];
  return g;
}

double similarity_scale(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target) {
  const Eigen::Index n = source.cols();
  if (n == 0 || target.cols() != n) return std::numeric_limits<double>::quiet_NaN();
  const Eigen::Vector3d ms = source.rowwise().mean(), mt = target.rowwise().mean();
  Eigen::Matrix3d cross = Eigen::Matrix3d::Zero();
  double var = 0;
  constexpr Eigen::Index kBlock = 4096;
  for (Eigen::Index b = 0; b < n; b += kBlock) {
    const Eigen::Index m = std::min(kBlock, n - b);
    const Eigen::Matrix3Xd ds = source.middleCols(b, m).colwise() - ms;
    const Eigen::Matrix3Xd dt = target.middleCols(b, m).colwise() - mt;
    cross.noalias() += dt * ds.transpose();
    var += ds.squaredNorm();
  }
  if (!(var > 0)) return std::numeric_limits<double>::quiet_NaN();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(cross, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const double d = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
  const Eigen::Vector3d sv = svd.singularValues();
  return (sv[0] + sv[1] + d * sv[2]) / var;
}

}  // namespace coreg
