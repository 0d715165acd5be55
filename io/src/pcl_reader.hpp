#pragma once
// PCD and PLY through PCL (private to coreg_io).
#include <string>

#include "coreg/io/point_set.hpp"

namespace coreg::detail {
/// x, y, z of every point, read at the file's own precision (float or double), no ids.
PointSet read_pcl_points(const std::string& path, bool pcd);
}  // namespace coreg::detail
