#include "coreg/jobs/analyze.hpp"

#include "coreg/core/error.hpp"
#include "coreg/core/warnings.hpp"
#include "coreg/io/json_fields.hpp"
#include "coreg/io/text_table.hpp"
#include "coreg/io/transform_file.hpp"
#include "coreg/jobs/compensate.hpp"
#include "coreg/jobs/messages.hpp"
#include "coreg/jobs/text.hpp"
#include "coreg/registration/result_json.hpp"

namespace coreg {
namespace {

// Eq. 3: e = p_T - p_W in B_T.
void two_robots(AnalyzeJob& job, AnalysisReport& rep) {
  const Frames frames = resolve_frames(job.bases, false);
  rep.B_T_T_B_W = frames.B_T_T_B_W;
  rep.pairs = pair_points(std::move(job.first), std::move(job.second), job.pair_by,
                          job.allow_unpaired, job.first_name, job.second_name, &rep.unpaired);
  if (rep.pairs.size() == 0) throw InputError("no pairs: the two files share no point id");
  check_paired_scale(rep.pairs, job.max_scale_difference, job.first_name, job.second_name);
  rep.pairs.source = frames.B_T_T_S * rep.pairs.source;
  rep.pairs.target = frames.B_T_T_S * rep.pairs.target;
  rep.e = cooperative_errors(rep.pairs);
  rep.stats = deviation_stats(rep.e);
}

// Eq. 1: e = p_a - T p_d with the desired points fitted into the measuring frame.
void one_robot(AnalyzeJob& job, AnalysisReport& rep) {
  rep.pairs = pair_points(std::move(job.second), std::move(job.first), job.pair_by,
                          job.allow_unpaired, job.second_name, job.first_name, &rep.unpaired);
  check_paired_scale(rep.pairs, job.max_scale_difference, job.second_name, job.first_name);
  rep.fit = estimate_rigid(rep.pairs.source, rep.pairs.target, job.estimation);
  require_usable(*rep.fit, "no fit of the desired points into the measured frame");
  judge_posedness(rep.fit->posedness, job.estimation.posedness,
                  "analyze: the fit of the desired points");
  rep.e = rep.pairs.target - rep.fit->T_target_source * rep.pairs.source;
  rep.stats = deviation_stats(select_columns(rep.e, rep.fit->inlier));
  if (rep.fit->termination == Termination::MaxIterations) warn(rep.fit->detail);
}

}  // namespace

AnalysisReport run_analyze(AnalyzeJob job) {
  AnalysisReport rep;
  rep.two_robots = job.two_robots;
  rep.settings = job.estimation;
  rep.first_file = job.first.source;
  rep.second_file = job.second.source;
  const std::string first = job.first_name, second = job.second_name;
  if (job.two_robots)
    two_robots(job, rep);
  else
    one_robot(job, rep);
  if (!rep.e.allFinite())
    throw NonFiniteResult("a deviation is not finite although every input was");
  require_finite(rep.to_json(), "analyze's result");
  const auto& only_first =
      job.two_robots ? rep.unpaired.only_in_source : rep.unpaired.only_in_target;
  const auto& only_second =
      job.two_robots ? rep.unpaired.only_in_target : rep.unpaired.only_in_source;
  for (const auto& id : only_first) warn("skipped: " + id + " only in " + first);
  for (const auto& id : only_second) warn("skipped: " + id + " only in " + second);
  return rep;
}

nlohmann::json AnalysisReport::to_json() const {
  nlohmann::json j;
  if (two_robots) {
    j = {{"mode", "cooperative"},
         {"frame", "B_T"},
         {"tool_file", first_file},
         {"workpiece_file", second_file},
         {"n_pairs", pairs.size()},
         {"std_definition", "sample standard deviation (N - 1)"},
         {"before", stats_to_json(stats)},
         {"unpaired",
          {{"only_in_tool", unpaired.only_in_source},
           {"only_in_workpiece", unpaired.only_in_target}}}};
    if (B_T_T_B_W) j["B_T_T_B_W"] = transform_to_json(*B_T_T_B_W);
    j["points"] = points_to_json(pairs, e);
  } else {
    j = registration_to_json(*fit, pairs.ids);
    j["mode"] = "single";
    j["measured_file"] = first_file;
    j["desired_file"] = second_file;
    j["settings"] = settings_to_json(settings);
    j["T_measured_desired"] = transform_to_json(fit->T_target_source);
    j["std_definition"] = "sample standard deviation (N - 1)";
    j["residual"] = stats_to_json(stats);
  }
  j["coreg_version"] = coreg_version();
  return j;
}

std::string AnalysisReport::text() const {
  if (two_robots)
    return stats_table("Relative positional deviations e = p_T - p_W, frame B_T", stats, false);
  return "Best fit of the desired points into the measuring frame: " +
         pose_line(fit->T_target_source) + "\n" +
         stats_table("Positional deviations e = p_a - p_d (Eq. 1, 2)", stats, false);
}

void AnalysisReport::write_per_point(std::ostream& out) const {
  out << "id,e_x,e_y,e_z,eps\n";
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    const Eigen::Vector3d v = e.col(static_cast<Eigen::Index>(i));
    out << csv_field(pairs.ids[i]) << ',' << format_number(v.x()) << ',' << format_number(v.y()) << ','
        << format_number(v.z()) << ',' << format_number(v.norm()) << '\n';
  }
}

}  // namespace coreg
