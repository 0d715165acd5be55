#pragma once
// Rigid transforms and their three written forms (docs/frames.md, "Rotations"):
//   r = (alpha, beta, gamma) in degrees, fixed axes x, y, z: R = Rz(gamma) * Ry(beta) * Rx(alpha);
//   KUKA writes the same rotation as A, B, C with A = gamma, B = beta, C = alpha.
// Angles are radians inside coreg; these functions are the edge where degrees come in and go out.
#include <Eigen/Geometry>

namespace coreg {

/// R = Rz(gamma) Ry(beta) Rx(alpha), angles (alpha, beta, gamma) in degrees.
Eigen::Matrix3d rotation_from_deg(const Eigen::Vector3d& alpha_beta_gamma_deg);

/// (alpha, beta, gamma) in degrees with beta in [-90, 90]; at beta = +-90 deg (gimbal lock)
/// alpha is set to 0 and gamma carries the whole rotation about z.
Eigen::Vector3d rotation_to_deg(const Eigen::Matrix3d& R);

/// Transform from translation (mm) and (alpha, beta, gamma) (deg).
Eigen::Isometry3d pose_from_deg(const Eigen::Vector3d& translation_mm,
                                const Eigen::Vector3d& alpha_beta_gamma_deg);

/// KUKA frame X, Y, Z (mm), A, B, C (deg), R = Rz(A) Ry(B) Rx(C).
Eigen::Isometry3d pose_from_kuka(const Eigen::Matrix<double, 6, 1>& xyzabc);
Eigen::Matrix<double, 6, 1> pose_to_kuka(const Eigen::Isometry3d& T);

/// Largest deviation of R from an orthonormal matrix with det +1: max |R^T R - I| and |det R - 1|.
double rotation_defect(const Eigen::Matrix3d& R);

}  // namespace coreg
