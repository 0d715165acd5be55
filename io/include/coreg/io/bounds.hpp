#pragma once
// The physical bounds of what coreg reads (docs/cli.md, "Plausible values"): a number outside
// them is a mistake in the file (a wrong column, a wrong unit, a corrupt export), never a
// measurement, and is refused where it is read, with its file, line and field.
#include <cstddef>
#include <string>

namespace coreg {

/// No measured or commanded position lies farther than 10,000 km from its origin (mm).
constexpr double kMaxCoordinateMm = 1e10;
/// Rotation angles of a pose (alpha, beta, gamma; KUKA A, B, C): at most one turn either way.
constexpr double kMaxAngleDeg = 360;
/// Robot joint values: at most three turns either way (no joint's limits reach further).
constexpr double kMaxJointDeg = 1080;

/// `value` when |value| <= bound; else InputError "FILE:LINE: field 'F': V UNIT is not a
/// plausible WHAT (|WHAT| <= BOUND UNIT)". Line 0 and an empty field are left out.
double within(double value, double bound, const std::string& unit, const std::string& what,
              const std::string& file, std::size_t line, const std::string& field);

}  // namespace coreg
