// coreg calibrate: base frames and reflector offsets by circle fits (paper sections 3.1, 4.2),
// the base-to-base transform (Eq. 7), and a cell with the calibrated values.
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <map>
#include <memory>

#include "commands.hpp"
#include "common.hpp"
#include "coreg/calib/circle.hpp"
#include "coreg/grid/cell.hpp"
#include "coreg/io/bounds.hpp"
#include "coreg/io/error.hpp"
#include "coreg/jobs/compensate.hpp"
#include "coreg/io/point_file.hpp"
#include "coreg/io/text_table.hpp"
#include "coreg/io/transform_file.hpp"

namespace coreg::cli {
namespace {

// Documented tolerances (docs/cli.md): the measured A1-A2 geometry against the model's, and the
// largest reflector offset a flange reflector has.
constexpr double kAxisToleranceMm = 5, kAxisToleranceDeg = 1, kMaxReflectorOffsetMm = 500;

struct Sweep {
  Eigen::Matrix3Xd p;
  std::vector<double> angle;
};

// A sweep: its points by the common format flags (any delimiter, header or none, unit, columns),
// and, where needed, the swept joint's angle from `angle_column` (a header name or a 1-based
// index), on the same rows.
Sweep read_sweep(const std::string& path, const PointReadOptions& ro,
                 const std::string& angle_column, bool need_angles) {
  PointReadOptions po = ro;
  po.id_column = "none";
  const PointSet ps = read_points(path, po);
  Sweep s;
  s.p = ps.xyz;
  if (!need_angles) return s;
  const TextTable t = read_text_table(path, ro.text);
  const std::size_t col = resolve_column(t, angle_column, "--angle-column");
  std::map<std::size_t, const TextRow*> by_line;
  for (const TextRow& r : t.rows) by_line[r.line] = &r;
  TextFormat fmt = ro.text;
  fmt.delimiter = t.delimiter;
  const std::string name = t.header.empty() ? "column " + angle_column
                           : col < t.header.size() ? t.header[col] : angle_column;
  for (std::size_t i = 0; i < ps.size(); ++i) {
    const TextRow& r = *by_line.at(ps.lines[i]);
    if (col >= r.fields.size())
      throw InputError(path, r.line, name, "missing: the row has " +
                                               std::to_string(r.fields.size()) + " fields");
    s.angle.push_back(within(parse_number(r.fields[col], fmt, path, r.line, name), kMaxJointDeg,
                             "deg", "joint value", path, r.line, name));
  }
  return s;
}

nlohmann::json circle_json(const CircleFit& c) {
  auto v3 = [](const Eigen::Vector3d& v) { return nlohmann::json{v.x(), v.y(), v.z()}; };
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

void report_circle(const std::string& name, const CircleFit& c) {
  std::cerr << std::fixed << std::setprecision(4) << name << ": radius " << c.radius << " mm (u "
            << c.radius_u << "), " << c.n << " points over " << std::setprecision(1) << c.arc_deg
            << " deg, rms " << std::setprecision(4) << c.rms_mm << " mm, max " << c.max_mm
            << " mm\n";
  if (c.short_arc)
    std::cerr << "warning: " << name
              << ": the arc is shorter than 30 deg; the axis is weakly determined\n";
}

struct Options {
  std::string robot = "kr6-r900-sixx", a1, a2, sweep, output, tool, workpiece, cell, tool_reflector,
              workpiece_reflector, points, angle_column = "angle_deg";
  FormatOptions format;
  double a1_during_a2 = 0;
  int joint = 5;
  std::vector<double> at = {0, -90, 90, 0, 0, 0};
  PosednessOptions posedness;
};

int run_base(const Options& o) {
  check_outputs({{o.output, "-o"}}, {o.a1, o.a2});
  const RobotModel m = load_robot(o.robot);
  const Sweep s1 = read_sweep(o.a1, o.format.for_file("a1"), o.angle_column, true);
  const Sweep s2 = read_sweep(o.a2, o.format.for_file("a2"), o.angle_column, true);
  const BaseCalibration b =
      calibrate_base(m, s1.p, s1.angle, s2.p, s2.angle, o.a1_during_a2, o.a1 + ", " + o.a2);
  const Posedness pose_u = base_posedness(b, o.posedness.policy);
  judge_posedness(pose_u, o.posedness.policy, "calibrate base");
  report_circle("A1 circle", b.a1);
  report_circle("A2 circle", b.a2);
  std::cerr << std::fixed << std::setprecision(4) << "A1-A2 common perpendicular "
            << b.perpendicular.distance << " mm (model " << b.perpendicular_nominal_mm
            << "), angle " << b.axis_angle_deg << " deg (model " << b.axis_angle_nominal_deg
            << ")\n";
  // The model fixes where the base lies on the measured axes: a model whose A1-A2 geometry
  // differs from the robot's moves the base with it.
  if (std::abs(b.perpendicular.distance - b.perpendicular_nominal_mm) > kAxisToleranceMm ||
      std::abs(b.axis_angle_deg - b.axis_angle_nominal_deg) > kAxisToleranceDeg)
    std::cerr << std::fixed << std::setprecision(4)
              << "warning: the measured A1-A2 axes (common perpendicular " << b.perpendicular.distance
              << " mm, angle " << b.axis_angle_deg << " deg) depart from " << m.name << "'s ("
              << b.perpendicular_nominal_mm << " mm, " << b.axis_angle_nominal_deg
              << " deg) by more than " << format_number(kAxisToleranceMm) << " mm or "
              << format_number(kAxisToleranceDeg) << " deg: is --robot the measured robot's model? The base is placed on the axes "
                 "by the model's geometry\n";
  std::cerr << "S_T_B: " << pose_line(b.S_T_B) << "\n";
  nlohmann::json j = transform_to_json(b.S_T_B);
  j["what"] = "S_T_B: the robot's base frame in the tracker frame, from its A1 and A2 circles";
  j["robot"] = m.name;
  j["fit"] = {{"a1", circle_json(b.a1)},
              {"a2", circle_json(b.a2)},
              {"perpendicular_mm", b.perpendicular.distance},
              {"perpendicular_nominal_mm", b.perpendicular_nominal_mm},
              {"axis_angle_deg", b.axis_angle_deg},
              {"axis_angle_nominal_deg", b.axis_angle_nominal_deg}};
  j["ill_conditioned"] = pose_u.ill_conditioned;
  write_json(o.output, j);
  return kOk;
}

int run_reflector(const Options& o) {
  check_outputs({{o.output, "-o"}}, {o.sweep});
  const RobotModel m = load_robot(o.robot);
  if (o.at.size() != 6) throw InputError("--at: expected 6 joint values A1..A6 (deg)");
  Joints q;
  for (int k = 0; k < 6; ++k) q[k] = o.at[static_cast<std::size_t>(k)];
  const Sweep s = read_sweep(o.sweep, o.format.for_file("sweep"), o.angle_column, false);
  const ReflectorCalibration r = calibrate_reflector(m, s.p, q, o.joint, o.sweep);
  report_circle("A" + std::to_string(o.joint) + " circle", r.circle);
  std::cerr << std::fixed << std::setprecision(4) << "reflector offset " << r.offset_mm
            << " mm = radius " << r.circle.radius << " - axis to flange " << r.axis_to_flange_mm
            << " mm\n";
  // The offset is the radius less the axis-to-flange distance only for a reflector on the
  // flange axis swept about a wrist axis; anything else is a circle, not an offset.
  if (!(r.offset_mm > 0 && r.offset_mm < kMaxReflectorOffsetMm))
    std::cerr << "warning: an offset of " << r.offset_mm << " mm is no reflector on the flange "
              << "(expected 0 .. " << kMaxReflectorOffsetMm << " mm): is --joint the swept wrist "
              << "axis? For a plain circle fit use coreg calibrate circle\n";
  nlohmann::json j = {{"what", "flange -> reflector z offset from a circle about A" +
                                   std::to_string(o.joint) + " (no eccentricity assumed)"},
                      {"radius_mm", r.circle.radius},
                      {"offset_mm", r.offset_mm},
                      {"offset_u_mm", r.circle.radius_u},
                      {"axis_to_flange_mm", r.axis_to_flange_mm},
                      {"fit", circle_json(r.circle)}};
  j["F_T_R"] = transform_to_json(Eigen::Isometry3d(Eigen::Translation3d(0, 0, r.offset_mm)));
  write_json(o.output, j);
  return kOk;
}

// A plain circle through any point file: centre, normal, radius, their uncertainties, the fit.
int run_circle(const Options& o) {
  check_outputs({{o.output, "-o"}}, {o.points});
  const Sweep s = read_sweep(o.points, o.format.for_file("points"), o.angle_column, false);
  const CircleFit c = fit_circle(s.p, o.points);
  report_circle("circle", c);
  std::cerr << std::fixed << std::setprecision(4) << "centre (" << c.centre.x() << ", "
            << c.centre.y() << ", " << c.centre.z() << ") mm (u " << c.centre_u.x() << ", "
            << c.centre_u.y() << ", " << c.centre_u.z() << "), normal (" << c.normal.x() << ", "
            << c.normal.y() << ", " << c.normal.z() << ") (u " << c.normal_u_deg << " deg)\n";
  nlohmann::json j = circle_json(c);
  j["what"] = "a 3-D circle fitted to the points of " + o.points + " (mm)";
  write_json(o.output, j);
  return kOk;
}

int run_pair(const Options& o) {
  check_outputs({{o.output, "-o"}}, {o.tool, o.workpiece});
  const Eigen::Isometry3d B = read_transform(o.tool).inverse() * read_transform(o.workpiece);
  std::cerr << "B_T_T_B_W (Eq. 7): " << pose_line(B) << "\n";
  nlohmann::json j = transform_to_json(B);
  j["what"] = "B_T_T_B_W = inverse(S_T_B_T) * S_T_B_W (Eq. 7)";
  j["tool_base_file"] = o.tool;
  j["workpiece_base_file"] = o.workpiece;
  write_json(o.output, j);
  return kOk;
}

double read_offset(const std::string& path) {
  const nlohmann::json j = read_json_file(path);
  if (!j.is_object() || !j.contains("offset_mm") || !j["offset_mm"].is_number())
    throw InputError(path, 0, "offset_mm",
                     "missing: expected the JSON of coreg calibrate reflector");
  return j["offset_mm"].get<double>();
}

int run_cell(const Options& o) {
  check_outputs({{o.output, "-o"}},
                {o.cell, o.tool, o.workpiece, o.tool_reflector, o.workpiece_reflector});
  Cell c = load_cell(o.cell);
  if (!o.tool.empty()) c.tool.S_T_B = read_transform(o.tool);
  if (!o.workpiece.empty()) c.workpiece.S_T_B = read_transform(o.workpiece);
  if (!o.tool_reflector.empty())
    c.tool.F_T_R =
        Eigen::Translation3d(0, 0, read_offset(o.tool_reflector)) * Eigen::Isometry3d::Identity();
  if (!o.workpiece_reflector.empty())
    c.workpiece.F_T_R = Eigen::Translation3d(0, 0, read_offset(o.workpiece_reflector)) *
                        Eigen::Isometry3d::Identity();
  c.name += "-calibrated";
  c.simulation = nlohmann::json();  // what the controllers believe, not what is true
  std::cerr << "B_T_T_B_W (Eq. 7) of the calibrated cell: " << pose_line(c.B_T_T_B_W()) << "\n";
  write_json(o.output, cell_to_json(c));
  return kOk;
}

}  // namespace

Runner add_calibrate(CLI::App& app) {
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand(
      "calibrate",
      "Calibrations by circle fits (paper sections 3.1, 4.2): a robot's base frame from its A1\n"
      "and A2 circles, a reflector's offset from a wrist sweep, the base-to-base transform\n"
      "(Eq. 7), and a cell with the calibrated values; and a robot's kinematic calibration\n"
      "(section 2.4) from tracker measurements. Sweep files: any point file (the format flags\n"
      "of every command) with x, y, z (tracker frame S) and the swept joint's angle (deg,\n"
      "--angle-column, default angle_deg).");
  cmd->require_subcommand(1);
  CLI::App* base = cmd->add_subcommand(
      "base", "S_T_B from an A1 sweep (a reflector on link 1) and an A2 sweep (on link 2)");
  base->add_option("--robot", o->robot, "robot description file or preset")->capture_default_str();
  base->add_option("--a1", o->a1, "the A1 sweep")->check(CLI::ExistingFile)->required();
  base->add_option("--a2", o->a2, "the A2 sweep")->check(CLI::ExistingFile)->required();
  base->add_option("--a1-during-a2", o->a1_during_a2, "A1 (deg) while A2 was swept")
      ->capture_default_str();
  base->add_option("-o,--output", o->output, "S_T_B JSON (coreg transform form with the fit)")
      ->required();
  o->posedness.add_to(*base);
  base->add_option("--angle-column", o->angle_column,
                   "the column of the swept joint's angle (deg): header name or 1-based index")
      ->capture_default_str();
  o->format.add_to(*base, {"a1", "a2"});
  CLI::App* refl = cmd->add_subcommand(
      "reflector",
      "the flange -> reflector z offset from a wrist pitch sweep: radius minus the "
      "model's axis-to-flange distance");
  refl->add_option("--sweep", o->sweep, "the sweep (x, y, z; angles optional)")
      ->check(CLI::ExistingFile)
      ->required();
  refl->add_option("--robot", o->robot, "robot description file or preset")->capture_default_str();
  refl->add_option("--joint", o->joint, "the swept joint (1-based)")
      ->check(CLI::Range(1, 6))
      ->capture_default_str();
  refl->add_option("--at", o->at,
                   "the configuration A1..A6 (deg) of the sweep, the swept joint at 0")
      ->expected(6)
      ->delimiter(',');
  refl->add_option("-o,--output", o->output, "JSON with radius_mm, offset_mm and the fit")
      ->required();
  o->format.add_to(*refl, {"sweep"});
  CLI::App* circ = cmd->add_subcommand(
      "circle", "a 3-D circle fitted to any point file: centre, normal, radius, uncertainties");
  circ->add_option("--points", o->points, "the points (text, PCD, PLY; mm)")
      ->check(CLI::ExistingFile)
      ->required();
  circ->add_option("-o,--output", o->output, "JSON with the circle ('-': stdout)")->required();
  o->format.add_to(*circ, {"points"});
  CLI::App* pair = cmd->add_subcommand("pair", "Eq. 7: B_T_T_B_W = inverse(S_T_B_T) * S_T_B_W");
  pair->add_option("--tool", o->tool, "S_T_B_T (transform file)")
      ->check(CLI::ExistingFile)
      ->required();
  pair->add_option("--workpiece", o->workpiece, "S_T_B_W (transform file)")
      ->check(CLI::ExistingFile)
      ->required();
  pair->add_option("-o,--output", o->output, "B_T_T_B_W JSON")->required();
  CLI::App* cell = cmd->add_subcommand(
      "cell",
      "a cell file with calibrated bases and reflector offsets, for coreg grid and "
      "simulate --plan-cell (its simulation section is dropped)");
  cell->add_option("--cell", o->cell, kCellHelp)->required();
  cell->add_option("--tool-base", o->tool, "S_T_B_T of calibrate base")->check(CLI::ExistingFile);
  cell->add_option("--workpiece-base", o->workpiece, "S_T_B_W of calibrate base")
      ->check(CLI::ExistingFile);
  cell->add_option("--tool-reflector", o->tool_reflector, "JSON of calibrate reflector")
      ->check(CLI::ExistingFile);
  cell->add_option("--workpiece-reflector", o->workpiece_reflector, "JSON of calibrate reflector")
      ->check(CLI::ExistingFile);
  cell->add_option("-o,--output", o->output, "the cell file to write")->required();
  Runner kinematics;
  CLI::App* kin = add_calibrate_kinematics(*cmd, kinematics);
  Runner cooperative;
  CLI::App* coop = add_calibrate_cooperative(*cmd, cooperative);
  Runner validation;
  CLI::App* val = add_calibrate_validate(*cmd, validation);
  return [o, base, refl, circ, pair, kin, kinematics, coop, cooperative, val, validation]() {
    if (circ->parsed()) return run_circle(*o);
    if (kin->parsed()) return kinematics();
    if (val->parsed()) return validation();
    if (coop->parsed()) return cooperative();
    if (base->parsed()) return run_base(*o);
    if (refl->parsed()) return run_reflector(*o);
    if (pair->parsed()) return run_pair(*o);
    return run_cell(*o);
  };
}

}  // namespace coreg::cli
