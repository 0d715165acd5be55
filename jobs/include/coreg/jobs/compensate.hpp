#pragma once
// coreg compensate as one call: the pairs of the two robots' measurements, C and T_C with its
// uncertainty (covariance and bootstrap), the held-out figures, Tables 1 and 2, and the JSON the
// command writes.
#include <Eigen/Geometry>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "coreg/core/point_set.hpp"
#include "coreg/registration/compensation.hpp"
#include "coreg/registration/pairs.hpp"
#include "coreg/registration/uncertainty.hpp"
#include "coreg/registration/weighted.hpp"

namespace coreg {

struct CompensateJob {
  PointSet tool, workpiece;  ///< measured reflector positions (frame `bases.frame`, mm)
  /// How the two sets are named in messages ("--tool" on the command line).
  std::string tool_name = "tool", workpiece_name = "workpiece";
  PairBy pair_by = PairBy::Id;
  bool allow_unpaired = false;
  /// Paired sets whose similarity scale departs from 1 by more than this are refused (2 %).
  double max_scale_difference = 0.02;
  BaseInputs bases;
  EstimationSettings estimation;
  int bootstrap = 200;  ///< resamples for T_C's intervals (0: none)
  std::uint64_t seed = 1;
  int folds = 5;  ///< held-out figures (0: none; more than the pairs: leave-one-out)
  std::uint64_t fold_seed = 1;
  bool keep_deviations = true;  ///< per-pair e and e' (the JSON's points, per-point CSV)
  /// Measurement uncertainty, for a fit weighted by it (weighted.hpp): each point's sigma per
  /// axis (mm, the files' frame; one column a point of `tool` / `workpiece`, in their order, or
  /// empty for a side without), or a tracker model (the tracker at the origin of S); one of the
  /// two. None: every pair weighs the same.
  Eigen::Matrix3Xd tool_sigma, workpiece_sigma;
  std::optional<TrackerUncertainty> tracker;
};

struct HeldOutFigures {
  int folds = 0, failed = 0;
  std::uint64_t seed = 0;
  std::optional<DeviationStats> stats;  ///< over every pair predicted by a fit without it
};

struct CompensationReport {
  std::vector<std::string> inputs;  ///< the files it was made from, never written over
  CompensationResult result;
  Pairs pairs;  ///< in B_T
  PairingReport unpaired;
  EstimationSettings settings;
  RigidUncertainty uncertainty;
  /// The pairs' measurement covariances in B_T (empty for an unweighted fit) and what gave them.
  PairCovariances covariances;
  std::string weighted_by;
  HeldOutFigures held_out;
  std::string tool_file, workpiece_file;
  /// The JSON of coreg compensate --json (with "points" when asked and kept), coreg_version
  /// included; the caller adds "command".
  nlohmann::json to_json(bool with_points = true) const;
  /// The same JSON written to `out` with `extra` fields (e.g. "command") and the per-pair
  /// "points" streamed, one line a pair, without a tree of them: a million pairs are about 190
  /// MB of text and no more memory than the report holds.
  void write_json(std::ostream& out, bool with_points, const nlohmann::json& extra = {}) const;
  /// Tables 1 and 2, the fit, T_C and its uncertainty, as the command prints them.
  std::string text() const;
  /// id, e before, e after (mm) and inlier (1/0) per pair, as CSV (the job must keep the
  /// deviations).
  void write_per_point(std::ostream& out) const;
};

/// The job. Throws InputError for inconsistent input (names, units, frames), NoResultError when
/// the pairs give no transform (too few, degenerate, rejection below its floor) and
/// IllConditionedError when the fit's own covariance does not determine it (unless the
/// estimation's posedness policy allows it; then a warning). Messages name settings as
/// {allow_ill_conditioned}, {min_kept}, {max_scale_difference} and {unit:NAME}.
CompensationReport run_compensate(CompensateJob job);

/// The paired sets' scale check of every paired job: InputError when the similarity scale of
/// target against source departs from 1 by more than `bound`, naming the likely unit mismatch.
void check_paired_scale(const Pairs& p, double bound, const std::string& source_name,
                        const std::string& target_name);

/// The posedness policy applied: IllConditionedError naming `what` unless determined or
/// allowed; when allowed, a warning.
void judge_posedness(const Posedness& p, const PosednessPolicy& policy, const std::string& what);

/// NoResultError "WHAT: TERMINATION: DETAIL" unless the fit is usable.
void require_usable(const RegistrationResult& r, const std::string& what);

}  // namespace coreg
