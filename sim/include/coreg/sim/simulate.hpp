#pragma once
// A measurement simulator standing in for two real robots and a laser tracker (paper sections
// 4.1 to 4.3). The simulated robots differ from their nominal models as real ones do:
//  - the workpiece robot's true base is the nominal one times T_C (B_T_T_B_W_true =
//    B_T_T_B_W * T_C, docs/frames.md), the tool robot's base is as calibrated;
//  - geometric errors per joint: DH deltas (a, alpha, d) and joint zero offsets (theta0);
//  - joint compliance under gravity: every joint yields by compliance x gravity torque, the
//    torque from lumped link masses (at the middle of each link) and the payload at the reflector;
//  - the reflector sits off its nominal (calibrated) flange -> reflector transform.
// Each measurement adds the robot's repeatability (ISO 9283 RP: mean + 3 sd of the distances
// to the mean position; drawn as an isotropic Gaussian with per-axis sd RP / 3.616) and the
// tracker's noise (isotropic Gaussian, per-axis sd); a fraction of measurements can be gross
// outliers. Every random number comes from std::mt19937_64 seeded through std::seed_seq (both
// fixed by the C++ standard) and coreg's own transforms, so a seed gives the same bytes
// everywhere.
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "coreg/grid/plan.hpp"

namespace coreg {

/// Per-robot error sizes and physical data. Values drawn from a size use the seed; explicit
/// values (has_dh_deltas, has_reflector_offset) are used as given.
struct RobotSimulation {
  double repeatability_mm = 0.03;                 ///< ISO 9283 RP (the KR 6: +-0.03 mm)
  double dh_length_sigma_mm = 0;                  ///< sd of the a and d deltas
  double dh_angle_sigma_deg = 0;                  ///< sd of the alpha deltas
  double joint_offset_sigma_deg = 0;              ///< sd of the joint zero offsets (theta0 deltas)
  double reflector_offset_sigma_mm = 0;           ///< sd per axis of the reflector's true offset
  std::array<double, 6> compliance_deg_per_Nm{};  ///< joint yield per N m of gravity torque
  std::array<double, 6> link_mass_kg{};           ///< lumped at the middle of link i
  double payload_kg = 0;  ///< at the reflector (adapter plate and reflector)
  bool has_dh_deltas = false;
  std::array<std::array<double, 4>, 6>
      dh_deltas{};  ///< per joint: da (mm), dalpha (deg), dd (mm), dtheta0 (deg)
  bool has_reflector_offset = false;
  Eigen::Vector3d reflector_offset_mm = Eigen::Vector3d::Zero();  ///< in the flange frame
};

struct SimulationSpec {
  Eigen::Isometry3d T_C = Eigen::Isometry3d::Identity();  ///< true base error, in B_W
  double tracker_noise_mm = 0.015;                        ///< per-axis sd
  double outlier_fraction = 0;                            ///< share of points with a gross error
  double outlier_min_mm = 3, outlier_max_mm = 10;
  int decimals = 4;  ///< decimals of the coordinates written (the tracker's 0.1 um)
  RobotSimulation tool, workpiece;
  const RobotSimulation& robot(Role r) const { return r == Role::Tool ? tool : workpiece; }
  RobotSimulation& robot(Role r) { return r == Role::Tool ? tool : workpiece; }
};

/// The cell's "simulation" object (docs/cli.md); a null value gives perfect robots, exact
/// bases and the default tracker noise. Throws InputError naming `where` and the key.
SimulationSpec simulation_from_json(const nlohmann::json& j, const std::string& where);
nlohmann::json simulation_to_json(const SimulationSpec& s);

/// One robot as it really is.
struct TrueRobot {
  RobotModel model;                                         ///< nominal + DH deltas
  Eigen::Isometry3d S_T_B = Eigen::Isometry3d::Identity();  ///< true base in S
  Eigen::Isometry3d F_T_R = Eigen::Isometry3d::Identity();  ///< true flange -> reflector
  std::array<std::array<double, 4>, 6> dh_deltas{};
  Eigen::Vector3d reflector_offset_mm = Eigen::Vector3d::Zero();
};

struct TrueCell {
  std::uint64_t seed = 0;
  SimulationSpec spec;
  TrueRobot tool, workpiece;
  const TrueRobot& robot(Role r) const { return r == Role::Tool ? tool : workpiece; }
};

/// Draws the true cell (the errors) from the seed.
TrueCell make_true_cell(const Cell& cell, const SimulationSpec& spec, std::uint64_t seed);

/// Joint deflection (deg) of the true robot at commanded q under gravity (-z of its base).
Joints gravity_deflection(const TrueRobot& r, const RobotSimulation& s, const Joints& q);

/// The reflector's true position in S for commanded joints q, without random scatter.
Eigen::Vector3d true_reflector(const TrueRobot& r, const RobotSimulation& s, const Joints& q);

/// Portable random draws (std::*_distribution differ between standard libraries).
class Rng {
 public:
  /// Stream `stream` of seed `seed`: independent sequences for the truth and each measurement.
  Rng(std::uint64_t seed, std::uint64_t stream);
  double uniform();  ///< [0, 1)
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  double normal();  ///< standard normal (Box-Muller)
  /// Three standard normals, drawn z first, then y, then x: a fixed order on every compiler (the
  /// order GCC gave `Vector3d(normal(), normal(), normal())`, whose arguments C++ may evaluate in
  /// any order, when the shipped datasets were written).
  Eigen::Vector3d normal3();
  Eigen::Vector3d unit();

 private:
  std::mt19937_64 g_;
};

struct Measurement {
  std::vector<std::string> ids;
  Eigen::Matrix3Xd tool_s, workpiece_s;        ///< measured, S frame (mm)
  Eigen::Matrix3Xd tool_true, workpiece_true;  ///< without repeatability, noise and outliers
  std::vector<std::string> outlier_ids;
  std::vector<std::string> outlier_robots;
};

/// Measures both robots at every point: the tool robot with `tool_q[i]`, the workpiece robot
/// with `workpiece_q[i]` (the plan's joints, or Eq. 6's in the closed loop), random numbers
/// from stream `stream` of the true cell's seed.
Measurement measure(const TrueCell& t, const std::vector<std::string>& ids,
                    const std::vector<Joints>& tool_q, const std::vector<Joints>& workpiece_q,
                    std::uint64_t stream);

/// The rigid transform that best maps the tool robot's true reflector positions onto the
/// workpiece robot's in B_T (Umeyama's closed form): the C an ideal estimator finds, T_C plus
/// the rigid part of the robots' own errors.
Eigen::Isometry3d ideal_C(const Cell& cell, const Measurement& m);

/// A calibration sweep (paper section 4.2): one joint turns through `angles_deg` from the
/// configuration q0, a reflector on link `link` (at `local` in that link's DH frame) or, for
/// link 0, the flange reflector, is measured at every angle.
struct SweepSpec {
  std::string name;  ///< "a1", "a2", "a5"
  int joint = 1;     ///< 1-based
  int link = 1;      ///< 1..6, or 0 for the flange reflector
  Eigen::Vector3d local = Eigen::Vector3d::Zero();
  Joints q0 = Joints::Zero();
  std::vector<double> angles_deg;
};

/// The sweeps coreg simulate --sweeps measures: A1 from -120 to 120 deg at HOME (a reflector on
/// the rotating column), A2 from -150 to -30 deg with A1 at 0 (a reflector on the lower arm),
/// A5 from -90 to 90 deg at HOME (the flange reflector), every 2 deg.
std::vector<SweepSpec> calibration_sweeps();

/// The sweep as the tracker measures it (S frame, mm), random numbers from `stream`.
Eigen::Matrix3Xd measure_sweep(const TrueCell& t, Role r, const SweepSpec& s, std::uint64_t stream);

/// The base frame the true robot's A1 and A2 axes define (what a perfect circle calibration
/// finds): the true axes in S mapped onto the nominal model's axes.
Eigen::Isometry3d axis_defined_base(const TrueCell& t, const Cell& c, Role r);

/// The reflector offset a perfect A5 sweep finds: the true distance from the swept axis to the
/// reflector less the nominal model's axis-to-flange distance (the offset the controller's
/// nominal model needs).
double effective_reflector_offset(const TrueCell& t, const Cell& c, Role r, const SweepSpec& a5);

}  // namespace coreg
