// coreg calibrate: base frames and reflector offsets by circle fits (paper sections 3.1, 4.2),
// the base-to-base transform (Eq. 7), and a cell with the calibrated values.
#include <iostream>
#include <memory>

#include "commands.hpp"
#include "common.hpp"
#include "coreg/core/error.hpp"
#include "coreg/io/transform_file.hpp"
#include "coreg/jobs/calibrate.hpp"

namespace coreg::cli {
namespace {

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
  const BaseReport r =
      run_calibrate_base(m, s1, s2, o.a1_during_a2, o.posedness.policy, o.a1 + ", " + o.a2);
  std::cerr << r.text();
  write_json(o.output, r.to_json());
  return kOk;
}

int run_reflector(const Options& o) {
  check_outputs({{o.output, "-o"}}, {o.sweep});
  const RobotModel m = load_robot(o.robot);
  if (o.at.size() != 6) throw InputError("--at: expected 6 joint values A1..A6 (deg)");
  Joints q;
  for (int k = 0; k < 6; ++k) q[k] = o.at[static_cast<std::size_t>(k)];
  const Sweep s = read_sweep(o.sweep, o.format.for_file("sweep"), o.angle_column, false);
  const ReflectorReport r = run_calibrate_reflector(m, s, q, o.joint, o.sweep);
  std::cerr << r.text();
  write_json(o.output, r.to_json());
  return kOk;
}

int run_circle(const Options& o) {
  check_outputs({{o.output, "-o"}}, {o.points});
  const Sweep s = read_sweep(o.points, o.format.for_file("points"), o.angle_column, false);
  const CircleReport r = run_fit_circle(s.p, o.points);
  std::cerr << r.text();
  write_json(o.output, r.to_json());
  return kOk;
}

int run_pair(const Options& o) {
  check_outputs({{o.output, "-o"}}, {o.tool, o.workpiece});
  const BaseToBase b =
      base_to_base(read_transform(o.tool), read_transform(o.workpiece), o.tool, o.workpiece);
  std::cerr << "B_T_T_B_W (Eq. 7): " << pose_line(b.B_T_T_B_W) << "\n";
  write_json(o.output, b.to_json());
  return kOk;
}

int run_cell(const Options& o) {
  check_outputs({{o.output, "-o"}},
                {o.cell, o.tool, o.workpiece, o.tool_reflector, o.workpiece_reflector});
  CellCalibrations c;
  if (!o.tool.empty()) c.tool_base = read_transform(o.tool);
  if (!o.workpiece.empty()) c.workpiece_base = read_transform(o.workpiece);
  if (!o.tool_reflector.empty()) c.tool_reflector_mm = read_reflector_offset(o.tool_reflector);
  if (!o.workpiece_reflector.empty())
    c.workpiece_reflector_mm = read_reflector_offset(o.workpiece_reflector);
  const Cell cell = calibrated_cell(load_cell(o.cell), c);
  std::cerr << "B_T_T_B_W (Eq. 7) of the calibrated cell: " << pose_line(cell.B_T_T_B_W()) << "\n";
  write_json(o.output, cell_to_json(cell));
  return kOk;
}

}  // namespace

Runner add_calibrate(CLI::App& app) {
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand("calibrate", job_text("calibrate"));
  cmd->require_subcommand(1);
  CLI::App* base = cmd->add_subcommand("base", job_text("calibrate base"));
  add_parameter(*base, "calibrate_base.robot", o->robot);
  add_input(*base, "calibrate_base.a1", o->a1)->required();
  add_input(*base, "calibrate_base.a2", o->a2)->required();
  add_parameter(*base, "calibrate_base.a1_during_a2", o->a1_during_a2);
  add_parameter(*base, "calibrate_base.output", o->output)->required();
  o->posedness.add_to(*base);
  add_parameter(*base, "calibrate_base.angle_column", o->angle_column);
  o->format.add_to(*base, {"a1", "a2"});
  CLI::App* refl = cmd->add_subcommand("reflector", job_text("calibrate reflector"));
  add_input(*refl, "reflector.sweep", o->sweep)->required();
  add_parameter(*refl, "reflector.robot", o->robot);
  add_parameter(*refl, "reflector.joint", o->joint)->check(CLI::Range(1, 6));
  add_parameter(*refl, "reflector.at", o->at)->expected(6)->delimiter(',');
  add_parameter(*refl, "reflector.output", o->output)->required();
  o->format.add_to(*refl, {"sweep"});
  CLI::App* circ = cmd->add_subcommand("circle", job_text("calibrate circle"));
  add_input(*circ, "circle.points", o->points)->required();
  add_parameter(*circ, "circle.output", o->output)->required();
  o->format.add_to(*circ, {"points"});
  CLI::App* pair = cmd->add_subcommand("pair", job_text("calibrate pair"));
  add_input(*pair, "pair.tool", o->tool)->required();
  add_input(*pair, "pair.workpiece", o->workpiece)->required();
  add_parameter(*pair, "pair.output", o->output)->required();
  CLI::App* cell = cmd->add_subcommand("cell", job_text("calibrate cell"));
  add_parameter(*cell, "setup.cell", o->cell)->required();
  add_input(*cell, "cell.tool_base", o->tool);
  add_input(*cell, "cell.workpiece_base", o->workpiece);
  add_input(*cell, "cell.tool_reflector", o->tool_reflector);
  add_input(*cell, "cell.workpiece_reflector", o->workpiece_reflector);
  add_parameter(*cell, "cell.output", o->output)->required();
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
