#pragma once
// The point spacing of a cloud, shared by global registration (its automatic voxel) and the
// judgements that need a cloud's own length scale (surface determinacy, divergence).
#include <Eigen/Core>

namespace coreg::detail {

/// The median distance from a sample of points to the nearest of another sample (odd against
/// even positions, at most 4,000 each): the spacing of a scan whose neighbours alternate, up to
/// about 1.4 x the spacing of one in random order. Duplicates are skipped; 0 for fewer than 2
/// distinct points.
double point_spacing(const Eigen::Matrix3Xd& p);

}  // namespace coreg::detail
