// coreg analyze: Eq. 3/4 (two robots) or Eq. 1/2 (one robot) and the Table 1 statistics.
#include <iostream>
#include <memory>

#include "commands.hpp"
#include "common.hpp"
#include "coreg/io/error.hpp"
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
  check_output(o.json, inputs, "--json");
  check_output(o.per_point, inputs, "--per-point");
  const Frames frames = resolve_frames(o.bases.read(), false);
  PointSet tool = read_points(o.tool, o.format.for_file("tool"));
  PointSet work = read_points(o.workpiece, o.format.for_file("workpiece"));
  PairingReport unpaired;
  Pairs pairs = pair_points(tool, work, o.pairing.by(), o.pairing.allow_unpaired, "--tool",
                            "--workpiece", &unpaired);
  if (pairs.size() == 0) throw InputError("no pairs: the two files share no point id");
  pairs.source = frames.B_T_T_S * pairs.source;
  pairs.target = frames.B_T_T_S * pairs.target;
  const Eigen::Matrix3Xd e = cooperative_errors(pairs);
  const DeviationStats st = deviation_stats(e);
  const bool json_stdout = o.json == "-";
  std::ostream& table = json_stdout ? std::cerr : std::cout;
  table << stats_table("Relative positional deviations e = p_T - p_W, frame B_T", st, false);
  for (const auto& id : unpaired.only_in_source)
    std::cerr << "skipped: " << id << " only in --tool\n";
  for (const auto& id : unpaired.only_in_target)
    std::cerr << "skipped: " << id << " only in --workpiece\n";
  if (!o.json.empty()) {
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
    j["points"] = points_to_json(pairs, e);
    write_json(o.json, j);
  }
  if (!o.per_point.empty()) write_per_point(o.per_point, pairs.ids, e);
  return kOk;
}

int run_single(const AnalyzeOptions& o) {
  release_large_blocks_when_freed();
  const std::vector<std::string> inputs = {o.measured, o.desired};
  check_output(o.json, inputs, "--json");
  check_output(o.per_point, inputs, "--per-point");
  PointSet measured = read_points(o.measured, o.format.for_file("measured"));
  PointSet desired = read_points(o.desired, o.format.for_file("desired"));
  PairingReport unpaired;
  const Pairs pairs = pair_points(desired, measured, o.pairing.by(), o.pairing.allow_unpaired,
                                  "--desired", "--measured", &unpaired);
  const EstimationSettings es = o.method.read();
  const RegistrationResult fit = estimate_rigid(pairs.source, pairs.target, es);
  if (!fit.usable()) {
    std::cerr << "coreg: analyze: no fit of the desired points into the measured frame: "
              << termination_name(fit.termination) << ": " << fit.detail << "\n";
    return kNoResult;
  }
  // Eq. 1: e = p_a - p_d with the desired points expressed in the measuring frame.
  const Eigen::Matrix3Xd e = pairs.target - fit.T_target_source * pairs.source;
  const DeviationStats st = deviation_stats(select_columns(e, fit.inlier));
  const bool json_stdout = o.json == "-";
  std::ostream& table = json_stdout ? std::cerr : std::cout;
  table << "Best fit of the desired points into the measuring frame: "
        << pose_line(fit.T_target_source) << "\n";
  table << stats_table("Positional deviations e = p_a - p_d (Eq. 1, 2)", st, false);
  if (fit.termination == Termination::MaxIterations) std::cerr << "warning: " << fit.detail << "\n";
  if (!o.json.empty()) {
    nlohmann::json j = registration_to_json(fit, pairs.ids);
    j["mode"] = "single";
    j["measured_file"] = o.measured;
    j["desired_file"] = o.desired;
    j["settings"] = settings_to_json(es);
    j["T_measured_desired"] = transform_to_json(fit.T_target_source);
    j["std_definition"] = "sample standard deviation (N - 1)";
    j["residual"] = stats_to_json(st);
    write_json(o.json, j);
  }
  if (!o.per_point.empty()) write_per_point(o.per_point, pairs.ids, e);
  return kOk;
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
  o->format.add_to(*cmd, {"tool", "workpiece", "measured", "desired"});
  return [o]() -> int {
    if (o->tool.empty() && o->measured.empty())
      throw InputError(
          "analyze needs --tool and --workpiece (two robots) or --measured and --desired (one "
          "robot)");
    return o->tool.empty() ? run_single(*o) : run_cooperative(*o);
  };
}

}  // namespace coreg::cli
