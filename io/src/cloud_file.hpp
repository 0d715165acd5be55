#pragma once
// PCD and PLY files, checked before anything is parsed (private to coreg_io).
//
// PCL's own readers trust the header: an empty PCD file crashes loadPCDFile, a PLY header with
// 2^32+1 vertices aborts on an assert, WIDTH -5 throws std::length_error, a huge POINTS count
// allocates gigabytes, an ASCII row "foo bar baz" loads as (0, 0, 0) and a truncated header loads
// as 0 points, all with success. So coreg reads the header itself, checks every field, every count
// against what the file's size can hold, and only then touches the data: ASCII and binary rows
// directly (a memcpy per field), binary_compressed PCD through PCL's LZF decompressor.
#include <cstdint>
#include <string>

#include "coreg/core/error.hpp"
#include "coreg/core/point_set.hpp"

namespace coreg::detail {

/// A line or point number as PointSet::lines holds it; InputError past 2^32 - 1.
inline std::uint32_t line_number(std::size_t line, const std::string& path) {
  if (line > 0xffffffffu)
    throw InputError(path, 0, "", "more than 4294967295 lines or points: more than coreg reads");
  return static_cast<std::uint32_t>(line);
}

struct CloudFile {
  /// x, y, z (and normal_x, normal_y, normal_z or nx, ny, nz when all three are present) of every
  /// point as the file holds them (NaN included), in the file's unit; no ids.
  PointSet points;
  /// True when points.lines are line numbers (ASCII data), false when they are point numbers.
  bool lines_are_lines = false;
  /// The unit a header comment "unit: m" names (PCD "# unit: m", PLY "comment unit: m", as coreg
  /// writes them), and its line; empty when none does.
  std::string unit;
  std::size_t unit_line = 0;
};

/// Throws InputError naming the file, the header line (or the byte offset of binary data) and the
/// field for every inconsistency; see cloud_file.cpp for the list.
CloudFile read_pcd(const std::string& path);
CloudFile read_ply(const std::string& path);

}  // namespace coreg::detail
