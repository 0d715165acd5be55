// read_plan on a measurement plan (CSV as coreg grid writes it). Input: the file.
#include <cstdint>

#include "coreg/grid/plan.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace coreg;
  static const fuzz::ScratchFile file("plan.csv");
  const std::string& path = file.write(data, size);
  Plan plan;
  if (!fuzz::read_or_input_error([&] { plan = read_plan(path); })) return 0;
  std::vector<std::size_t> lines;
  std::vector<std::string> ids;
  for (const auto& p : plan.points) {
    lines.push_back(p.line);
    ids.push_back(p.id);
    fuzz::check(!p.id.empty(), "read_plan: an empty id");
    fuzz::check(p.p_b_t.allFinite() && p.tool.allFinite() && p.workpiece.allFinite(),
                "read_plan: point " + p.id + " is not finite");
  }
  fuzz::check_rows(lines, ids, plan.points.size(), "read_plan");
  fuzz::check(plan.counts.kept == plan.points.size(), "read_plan: counts.kept is not the count");
  return 0;
}
