#pragma once
// coreg report as one call: a folder with index.html (both tables beside the paper's, T_C and
// the corrected base transform in all their forms, the uncertainty, the rejected pairs, the
// provenance) and every figure, from a compensation's per-point results.
#include <optional>
#include <string>
#include <vector>

#include "coreg/grid/plan.hpp"
#include "coreg/jobs/maps.hpp"

namespace coreg {

struct ReportJob {
  PointResults results;     ///< of a compensation (has_after)
  std::optional<Plan> plan; ///< for the measurement path figure
  std::string title = "coreg accuracy report";
  MapOptions maps;          ///< views and components "all"; its style is every figure's
  std::string command;      ///< what made the report, for its provenance
};

/// The names of the files write_report writes into its folder, for the checks before the work.
/// InputError when the results are no compensation.
std::vector<std::string> report_files(const ReportJob& job);

/// The page (every value read from the results' JSON, escaped), for the maps `report_files`
/// lists.
std::string report_html(const ReportJob& job, const std::vector<MapFile>& maps);

/// Writes index.html and every figure into `dir` (created when missing); the page last, so
/// that a failure leaves no page pointing at missing figures. Returns the number of figures.
std::size_t write_report(const ReportJob& job, const std::string& dir);

}  // namespace coreg
