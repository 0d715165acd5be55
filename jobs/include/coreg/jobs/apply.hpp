#pragma once
// coreg apply as one call: Eq. 6, the workpiece robot's target poses B_W_T_P =
// inverse(B_T_T'_B_W) * B_T_T_P for the tool robot's targets, with the corrected base transform
// of a compensation (Eq. 5).
#include <Eigen/Geometry>
#include <ostream>
#include <vector>

#include "coreg/io/point_file.hpp"

namespace coreg {

struct ApplyReport {
  std::vector<std::string> inputs;  ///< the files it was made from, never written over
  PoseList poses;  ///< B_W_T_P per target, X Y Z (mm) A B C (deg, KUKA), the targets' ids
  /// id,X,Y,Z,A,B,C as the command writes it.
  void write_csv(std::ostream& out) const;
};

/// Eq. 6 for every pose of `targets` (B_T_T_P, X Y Z A B C) with `B_T_T_B_W_corrected`.
ApplyReport run_apply(const Eigen::Isometry3d& B_T_T_B_W_corrected, const PoseList& targets);

}  // namespace coreg
