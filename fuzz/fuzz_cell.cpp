// load_cell on a cell file (JSON; robot models inline, presets or files beside it). Input: the
// file.
#include <cstdint>

#include "coreg/grid/cell.hpp"
#include "coreg/io/transform_file.hpp"
#include "fuzz_support.hpp"

namespace {

void check_robot(const coreg::CellRobot& r, const std::string& what) {
  using namespace coreg;
  fuzz::check(fuzz::read_or_input_error([&] { r.model.validate(what); }),
              what + ": read, but validate() rejects its model");
  fuzz::check_rigid(r.model.flange, what + ": flange");
  fuzz::check(r.model.opw.has_value(), what + ": a model without OPW parameters");
  fuzz::check_rigid(r.S_T_B, what + ": S_T_B");
  fuzz::check_rigid(r.F_T_R, what + ": F_T_R");
  Eigen::Isometry3d R = Eigen::Isometry3d::Identity();
  R.linear() = r.B_R_R;
  fuzz::check_rigid(R, what + ": reflector orientation");
  fuzz::check(within_limits(r.model, r.reference), what + ": reference joints outside the limits");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace coreg;
  static const fuzz::ScratchFile file("cell.json");
  const std::string& path = file.write(data, size);
  Cell c;
  if (!fuzz::read_or_input_error([&] { c = load_cell(path); })) return 0;
  check_robot(c.tool, "load_cell: tool");
  check_robot(c.workpiece, "load_cell: workpiece");
  fuzz::check(c.box.min_mm.allFinite() && c.box.max_mm.allFinite(), "load_cell: box not finite");
  fuzz::check((c.box.min_mm.array() <= c.box.max_mm.array()).all(), "load_cell: box min > max");
  fuzz::check(c.box.step_mm > 0, "load_cell: step not positive");
  fuzz::check(c.joint_margin_deg >= 0 && c.joint_margin_deg < 90, "load_cell: margin out of range");
  // What coreg writes for a cell it read (cell_to_json, --print-cell) reads back.
  Cell back;
  const bool ok = fuzz::read_or_input_error(
      [&] { back = cell_from_json(parse_json(cell_to_json(c).dump(), path), path, file.dir()); });
  fuzz::check(ok, "load_cell: the cell written as JSON does not read back");
  fuzz::check(back.box.min_mm == c.box.min_mm && back.box.max_mm == c.box.max_mm &&
                  back.box.step_mm == c.box.step_mm,
              "load_cell: the cell written as JSON reads back with another box");
  return 0;
}
