#pragma once
// The measurement plan (paper section 3.2, Figure 4): the grid points both robots reach, in
// path order, with the joint values that put each robot's reflector there.
#include <Eigen/Core>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "coreg/grid/cell.hpp"

namespace coreg {

struct PlanPoint {
  std::string id;
  Eigen::Vector3d p_b_t = Eigen::Vector3d::Zero();  ///< reflector position, B_T frame (mm)
  Joints tool = Joints::Zero();                     ///< A1..A6 (deg)
  Joints workpiece = Joints::Zero();
  std::size_t line = 0;  ///< line in the plan file it was read from (0: generated)
  const Joints& joints(Role r) const { return r == Role::Tool ? tool : workpiece; }
};

/// Why a candidate point was left out.
struct GridCounts {
  std::size_t candidates = 0;
  std::size_t kept = 0;
  std::size_t tool_unreachable = 0;       ///< the tool robot cannot reach it (either may add)
  std::size_t workpiece_unreachable = 0;  ///< the workpiece robot cannot reach it
};

struct Plan {
  std::string source;  ///< file it was read from, or the cell it was made for
  std::string cell_name;
  std::vector<PlanPoint> points;
  GridCounts counts;
};

/// Decimals of the joint values in plans and programs: 1e-4 deg (about 2 um at 1 m reach),
/// within what a KRL REAL (32-bit float) holds for every joint range.
constexpr int kJointDecimals = 4;

/// q rounded to kJointDecimals, as plans and programs hold it.
Joints round_joints(const Joints& q);

/// The grid of Figure 4 exactly: z from bottom to top (outer), y from min to max (middle), x
/// (inner) from min to max and back, toggled on every row, at the cell's constant step. A point
/// is kept when both robots reach it by IK with the reflector in its measuring orientation and
/// every joint at least `margin_deg` inside its limits; each robot's solution is the one
/// nearest (largest joint difference) to its previous point's, starting from the cell's
/// reference configuration. Joint values are rounded to kJointDecimals. Ids are P001, P002, ...
/// Reports its progress per candidate (core/progress.hpp).
Plan make_plan(const Cell& cell, double margin_deg);

/// The flange pose that puts robot r's reflector at `p` (in r's own base frame) in its
/// measuring orientation: B_T_F = [B_R_R, p] * inverse(F_T_R).
Eigen::Isometry3d flange_target(const CellRobot& r, const Eigen::Vector3d& p_b);

/// Joints that put robot r's reflector at p_b (its base frame) in its measuring orientation: the
/// IK solution nearest `reference`, rounded to kJointDecimals, within the limits less the margin.
std::optional<Joints> reflector_ik(const CellRobot& r, const Eigen::Vector3d& p_b,
                                   const Joints& reference, double margin_deg);

/// The plan point in robot r's base frame (the workpiece robot's through the nominal B_T_T_B_W,
/// or the one given).
Eigen::Vector3d point_in_base(const Cell& cell, Role r, const Eigen::Vector3d& p_b_t);

/// CSV: comment lines (cell, box, counts), then the header
/// id,x,y,z,tool_A1..tool_A6,workpiece_A1..workpiece_A6 (mm, deg). Written atomically.
void write_plan(const std::string& path, const Plan& plan,
                const std::vector<std::string>& comments);

/// Reads a plan written by write_plan (columns found by their header names, so extra columns
/// may follow). Throws InputError naming file, line and field.
Plan read_plan(const std::string& path);

/// Checks that the plan's joint values put each robot's reflector on the plan's point under
/// the cell's nominal models (within `tolerance_mm`) and within the joint limits; throws
/// InputError naming the plan's line otherwise (a plan made for another cell).
void check_plan_against_cell(const Plan& plan, const Cell& cell, double tolerance_mm = 0.01);

}  // namespace coreg
