// coreg analyze: Eq. 3/4 (two robots) or Eq. 1/2 (one robot) and the Table 1 statistics.
#include <memory>
#include <tuple>

#include "commands.hpp"
#include "common.hpp"
#include "coreg/core/error.hpp"
#include "coreg/core/memory.hpp"
#include "coreg/io/output_file.hpp"
#include "coreg/jobs/analyze.hpp"

namespace coreg::cli {
namespace {

struct AnalyzeOptions {
  std::string tool, workpiece, measured, desired;
  FormatOptions format;
  PairOptions pairing;
  BaseOptions bases;
  MethodOptions method;
  PosednessOptions posedness;
  std::string json, per_point;
};

int run(const AnalyzeOptions& o, bool two) {
  const std::vector<std::string> inputs =
      two ? std::vector<std::string>{o.tool, o.workpiece, o.bases.tool_base, o.bases.workpiece_base,
                                     o.bases.base}
          : std::vector<std::string>{o.measured, o.desired};
  check_outputs({{o.json, "--json"}, {o.per_point, "--per-point"}}, inputs);
  AnalyzeJob job;
  job.two_robots = two;
  job.first_name = two ? "--tool" : "--measured";
  job.second_name = two ? "--workpiece" : "--desired";
  job.pair_by = o.pairing.by();
  job.allow_unpaired = o.pairing.allow_unpaired;
  job.max_scale_difference = o.pairing.max_scale_difference;
  if (two) {
    job.bases = o.bases.read();
    resolve_frames(job.bases, false);  // a frame mistake is found before the files are read
  } else {
    job.estimation = o.method.read();
    job.estimation.posedness = o.posedness.policy;
  }
  release_large_blocks_when_freed();  // the readers' freed buffers leave before the pairing
  std::tie(job.first, job.second) = read_two_point_files(
      two ? o.tool : o.measured, o.format.for_file(two ? "tool" : "measured"),
      two ? o.workpiece : o.desired, o.format.for_file(two ? "workpiece" : "desired"));
  const AnalysisReport rep = run_analyze(std::move(job));
  table_stream({o.json, o.per_point}) << rep.text();
  if (!o.json.empty()) write_json(o.json, rep.to_json());
  if (!o.per_point.empty())
    write_output(o.per_point, [&](std::ostream& f) { rep.write_per_point(f); });
  return kOk;
}

// The flags of the other mode would change nothing: two robots fit nothing and read no
// --measured/--desired; one robot has no robot bases.
void refuse_other_mode(const CLI::App& cmd, bool two_robots) {
  auto format_flags = [](std::initializer_list<const char*> files) {
    std::vector<std::string> f;
    for (const char* file : files)
      for (const char* k : {"columns", "id-column", "unit", "delimiter", "decimal", "header"})
        f.push_back(std::string("--") + file + "-" + k);
    return f;
  };
  if (two_robots) {
    refuse_unused(cmd,
                  {"--method", "--reject", "--max-iterations", "--max-correspondence-distance",
                   "--translation-epsilon", "--rotation-epsilon", "--ransac-iterations",
                   "--max-rounds", "--min-kept", "--max-rotation-uncertainty",
                   "--max-translation-uncertainty", "--allow-ill-conditioned"},
                  "with two robots (--tool, --workpiece): e = p_T - p_W fits nothing");
    refuse_unused(cmd, format_flags({"measured", "desired"}),
                  "with two robots (--tool, --workpiece)");
  } else {
    refuse_unused(cmd, {"--frame", "--tool-base", "--workpiece-base", "--base"},
                  "with one robot (--measured, --desired): the fit finds the frame");
    refuse_unused(cmd, format_flags({"tool", "workpiece"}),
                  "with one robot (--measured, --desired)");
  }
}

}  // namespace

Runner add_analyze(CLI::App& app) {
  auto o = std::make_shared<AnalyzeOptions>();
  CLI::App* cmd = app.add_subcommand("analyze", job_text("analyze"));
  const std::string g = "Inputs";
  auto* tool = add_input(*cmd, "analyze.tool", o->tool)->group(g);
  auto* work = add_input(*cmd, "analyze.workpiece", o->workpiece)->group(g);
  auto* meas = add_input(*cmd, "analyze.measured", o->measured)->group(g);
  auto* des = add_input(*cmd, "analyze.desired", o->desired)->group(g);
  // Two robots (tool and workpiece) or one (measured and desired), each pair whole.
  for (auto [a, b] :
       {std::pair{tool, work}, std::pair{work, tool}, std::pair{meas, des}, std::pair{des, meas}})
    a->needs(b);
  for (auto* a : {tool, work}) a->excludes(meas)->excludes(des);  // CLI11: both ways
  add_parameter(*cmd, "analyze.json", o->json)->group("Outputs");
  add_parameter(*cmd, "analyze.per_point", o->per_point)->group("Outputs");
  o->pairing.add_to(*cmd);
  o->bases.add_to(*cmd);
  o->method.add_to(*cmd, "Estimation (one robot: the fit of the desired points)");
  o->posedness.add_to(*cmd);
  o->format.add_to(*cmd, {"tool", "workpiece", "measured", "desired"});
  return [o, cmd]() -> int {
    if (o->tool.empty() && o->measured.empty())
      throw InputError(
          "analyze needs --tool and --workpiece (two robots) or --measured and --desired (one "
          "robot)");
    refuse_other_mode(*cmd, !o->tool.empty());
    if (o->tool.empty()) refuse_unused_estimation(*cmd, o->method.read());
    return run(*o, !o->tool.empty());
  };
}

}  // namespace coreg::cli
