#include "coreg/io/json_fields.hpp"

#include "coreg/io/error.hpp"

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

}  // namespace coreg
