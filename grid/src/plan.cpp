#include "coreg/grid/plan.hpp"

#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>

#include "coreg/core/error.hpp"
#include "coreg/core/progress.hpp"
#include "coreg/io/bounds.hpp"
#include "coreg/io/output_file.hpp"
#include "coreg/io/text_table.hpp"

namespace coreg {
namespace {

const char* kJointNames[6] = {"A1", "A2", "A3", "A4", "A5", "A6"};

std::string point_id(std::size_t i, std::size_t total) {
  const int width = total < 1000 ? 3 : static_cast<int>(std::to_string(total).size());
  char buf[32];
  std::snprintf(buf, sizeof buf, "P%0*zu", width, i);
  return buf;
}

}  // namespace

Joints round_joints(const Joints& q) {
  const double f = std::pow(10.0, kJointDecimals);
  Joints out;
  for (int k = 0; k < 6; ++k) out[k] = std::round(q[k] * f) / f;
  return out;
}

Eigen::Isometry3d flange_target(const CellRobot& r, const Eigen::Vector3d& p_b) {
  Eigen::Isometry3d B_T_R = Eigen::Isometry3d::Identity();
  B_T_R.linear() = r.B_R_R;
  B_T_R.translation() = p_b;
  return B_T_R * r.F_T_R.inverse();
}

Eigen::Vector3d point_in_base(const Cell& cell, Role r, const Eigen::Vector3d& p_b_t) {
  return r == Role::Tool ? p_b_t : Eigen::Vector3d(cell.B_T_T_B_W().inverse() * p_b_t);
}

std::optional<Joints> reflector_ik(const CellRobot& r, const Eigen::Vector3d& p_b,
                                   const Joints& reference, double margin_deg) {
  auto q =
      nearest_solution(inverse_kinematics(r.model, flange_target(r, p_b), margin_deg), reference);
  if (!q) return q;
  *q = round_joints(*q);
  if (!within_limits(r.model, *q, margin_deg)) return std::nullopt;  // rounded over the edge
  return q;
}

Plan make_plan(const Cell& cell, double margin_deg) {
  const MeasurementBox& b = cell.box;
  if (!(b.step_mm > 0)) throw InputError(cell.source + ": box step must be positive");
  int n[3];
  double total = 1;
  for (int k = 0; k < 3; ++k) {
    // A box side that is not a whole number of steps ends at the last step inside it.
    const double steps = std::floor((b.max_mm[k] - b.min_mm[k]) / b.step_mm + 1e-9);
    total *= steps + 1;
    if (steps > 1e4 || total > 1e7)
      throw InputError(cell.source + ": a step of " + format_number(b.step_mm) +
                       " mm makes more than 10^7 grid points (or 10^4 along one axis)");
    n[k] = static_cast<int>(steps);
  }
  Plan plan;
  plan.source = cell.source;
  plan.cell_name = cell.name;
  plan.counts.candidates = static_cast<std::size_t>(n[0] + 1) * static_cast<std::size_t>(n[1] + 1) *
                           static_cast<std::size_t>(n[2] + 1);
  const Eigen::Isometry3d W_T_T = cell.B_T_T_B_W().inverse();
  Joints prev_t = cell.tool.reference, prev_w = cell.workpiece.reference;
  bool toggle = true;
  std::size_t done = 0;
  ProgressStep progress("grid", plan.counts.candidates);
  for (int iz = 0; iz <= n[2]; ++iz)
    for (int iy = 0; iy <= n[1]; ++iy) {
      for (int j = 0; j <= n[0]; ++j) {
        const int ix = toggle ? j : n[0] - j;
        const Eigen::Vector3d p = b.min_mm + b.step_mm * Eigen::Vector3d(ix, iy, iz);
        const auto qt = reflector_ik(cell.tool, p, prev_t, margin_deg);
        const auto qw = reflector_ik(cell.workpiece, W_T_T * p, prev_w, margin_deg);
        if (!qt) ++plan.counts.tool_unreachable;
        if (!qw) ++plan.counts.workpiece_unreachable;
        if (qt && qw) {
          PlanPoint pt;
          pt.p_b_t = p;
          pt.tool = prev_t = *qt;
          pt.workpiece = prev_w = *qw;
          plan.points.push_back(pt);
        }
        progress(++done);
      }
      toggle = !toggle;
    }
  plan.counts.kept = plan.points.size();
  for (std::size_t i = 0; i < plan.points.size(); ++i)
    plan.points[i].id = point_id(i + 1, plan.points.size());
  return plan;
}

void write_plan(const std::string& path, const Plan& plan,
                const std::vector<std::string>& comments) {
  write_file_atomic(path, [&](std::ostream& out) {
    for (const auto& c : comments) out << "# " << c << '\n';
    out << "id,x,y,z";
    for (const char* role : {"tool", "workpiece"})
      for (const char* a : kJointNames) out << ',' << role << '_' << a;
    out << '\n';
    for (const auto& p : plan.points) {
      out << csv_field(p.id);
      for (int k = 0; k < 3; ++k) out << ',' << format_number(p.p_b_t[k]);
      for (const Joints* q : {&p.tool, &p.workpiece})
        for (int k = 0; k < 6; ++k) out << ',' << format_fixed((*q)[k], kJointDecimals);
      out << '\n';
    }
  });
}

Plan read_plan(const std::string& path) {
  TextFormat fmt;
  fmt.delimiter = ',';
  fmt.decimal = Decimal::Point;
  fmt.header = HeaderMode::Yes;
  const TextTable t = read_text_table(path, fmt);
  std::vector<std::string> names = {"id", "x", "y", "z"};
  for (const char* role : {"tool", "workpiece"})
    for (const char* a : kJointNames) names.push_back(std::string(role) + "_" + a);
  std::vector<std::size_t> col;
  for (const auto& name : names) {
    std::size_t found = t.header.size();
    for (std::size_t i = 0; i < t.header.size(); ++i)
      if (t.header[i] == name) found = i;
    if (found == t.header.size())
      throw InputError(path, 0, name,
                       "missing from the header: a plan has the columns id,x,y,z,tool_A1.."
                       "tool_A6,workpiece_A1..workpiece_A6 (coreg grid writes it)");
    col.push_back(found);
  }
  Plan plan;
  plan.source = path;
  std::map<std::string, std::size_t> seen;
  for (const auto& row : t.rows) {
    PlanPoint p;
    p.line = row.line;
    auto field = [&](std::size_t k) -> const std::string& {
      if (col[k] >= row.fields.size())
        throw InputError(path, row.line, names[k],
                         "missing: the row has " + std::to_string(row.fields.size()) + " fields");
      return row.fields[col[k]];
    };
    p.id = field(0);
    if (p.id.empty()) throw InputError(path, row.line, "id", "empty");
    if (auto it = seen.find(p.id); it != seen.end())
      throw InputError(path, row.line, "id",
                       quote_text(p.id) + " already on line " + std::to_string(it->second));
    seen[p.id] = row.line;
    const auto number = [&](std::size_t c, double bound, const char* unit, const char* what) {
      return within(parse_number(field(c), fmt, path, row.line, names[c]), bound, unit, what, path,
                    row.line, names[c]);
    };
    for (int k = 0; k < 3; ++k)
      p.p_b_t[k] = number(1 + static_cast<std::size_t>(k), kMaxCoordinateMm, "mm", "coordinate");
    for (std::size_t k = 0; k < 6; ++k) {
      p.tool[static_cast<Eigen::Index>(k)] = number(4 + k, kMaxJointDeg, "deg", "joint value");
      p.workpiece[static_cast<Eigen::Index>(k)] =
          number(10 + k, kMaxJointDeg, "deg", "joint value");
    }
    plan.points.push_back(p);
  }
  if (plan.points.empty()) throw InputError(path, 0, "", "the plan has no points");
  plan.counts.kept = plan.points.size();
  return plan;
}

void check_plan_against_cell(const Plan& plan, const Cell& cell, double tolerance_mm) {
  for (const auto& p : plan.points)
    for (Role r : {Role::Tool, Role::Workpiece}) {
      const CellRobot& robot = cell.robot(r);
      const Joints& q = p.joints(r);
      const std::string field = role_name(r) + "_A1..A6";
      if (!within_limits(robot.model, q))
        throw InputError(plan.source, p.line, field,
                         "point " + p.id + " is outside the joint limits of the " + role_name(r) +
                             " robot of cell '" + cell.name + "'");
      const Eigen::Vector3d want = point_in_base(cell, r, p.p_b_t);
      const Eigen::Vector3d got = (forward_kinematics(robot.model, q) * robot.F_T_R).translation();
      const double d = (got - want).norm();
      if (d > tolerance_mm) {
        std::ostringstream m;
        m << "point " << p.id << ": these joints put the " << role_name(r) << " robot's reflector "
          << d << " mm from the point under cell '" << cell.name << "' (tolerance " << tolerance_mm
          << " mm): was the plan made for another cell?";
        throw InputError(plan.source, p.line, field, m.str());
      }
    }
}

}  // namespace coreg
