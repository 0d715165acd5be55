#pragma once
// Rigid transforms in files: coreg's JSON form, 4x4 (or 3x4) text matrices as CloudCompare and
// PCL tools write them, and the KUKA forms "X Y Z A B C" and "{X .., Y .., Z .., A .., B .., C
// ..}".
#include <Eigen/Geometry>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>

namespace coreg {

/// Reads a transform file. JSON: an object with "matrix" (4x4, row-major rows) and/or
/// "translation_mm" + "rotation_deg", or an object holding exactly one such object.
/// Text: 16 or 12 numbers (row-major), 6 numbers X Y Z A B C, or KRL "{X 1, Y 2, ...}".
/// The rotation must be orthonormal with det +1 to 1e-6; throws InputError otherwise.
Eigen::Isometry3d read_transform(const std::string& path);

/// The transform under `key` of a JSON file (a compensation's "C_B_T", a simulation's
/// "T_C"); InputError naming the file and key when it has none.
Eigen::Isometry3d read_transform(const std::string& path, const std::string& key);

/// The 4x4 matrix as text, a row a line, each number in the shortest digits that read back
/// exactly (a form read_transform reads).
std::string transform_matrix_text(const Eigen::Isometry3d& T);

/// A transform from a JSON value (as above); `where` names it in messages ("file.json: T_C").
Eigen::Isometry3d transform_from_json(const nlohmann::json& value, const std::string& where);

/// Parses JSON text read from `path`; throws InputError "PATH: not valid JSON: ..." otherwise.
nlohmann::json parse_json(const std::string& text, const std::string& path);
/// Reads and parses a JSON file (InputError when it cannot be opened or parsed).
nlohmann::json read_json_file(const std::string& path);

/// An element of a long array, handed over as it is parsed: its index and value.
using JsonElement = std::function<void(std::size_t index, const nlohmann::json& value)>;

/// Reads and parses a JSON file whose top-level array `key` may be too long to hold as a tree
/// (a million per-pair results are over a gigabyte of it): each element goes to `element`
/// instead, and the document comes back with that array empty. A top-level `key` that is not
/// an array is kept as it is. InputError as read_json_file; what `element` throws passes on.
nlohmann::json read_json_file(const std::string& path, const std::string& key,
                              const JsonElement& element);

/// {"translation_mm", "rotation_deg", "kuka_xyzabc", "matrix"}: every form of one transform.
nlohmann::json transform_to_json(const Eigen::Isometry3d& T);

}  // namespace coreg
