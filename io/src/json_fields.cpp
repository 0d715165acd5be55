#include "coreg/io/json_fields.hpp"

#include <cmath>

#include "coreg/io/bounds.hpp"
#include "coreg/core/error.hpp"
#include "coreg/io/text_table.hpp"

namespace coreg {

Eigen::Vector3d json_vec3(const nlohmann::json& v, const std::string& where) {
  if (!v.is_array() || v.size() != 3) throw InputError(where + ": expected an array of 3 numbers");
  Eigen::Vector3d out;
  for (int i = 0; i < 3; ++i) {
    if (!v[static_cast<std::size_t>(i)].is_number())
      throw InputError(where + "[" + std::to_string(i) + "]: not a number");
    out[i] = v[static_cast<std::size_t>(i)].get<double>();
  }
  if (!out.allFinite()) throw InputError(where + ": not finite");
  return out;
}

void json_only_keys(const nlohmann::json& j, std::initializer_list<const char*> keys,
                    const std::string& where) {
  if (!j.is_object()) return;
  for (const auto& item : j.items()) {
    bool ok = false;
    for (const char* k : keys) ok = ok || item.key() == k;
    if (ok) continue;
    std::string list;
    for (const char* k : keys) list += (list.empty() ? "" : ", ") + std::string(k);
    throw InputError(where + ": unknown key '" + item.key() + "' (expected " + list + ")");
  }
}

namespace {

// The path of the first non-finite number below `j` ("" when none), e.g. "a.b[2]".
bool find_nonfinite(const nlohmann::json& j, std::string& path) {
  if (j.is_number_float()) return !std::isfinite(j.get<double>());
  if (j.is_object()) {
    for (const auto& item : j.items())
      if (find_nonfinite(item.value(), path)) {
        path = item.key() + (path.empty() || path[0] == '[' ? "" : ".") + path;
        return true;
      }
  } else if (j.is_array()) {
    for (std::size_t i = 0; i < j.size(); ++i)
      if (find_nonfinite(j[i], path)) {
        path = "[" + std::to_string(i) + "]" + (path.empty() || path[0] == '[' ? "" : ".") + path;
        return true;
      }
  }
  return false;
}

}  // namespace

double within(double value, double bound, const std::string& unit, const std::string& what,
              const std::string& file, std::size_t line, const std::string& field) {
  if (std::fabs(value) <= bound) return value;
  throw InputError(file, line, field,
                   format_number(value) + " " + unit + " is not a plausible " + what + " (|" +
                       what + "| <= " + format_number(bound) + " " + unit + ")");
}

void require_finite(const nlohmann::json& j, const std::string& what) {
  std::string path;
  if (find_nonfinite(j, path))
    throw NonFiniteResult(what + ": '" + path +
                          "' is not a finite number although every input was");
}

}  // namespace coreg
