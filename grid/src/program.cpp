#include "coreg/grid/program.hpp"

#include <cctype>
#include <cstdio>
#include <sstream>

#include "coreg/core/error.hpp"
#include "coreg/io/text_table.hpp"

namespace coreg {
namespace {}  // namespace

void check_krl_name(const std::string& name) {
  bool ok = !name.empty() && name.size() <= 24 &&
            (std::isalpha(static_cast<unsigned char>(name[0])) || name[0] == '_');
  for (char ch : name) ok = ok && (std::isalnum(static_cast<unsigned char>(ch)) || ch == '_');
  if (!ok)
    throw InputError("program name '" + name +
                     "' is not a KRL name: a letter or '_' first, then letters, digits or '_', "
                     "at most 24 characters");
}

KrlProgram make_krl(const Plan& plan, const ProgramSettings& s) {
  KrlProgram p;
  p.name = s.name.empty() ? "coreg_" + role_name(s.robot) : s.name;
  check_krl_name(p.name);
  if (!(s.wait_s >= 0)) throw InputError("--wait: must be >= 0 s");
  if (!(s.velocity_pct > 0 && s.velocity_pct <= 100))
    throw InputError("--velocity: must be in (0, 100] %");
  const std::string role = role_name(s.robot);
  const std::string origin = s.plan_file.empty() ? plan.source : s.plan_file;

  std::ostringstream dat;
  dat << "&ACCESS RVP\n&REL 1\nDEFDAT " << p.name << " PUBLIC\n"
      << ";coreg " COREG_GRID_VERSION ": " << plan.points.size() << " measurement points of the "
      << role << " robot from " << origin << " (deg)\n"
      << "DECL REAL WAIT_S=" << format_fixed(s.wait_s, 3) << "\n";
  for (std::size_t i = 0; i < plan.points.size(); ++i) {
    const auto& q = plan.points[i].joints(s.robot);
    dat << "DECL E6AXIS XP" << i + 1 << "={";
    for (int k = 0; k < 6; ++k)
      dat << (k ? "," : "") << "A" << k + 1 << ' ' << format_fixed(q[k], kJointDecimals);
    dat << ",E1 0.0,E2 0.0,E3 0.0,E4 0.0,E5 0.0,E6 0.0} ;" << plan.points[i].id << "\n";
  }
  dat << "ENDDAT\n";

  std::ostringstream src;
  src << "&ACCESS RVP\n&REL 1\nDEF " << p.name << "( )\n"
      << ";coreg " COREG_GRID_VERSION ": measurement path of the " << role << " robot, "
      << plan.points.size() << " points from " << origin << "\n"
      << ";PTP with exact stop to every point, then WAIT SEC WAIT_S for the laser tracker\n"
      << "INT I\n"
      << "BAS(#INITMOV,0)\n"
      << "FOR I=1 TO 6\n  $VEL_AXIS[I]=" << format_fixed(s.velocity_pct, 1) << "\nENDFOR\n";
  for (std::size_t i = 0; i < plan.points.size(); ++i)
    src << ";" << plan.points[i].id << "\nPTP XP" << i + 1 << "\nWAIT SEC WAIT_S\n";
  src << "END\n";
  p.src = src.str();
  p.dat = dat.str();
  return p;
}

std::string make_joint_csv(const Plan& plan, Role robot) {
  std::ostringstream out;
  out << "# coreg " COREG_GRID_VERSION ": joint values of the " << role_name(robot)
      << " robot, path order, deg\nid,A1,A2,A3,A4,A5,A6\n";
  for (const auto& pt : plan.points) {
    out << csv_field(pt.id);
    for (int k = 0; k < 6; ++k) out << ',' << format_fixed(pt.joints(robot)[k], kJointDecimals);
    out << '\n';
  }
  return out.str();
}

}  // namespace coreg
