// coreg report: one folder with index.html, both tables beside the paper's, T_C and the corrected
// base transform in all their forms, every figure, the rejected pairs, and how it was made.
#include <filesystem>
#include <iostream>
#include <memory>

#include "commands.hpp"
#include "common.hpp"
#include "coreg/io/output_file.hpp"
#include "coreg/jobs/report.hpp"
#include "figures.hpp"

namespace coreg::cli {
namespace {

struct ReportOptions {
  std::string compensation, plan, output, title = "coreg accuracy report";
  StyleOptions style;
};

int run(const ReportOptions& o) {
  refuse_stdout(o.output, "-o", "a folder (index.html and its figures)");
  ReportJob job;
  job.results = read_point_results(o.compensation);
  if (!o.plan.empty()) job.plan = read_plan(o.plan);
  job.title = o.title;
  job.maps = o.style.map_options("all", "all");  // bad flags fail before anything is made
  job.command = command_line();
  check_folder_outputs(o.output, report_files(job), {o.compensation, o.plan}, "-o");
  check_output_folder(o.output, "-o");
  const std::size_t figures = write_report(job, o.output, "-o");
  std::cerr << "wrote " << (std::filesystem::path(o.output) / "index.html").string() << " with "
            << figures << " figures\n";
  return kOk;
}

}  // namespace

Runner add_report(CLI::App& app) {
  auto o = std::make_shared<ReportOptions>();
  CLI::App* cmd = app.add_subcommand("report", job_text("report"));
  add_input(*cmd, "report.compensation", o->compensation)->required();
  add_input(*cmd, "report.plan", o->plan);
  add_parameter(*cmd, "report.output", o->output)->required();
  add_parameter(*cmd, "report.title", o->title);
  o->style.add_to(*cmd);
  return [o]() { return run(*o); };
}

}  // namespace coreg::cli
