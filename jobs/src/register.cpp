#include "coreg/jobs/register.hpp"

#include <chrono>
#include <cmath>
#include <sstream>
#include <utility>

#include "coreg/core/error.hpp"
#include "coreg/core/pose.hpp"
#include "coreg/core/warnings.hpp"
#include "coreg/io/json_fields.hpp"
#include "coreg/io/text_table.hpp"
#include "coreg/io/transform_file.hpp"
#include "coreg/jobs/compensate.hpp"
#include "coreg/jobs/messages.hpp"
#include "coreg/registration/result_json.hpp"

namespace coreg {
namespace {


void fill_from_pairs(RegistrationReport& out, const RegisterJob& job) {
  EstimationSettings es;
  es.method = job.estimator;
  if (es.method == Method::Icp)
    throw InputError("the estimator icp is a method of its own: register by the icp method");
  es.rejection = job.settings.rejection;
  es.rejection.max_rounds = 20;
  es.robust = job.settings.robust;
  es.posedness = job.settings.posedness;
  const Pairs pairs = pair_points(job.source, job.target, job.pair_by, job.allow_unpaired,
                                  job.source_name, job.target_name);
  check_paired_scale(pairs, job.max_scale_difference, job.source_name, job.target_name);
  const auto t0 = std::chrono::steady_clock::now();
  const RegistrationResult r = estimate_rigid(pairs.source, pairs.target, es);
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  out.T_target_source = r.T_target_source;
  out.termination = r.termination;
  out.detail = r.detail;
  out.iterations = r.rounds;
  out.posedness = r.posedness;
  if (!r.usable()) return;
  out.distance = r.residual_mm;
  out.inlier = r.inlier;
  out.ids = pairs.ids;
  out.moved = r.T_target_source * pairs.source;
  out.inliers = r.n_inliers();
  out.inlier_rmse_mm = r.rms_inliers_mm;
  out.fitness_mm2 = r.rms_inliers_mm * r.rms_inliers_mm;
  out.inlier_fraction = static_cast<double>(out.inliers) / static_cast<double>(pairs.size());
  out.low_overlap = out.inlier_fraction < job.settings.min_inlier_fraction;
  out.source_used = out.target_used = pairs.size();
  out.extra["estimator"] = method_name(es.method);
  out.extra["rejected"] = r.rejected.size();
  if (es.robust.active())
    out.extra["robust"] = {{"K_mm", r.robust_scale_mm},
                           {"weighted_fits", r.iterations},
                           {"weight_sum", r.weight.sum()}};
}

// What every cloud method reports, `distance_mm` the limit of its inliers.
void fill_from_cloud_result(RegistrationReport& out, const RegisterJob& job, const CloudResult& r,
                            double distance_mm) {
  out.T_target_source = r.T_target_source;
  out.termination = r.termination;
  out.detail = r.detail;
  out.iterations = r.iterations;
  out.seconds = r.seconds;
  out.posedness = r.posedness;
  if (!r.usable()) return;
  out.distance = r.distance_mm;
  for (Eigen::Index i = 0; i < r.distance_mm.size(); ++i)
    out.inlier.push_back(r.distance_mm[i] <= distance_mm);
  out.ids = job.source.ids;
  out.moved = r.T_target_source * job.source.xyz;
  out.fitness_mm2 = r.fitness_mm2;
  out.inlier_rmse_mm = r.inlier_rmse_mm;
  out.inliers = r.inliers;
  out.inlier_fraction = r.inlier_fraction;
  out.low_overlap = r.low_overlap;
  out.normals_estimated = r.normals_estimated;
  out.source_used = r.source_used;
  out.target_used = r.target_used;
}

void fill_from_clouds(RegistrationReport& out, const RegisterJob& job) {
  const CloudSettings& cs = job.settings;
  const CloudResult r = register_clouds(job.source.xyz, job.source.normals, job.target.xyz,
                                        job.target.normals, job.initial, cs);
  fill_from_cloud_result(out, job, r, cs.max_correspondence_distance_mm);
  if (cs.method == CloudMethod::Ndt)
    out.extra["ndt"] = {{"resolution_mm", r.ndt_resolution_mm},
                        {"step_size_mm", r.ndt_step_size_mm},
                        {"outlier_ratio", cs.ndt_outlier_ratio}};
}

nlohmann::json stage_json(const std::string& name, const GlobalStage& st) {
  return {{"stage", name},
          {"termination", termination_name(st.termination)},
          {"detail", st.detail},
          {"iterations", st.iterations},
          {"candidates", st.candidates},
          {"inliers", st.inliers},
          {"inlier_fraction", st.inlier_fraction},
          {"fitness_mm2", st.fitness_mm2},
          {"seconds", st.seconds}};
}

nlohmann::json global_json(const GlobalResult& r, const GlobalSettings& g) {
  nlohmann::json j = {{"voxel_mm", r.voxel_mm},
                      {"voxel_automatic", r.voxel_automatic},
                      {"point_spacing_mm", r.spacing_mm},
                      {"normal_radius_mm", r.normal_radius_mm},
                      {"feature_radius_mm", r.feature_radius_mm},
                      {"inlier_distance_mm", r.inlier_distance_mm},
                      {"settings",
                       {{"normal_radius_voxels", g.normal_radius},
                        {"feature_radius_voxels", g.feature_radius},
                        {"match_ratio", g.match_ratio},
                        {"mutual", g.mutual},
                        {"consensus_iterations", g.max_iterations},
                        {"consensus_confidence", g.confidence},
                        {"inlier_distance_voxels", g.inlier_distance},
                        {"edge_similarity", g.edge_similarity},
                        {"min_consensus", g.min_consensus},
                        {"seed", g.seed},
                        {"refine_voxel_voxels", g.refine_voxel},
                        {"refine", cloud_method_name(g.refine.method)},
                        {"ambiguity", g.ambiguity},
                        {"cross_check", g.cross_check}}},
                      {"T_coarse", transform_to_json(r.T_coarse)},
                      {"overlap",
                       {{"distance_mm", r.overlap_distance_mm},
                        {"fraction", r.overlap_fraction},
                        {"what",
                         "the source points within 3 robust sigma of the refined distances (at "
                         "least the point spacing) of the target"}}},
                      {"hypotheses",
                       {{"winner_support", r.winner_support},
                        {"runner_up_support", r.runner_up_support}}}};
  j["stages"] = {stage_json("features (source)", r.features_source),
                 stage_json("features (target)", r.features_target),
                 stage_json("matching", r.matching), stage_json("consensus", r.consensus),
                 stage_json("refinement", r.refinement)};
  if (r.runner_up.candidates > 0) j["stages"].push_back(stage_json("runner-up", r.runner_up));
  if (g.cross_check) {
    j["stages"].push_back(stage_json("cross-check", r.cross_check));
    j["cross_check"] = {{"T_target_source", transform_to_json(r.T_reverse)},
                        {"apart_mm", r.cross_check_mm}};
  }
  return j;
}

// The stages' lines of the summary.
std::string global_text(const GlobalResult& r) {
  std::ostringstream log;
  log << "features: voxel " << format_significant(r.voxel_mm, 4)
      << (r.voxel_automatic ? " (automatic)" : "") << ", normals within "
      << format_significant(r.normal_radius_mm, 4) << ", FPFH within "
      << format_significant(r.feature_radius_mm, 4) << "; " << r.features_source.inliers
      << " source and "
      << r.features_target.inliers << " target features\n";
  log << "matching: " << r.matching.detail << "\n";
  log << "consensus: " << termination_name(r.consensus.termination) << " (" << r.consensus.detail
      << ")\n";
  if (r.runner_up.candidates > 0)
    log << "runner-up: " << r.runner_up_support << " against " << r.winner_support
        << " matches, refined: " << r.runner_up.detail << "\n";
  if (r.usable())
    log << "overlap: " << format_fixed(100 * r.overlap_fraction, 1) << " % of the source within "
        << format_significant(r.overlap_distance_mm, 3) << " mm of the target\n";
  if (r.cross_check.termination != Termination::Failed || !r.cross_check.detail.empty())
    log << "cross-check (target onto source): " << termination_name(r.cross_check.termination)
        << " (" << r.cross_check.detail << ")\n";
  return log.str();
}

void fill_from_global(RegistrationReport& out, RegisterJob& job) {
  if (!job.initial.isApprox(Eigen::Isometry3d::Identity(), 0))
    throw InputError("{initial}: global registration takes no initial guess");
  GlobalSettings g = job.global;
  g.refine = job.settings;
  const GlobalResult r = register_global(job.source.xyz, job.target.xyz, g);
  // The report's limit of an inlier is the refinement's, which defaults to the inlier distance.
  if (!std::isfinite(job.settings.max_correspondence_distance_mm) && r.inlier_distance_mm > 0)
    job.settings.max_correspondence_distance_mm = r.inlier_distance_mm;
  fill_from_cloud_result(out, job, r, job.settings.max_correspondence_distance_mm);
  out.extra["global"] = global_json(r, g);
  out.stages = global_text(r);
}

nlohmann::json parameters_json(const CloudSettings& s, const std::string& method) {
  nlohmann::json p = {{"method", method},
                      {"max_iterations", s.max_iterations},
                      {"translation_epsilon_mm", s.translation_epsilon_mm},
                      {"rotation_epsilon_deg", s.rotation_epsilon_deg},
                      {"fitness_epsilon", s.fitness_epsilon},
                      {"reciprocal", s.reciprocal},
                      {"voxel_mm", s.voxel_mm},
                      {"reject", rejection_name(s.rejection)},
                      {"robust", robust_name(s.robust)},
                      {"min_inlier_fraction", s.min_inlier_fraction}};
  // JSON has no infinity: no limit is null.
  p["max_correspondence_distance_mm"] = std::isfinite(s.max_correspondence_distance_mm)
                                            ? nlohmann::json(s.max_correspondence_distance_mm)
                                            : nlohmann::json(nullptr);
  if (method == "global") p["refine"] = cloud_method_name(s.method);
  if (s.method == CloudMethod::PointToPlane) p["normal_neighbours"] = s.normal_neighbours;
  if (s.method == CloudMethod::Gicp) p["gicp_neighbours"] = s.gicp_neighbours;
  return p;
}

// What a pairs registration cannot take.
void check_pairs_settings(const RegisterJob& job) {
  if (!job.initial.isApprox(Eigen::Isometry3d::Identity(), 0))
    throw InputError("{initial}: pairs is a closed-form fit and takes no initial guess");
  if (job.settings.voxel_mm > 0) throw InputError("{voxel}: pairs keeps every pair");
  if (std::isfinite(job.settings.max_correspondence_distance_mm))
    throw InputError(
        "{max_correspondence_distance}: pairs has its pairs; reject far ones with a distance "
        "rejection");
  if (job.pair_by == PairBy::Order &&
      (job.source.nonfinite_removed || job.target.nonfinite_removed))
    throw InputError("{pair_by} order: points with NaN coordinates were left out of " +
                     (job.source.nonfinite_removed ? job.source.source : job.target.source) +
                     ", so the rows no longer line up; pair by id");
}

}  // namespace

RegistrationReport run_register(RegisterJob job) {
  RegistrationReport out;
  out.pairs = job.method == "pairs";
  const bool global = job.method == "global";
  out.method = out.pairs    ? "pairs (" + method_name(job.estimator) + ")"
               : global ? "global (" + job.refine + ")"
                        : job.method;
  if (!out.pairs) job.settings.method = parse_cloud_method(global ? job.refine : job.method);
  if (global) {
    job.global.threads = job.settings.threads;
    job.global.validate();
  }
  // A pairs fit takes every kernel (gnc too), a cloud method only its own: judged apart.
  const RobustSettings robust = std::exchange(job.settings.robust, RobustSettings{});
  if (!out.pairs) job.settings.robust = robust;
  job.settings.validate();
  job.settings.robust = robust;
  robust.validate();
  if (out.pairs) check_pairs_settings(job);
  for (const PointSet* p : {&job.source, &job.target})
    if (p->nonfinite_removed)
      warn(p->source + ": " + std::to_string(p->nonfinite_removed) +
           " points with a NaN or infinite coordinate left out, " + std::to_string(p->size()) +
           " kept");
  out.source_file = job.source.source;
  out.target_file = job.target.source;
  out.source_points = job.source.size();
  out.target_points = job.target.size();
  out.source_nonfinite = job.source.nonfinite_removed;
  out.target_nonfinite = job.target.nonfinite_removed;
  out.unit = job.source.unit.empty() || job.target.unit.empty() ? "" : "mm";
  out.source_normals = job.source.has_normals();
  out.target_normals = job.target.has_normals();
  if (out.pairs)
    fill_from_pairs(out, job);
  else if (global)
    fill_from_global(out, job);
  else
    fill_from_clouds(out, job);
  if (out.termination != Termination::Converged && out.termination != Termination::MaxIterations)
    throw NoResultError(
        "no transform: " + termination_name(out.termination) + ": " + out.detail +
        (out.termination == Termination::TooManyRejected ? "; {min_kept} lowers the floor" : ""));
  judge_posedness(out.posedness, job.settings.posedness, "register");
  job.source = PointSet();
  job.target = PointSet();
  out.inputs_summary = std::move(job);
  require_finite(out.to_json(), "register's result");
  if (!out.moved.allFinite() || !out.distance.allFinite())
    throw NonFiniteResult("a moved point or a distance is not finite although every input was");
  if (out.termination == Termination::MaxIterations) warn(out.detail);
  return out;
}

nlohmann::json RegistrationReport::to_json() const {
  const RegisterJob& job = inputs_summary;
  nlohmann::json j;
  j["T_target_source"] = transform_to_json(T_target_source);
  j["initial"] = transform_to_json(job.initial);
  j["parameters"] = parameters_json(job.settings, pairs ? "pairs" : job.method);
  if (pairs) j["parameters"]["pair_by"] = job.pair_by == PairBy::Order ? "order" : "id";
  j["source"] = {{"file", source_file},
                 {"points", source_points},
                 {"nonfinite_removed", source_nonfinite},
                 {"used", source_used},
                 {"has_normals", source_normals}};
  j["target"] = {{"file", target_file},
                 {"points", target_points},
                 {"nonfinite_removed", target_nonfinite},
                 {"used", target_used},
                 {"has_normals", target_normals}};
  j["unit"] = unit.empty() ? "not given: the files' own (every _mm figure is in it)" : "mm";
  j["termination"] = termination_name(termination);
  j["detail"] = detail;
  j["ill_conditioned"] = posedness.ill_conditioned;
  j["posedness"] = posedness_to_json(posedness);
  j["iterations"] = iterations;
  j["fitness_mm2"] = fitness_mm2;
  j["fitness_formula"] =
      "mean of d_i^2 over the source points i whose distance d_i to the nearest target point "
      "(pairs: to its partner) is at most max_correspondence_distance_mm (PCL's "
      "getFitnessScore)";
  j["inliers"] = inliers;
  j["inlier_fraction"] = inlier_fraction;
  j["inlier_rmse_mm"] = inlier_rmse_mm;
  j["low_overlap"] = low_overlap;
  j["normals_estimated"] = normals_estimated;
  j["runtime_s"] = seconds;
  for (const auto& [k, v] : extra.items()) j[k] = v;
  j["coreg_version"] = coreg_version();
  return j;
}

std::string RegistrationReport::text() const {
  const CloudSettings& cs = inputs_summary.settings;
  const double mcd = cs.max_correspondence_distance_mm;
  // A length in mm, or in the files' own unit where it is not known.
  const std::string mm = unit.empty() ? " (the files' unit)" : " mm";
  const std::string mm2 = unit.empty() ? " (the files' unit squared)" : " mm^2";
  const std::string within =
      std::isfinite(mcd) ? "within " + format_number(mcd) + mm + " of" : "with a neighbour in";
  std::ostringstream log;
  log << "coreg register: " << method << ", source " << source_points << " points"
      << (source_used != source_points && !pairs
              ? " (" + std::to_string(source_used) + " after the voxel grid)"
              : "")
      << ", target " << target_points << " points"
      << (target_used != target_points && !pairs
              ? " (" + std::to_string(target_used) + " after the voxel grid)"
              : "")
      << '\n';
  log << stages;
  log << "termination: " << termination_name(termination) << " (" << detail << ")\n";
  if (pairs)
    log << "fitness " << format_number(fitness_mm2) << mm2
        << " (mean squared residual of the inlier pairs)\n";
  else
    log << "fitness " << format_number(fitness_mm2) << mm2
        << " (mean squared distance of the source points " << within
        << " the target: PCL's getFitnessScore formula)\n";
  log << "inliers " << inliers << " of " << distance.size() << " ("
      << format_fixed(100 * inlier_fraction, 1) << " %), inlier RMSE "
      << format_number(inlier_rmse_mm) << mm << ", " << format_fixed(seconds, 3) << " s\n";
  const Eigen::Vector3d t = T_target_source.translation();
  const Eigen::Vector3d r = rotation_to_deg(T_target_source.linear());
  log << "T_target_source: t = (" << format_fixed(t.x(), 4) << ", " << format_fixed(t.y(), 4)
      << ", " << format_fixed(t.z(), 4) << ")" << mm << ", r = (" << format_fixed(r.x(), 4) << ", "
      << format_fixed(r.y(), 4) << ", " << format_fixed(r.z(), 4) << ") deg\n";
  if (low_overlap)
    log << "warning: only " << format_fixed(100 * inlier_fraction, 1)
        << " % of the source points lie " << within << " the target ({min_inlier_fraction} "
        << format_number(cs.min_inlier_fraction) << "): the result may be a wrong local minimum\n";
  if (normals_estimated)
    log << "normals estimated from " << cs.normal_neighbours << " neighbours per point\n";
  return log.str();
}

void RegistrationReport::write_distances(std::ostream& f) const {
  f << "# coreg register: per " << (pairs ? "pair" : "source point")
    << ", the moved source point and its distance to "
    << (pairs ? "its partner" : "the nearest target point") << " ("
    << (unit.empty() ? "the files' unit, not given" : "mm") << ")\n";
  f << "id,x,y,z,distance_mm,inlier\n";
  for (Eigen::Index i = 0; i < distance.size(); ++i) {
    const auto u = static_cast<std::size_t>(i);
    f << (ids.empty() ? std::to_string(i + 1) : csv_field(ids[u]));
    for (int k = 0; k < 3; ++k) f << ',' << format_number(moved(k, i));
    f << ',' << format_number(distance[i]) << ',' << (inlier[u] ? 1 : 0) << '\n';
  }
}

PointSet RegistrationReport::moved_source(const PointSet& source) const {
  PointSet out;
  out.ids = source.ids;
  out.unit = source.unit;  // a unit not known stays so in the file written
  out.xyz = T_target_source * source.xyz;
  if (source.has_normals()) out.normals = T_target_source.linear() * source.normals;
  return out;
}

void RegistrationReport::draw_distance_map(MapView view,
                                           const std::optional<std::pair<double, double>>& range,
                                           const FigureStyle& style, const std::string& png) const {
  CloudMapSettings ms;
  ms.view = view;
  ms.title = "Distance to the target after " + method;
  const std::string u = unit.empty() ? "(the files' unit)" : "(mm)";
  ms.value_label = pairs ? "distance to partner " + u : "distance to nearest target point " + u;
  ms.range = range;
  render_cloud_map(moved, distance, ms, style, png);
}

}  // namespace coreg
