#pragma once
// PCD headers through PCL (private to coreg_io); reading is in cloud_file.hpp.
#include <string>

#include "coreg/io/point_set.hpp"

namespace coreg::detail {
/// PCL's header of a binary PCD file with n unorganised points of double x, y, z (and normals).
std::string pcd_header_double(std::size_t n, bool normals);
}  // namespace coreg::detail
