#pragma once
// The text forms every job prints: Table 1 / Table 2 and a pose in one line.
#include <Eigen/Geometry>
#include <string>

#include "coreg/registration/statistics.hpp"

namespace coreg {

/// Table 1 / Table 2 layout: one row per component, mean, min, max, sigma (mm).
std::string stats_table(const std::string& title, const DeviationStats& s, bool primed);

/// "t = (x, y, z) mm, r = (alpha, beta, gamma) deg".
std::string pose_line(const Eigen::Isometry3d& T);

}  // namespace coreg
