#pragma once
// Robot programs for a measurement plan (paper section 4.3): every point in path order, a PTP
// motion with the plan's axis values, then a wait so that the tracker can measure.
#include <string>

#include "coreg/grid/plan.hpp"

namespace coreg {

struct ProgramSettings {
  Role robot = Role::Tool;
  std::string name;          ///< KRL module name; empty: coreg_tool / coreg_workpiece
  double wait_s = 2.0;       ///< WAIT SEC after every motion
  double velocity_pct = 20;  ///< $VEL_AXIS for every axis, % of the axis' maximum speed
  std::string plan_file;     ///< named in the program's header comment
};

/// Throws InputError unless `name` is a KRL name: a letter or '_' first, then letters, digits
/// or '_', at most 24 characters.
void check_krl_name(const std::string& name);

struct KrlProgram {
  std::string name;
  std::string src;  ///< DEF name( ) ... END
  std::string dat;  ///< DEFDAT name ... ENDDAT: one DECL E6AXIS per point
};

/// A KUKA KRL module: the .dat declares each point's axis values (XP1, XP2, ..., with the plan
/// id in a comment), the .src moves to them by PTP (exact stop), each followed by WAIT SEC.
KrlProgram make_krl(const Plan& plan, const ProgramSettings& s);

/// CSV id,A1..A6 (deg) of one robot, in path order.
std::string make_joint_csv(const Plan& plan, Role robot);

}  // namespace coreg
