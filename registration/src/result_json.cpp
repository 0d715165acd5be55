#include "coreg/registration/result_json.hpp"

#include <cmath>

#include "coreg/io/text_table.hpp"
#include "coreg/io/transform_file.hpp"

namespace coreg {
namespace {

nlohmann::json component(const ComponentStats& c) {
  nlohmann::json j = {{"mean", c.mean}, {"min", c.min}, {"max", c.max}};
  j["std"] = std::isfinite(c.std) ? nlohmann::json(c.std) : nlohmann::json(nullptr);
  return j;
}

nlohmann::json v3(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

nlohmann::json number_or_null(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

// What the target's surface fixes (determinacy.hpp), each motion least constrained first.
nlohmann::json surfaces_to_json(const SurfaceDeterminacy& d) {
  nlohmann::json motions = nlohmann::json::array();
  for (const SurfaceMotion& m : d.motions) {
    nlohmann::json j = {{"constraint", m.constraint},
                        {"rotation_share", m.rotation_share},
                        {"kind", m.rotation_share >= 0.5 ? "rotation" : "translation"},
                        {"axis", v3(m.axis)},
                        {"std_displacement", number_or_null(m.std_displacement)},
                        {"std_rotation_deg", number_or_null(m.std_rotation_deg)},
                        {"determined", m.determined}};
    if (m.rotation_share >= 0.5) j["through"] = v3(m.point);
    motions.push_back(j);
  }
  return {{"what",
           "the motions the target's surface resists least to most where the source overlaps "
           "it: constraint = the share of a motion that moves the overlapping points off the "
           "surface (RMS); below min_constraint a motion is undetermined"},
          {"undetermined", d.undetermined},
          {"min_constraint", d.min_constraint},
          {"overlapping_points", d.overlap},
          {"covered_surface_points", d.covered},
          {"voxel", d.voxel},
          {"sigma_point_to_plane", d.sigma},
          {"motions", motions}};
}

}  // namespace

nlohmann::json stats_to_json(const DeviationStats& s) {
  return {{"n", s.n},
          {"x", component(s.x)},
          {"y", component(s.y)},
          {"z", component(s.z)},
          {"eps", component(s.eps)}};
}

nlohmann::json posedness_to_json(const Posedness& p) {
  auto v3 = [](const Eigen::Vector3d& v) { return nlohmann::json{v.x(), v.y(), v.z()}; };
  // An undetermined rotation's uncertainty is infinite: JSON has no infinity, so null.
  auto num = [](double v) {
    return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
  };
  nlohmann::json j = {
      {"ill_conditioned", p.ill_conditioned},
      {"what",
       "1-sigma uncertainties from the fit's covariance sigma^2 (J^T J)^-1: the rotation about "
       "its worst-determined axis, the translation at the points' centroid"},
      {"pairs", p.n},
      {"rotation_std_deg", num(p.rotation_deg)},
      {"weak_axis", v3(p.weak_axis)},
      {"translation_std", num(p.translation)},
      {"sigma_fit", p.sigma_fit},
      {"sigma_judged", p.sigma},
      {"extent", p.extent},
      {"spread", v3(p.spread)},
      {"tolerance", {{"rotation_deg", p.max_rotation_deg}, {"translation", p.max_translation}}}};
  if (p.surfaces.assessed) j["surfaces"] = surfaces_to_json(p.surfaces);
  if (!p.message.empty()) j["message"] = p.message;
  return j;
}

nlohmann::json settings_to_json(const EstimationSettings& s) {
  nlohmann::json j = {{"method", method_name(s.method)}, {"reject", rejection_name(s.rejection)}};
  if (s.rejection.rule || s.robust.active()) j["min_kept"] = s.rejection.min_kept_fraction;
  j["robust"] = robust_name(s.robust);
  if (s.robust.active()) {
    j["robust_iterations"] = s.robust.max_iterations;
    j["robust_zero_weight"] = s.robust.zero_weight;
  }
  j["posedness"] = {{"max_rotation_uncertainty_deg", s.posedness.max_rotation_deg},
                    {"allow_ill_conditioned", s.posedness.allow_ill_conditioned}};
  j["posedness"]["max_translation_uncertainty"] =
      s.posedness.max_translation > 0
          ? nlohmann::json(s.posedness.max_translation)
          : nlohmann::json(format_number(100 * s.posedness.translation_share) +
                           " % of the points' extent");
  if (s.rejection.rule) {
    const nlohmann::json extra = s.rejection.rule->settings();
    for (const auto& [k, v] : extra.items()) j[k] = v;
    if (!s.rejection.rule->one_shot()) j["max_rounds"] = s.rejection.max_rounds;
  }
  if (s.method == Method::Icp) {
    j["icp"] = {{"max_iterations", s.icp.max_iterations},
                {"translation_epsilon_mm", s.icp.translation_epsilon_mm},
                {"rotation_epsilon_deg", s.icp.rotation_epsilon_deg}};
    j["icp"]["max_correspondence_distance_mm"] =
        std::isfinite(s.icp.max_correspondence_distance_mm)
            ? nlohmann::json(s.icp.max_correspondence_distance_mm)
            : nlohmann::json("inf");
  }
  return j;
}

nlohmann::json registration_to_json(const RegistrationResult& r, const IdList& ids) {
  nlohmann::json j;
  j["method"] = method_name(r.method);
  j["termination"] = termination_name(r.termination);
  j["termination_detail"] = r.detail;
  j["iterations"] = r.iterations;
  j["rejection_rounds"] = r.rounds;
  j["n_pairs"] = ids.size();
  j["n_inliers"] = r.usable() ? r.n_inliers() : 0;
  j["rms_inliers_mm"] = r.rms_inliers_mm;
  nlohmann::json rej = nlohmann::json::array();
  nlohmann::json detail = nlohmann::json::array();
  for (const auto& p : r.rejected) {
    rej.push_back(ids[p.index]);
    detail.push_back({{"id", ids[p.index]}, {"residual_mm", p.residual_mm}, {"reason", p.reason}});
  }
  j["rejected"] = rej;
  j["rejected_detail"] = detail;
  if (r.weight.size() > 0) {
    // The kernel's K as used (gnc: found in the data unless given) and how the weights ended.
    const auto n = static_cast<double>(r.weight.size());
    j["robust"] = {{"K_mm", r.robust_scale_mm},
                   {"weighted_fits", r.iterations},
                   {"weight_sum", r.weight.sum()},
                   {"full_weight_share",
                    static_cast<double>((r.weight.array() >= 1.0 - 1e-12).count()) / n}};
  }
  if (r.usable()) {
    j["ill_conditioned"] = r.posedness.ill_conditioned;
    j["posedness"] = posedness_to_json(r.posedness);
  }
  if (r.geometry.nearly_collinear)
    j["warning"] =
        "the points are nearly collinear: the rotation about their line is poorly determined";
  return j;
}

nlohmann::json compensation_to_json(const CompensationResult& r, const Pairs& pairs,
                                    const EstimationSettings& s) {
  nlohmann::json j = registration_to_json(r.fit, pairs.ids);
  j["settings"] = settings_to_json(s);
  j["frame"] = "B_T";
  j["std_definition"] = "sample standard deviation (N - 1)";
  j["B_T_T_B_W"] = transform_to_json(r.B_T_T_B_W);
  j["T_C"] = transform_to_json(r.T_C);
  j["T_C_frame"] = "B_W";
  j["C_B_T"] = transform_to_json(r.fit.T_target_source);
  j["B_T_T_B_W_corrected"] = transform_to_json(r.B_T_T_B_W_corrected);
  j["before"] = stats_to_json(r.before);
  j["after"] = stats_to_json(r.after);
  j["after_all_pairs"] = stats_to_json(r.after_all);
  // No deviation before (the sets coincide): no share of it to remove, null in the JSON.
  j["reduction"] = std::isfinite(r.reduction) ? nlohmann::json(r.reduction) : nlohmann::json();
  return j;
}

nlohmann::json points_to_json(const Pairs& pairs, const Eigen::Matrix3Xd& e,
                              const Eigen::Matrix3Xd* e_after, const std::vector<bool>* inlier,
                              const Eigen::VectorXd* weight) {
  nlohmann::json out = nlohmann::json::array();
  auto v3 = [](const Eigen::Vector3d& v) { return nlohmann::json{v.x(), v.y(), v.z()}; };
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    const auto c = static_cast<Eigen::Index>(i);
    nlohmann::json p = {
        {"id", pairs.ids[i]}, {"p_T_mm", v3(pairs.source.col(c))}, {"e_mm", v3(e.col(c))}};
    if (e_after) p["e_after_mm"] = v3(e_after->col(c));
    if (inlier) p["inlier"] = static_cast<bool>((*inlier)[i]);
    if (weight) p["weight"] = (*weight)[c];
    out.push_back(p);
  }
  return out;
}

}  // namespace coreg
