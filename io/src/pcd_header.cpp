#include "pcd_header.hpp"

namespace coreg::detail {

std::string pcd_header_double(std::size_t n, bool normals) {
  const std::string count = std::to_string(n);
  const char* six = normals ? " 8 8 8" : "";
  return std::string("# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z") +
         (normals ? " normal_x normal_y normal_z" : "") + "\nSIZE 8 8 8" + six + "\nTYPE F F F" +
         (normals ? " F F F" : "") + "\nCOUNT 1 1 1" + (normals ? " 1 1 1" : "") + "\nWIDTH " +
         count + "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " + count + "\nDATA binary\n";
}

}  // namespace coreg::detail
