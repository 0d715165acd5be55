// coreg grid: the measurement plan of the paper's Figure 4 for a cell.
#include <iostream>
#include <memory>
#include <sstream>

#include "commands.hpp"
#include "common.hpp"
#include "coreg/core/error.hpp"
#include "coreg/grid/plan.hpp"
#include "coreg/io/text_table.hpp"

namespace coreg::cli {
namespace {

struct GridOptions {
  std::string cell, output;
  double margin_deg = -1;
  double step_mm = 0;
  bool print_cell = false;
};

int run(const GridOptions& o) {
  refuse_stdout(o.output, "-o", "a plan file");
  Cell cell = load_cell(o.cell);
  if (o.step_mm > 0) {
    cell.box.step_mm = o.step_mm;
    check_box(cell.box, "--step");
  }
  if (o.print_cell) {
    std::cout << cell_to_json(cell).dump(2) << '\n';
    return kOk;
  }
  if (o.output.empty()) throw InputError("-o/--output: required (the plan CSV to write)");
  check_outputs({{o.output, "-o"}}, {o.cell});
  const double margin = o.margin_deg >= 0 ? o.margin_deg : cell.joint_margin_deg;
  const Plan plan = make_plan(cell, margin);
  const auto& b = cell.box;
  std::ostringstream box;
  box << "box x " << format_number(b.min_mm.x()) << ".." << format_number(b.max_mm.x()) << ", y "
      << format_number(b.min_mm.y()) << ".." << format_number(b.max_mm.y()) << ", z "
      << format_number(b.min_mm.z()) << ".." << format_number(b.max_mm.z()) << " mm (B_T), step "
      << format_number(b.step_mm) << " mm, joint-limit margin " << format_number(margin) << " deg";
  std::ostringstream counts;
  counts << plan.counts.kept << " of " << plan.counts.candidates
         << " grid points reached by both robots (" << plan.counts.tool_unreachable
         << " out of the tool robot's reach, " << plan.counts.workpiece_unreachable
         << " out of the workpiece robot's)";
  if (plan.points.empty())
    throw InputError(cell.source + ": no grid point is reachable by both robots (" + box.str() +
                     ")");
  write_plan(
      o.output, plan,
      {"coreg " COREG_VERSION " grid, cell '" + cell.name + "' (" + cell.source + ")", box.str(),
       counts.str(), "x,y,z: reflector position in B_T (mm); <robot>_A1..A6: joint values (deg)"});
  std::cerr << counts.str() << "\n" << box.str() << "\nwrote the plan to " << o.output << "\n";
  return kOk;
}

}  // namespace

Runner add_grid(CLI::App& app) {
  auto o = std::make_shared<GridOptions>();
  CLI::App* cmd = app.add_subcommand("grid", job_text("grid"));
  add_parameter(*cmd, "setup.cell", o->cell)->required();
  add_parameter(*cmd, "grid.output", o->output);
  add_parameter(*cmd, "grid.margin", o->margin_deg)->check(CLI::Range(0.0, 89.0));
  add_parameter(*cmd, "grid.step", o->step_mm)->check(positive_number());
  add_parameter(*cmd, "grid.print_cell", o->print_cell);
  return [o]() { return run(*o); };
}

}  // namespace coreg::cli
