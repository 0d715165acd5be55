#include "convert.hpp"

#include <deque>
#include <map>
#include <stdexcept>

#include "coreg/core/error.hpp"
#include "coreg/io/point_file.hpp"
#include "coreg/io/transform_file.hpp"
#include "coreg/jobs/parameters.hpp"

namespace coreg::py {

std::string python_text(const std::string& message) {
  // Where Python's keyword differs from the parameter's name, or is a switch.
  static const std::map<std::string, std::string> keywords = {
      {"allow_ill_conditioned", "allow_ill_conditioned=True"},
      {"allow_unpaired", "allow_unpaired=True"},
      {"fold_by", "groups="},
      {"temperature_column", "temperature="},
      {"view", "views="},
      {"component", "components="},
  };
  return name_parameters(message, [](const std::string& name) {
    const auto it = keywords.find(name);
    return it != keywords.end() ? it->second : name + "=";
  });
}

const char* docstring(const std::string& summary, const std::vector<std::string>& names,
                      const std::vector<std::string>& scopes,
                      const std::map<std::string, std::string>& own) {
  static std::deque<std::string> texts;  // pybind keeps the pointer, not the text
  std::string doc = summary + "\n\nParameters\n----------\n";
  for (const auto& name : names) {
    std::string text;
    if (own.count(name)) text = own.at(name);
    for (auto s = scopes.begin(); text.empty() && s != scopes.end(); ++s)
      if (is_parameter(*s + "." + name)) text = parameter_help(*s + "." + name);
    if (text.empty()) throw std::logic_error("docstring: no description of " + name);
    doc += name + "\n    " + python_text(text) + "\n";
  }
  texts.push_back(std::move(doc));
  return texts.back().c_str();
}

pyb::array_t<double> to_array(const Eigen::Matrix3Xd& m) {
  pyb::array_t<double> a({static_cast<pyb::ssize_t>(m.cols()), pyb::ssize_t{3}});
  // A 3xN column-major matrix is an (N, 3) row-major array, byte for byte.
  std::copy(m.data(), m.data() + m.size(), a.mutable_data());
  return a;
}

pyb::array_t<double> to_array(const Eigen::Isometry3d& T) {
  pyb::array_t<double> a({pyb::ssize_t{4}, pyb::ssize_t{4}});
  auto r = a.mutable_unchecked<2>();
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) r(i, j) = T.matrix()(i, j);
  return a;
}

pyb::array_t<double> to_array(const Eigen::VectorXd& v) {
  pyb::array_t<double> a(static_cast<pyb::ssize_t>(v.size()));
  std::copy(v.data(), v.data() + v.size(), a.mutable_data());
  return a;
}

Eigen::Matrix3Xd to_matrix(const pyb::handle& h, const std::string& what) {
  const auto a = pyb::array_t<double, pyb::array::c_style | pyb::array::forcecast>::ensure(h);
  if (!a || a.ndim() != 2 || a.shape(1) != 3)
    throw InputError(what + ": expected an (N, 3) array of coordinates");
  Eigen::Matrix3Xd m(3, a.shape(0));
  std::copy(a.data(), a.data() + a.size(), m.data());
  if (!m.allFinite()) throw InputError(what + ": a coordinate is not finite");
  return m;
}

bool is_path(const pyb::handle& o) {
  return pyb::isinstance<pyb::str>(o) || pyb::hasattr(o, "__fspath__");
}

std::string path_of(const pyb::handle& o) {
  return pyb::module_::import("os").attr("fspath")(o).cast<std::string>();
}

PointSet to_points(const pyb::handle& o, const std::string& what, bool drop_nonfinite) {
  if (pyb::isinstance<PointSet>(o)) return o.cast<PointSet>();
  if (is_path(o)) {
    PointReadOptions ro;
    ro.drop_nonfinite = drop_nonfinite;
    const std::string path = path_of(o);
    // A large file is read on every core, whose warnings take the GIL: let go of it meanwhile.
    pyb::gil_scoped_release release;
    return read_points(path, ro);
  }
  PointSet ps;
  ps.xyz = to_matrix(o, what);
  for (Eigen::Index i = 0; i < ps.xyz.cols(); ++i)
    for (int k = 0; k < 3; ++k)
      within(ps.xyz(k, i), kMaxCoordinateMm, "mm", "coordinate", what, 0,
             "[" + std::to_string(i) + ", " + std::to_string(k) + "]");
  ps.source = what;
  return ps;
}

std::pair<PointSet, PointSet> to_two_points(const pyb::handle& first, const std::string& first_what,
                                            const pyb::handle& second,
                                            const std::string& second_what, bool drop_nonfinite) {
  if (pyb::isinstance<PointSet>(first) || pyb::isinstance<PointSet>(second) || !is_path(first) ||
      !is_path(second))
    return {to_points(first, first_what, drop_nonfinite),
            to_points(second, second_what, drop_nonfinite)};
  PointReadOptions ro;
  ro.drop_nonfinite = drop_nonfinite;
  const std::string a = path_of(first), b = path_of(second);
  // The second file is read on a thread of its own, whose warnings take the GIL to reach
  // Python's warnings: this thread lets go of it meanwhile.
  pyb::gil_scoped_release release;
  return read_two_point_files(a, ro, b, ro);
}

Eigen::Isometry3d to_transform(const pyb::handle& o, const std::string& what) {
  if (is_path(o)) return read_transform(path_of(o));
  const auto a = pyb::array_t<double, pyb::array::c_style | pyb::array::forcecast>::ensure(o);
  if (!a || a.ndim() != 2 || a.shape(0) != 4 || a.shape(1) != 4)
    throw InputError(what + ": expected a transform file or a 4x4 array");
  nlohmann::json rows = nlohmann::json::array();
  for (int i = 0; i < 4; ++i) {
    nlohmann::json row = nlohmann::json::array();
    for (int j = 0; j < 4; ++j) row.push_back(a.at(i, j));
    rows.push_back(row);
  }
  return transform_from_json({{"matrix", rows}}, what);
}

pyb::object to_python(const nlohmann::json& j) {
  return pyb::module_::import("json").attr("loads")(j.dump());
}

}  // namespace coreg::py
