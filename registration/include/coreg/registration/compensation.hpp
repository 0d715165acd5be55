#pragma once
// The cooperative analysis and compensation of the paper (Eq. 3 to 7) in the frames of
// docs/frames.md.
#include <Eigen/Geometry>
#include <optional>
#include <string>
#include <vector>

#include "coreg/registration/estimation.hpp"
#include "coreg/registration/pairs.hpp"
#include "coreg/registration/statistics.hpp"

namespace coreg {

/// The frame the measured positions are written in.
enum class MeasuredFrame { S, B_T };

/// The base transforms the user gave; resolve() works out what a command can use.
struct BaseInputs {
  MeasuredFrame frame = MeasuredFrame::S;
  std::optional<Eigen::Isometry3d> S_T_B_T;    ///< --tool-base
  std::optional<Eigen::Isometry3d> S_T_B_W;    ///< --workpiece-base
  std::optional<Eigen::Isometry3d> B_T_T_B_W;  ///< --base
};

struct Frames {
  Eigen::Isometry3d B_T_T_S = Eigen::Isometry3d::Identity();  ///< maps measured points to B_T
  std::optional<Eigen::Isometry3d> B_T_T_B_W;                 ///< Eq. 7 or --base
};

/// Checks the combination: frame S needs --tool-base; --base excludes --workpiece-base; Eq. 7
/// needs both robot bases. `need_base_transform` makes B_T_T_B_W mandatory. Throws InputError.
Frames resolve_frames(const BaseInputs& in, bool need_base_transform);

/// Eq. 3: e_i = p_T,i - p_W,i (3xN, mm).
Eigen::Matrix3Xd cooperative_errors(const Pairs& tool_workpiece);

/// C, fitted in B_T with p_W = C * p_T, as a compensation in B_W (docs/frames.md):
/// T_C = inverse(B_T_T_B_W) * C * B_T_T_B_W.
Eigen::Isometry3d compensation_from_c(const Eigen::Isometry3d& C,
                                      const Eigen::Isometry3d& B_T_T_B_W);

/// Eq. 6: B_W_T_P = inverse(T_C) * inverse(B_T_T_B_W) * B_T_T_P.
Eigen::Isometry3d workpiece_target(const Eigen::Isometry3d& T_C, const Eigen::Isometry3d& B_T_T_B_W,
                                   const Eigen::Isometry3d& B_T_T_P);

struct CompensationResult {
  RegistrationResult fit;  ///< C = fit.T_target_source (B_T frame)
  Eigen::Isometry3d T_C = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d B_T_T_B_W = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d B_T_T_B_W_corrected = Eigen::Isometry3d::Identity();  ///< Eq. 5
  Eigen::Matrix3Xd e_before;  ///< Eq. 3, every pair (empty unless keep_deviations)
  Eigen::Matrix3Xd e_after;   ///< e'_i = p_T,i - inverse(C) * p_W,i, every pair (likewise)
  DeviationStats before;      ///< over every pair (Table 1)
  DeviationStats after;       ///< over the inliers (Table 2)
  DeviationStats after_all;   ///< over every pair, rejected ones included
  double reduction = 0;       ///< 1 - mean(eps') / mean(eps), over the inliers
};

/// Fits C from pairs (source p_T, target p_W, both in B_T) and derives T_C, Eq. 5 and the
/// residuals. When fit.usable() is false the transforms stay identity and must not be used.
/// Without `keep_deviations`, e_before and e_after stay empty (the statistics are the same):
/// 48 MB less for a million pairs.
/// `covariances` (B_T): the fit weighted by the measurements' uncertainty (estimate_rigid).
CompensationResult compensate(const Pairs& pairs_in_b_t, const Eigen::Isometry3d& B_T_T_B_W,
                              const EstimationSettings& settings, bool keep_deviations = true,
                              const PairCovariances* covariances = nullptr);

}  // namespace coreg
