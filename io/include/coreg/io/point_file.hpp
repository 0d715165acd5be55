#pragma once
// Reading measured or desired positions from point files: text (see text_table.hpp), PCD and PLY.
#include <string>
#include <utility>
#include <vector>

#include "coreg/io/bounds.hpp"
#include "coreg/core/point_set.hpp"
#include "coreg/io/text_table.hpp"

namespace coreg {

struct PointReadOptions {
  TextFormat text;
  /// Three columns for x, y, z: header names or 1-based indices. Empty: columns named x, y, z
  /// (or ending in _x, " x", ...), or for a file without header 3 fields x,y,z / 4 fields id,x,y,z.
  std::vector<std::string> columns;
  /// Id column: a header name or 1-based index; empty detects a column named id, point, name or
  /// point_id (or column 1 of a 4-field file without header); "none" reads no ids.
  std::string id_column;
  /// Factor that turns the file's unit into mm: 1 for mm, 1000 for m. A text header whose x, y,
  /// z names carry a unit ("X [mm]", "x (m)", "Y/cm"; mm, cm, m, um) gives the unit instead,
  /// unless the caller gave one (`unit_given`) that differs: an InputError.
  double unit_to_mm = 1.0;
  bool unit_given = false;
  /// Leave out (and count in PointSet::nonfinite_removed) points with a NaN coordinate, as
  /// organised clouds mark missing depths (PCD and PLY: also infinite ones; text: the field
  /// "nan"); otherwise such a point is an error. A file with no point left is an error.
  bool drop_nonfinite = false;
  /// Text: read the common row (plain numbers, one delimiter, no quotes) in one pass. false
  /// sends every row through the general path; the result is the same (a test holds them to
  /// it), only slower.
  bool fast_rows = true;
  /// Text: threads that read a large file's parts at once (0: one a core); each part has at
  /// least `part_bytes` bytes. The result is the same on any number (a test holds them to it).
  std::size_t threads = 0;
  std::size_t part_bytes = std::size_t{1} << 20;
};

/// Parses "mm" or "m" into the factor to mm; throws InputError otherwise.
double unit_factor(const std::string& unit, const std::string& option_name);

/// Reads points by file ending: .pcd and .ply through PCL, anything else as text.
/// Every coordinate must be finite and within kMaxCoordinateMm; ids must be unique. Throws
/// InputError otherwise.
PointSet read_points(const std::string& path, const PointReadOptions& options);

/// Three more columns of a text file already read as `points` (e.g. std_x, std_y, std_z: each
/// point's sigma per axis), in the same rows and the coordinates' unit (a header's "x [m]" holds
/// for them too). Throws InputError for a PCD or PLY file, or columns the file does not have.
Eigen::Matrix3Xd read_point_columns(const std::string& path, const PointSet& points,
                                    PointReadOptions options,
                                    const std::vector<std::string>& columns,
                                    const std::string& flag);

/// Two files read at the same time, the second on a thread of its own, each on half the cores
/// (options.threads is replaced); an error in the first file is reported first.
std::pair<PointSet, PointSet> read_two_point_files(const std::string& first,
                                                   PointReadOptions first_options,
                                                   const std::string& second,
                                                   PointReadOptions second_options);

enum class PointFileFormat { Pcd, Ply, Csv };
/// "pcd", "ply", "csv"; throws InputError naming the option otherwise.
PointFileFormat parse_point_format(const std::string& name, const std::string& option_name);
/// The format a file name's ending names (.pcd, .ply; anything else: CSV).
PointFileFormat point_format_of(const std::string& path);

/// Writes points (mm) divided by `mm_per_unit` (1000 writes metres), atomically (see
/// output_file.hpp): PCD and PLY binary with double x, y, z (and normal_x, normal_y, normal_z
/// when the set has normals); CSV "id,x,y,z[,normal_x,normal_y,normal_z]" with the shortest
/// digits that read back exactly, ids from the set or 1..N.
void write_points(const std::string& path, const PointSet& points, PointFileFormat format,
                  double mm_per_unit, const std::string& comment);

/// Tool-robot target poses for Eq. 6: a text file with an id and X, Y, Z (mm), A, B, C (deg)
/// (KUKA convention). Columns: header names X,Y,Z,A,B,C (and an id column as for points) or,
/// without header, 7 fields id,X,Y,Z,A,B,C.
struct PoseList {
  IdList ids;
  std::vector<std::size_t> lines;
  std::vector<Eigen::Matrix<double, 6, 1>> xyzabc;
  std::string source;
};
PoseList read_poses(const std::string& path, const TextFormat& format,
                    const std::string& id_column);

}  // namespace coreg
