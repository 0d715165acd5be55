#pragma once
// Reading fields of the JSON files coreg takes (cells, simulations, transforms, results), with
// messages that name where in the file a value is wrong.
#include <Eigen/Core>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <string>

namespace coreg {

/// Three finite numbers; throws InputError "WHERE: expected an array of 3 numbers",
/// "WHERE[i]: not a number" or "WHERE: not finite".
Eigen::Vector3d json_vec3(const nlohmann::json& v, const std::string& where);

/// Throws InputError "WHERE: unknown key 'K' (expected A, B, ...)" for a key of the object `j`
/// not in `keys`, so that a misspelt key is never silently ignored. Non-objects pass.
void json_only_keys(const nlohmann::json& j, std::initializer_list<const char*> keys,
                    const std::string& where);

/// Throws NonFiniteResult naming the first number in `j` that is NaN or infinite ("WHAT: key
/// 'T_C.translation_mm[1]' is not finite"): JSON has no such numbers (nlohmann would write
/// null), and a result must never carry one. Deliberate nulls (json(nullptr)) pass.
void require_finite(const nlohmann::json& j, const std::string& what);

}  // namespace coreg
