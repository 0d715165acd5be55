#pragma once
// Between Python and coreg: numpy arrays and coreg's matrices, point sets from paths or arrays,
// transforms from paths or 4x4 arrays, JSON to dicts, messages in Python's terms.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>
#include <map>
#include <string>
#include <vector>

#include "coreg/core/point_set.hpp"

namespace coreg::py {

namespace pyb = pybind11;

/// A library message with its {setting} names as this module's keywords ("min_kept=").
std::string python_text(const std::string& message);

/// A function's docstring: `summary`, then numpydoc's Parameters, each of `names` with its
/// text in `own` (Python's own forms: arrays, tuples) or else the library's description of
/// SCOPE.NAME for the first of `scopes` that has one (jobs/parameters.hpp), in Python's terms.
/// A name described nowhere is a std::logic_error: the module does not import, and every test
/// fails. The text lives as long as the module.
const char* docstring(const std::string& summary, const std::vector<std::string>& names,
                      const std::vector<std::string>& scopes,
                      const std::map<std::string, std::string>& own = {});

/// (N, 3) float64 array (a copy) of a 3xN matrix; (4, 4) of a transform.
pyb::array_t<double> to_array(const Eigen::Matrix3Xd& m);
pyb::array_t<double> to_array(const Eigen::Isometry3d& T);
pyb::array_t<double> to_array(const Eigen::VectorXd& v);

/// A 3xN matrix from an (N, 3) array; InputError naming `what` for another shape or a
/// non-finite entry.
Eigen::Matrix3Xd to_matrix(const pyb::handle& a, const std::string& what);

/// A point set from a coreg.PointSet, a path (read as coreg reads files; `drop_nonfinite` as
/// register reads scans), or an (N, 3) array (no ids).
PointSet to_points(const pyb::handle& o, const std::string& what, bool drop_nonfinite);

/// A path: a str or an os.PathLike.
bool is_path(const pyb::handle& o);
/// The file system path a str or an os.PathLike names (os.fspath, not str()).
std::string path_of(const pyb::handle& o);

/// to_points of two inputs; two paths are read at the same time (read_two_point_files), as the
/// command line reads them.
std::pair<PointSet, PointSet> to_two_points(const pyb::handle& first, const std::string& first_what,
                                            const pyb::handle& second,
                                            const std::string& second_what, bool drop_nonfinite);

/// A rigid transform from a path (any transform file coreg reads) or a 4x4 array (checked
/// rigid).
Eigen::Isometry3d to_transform(const pyb::handle& o, const std::string& what);

/// A Python dict (through json.loads) of a JSON value.
pyb::object to_python(const nlohmann::json& j);

}  // namespace coreg::py
