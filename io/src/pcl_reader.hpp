#pragma once
// PCD and PLY through PCL (private to coreg_io).
#include <string>

#include "coreg/io/point_set.hpp"

namespace coreg::detail {
/// x, y, z (and normal_x, normal_y, normal_z when all three are present) of every point, read at
/// the file's own precision (float or double), no ids.
PointSet read_pcl_points(const std::string& path, bool pcd);
}  // namespace coreg::detail

namespace coreg::detail {
/// PCL's header of a binary PCD file with n unorganised points of double x, y, z (and normals).
std::string pcd_header_double(std::size_t n, bool normals);
}  // namespace coreg::detail
