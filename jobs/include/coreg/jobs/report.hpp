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

/// The names (patterns) of what write_report writes into its folder: an earlier report's files,
/// which the next one's folder does not keep.
std::vector<std::string> report_outputs();

/// Writes index.html and every figure into a staging folder that then replaces `dir` whole
/// (stage_folder: what else `dir` held is kept, an earlier report's files are not), so that an
/// old page never stands beside new figures nor a failure leaves half a report; in the caller's
/// OutputTransaction when one is open (put in place by its commit). `flag` names `dir` in
/// messages. Returns the number of figures.
std::size_t write_report(const ReportJob& job, const std::string& dir,
                         const std::string& flag = "folder");

}  // namespace coreg
