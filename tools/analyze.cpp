// coreg analyze: Eq. 3/4 (two robots) or Eq. 1/2 (one robot) and the Table 1 statistics.
#include <iostream>
#include <memory>

#include "commands.hpp"
#include "common.hpp"
#include "coreg/io/error.hpp"
#include "coreg/jobs/compensate.hpp"
#include "coreg/io/json_fields.hpp"
#include "coreg/io/memory.hpp"
#include "coreg/io/output_file.hpp"
#include "coreg/io/text_table.hpp"
#include "coreg/io/transform_file.hpp"
#include "coreg/registration/result_json.hpp"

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

void write_per_point(const std::string& path, const IdList& ids, const Eigen::Matrix3Xd& e) {
  write_file_atomic(path, [&](std::ostream& out) {
    out << "id,e_x,e_y,e_z,eps\n";
    for (std::size_t i = 0; i < ids.size(); ++i) {
      const Eigen::Vector3d v = e.col(static_cast<Eigen::Index>(i));
      out << ids[i] << ',' << format_number(v.x()) << ',' << format_number(v.y()) << ','
          << format_number(v.z()) << ',' << format_number(v.norm()) << '\n';
    }
  });
}

int run_cooperative(const AnalyzeOptions& o) {
  release_large_blocks_when_freed();  // as compensate
  const std::vector<std::string> inputs = {o.tool, o.workpiece, o.bases.tool_base,
                                           o.bases.workpiece_base, o.bases.base};
  check_outputs({{o.json, "--json"}, {o.per_point, "--per-point"}}, inputs);
  const Frames frames = resolve_frames(o.bases.read(), false);
  PointSet tool = read_points(o.tool, o.format.for_file("tool"));
  PointSet work = read_points(o.workpiece, o.format.for_file("workpiece"));
  PairingReport unpaired;
  Pairs pairs = pair_points(tool, work, o.pairing.by(), o.pairing.allow_unpaired, "--tool",
                            "--workpiece", &unpaired);
  if (pairs.size() == 0) throw InputError("no pairs: the two files share no point id");
  check_paired_scale(pairs, o.pairing.max_scale_difference, "--tool", "--workpiece");
  pairs.source = frames.B_T_T_S * pairs.source;
  pairs.target = frames.B_T_T_S * pairs.target;
  const Eigen::Matrix3Xd e = cooperative_errors(pairs);
  if (!e.allFinite()) throw NonFiniteResult("a deviation is not finite although every input was");
  const DeviationStats st = deviation_stats(e);
  nlohmann::json j = {{"mode", "cooperative"},
                        {"frame", "B_T"},
                        {"tool_file", o.tool},
                        {"workpiece_file", o.workpiece},
                        {"n_pairs", pairs.size()},
                        {"std_definition", "sample standard deviation (N - 1)"},
                        {"before", stats_to_json(st)},
                        {"unpaired",
                         {{"only_in_tool", unpaired.only_in_source},
                          {"only_in_workpiece", unpaired.only_in_target}}}};
  if (frames.B_T_T_B_W) j["B_T_T_B_W"] = transform_to_json(*frames.B_T_T_B_W);
  require_finite(j, "analyze's result");
  const bool json_stdout = o.json == "-";
  std::ostream& table = json_stdout ? std::cerr : std::cout;
  table << stats_table("Relative positional deviations e = p_T - p_W, frame B_T", st, false);
  for (const auto& id : unpaired.only_in_source)
    std::cerr << "skipped: " << id << " only in --tool\n";
  for (const auto& id : unpaired.only_in_target)
    std::cerr << "skipped: " << id << " only in --workpiece\n";
  if (!o.json.empty()) {
    j["points"] = points_to_json(pairs, e);
    write_json(o.json, j);
  }
  if (!o.per_point.empty()) write_per_point(o.per_point, pairs.ids, e);
  return kOk;
}

int run_single(const AnalyzeOptions& o) {
  release_large_blocks_when_freed();
  const std::vector<std::string> inputs = {o.measured, o.desired};
  check_outputs({{o.json, "--json"}, {o.per_point, "--per-point"}}, inputs);
  PointSet measured = read_points(o.measured, o.format.for_file("measured"));
  PointSet desired = read_points(o.desired, o.format.for_file("desired"));
  PairingReport unpaired;
  const Pairs pairs = pair_points(desired, measured, o.pairing.by(), o.pairing.allow_unpaired,
                                  "--desired", "--measured", &unpaired);
  check_paired_scale(pairs, o.pairing.max_scale_difference, "--desired", "--measured");
  EstimationSettings es = o.method.read();
  es.posedness = o.posedness.policy;
  const RegistrationResult fit = estimate_rigid(pairs.source, pairs.target, es);
  require_usable(fit, "no fit of the desired points into the measured frame");
  judge_posedness(fit.posedness, es.posedness, "analyze: the fit of the desired points");
  // Eq. 1: e = p_a - p_d with the desired points expressed in the measuring frame.
  const Eigen::Matrix3Xd e = pairs.target - fit.T_target_source * pairs.source;
  if (!e.allFinite()) throw NonFiniteResult("a deviation is not finite although every input was");
  const DeviationStats st = deviation_stats(select_columns(e, fit.inlier));
  nlohmann::json j = registration_to_json(fit, pairs.ids);
  j["mode"] = "single";
  j["measured_file"] = o.measured;
  j["desired_file"] = o.desired;
  j["settings"] = settings_to_json(es);
  j["T_measured_desired"] = transform_to_json(fit.T_target_source);
  j["std_definition"] = "sample standard deviation (N - 1)";
  j["residual"] = stats_to_json(st);
  require_finite(j, "analyze's result");
  const bool json_stdout = o.json == "-";
  std::ostream& table = json_stdout ? std::cerr : std::cout;
  table << "Best fit of the desired points into the measuring frame: "
        << pose_line(fit.T_target_source) << "\n";
  table << stats_table("Positional deviations e = p_a - p_d (Eq. 1, 2)", st, false);
  if (fit.termination == Termination::MaxIterations) std::cerr << "warning: " << fit.detail << "\n";
  if (!o.json.empty()) write_json(o.json, j);
  if (!o.per_point.empty()) write_per_point(o.per_point, pairs.ids, e);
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
    refuse_unused(cmd, format_flags({"measured", "desired"}), "with two robots (--tool, --workpiece)");
  } else {
    refuse_unused(cmd, {"--frame", "--tool-base", "--workpiece-base", "--base"},
                  "with one robot (--measured, --desired): the fit finds the frame");
    refuse_unused(cmd, format_flags({"tool", "workpiece"}), "with one robot (--measured, --desired)");
  }
}

}  // namespace

Runner add_analyze(CLI::App& app) {
  auto o = std::make_shared<AnalyzeOptions>();
  CLI::App* cmd = app.add_subcommand(
      "analyze",
      "Deviations between paired measurements and their statistics (paper Table 1).\n"
      "Two robots (Eq. 3, 4): --tool T --workpiece W, e = p_T - p_W in the tool robot's base "
      "frame.\n"
      "One robot (Eq. 1, 2): --measured M --desired D; the desired points are fitted rigidly into "
      "the measuring frame and e = p_a - p_d.");
  const std::string g = "Inputs";
  auto* tool =
      cmd->add_option("--tool", o->tool, "measured tool robot reflector positions (text, PCD, PLY)")
          ->check(CLI::ExistingFile)
          ->group(g);
  auto* work =
      cmd->add_option("--workpiece", o->workpiece, "measured workpiece robot reflector positions")
          ->check(CLI::ExistingFile)
          ->group(g);
  auto* meas = cmd->add_option("--measured", o->measured, "one robot: measured positions p_a")
                   ->check(CLI::ExistingFile)
                   ->group(g);
  auto* des =
      cmd->add_option("--desired", o->desired, "one robot: desired (commanded) positions p_d")
          ->check(CLI::ExistingFile)
          ->group(g);
  tool->needs(work);
  work->needs(tool);
  meas->needs(des);
  des->needs(meas);
  tool->excludes(meas);
  tool->excludes(des);
  work->excludes(meas);
  work->excludes(des);
  cmd->add_option(
         "--json", o->json,
         "write the statistics as JSON to this file ('-': stdout, the table goes to stderr)")
      ->group("Outputs");
  cmd->add_option("--per-point", o->per_point,
                  "write id,e_x,e_y,e_z,eps (mm) per pair to this CSV file")
      ->group("Outputs");
  o->pairing.add_to(*cmd);
  o->bases.add_to(*cmd);
  o->method.add_to(*cmd, "svd", "Estimation (one robot: the fit of the desired points)");
  o->posedness.add_to(*cmd);
  o->format.add_to(*cmd, {"tool", "workpiece", "measured", "desired"});
  return [o, cmd]() -> int {
    if (o->tool.empty() && o->measured.empty())
      throw InputError(
          "analyze needs --tool and --workpiece (two robots) or --measured and --desired (one "
          "robot)");
    refuse_other_mode(*cmd, !o->tool.empty());
    if (o->tool.empty()) refuse_unused_estimation(*cmd, o->method.read());
    return o->tool.empty() ? run_single(*o) : run_cooperative(*o);
  };
}

}  // namespace coreg::cli
