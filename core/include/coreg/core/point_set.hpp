#pragma once
// The one point-set type of coreg: 3xN doubles in millimetres, with optional ids and the place in
// the source file each point came from.
#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "coreg/core/id_list.hpp"

namespace coreg {

struct PointSet {
  Eigen::Matrix3Xd xyz;  ///< coordinates in mm, one column per point
  IdList ids;            ///< one per point, or empty when the source had no ids
  /// 1-based line (text, ASCII PCD/PLY) or point number (binary PCD/PLY) per point; a file of
  /// more than 2^32 - 1 lines or points is refused.
  std::vector<std::uint32_t> lines;
  std::string source;  ///< file name, for messages
  /// Unit normals in the file (PCD/PLY fields normal_x, normal_y, normal_z), one column per
  /// point, or empty when the file has none.
  Eigen::Matrix3Xd normals;
  /// Points left out because a coordinate was NaN or infinite (PointReadOptions::drop_nonfinite).
  std::size_t nonfinite_removed = 0;
  /// "text", "pcd" or "ply": how the file was read.
  std::string format = "text";
  /// The unit of xyz: "mm", or empty when a PCD or PLY file was read without one given (the
  /// file's own unit, which coreg does not know: results are reported in it, not as mm).
  std::string unit = "mm";
  /// The factor the file's numbers were multiplied by to give mm (the unit a header names, or the
  /// one the caller gave), so that more columns of the file read in the same unit and a file
  /// written from these points can be in the same unit.
  double unit_to_mm = 1;

  std::size_t size() const { return static_cast<std::size_t>(xyz.cols()); }
  bool has_ids() const { return !ids.empty(); }
  bool has_normals() const { return normals.cols() > 0; }
};

}  // namespace coreg
