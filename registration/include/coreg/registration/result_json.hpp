#pragma once
// The JSON that analyze and compensate write.
#include <nlohmann/json.hpp>

#include "coreg/registration/compensation.hpp"

namespace coreg {

/// {"n", "x":{"mean","min","max","std"}, "y":{..}, "z":{..}, "eps":{..}}; std is the sample
/// standard deviation (null for N < 2).
nlohmann::json stats_to_json(const DeviationStats& s);

/// {"ill_conditioned", "rotation_std_deg", "weak_axis", "translation_std", "sigma_fit",
/// "sigma_judged", "extent", "spread", "tolerance": {...}, "message"}: how well the data determine
/// the fit (posedness.hpp); lengths in the data's unit.
nlohmann::json posedness_to_json(const Posedness& p);

/// Settings as written into results, so that a result says how it was made.
nlohmann::json settings_to_json(const EstimationSettings& s);

/// The fit part of a result: method, termination, detail, iterations, rounds, n_pairs,
/// n_inliers, rms_inliers_mm, rejected (ids) and rejected_detail ({id, residual_mm, reason});
/// for a usable fit "ill_conditioned" and "posedness".
nlohmann::json registration_to_json(const RegistrationResult& r, const IdList& ids);

/// Everything compensate writes (the keys of issue "paired analysis and compensation"):
/// registration_to_json plus T_C, C_B_T, B_T_T_B_W, B_T_T_B_W_corrected, before, after,
/// after_all_pairs and reduction.
nlohmann::json compensation_to_json(const CompensationResult& r, const Pairs& pairs,
                                    const EstimationSettings& s);

/// Per-point data for figures: [{"id", "p_T_mm": [x, y, z], "e_mm": [..], and when given
/// "e_after_mm": [..], "inlier": bool, "weight": a robust fit's}], positions and deviations in
/// the result's frame.
nlohmann::json points_to_json(const Pairs& pairs, const Eigen::Matrix3Xd& e,
                              const Eigen::Matrix3Xd* e_after = nullptr,
                              const std::vector<bool>* inlier = nullptr,
                              const Eigen::VectorXd* weight = nullptr);

}  // namespace coreg
