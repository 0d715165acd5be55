#pragma once
// Kinematic calibration of one serial robot from tracker measurements of a point on its flange
// (the paper's section 2.4, beyond its rigid T_C): the base pose in the tracker frame, the
// flange -> point offset and the robot's geometric parameters (DH deltas of every row, joint
// zero offsets, Hayati's tilt for parallel axes), by Levenberg-Marquardt (Ceres) with an
// analytic Jacobian. Parameters the data cannot separate are found from the Jacobian at the
// start (each column against the span of those kept before it) and fixed at their nominal
// values; the report lists them and why.
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "coreg/robot/kinematics.hpp"

namespace coreg {

/// Where each of the 39 parameters lives in the parameter vector: the base's rotation vector
/// (rad, applied on the left of the start's rotation) and translation (mm), the flange -> point
/// offset (mm, flange frame), then for joint j (0-based) the deltas of its row: a (mm),
/// alpha (rad), d (mm), theta0 (rad), beta (rad).
/// Beyond the geometry (only with KinematicSettings::compliance / thermal): per joint j two
/// compliances (rad per m): the joint yields by c_tip * lever_tip + c_link * lever_link, the
/// levers (m) those of the weight of the measured point and of the next joint's axis point
/// about joint j's axis (a payload, and the distal link's own mass); a thermal drift of the
/// measured point in the tracker frame (mm per K) and a thermal scale of the whole arm about
/// its base (per K), both linear in the temperature's departure from the fitting samples' mean.
namespace kinematic_index {
constexpr int kBaseRotation = 0, kBaseTranslation = 3, kTool = 6, kJoints = 9, kPerJoint = 5;
constexpr int kGeometric = kJoints + 6 * kPerJoint;  ///< 39: base, offset, DH rows
constexpr int kCompliance = kGeometric, kThermal = kCompliance + 12, kThermalScale = kThermal + 3;
constexpr int kCount = kThermalScale + 1;
constexpr int joint(int j, int k) {
  return kJoints + kPerJoint * j + k;
}  ///< k: a, alpha, d, theta, beta
constexpr int compliance(int j, int k) {
  return kCompliance + 2 * j + k;
}  ///< k: tip, link
}  // namespace kinematic_index

enum class ParameterStatus {
  Free,       ///< identified
  Redundant,  ///< the data cannot tell it from the parameters kept before it: fixed at nominal
  Fixed,      ///< held by the model (base + offset only; beta where axes are not parallel)
};
std::string status_name(ParameterStatus s);  ///< "free", "redundant", "fixed"

struct KinematicParameter {
  std::string name;  ///< "base.rx", "tool.z", "J2.theta0", "J3.beta", ...
  std::string unit;  ///< "deg" or "mm"
  double value =
      0;  ///< base: the pose's rotation vector / translation; tool: the offset; DH: the delta
  double uncertainty = 0;  ///< standard uncertainty from the fit (0 unless free)
  ParameterStatus status = ParameterStatus::Free;
  std::string why;  ///< for redundant and fixed ones
  /// The prior's standard deviation for this parameter (0: no prior) and its centre (the nominal
  /// value: 0 for a DH delta, the start for the offset), in `unit`.
  double prior_sigma = 0, prior_centre = 0;
  /// For a free parameter with a prior: true when the data determined it (its uncertainty is
  /// below half the prior's), false when the prior did (it stays near nominal).
  bool by_data = true;
};

/// Which parameters a calibration frees, nested: each adds to the one before.
enum class KinematicModel {
  Base,          ///< the base pose and the point offset (9 parameters)
  JointOffsets,  ///< and every joint's zero offset theta0
  Lengths,       ///< and the lengths a and d
  Full,          ///< and the twists alpha and tilts beta: every DH parameter
};
/// "base", "offsets", "lengths", "full"; parse throws InputError otherwise.
std::string kinematic_model_name(KinematicModel m);
KinematicModel parse_kinematic_model(const std::string& name);

/// How far each class of parameters may plausibly deviate from the nominal robot (standard
/// deviations). It enters the least squares as a regularising term (a MAP estimate), weighted by
/// the residuals' own scatter: a parameter the data determine is untouched by it, one they do not
/// stays near nominal instead of running away along a near-redundancy. The base is free of it;
/// compliance and thermal terms are too.
struct KinematicPrior {
  bool enabled = true;
  double length_mm = 1.0;         ///< DH a and d
  double angle_deg = 0.1;         ///< DH alpha and Hayati's beta
  double joint_offset_deg = 0.1;  ///< the joints' zero offsets theta0
  double tool_mm = 25;            ///< the point offset, about its start (KinematicSettings)
  void validate() const;
};

/// "none", "default", or LENGTH_MM,ANGLE_DEG,OFFSET_DEG,TOOL_MM (decimal point); InputError
/// naming {prior} otherwise.
KinematicPrior parse_kinematic_prior(const std::string& spec);

struct KinematicSettings {
  KinematicModel model = KinematicModel::Full;
  KinematicPrior prior;
  /// false: the point offset is held at tool_start (a model whose probe is known).
  bool fit_tool = true;
  /// A column whose part outside the span of the columns kept before it is below this share of
  /// its norm is redundant: the data could tell it from those only with its error magnified by
  /// more than 1 / tolerance. 1e-3 leaves the IPA UR10's 25 parameters with condition 32 (1e-6
  /// keeps two more, condition 9,066, with a wrist twist of -15 deg and the same held-out error).
  double redundancy_tolerance = 1e-3;
  int max_iterations = 100;
  int threads = 0;  ///< cross-validation fits this many folds at a time (0: one a core); a fit uses one
  Eigen::Vector3d tool_start = Eigen::Vector3d::Zero();  ///< flange -> point guess (mm)
  bool compliance = false;  ///< joint compliance under gravity (base z up), 2 per joint
  bool thermal = false;     ///< thermal drift and scale; needs the samples' temperatures
};

struct ResidualSummary {
  std::size_t n = 0;
  double mean = 0, rms = 0, max = 0;  ///< of |measured - predicted| (mm)
};
ResidualSummary summarize_residuals(const Eigen::Matrix3Xd& measured,
                                    const Eigen::Matrix3Xd& predicted);

struct KinematicCalibration {
  RobotModel robot;  ///< the nominal model with the identified deltas in its rows
  Eigen::Isometry3d S_T_B = Eigen::Isometry3d::Identity();  ///< base in the tracker frame
  Eigen::Vector3d tool = Eigen::Vector3d::Zero();           ///< flange -> point (mm)
  std::vector<KinematicParameter> parameters;               ///< all 39, in kinematic_index order
  int n_free = 0;
  double condition_number = 0;  ///< of the free parameters' Jacobian, columns scaled to unit norm
  /// The same with the prior's information added (what the solver saw); 0 without a prior.
  double condition_number_with_prior = 0;
  double sigma_mm = 0;  ///< per-coordinate residual scatter sqrt(SSR / dof), the prior's weight
  ResidualSummary start, fit;   ///< on the fitting points: at the start and after the fit
  int iterations = 0;
  bool converged = false;   ///< false: stopped at the iteration cap or failed (see termination)
  std::string termination;  ///< Ceres's message
  // The terms beyond the geometry (zero unless modelled), for predict_points:
  RobotModel nominal;  ///< the levers are the nominal model's at the commanded joints
  Eigen::Vector3d lever_tool = Eigen::Vector3d::Zero();  ///< the point whose weight levers
  std::array<double, 12> compliance_rad_per_m{};         ///< [2 j + k], k: tip, link
  Eigen::Vector3d thermal_mm_per_K = Eigen::Vector3d::Zero();
  double thermal_scale_per_K = 0;
  double reference_temperature = 0;  ///< mean over the fitting samples
};

/// The fit. q: joint values (deg), measured: the points (tracker frame, mm), one column a
/// sample. The start is the nominal model, with the base and point offset found by alternating
/// a rigid fit (base) and a linear solve (base translation and offset). Throws InputError for
/// fewer than 10 samples, sizes that differ or non-finite values.
/// `temperature` (one per sample, any unit; K or deg C) is needed with settings.thermal.
KinematicCalibration calibrate_kinematics(const RobotModel& nominal, const std::vector<Joints>& q,
                                          const Eigen::Matrix3Xd& measured,
                                          const KinematicSettings& settings,
                                          const std::vector<double>* temperature = nullptr);

/// Parameters whose uncertainty or deviation passes a documented bound, and an ill-conditioned
/// problem (condition number above 2000), each as a sentence naming the parameters: for the
/// warnings a calibration prints. Bounds: a deviation beyond 3 prior sigmas (lengths 3 mm, angles
/// 0.3 deg, the offset 75 mm from its start) or an uncertainty beyond one prior sigma.
std::vector<std::string> calibration_warnings(const KinematicCalibration& c);

/// The points a calibration predicts for joint values q (tracker frame, mm); `temperature` for a
/// calibration with thermal terms (otherwise the reference temperature is taken).
Eigen::Matrix3Xd predict_points(const KinematicCalibration& c, const std::vector<Joints>& q,
                                const std::vector<double>* temperature = nullptr);

/// Held-out accuracy by k-fold cross-validation: the samples' groups (for instance all rows of
/// one commanded position) are dealt into `folds` folds by a seeded shuffle, each fold predicted
/// by a calibration fitted on the others. The summary is over every sample, each predicted once.
struct KinematicCrossValidation {
  int folds = 0;
  std::uint64_t seed = 0;
  std::size_t groups = 0;
  ResidualSummary held_out;
  std::vector<ResidualSummary> per_fold;
  bool all_converged = true;
  std::vector<int> fold;       ///< each sample's fold (0 .. folds-1), from kinematic_folds
  Eigen::Matrix3Xd predicted;  ///< each sample as the fit without its fold predicts it (S, mm)
};

/// The fold of each sample: the distinct groups in a seeded Fisher-Yates shuffle
/// (std::mt19937_64, no std distribution: the same on every platform), dealt round-robin.
/// Throws InputError unless 2 <= folds <= the number of groups.
std::vector<int> kinematic_folds(const std::vector<std::size_t>& group, int folds,
                                 std::uint64_t seed);
KinematicCrossValidation cross_validate_kinematics(
    const RobotModel& nominal, const std::vector<Joints>& q, const Eigen::Matrix3Xd& measured,
    const std::vector<std::size_t>& group, int folds, std::uint64_t seed,
    const KinematicSettings& settings, const std::vector<double>* temperature = nullptr);

/// Candidates of model selection by held-out error (--model auto): each nested model
/// cross-validated on the same folds; `chosen` is the one with the lowest held-out mean.
struct KinematicModelChoice {
  std::vector<KinematicModel> models;
  std::vector<KinematicCrossValidation> held_out;
  std::size_t chosen = 0;
};
KinematicModelChoice select_kinematic_model(const RobotModel& nominal,
                                            const std::vector<Joints>& q,
                                            const Eigen::Matrix3Xd& measured,
                                            const std::vector<std::size_t>& group, int folds,
                                            std::uint64_t seed, const KinematicSettings& settings,
                                            const std::vector<double>* temperature = nullptr);

/// How well a robot model predicts another series (calibrate validate).
enum class Refit {
  None,           ///< the model's own base and point offset
  Base,           ///< the tracker base refit (another set-up), the point offset kept
  BaseAndOffset,  ///< base and point offset refit
};
std::string refit_name(Refit r);  ///< "none", "base", "base+offset"
Refit parse_refit(const std::string& name);

struct KinematicValidation {
  Refit refit = Refit::None;
  ResidualSummary error;      ///< of the model, with the refit
  ResidualSummary nominal;    ///< of the nominal geometry, base and offset fitted to these points
  Eigen::Matrix3Xd predicted, predicted_nominal;  ///< per sample (tracker frame, mm)
  Eigen::Isometry3d S_T_B = Eigen::Isometry3d::Identity();  ///< the base used
  Eigen::Vector3d tool = Eigen::Vector3d::Zero();           ///< the point offset used
};

/// Predicts `measured` from joint values q with `model` (a calibrated description, or the
/// nominal one): with Refit::None its own `S_T_B` and `tool`; with Base the base fitted to these
/// points, `tool` kept; with BaseAndOffset both fitted (from `tool`). Beside it, the nominal
/// geometry with base and offset fitted: the best the nominal robot does on the same points.
KinematicValidation validate_kinematics(const RobotModel& model, const Eigen::Isometry3d& S_T_B,
                                        const Eigen::Vector3d& tool, const RobotModel& nominal,
                                        const std::vector<Joints>& q,
                                        const Eigen::Matrix3Xd& measured, Refit refit);

}  // namespace coreg
