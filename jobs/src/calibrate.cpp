// The circle-fit calibrations as library calls (jobs/calibrate.hpp).
#include "coreg/jobs/calibrate.hpp"

#include <cmath>
#include <iomanip>
#include <map>
#include <sstream>

#include "coreg/core/error.hpp"
#include "coreg/core/warnings.hpp"
#include "coreg/io/bounds.hpp"
#include "coreg/io/text_table.hpp"
#include "coreg/io/transform_file.hpp"
#include "coreg/jobs/compensate.hpp"
#include "coreg/jobs/text.hpp"

namespace coreg {
namespace {

nlohmann::json v3(const Eigen::Vector3d& v) {
  return {v.x(), v.y(), v.z()};
}

std::string circle_line(const std::string& name, const CircleFit& c) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(4) << name << ": radius " << c.radius << " mm (u "
    << c.radius_u << "), " << c.n << " points over " << std::setprecision(1) << c.arc_deg
    << " deg, rms " << std::setprecision(4) << c.rms_mm << " mm, max " << c.max_mm << " mm\n";
  return s.str();
}

void warn_short_arc(const std::string& name, const CircleFit& c) {
  if (c.short_arc) warn(name + ": the arc is shorter than 30 deg; the axis is weakly determined");
}

// The angle of every point of `ps`, from column `col` of the same rows of `t`.
std::vector<double> sweep_angles(const PointSet& ps, const TextTable& t, std::size_t col,
                                 const TextFormat& fmt, const std::string& name) {
  std::map<std::size_t, const TextRow*> by_line;
  for (const TextRow& r : t.rows) by_line[r.line] = &r;
  std::vector<double> angle;
  angle.reserve(ps.size());
  for (std::size_t i = 0; i < ps.size(); ++i) {
    const TextRow& r = *by_line.at(ps.lines[i]);
    if (col >= r.fields.size())
      throw InputError(ps.source, r.line, name,
                       "missing: the row has " + std::to_string(r.fields.size()) + " fields");
    angle.push_back(within(parse_number(r.fields[col], fmt, ps.source, r.line, name), kMaxJointDeg,
                           "deg", "joint value", ps.source, r.line, name));
  }
  return angle;
}

// The model fixes where the base lies on the measured axes: a model whose A1-A2 geometry
// differs from the robot's moves the base with it.
void warn_axis_geometry(const BaseCalibration& b, const std::string& robot) {
  if (std::abs(b.perpendicular.distance - b.perpendicular_nominal_mm) <= kAxisToleranceMm &&
      std::abs(b.axis_angle_deg - b.axis_angle_nominal_deg) <= kAxisToleranceDeg)
    return;
  std::ostringstream s;
  s << std::fixed << std::setprecision(4) << "the measured A1-A2 axes (common perpendicular "
    << b.perpendicular.distance << " mm, angle " << b.axis_angle_deg << " deg) depart from "
    << robot << "'s (" << b.perpendicular_nominal_mm << " mm, " << b.axis_angle_nominal_deg
    << " deg) by more than " << format_number(kAxisToleranceMm) << " mm or "
    << format_number(kAxisToleranceDeg)
    << " deg: is {robot} the measured robot's model? The base is placed on the axes by the "
       "model's geometry";
  warn(s.str());
}

}  // namespace

Sweep read_sweep(const std::string& path, const PointReadOptions& options,
                 const std::string& angle_column, bool need_angles) {
  PointReadOptions po = options;
  po.id_column = "none";
  const PointSet ps = read_points(path, po);
  Sweep s;
  s.p = ps.xyz;
  if (!need_angles) return s;
  const TextTable t = read_text_table(path, options.text);
  const std::size_t col = resolve_column(t, angle_column, "{angle_column}");
  TextFormat fmt = options.text;
  fmt.delimiter = t.delimiter;
  const std::string name = t.header.empty()        ? "column " + angle_column
                           : col < t.header.size() ? t.header[col]
                                                   : angle_column;
  s.angle = sweep_angles(ps, t, col, fmt, name);
  return s;
}

nlohmann::json circle_to_json(const CircleFit& c) {
  return {{"centre_mm", v3(c.centre)},
          {"normal", v3(c.normal)},
          {"radius_mm", c.radius},
          {"n_points", c.n},
          {"rms_mm", c.rms_mm},
          {"max_mm", c.max_mm},
          {"arc_deg", c.arc_deg},
          {"short_arc", c.short_arc},
          {"centre_u_mm", v3(c.centre_u)},
          {"radius_u_mm", c.radius_u},
          {"normal_u_deg", c.normal_u_deg},
          {"iterations", c.iterations}};
}

BaseReport run_calibrate_base(const RobotModel& model, const Sweep& a1, const Sweep& a2,
                              double a1_during_a2_deg, const PosednessPolicy& policy,
                              const std::string& what) {
  BaseReport r;
  r.robot = model.name;
  r.fit = calibrate_base(model, a1.p, a1.angle, a2.p, a2.angle, a1_during_a2_deg, what);
  r.posedness = base_posedness(r.fit, policy);
  judge_posedness(r.posedness, policy, "calibrate base");
  warn_short_arc("A1 circle", r.fit.a1);
  warn_short_arc("A2 circle", r.fit.a2);
  warn_axis_geometry(r.fit, model.name);
  return r;
}

std::string BaseReport::text() const {
  std::ostringstream s;
  s << circle_line("A1 circle", fit.a1) << circle_line("A2 circle", fit.a2) << std::fixed
    << std::setprecision(4) << "A1-A2 common perpendicular " << fit.perpendicular.distance
    << " mm (model " << fit.perpendicular_nominal_mm << "), angle " << fit.axis_angle_deg
    << " deg (model " << fit.axis_angle_nominal_deg << ")\n"
    << "S_T_B: " << pose_line(fit.S_T_B) << "\n";
  return s.str();
}

nlohmann::json BaseReport::to_json() const {
  nlohmann::json j = transform_to_json(fit.S_T_B);
  j["what"] = "S_T_B: the robot's base frame in the tracker frame, from its A1 and A2 circles";
  j["robot"] = robot;
  j["fit"] = {{"a1", circle_to_json(fit.a1)},
              {"a2", circle_to_json(fit.a2)},
              {"perpendicular_mm", fit.perpendicular.distance},
              {"perpendicular_nominal_mm", fit.perpendicular_nominal_mm},
              {"axis_angle_deg", fit.axis_angle_deg},
              {"axis_angle_nominal_deg", fit.axis_angle_nominal_deg}};
  j["ill_conditioned"] = posedness.ill_conditioned;
  return j;
}

ReflectorReport run_calibrate_reflector(const RobotModel& model, const Sweep& sweep,
                                        const Joints& at, int joint, const std::string& what) {
  ReflectorReport r;
  r.joint = joint;
  r.fit = calibrate_reflector(model, sweep.p, at, joint, what);
  const std::string name = "A" + std::to_string(joint) + " circle";
  warn_short_arc(name, r.fit.circle);
  // The offset is the radius less the axis-to-flange distance only for a reflector on the
  // flange axis swept about a wrist axis; anything else is a circle, not an offset.
  if (!(r.fit.offset_mm > 0 && r.fit.offset_mm < kMaxReflectorOffsetMm))
    warn("an offset of " + format_number(r.fit.offset_mm) +
         " mm is no reflector on the flange (expected 0 .. " +
         format_number(kMaxReflectorOffsetMm) +
         " mm): is {joint} the swept wrist axis? For a plain circle fit use calibrate circle");
  return r;
}

std::string ReflectorReport::text() const {
  std::ostringstream s;
  s << circle_line("A" + std::to_string(joint) + " circle", fit.circle) << std::fixed
    << std::setprecision(4) << "reflector offset " << fit.offset_mm << " mm = radius "
    << fit.circle.radius << " - axis to flange " << fit.axis_to_flange_mm << " mm\n";
  return s.str();
}

nlohmann::json ReflectorReport::to_json() const {
  nlohmann::json j = {{"what", "flange -> reflector z offset from a circle about A" +
                                   std::to_string(joint) + " (no eccentricity assumed)"},
                      {"radius_mm", fit.circle.radius},
                      {"offset_mm", fit.offset_mm},
                      {"offset_u_mm", fit.circle.radius_u},
                      {"axis_to_flange_mm", fit.axis_to_flange_mm},
                      {"fit", circle_to_json(fit.circle)}};
  j["F_T_R"] = transform_to_json(Eigen::Isometry3d(Eigen::Translation3d(0, 0, fit.offset_mm)));
  return j;
}

CircleReport run_fit_circle(const Eigen::Matrix3Xd& points, const std::string& what) {
  CircleReport r{fit_circle(points, what), what};
  warn_short_arc("circle", r.fit);
  return r;
}

std::string CircleReport::text() const {
  const CircleFit& c = fit;
  std::ostringstream s;
  s << circle_line("circle", c) << std::fixed << std::setprecision(4) << "centre (" << c.centre.x()
    << ", " << c.centre.y() << ", " << c.centre.z() << ") mm (u " << c.centre_u.x() << ", "
    << c.centre_u.y() << ", " << c.centre_u.z() << "), normal (" << c.normal.x() << ", "
    << c.normal.y() << ", " << c.normal.z() << ") (u " << c.normal_u_deg << " deg)\n";
  return s.str();
}

nlohmann::json CircleReport::to_json() const {
  nlohmann::json j = circle_to_json(fit);
  j["what"] = "a 3-D circle fitted to the points of " + what + " (mm)";
  return j;
}

BaseToBase base_to_base(const Eigen::Isometry3d& S_T_B_T, const Eigen::Isometry3d& S_T_B_W,
                        const std::string& tool_file, const std::string& workpiece_file) {
  return {S_T_B_T.inverse() * S_T_B_W, tool_file, workpiece_file};
}

nlohmann::json BaseToBase::to_json() const {
  nlohmann::json j = transform_to_json(B_T_T_B_W);
  j["what"] = "B_T_T_B_W = inverse(S_T_B_T) * S_T_B_W (Eq. 7)";
  j["tool_base_file"] = tool_file;
  j["workpiece_base_file"] = workpiece_file;
  return j;
}

double read_reflector_offset(const std::string& path) {
  const nlohmann::json j = read_json_file(path);
  if (!j.is_object() || !j.contains("offset_mm") || !j["offset_mm"].is_number())
    throw InputError(path, 0, "offset_mm",
                     "missing: expected the JSON of coreg calibrate reflector");
  return j["offset_mm"].get<double>();
}

Cell calibrated_cell(Cell cell, const CellCalibrations& c) {
  auto reflector = [](double z) { return Eigen::Isometry3d(Eigen::Translation3d(0, 0, z)); };
  if (c.tool_base) cell.tool.S_T_B = *c.tool_base;
  if (c.workpiece_base) cell.workpiece.S_T_B = *c.workpiece_base;
  if (c.tool_reflector_mm) cell.tool.F_T_R = reflector(*c.tool_reflector_mm);
  if (c.workpiece_reflector_mm) cell.workpiece.F_T_R = reflector(*c.workpiece_reflector_mm);
  cell.name += "-calibrated";
  cell.simulation = nlohmann::json();
  return cell;
}

}  // namespace coreg
