#pragma once
// Is a point set able to fix a rigid transform? Decided from the singular values of its centred
// scatter, never by hoping the solver notices.
#include <Eigen/Core>
#include <string>

namespace coreg {

enum class GeometryKind { Ok, TooFew, Coincident, Collinear };

struct GeometryCheck {
  GeometryKind kind = GeometryKind::Ok;
  std::size_t n = 0;
  Eigen::Vector3d spread_mm = Eigen::Vector3d::Zero();  ///< RMS extent along the principal axes,
                                                        ///< largest first
  bool nearly_collinear = false;  ///< spread_2 / spread_1 < 1e-3: rotation about the line is weak
  std::string message;            ///< empty when Ok
  bool ok() const { return kind == GeometryKind::Ok; }
};

/// No points is TooFew; one point is Coincident and two distinct points Collinear (degenerate,
/// not merely few: no number of copies of them fixes the rotation). Otherwise: not all at one place
/// (spread_1 <= 1e-9 mm), not on one line (spread_2 / spread_1 <= 1e-6: the spreads come from the
/// eigenvalues of the scatter, whose round-off leaves exactly collinear points a spread ratio of
/// about 1e-8). Coplanar points are fine for a rigid fit. `what` names the set.
GeometryCheck check_geometry(const Eigen::Matrix3Xd& points, const std::string& what);

/// The scale s of the least-squares similarity target_i ~ s R source_i + t (Umeyama 1991): about
/// 1 for two measurements of the same points, 1000 for a target in mm paired with a source in
/// metres read as mm. NaN when the source points coincide or the sizes differ.
double similarity_scale(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target);

}  // namespace coreg
