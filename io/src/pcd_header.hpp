#pragma once
// The header coreg writes on its binary PCD files (private to coreg_io); reading is in
// cloud_file.hpp.
#include <cstddef>
#include <string>

namespace coreg::detail {
/// The header of a binary PCD file with n unorganised points of double x, y, z (and normals),
/// byte for byte as PCL's PCDWriter::generateHeaderBinary writes it, DATA line included.
std::string pcd_header_double(std::size_t n, bool normals);
}  // namespace coreg::detail
