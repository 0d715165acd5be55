#include "coreg/grid/cell.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>

#include "coreg/core/error.hpp"
#include "coreg/io/text_table.hpp"
#include "coreg/io/json_fields.hpp"
#include "coreg/core/pose.hpp"
#include "coreg/io/transform_file.hpp"

namespace coreg {
namespace {

const nlohmann::json& at(const nlohmann::json& j, const char* key, const std::string& where) {
  if (!j.is_object()) throw InputError(where + ": expected an object");
  if (!j.contains(key)) throw InputError(where + ": " + key + ": missing");
  return j[key];
}

// {"rotation_deg": [alpha, beta, gamma]} and/or {"kuka_abc": [A, B, C]} (both must agree).
Eigen::Matrix3d orientation_from_json(const nlohmann::json& v, const std::string& where) {
  if (!v.is_object() || !(v.contains("rotation_deg") || v.contains("kuka_abc")))
    throw InputError(where +
                     ": expected {\"rotation_deg\": [alpha, beta, gamma]} or "
                     "{\"kuka_abc\": [A, B, C]} (deg)");
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  if (v.contains("rotation_deg"))
    R = rotation_from_deg(json_vec3(v["rotation_deg"], where + ".rotation_deg"));
  if (v.contains("kuka_abc")) {
    const Eigen::Vector3d abc = json_vec3(v["kuka_abc"], where + ".kuka_abc");
    Eigen::Matrix<double, 6, 1> xyzabc;
    xyzabc << 0, 0, 0, abc.x(), abc.y(), abc.z();
    const Eigen::Matrix3d K = pose_from_kuka(xyzabc).linear();
    if (v.contains("rotation_deg") && (K - R).cwiseAbs().maxCoeff() > 1e-9)
      throw InputError(where + ": rotation_deg and kuka_abc describe different rotations");
    R = K;
  }
  return R;
}

nlohmann::json orientation_to_json(const Eigen::Matrix3d& R) {
  const Eigen::Vector3d r = rotation_to_deg(R);
  return {{"rotation_deg", {r.x(), r.y(), r.z()}}, {"kuka_abc", {r.z(), r.y(), r.x()}}};
}

CellRobot robot_from_cell_json(const nlohmann::json& j, const std::string& where,
                               const std::string& folder) {
  if (!j.is_object()) throw InputError(where + ": expected an object");
  json_only_keys(j, {"model", "S_T_B", "F_T_R", "reflector_orientation", "reference_joints_deg"},
                 where);
  CellRobot r;
  const auto& m = at(j, "model", where);
  if (m.is_string()) {
    const std::string name = m.get<std::string>();
    const std::filesystem::path p = std::filesystem::path(folder) / name;
    r.model_name = name;
    r.model = std::ifstream(p) ? robot_from_json(read_json_file(p.string()), p.string())
                               : load_robot(name);
  } else {
    r.model = robot_from_json(m, where + ": model");
    r.model_name = r.model.name;
  }
  r.S_T_B = transform_from_json(at(j, "S_T_B", where), where + ": S_T_B");
  r.F_T_R = transform_from_json(at(j, "F_T_R", where), where + ": F_T_R");
  r.B_R_R = orientation_from_json(at(j, "reflector_orientation", where),
                                  where + ": reflector_orientation");
  if (j.contains("reference_joints_deg")) {
    const auto& q = j["reference_joints_deg"];
    if (!q.is_array() || q.size() != 6)
      throw InputError(where + ": reference_joints_deg: expected 6 numbers (A1..A6, deg)");
    for (std::size_t i = 0; i < 6; ++i)
      r.reference[static_cast<Eigen::Index>(i)] = q[i].get<double>();
  }
  if (!within_limits(r.model, r.reference))
    throw InputError(where + ": reference_joints_deg: outside the joint limits of " + r.model_name);
  if (!r.model.opw)
    throw InputError(where + ": model '" + r.model_name +
                     "' has no analytic inverse kinematics (opw), which the grid needs");
  return r;
}

// The simulated errors of the paper cell (coreg simulate). The robots' geometric errors were
// drawn once (seed 36 of sd 0.4 mm for a and d, 0.04 deg for alpha and the joint zero offsets,
// 0.02 mm per axis for the reflectors) and are fixed here, so that the preset is one cell and a
// seed changes only the measurement's scatter; the compliance (about 4e4 N m/rad at A2, A3) and
// T_C were then chosen so that the analysis reproduces the shape of the paper's Tables 1 and 2
// (docs/cli.md, "The paper cell").
nlohmann::json paper_simulation() {
  auto robot = [](const nlohmann::json& dh, const nlohmann::json& reflector) {
    return nlohmann::json{
        {"repeatability_mm", 0.03},
        {"compliance_deg_per_Nm", {0.0012, 0.0015, 0.0023, 0.0056, 0.0056, 0.0056}},
        {"link_mass_kg", {15, 9, 4, 3, 1.5, 0.5}},
        {"payload_kg", 0.4},
        {"dh_deltas", dh},
        {"reflector_offset_mm", reflector}};
  };
  using J = nlohmann::json;
  return {{"T_C", {{"translation_mm", {5.22, 5.23, 1.11}}, {"rotation_deg", {0.02, 0.0, 0.32}}}},
          {"tracker_noise_mm", 0.015},
          {"decimals", 4},
          {"robots",
           {{"tool", robot(J{{0.084, -0.0275, -0.268, 0.0709},
                             {0.109, -0.0308, -0.522, -0.034},
                             {-0.078, -0.0077, 0.622, -0.002},
                             {0.134, -0.0703, -0.136, 0.0357},
                             {-0.098, -0.0256, -0.03, -0.0641},
                             {0.261, 0.0348, 0.425, -0.027}},
                           J{-0.004, 0.006, 0.015})},
            {"workpiece", robot(J{{0.235, 0.0137, -0.004, 0.0191},
                                  {-0.198, -0.0385, -0.024, 0.0393},
                                  {-0.352, 0.0092, 0.465, 0.0564},
                                  {0.036, 0.0147, -0.489, -0.0219},
                                  {0.256, -0.0578, -0.067, -0.0473},
                                  {-0.27, 0.025, 0.054, 0.0476}},
                                J{-0.016, -0.015, -0.03})}}}};
}

}  // namespace

std::string role_name(Role r) {
  return r == Role::Tool ? "tool" : "workpiece";
}

Role parse_role(const std::string& s, const std::string& where) {
  if (s == "tool") return Role::Tool;
  if (s == "workpiece") return Role::Workpiece;
  throw InputError(where + ": '" + s + "' is not a robot role (tool or workpiece)");
}

Cell cell_from_json(const nlohmann::json& j, const std::string& where, const std::string& folder) {
  Cell c;
  c.source = where;
  try {
    if (!j.is_object()) throw InputError(where + ": expected a JSON object (a cell)");
    json_only_keys(
        j, {"name", "robots", "box", "joint_margin_deg", "simulation", "coreg_version", "command"},
        where);
    c.name = j.value("name", std::string("cell"));
    const auto& robots = at(j, "robots", where);
    c.tool = robot_from_cell_json(at(robots, "tool", where + ": robots"), where + ": robots.tool",
                                  folder);
    c.workpiece = robot_from_cell_json(at(robots, "workpiece", where + ": robots"),
                                       where + ": robots.workpiece", folder);
    json_only_keys(robots, {"tool", "workpiece"}, where + ": robots");
    const auto& box = at(j, "box", where);
    json_only_keys(box, {"min_mm", "max_mm", "step_mm"}, where + ": box");
    c.box.min_mm = json_vec3(at(box, "min_mm", where + ": box"), where + ": box.min_mm");
    c.box.max_mm = json_vec3(at(box, "max_mm", where + ": box"), where + ": box.max_mm");
    const auto& step = at(box, "step_mm", where + ": box");
    if (!step.is_number()) throw InputError(where + ": box.step_mm: expected a number (mm)");
    c.box.step_mm = step.get<double>();
    c.joint_margin_deg = j.value("joint_margin_deg", 0.0);
    if (j.contains("simulation")) c.simulation = j["simulation"];
  } catch (const nlohmann::json::exception& e) {
    throw InputError(where + ": " + e.what());
  }
  check_box(c.box, where);
  if (!(c.joint_margin_deg >= 0 && c.joint_margin_deg < 90))
    throw InputError(where + ": joint_margin_deg: expected 0 <= margin < 90 deg");
  return c;
}

void check_box(const MeasurementBox& box, const std::string& where) {
  if (!(box.step_mm > 0))
    throw InputError(where + ": box.step_mm: must be positive, got " +
                     std::to_string(box.step_mm));
  for (int i = 0; i < 3; ++i)
    if (!(box.min_mm[i] <= box.max_mm[i]))
      throw InputError(where + ": box: min_mm exceeds max_mm in " + std::string(1, "xyz"[i]));
  if (!(box.min_mm.cwiseAbs().maxCoeff() <= 1e6 && box.max_mm.cwiseAbs().maxCoeff() <= 1e6))
    throw InputError(where + ": box: a corner lies more than 1e6 mm (1 km) from the base: "
                             "not a robot cell");
  // The grid is walked point by point (IK for both robots at each): at most 10^6 points.
  double points = 1;
  for (int i = 0; i < 3; ++i)
    points *= std::floor((box.max_mm[i] - box.min_mm[i]) / box.step_mm + 1e-9) + 1;
  if ((box.max_mm - box.min_mm).maxCoeff() / box.step_mm > 1e4 || points > 1e6)
    throw InputError(where + ": box.step_mm: " + format_number(box.step_mm) + " mm gives " +
                     format_number(std::round(points)) +
                     " grid points; at most 10^6 (and 10^4 steps along one axis)");
}

nlohmann::json cell_to_json(const Cell& c) {
  auto robot = [](const CellRobot& r) {
    nlohmann::json j;
    j["model"] = robot_to_json(r.model);
    j["S_T_B"] = transform_to_json(r.S_T_B);
    j["F_T_R"] = transform_to_json(r.F_T_R);
    j["reflector_orientation"] = orientation_to_json(r.B_R_R);
    j["reference_joints_deg"] = std::vector<double>(r.reference.data(), r.reference.data() + 6);
    return j;
  };
  nlohmann::json j;
  j["name"] = c.name;
  j["robots"] = {{"tool", robot(c.tool)}, {"workpiece", robot(c.workpiece)}};
  j["box"] = {{"min_mm", {c.box.min_mm.x(), c.box.min_mm.y(), c.box.min_mm.z()}},
              {"max_mm", {c.box.max_mm.x(), c.box.max_mm.y(), c.box.max_mm.z()}},
              {"step_mm", c.box.step_mm}};
  j["joint_margin_deg"] = c.joint_margin_deg;
  if (!c.simulation.is_null()) j["simulation"] = c.simulation;
  return j;
}

std::vector<std::string> cell_preset_names() {
  return {"paper"};
}

Cell cell_preset(const std::string& name) {
  if (name != "paper") {
    std::string names;
    for (const auto& n : cell_preset_names()) names += (names.empty() ? "" : ", ") + n;
    throw InputError("cell '" + name + "' is neither a file nor a preset (" + names + ")");
  }
  // The paper's setup (sections 4.1, 4.2). The tracker stands about 1.7 m in front of the
  // robots (+x of B_T), level, its x axis toward them; the workpiece robot's base is the tool
  // robot's moved by t_B = (3.18, -1319.28, 0.17) mm, r_B = (0.00, 0.01, 0.26) deg (Eq. 7).
  // Both reflectors face the tracker (+x) while measuring; their offsets are the paper's.
  const Eigen::Isometry3d B_T_T_S = pose_from_deg({2200.0, -660.0, 250.0}, {0.02, -0.01, 176.8});
  const Eigen::Isometry3d B = pose_from_deg({3.18, -1319.28, 0.17}, {0.00, 0.01, 0.26});
  auto kr6 = [](double z_r) {
    CellRobot r;
    r.model_name = "kr6-r900-sixx";
    r.model = robot_preset(r.model_name);
    r.F_T_R = Eigen::Translation3d(0, 0, z_r) * Eigen::Isometry3d::Identity();
    r.B_R_R = rotation_from_deg({0, 90, 0});
    r.reference << 0, -90, 90, 0, 0, 0;  // HOME
    return r;
  };
  Cell c;
  c.name = "paper";
  c.source = "preset paper";
  c.tool = kr6(36.79);
  c.workpiece = kr6(36.71);
  c.tool.S_T_B = B_T_T_S.inverse();
  c.workpiece.S_T_B = c.tool.S_T_B * B;
  c.box.min_mm = {250, -860, 150};
  c.box.max_mm = {750, -460, 550};
  c.box.step_mm = 50;
  c.simulation = paper_simulation();
  return c;
}

Cell load_cell(const std::string& s) {
  if (!std::ifstream(s)) return cell_preset(s);
  const std::filesystem::path p(s);
  return cell_from_json(read_json_file(s), s, p.has_parent_path() ? p.parent_path().string() : ".");
}

}  // namespace coreg
