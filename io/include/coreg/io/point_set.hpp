#pragma once
// The one point-set type of coreg: 3xN doubles in millimetres, with optional ids and the place in
// the source file each point came from.
#include <Eigen/Core>
#include <cstddef>
#include <string>
#include <vector>

namespace coreg {

struct PointSet {
  Eigen::Matrix3Xd xyz;            ///< coordinates in mm, one column per point
  std::vector<std::string> ids;    ///< one per point, or empty when the source had no ids
  std::vector<std::size_t> lines;  ///< 1-based line (text) or point index (PCD/PLY) per point
  std::string source;              ///< file name, for messages

  std::size_t size() const { return static_cast<std::size_t>(xyz.cols()); }
  bool has_ids() const { return !ids.empty(); }
};

}  // namespace coreg
