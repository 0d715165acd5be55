#include "coreg/sim/simulate.hpp"

#include <Eigen/Geometry>
#include <cmath>

#include "coreg/calib/circle.hpp"
#include "coreg/core/error.hpp"
#include "coreg/io/json_fields.hpp"
#include "coreg/io/text_table.hpp"
#include "coreg/io/transform_file.hpp"

namespace coreg {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kGravity = 9.80665;  // m/s^2
/// RP = mean + 3 sd of the distance of an isotropic 3-D Gaussian (per-axis sd s) to its mean:
/// the distance is Maxwell distributed, mean 2 s sqrt(2/pi), sd s sqrt(3 - 8/pi).
const double kRpPerSigma = 2.0 * std::sqrt(2.0 / kPi) + 3.0 * std::sqrt(3.0 - 8.0 / kPi);

// The plausible bounds of the simulation's parameters (docs/cli.md, "Plausible values"):
// beyond them a simulated tracker or robot is no tracker or robot, and the draws overflow.
constexpr double kMaxScatterMm = 100;     // tracker noise, repeatability, sigmas of lengths
constexpr double kMaxErrorAngleDeg = 10;  // sigmas and deltas of DH angles and joint zeros
constexpr double kMaxErrorLengthMm = 1000;  // DH length deltas, reflector offsets, outliers
constexpr double kMaxComplianceDegPerNm = 1;
constexpr double kMaxMassKg = 10000;

// N numbers, each within +-bound[i % bounds].
template <std::size_t N>
std::array<double, N> numbers(const nlohmann::json& v, const std::string& where,
                              std::initializer_list<double> bounds, const char* units) {
  if (!v.is_array() || v.size() != N)
    throw InputError(where + ": expected an array of " + std::to_string(N) + " numbers");
  std::array<double, N> out{};
  for (std::size_t i = 0; i < N; ++i) {
    if (!v[i].is_number())
      throw InputError(where + ": expected numbers, got " + v.dump().substr(0, 80));
    out[i] = v[i].get<double>();
    const double b = *(bounds.begin() + static_cast<std::ptrdiff_t>(i % bounds.size()));
    if (!(std::fabs(out[i]) <= b))
      throw InputError(where + "[" + std::to_string(i) + "]: " + format_number(out[i]) +
                       " is not plausible (at most " + format_number(b) + " " + units + ")");
  }
  return out;
}

double non_negative(const nlohmann::json& j, const char* key, double fallback,
                    const std::string& where, double max, const char* unit) {
  if (!j.contains(key)) return fallback;
  if (!j[key].is_number()) throw InputError(where + ": " + key + ": expected a number");
  const double v = j[key].get<double>();
  if (!(v >= 0 && v <= max))
    throw InputError(where + ": " + key + ": " + format_number(v) +
                     " is not plausible: expected 0 .. " + format_number(max) + " " + unit);
  return v;
}

RobotSimulation robot_sim_from_json(const nlohmann::json& j, const std::string& where) {
  RobotSimulation r;
  if (j.is_null()) return r;
  if (!j.is_object()) throw InputError(where + ": expected an object");
  json_only_keys(j,
                 {"repeatability_mm", "dh_length_sigma_mm", "dh_angle_sigma_deg",
                  "joint_offset_sigma_deg", "reflector_offset_sigma_mm", "compliance_deg_per_Nm",
                  "link_mass_kg", "payload_kg", "dh_deltas", "reflector_offset_mm"},
                 where);
  r.repeatability_mm =
      non_negative(j, "repeatability_mm", r.repeatability_mm, where, kMaxScatterMm, "mm");
  r.dh_length_sigma_mm = non_negative(j, "dh_length_sigma_mm", 0.0, where, kMaxScatterMm, "mm");
  r.dh_angle_sigma_deg =
      non_negative(j, "dh_angle_sigma_deg", 0.0, where, kMaxErrorAngleDeg, "deg");
  r.joint_offset_sigma_deg =
      non_negative(j, "joint_offset_sigma_deg", 0.0, where, kMaxErrorAngleDeg, "deg");
  r.reflector_offset_sigma_mm =
      non_negative(j, "reflector_offset_sigma_mm", 0.0, where, kMaxScatterMm, "mm");
  r.payload_kg = non_negative(j, "payload_kg", 0.0, where, kMaxMassKg, "kg");
  if (j.contains("compliance_deg_per_Nm"))
    r.compliance_deg_per_Nm = numbers<6>(j["compliance_deg_per_Nm"],
                                         where + ": compliance_deg_per_Nm",
                                         {kMaxComplianceDegPerNm}, "deg/(N m)");
  if (j.contains("link_mass_kg"))
    r.link_mass_kg = numbers<6>(j["link_mass_kg"], where + ": link_mass_kg", {kMaxMassKg}, "kg");
  for (std::size_t i = 0; i < 6; ++i)
    if (!(r.compliance_deg_per_Nm[i] >= 0) || !(r.link_mass_kg[i] >= 0))
      throw InputError(where + ": compliance and masses must be >= 0 (joint " +
                       std::to_string(i + 1) + ")");
  if (j.contains("dh_deltas")) {
    const auto& d = j["dh_deltas"];
    if (!d.is_array() || d.size() != 6)
      throw InputError(where +
                       ": dh_deltas: expected 6 rows [da_mm, dalpha_deg, dd_mm, dtheta0_deg]");
    for (std::size_t i = 0; i < 6; ++i)
      r.dh_deltas[i] = numbers<4>(
          d[i], where + ": dh_deltas[" + std::to_string(i) + "]",
          {kMaxErrorLengthMm, kMaxErrorAngleDeg, kMaxErrorLengthMm, kMaxErrorAngleDeg}, "mm or deg");
    r.has_dh_deltas = true;
  }
  if (j.contains("reflector_offset_mm")) {
    r.reflector_offset_mm = json_vec3(j["reflector_offset_mm"], where + ": reflector_offset_mm");
    if (!(r.reflector_offset_mm.cwiseAbs().maxCoeff() <= kMaxErrorLengthMm))
      throw InputError(where + ": reflector_offset_mm: beyond " + format_number(kMaxErrorLengthMm) +
                       " mm, not plausible");
    r.has_reflector_offset = true;
  }
  return r;
}

nlohmann::json robot_sim_to_json(const RobotSimulation& r) {
  nlohmann::json j = {{"repeatability_mm", r.repeatability_mm},
                      {"dh_length_sigma_mm", r.dh_length_sigma_mm},
                      {"dh_angle_sigma_deg", r.dh_angle_sigma_deg},
                      {"joint_offset_sigma_deg", r.joint_offset_sigma_deg},
                      {"reflector_offset_sigma_mm", r.reflector_offset_sigma_mm},
                      {"compliance_deg_per_Nm", r.compliance_deg_per_Nm},
                      {"link_mass_kg", r.link_mass_kg},
                      {"payload_kg", r.payload_kg}};
  if (r.has_dh_deltas) j["dh_deltas"] = r.dh_deltas;
  if (r.has_reflector_offset)
    j["reflector_offset_mm"] = {r.reflector_offset_mm.x(), r.reflector_offset_mm.y(),
                                r.reflector_offset_mm.z()};
  return j;
}

TrueRobot make_true_robot(const CellRobot& nominal, const Eigen::Isometry3d& S_T_B_true,
                          const RobotSimulation& s, Rng& rng) {
  TrueRobot t;
  t.model = nominal.model;
  t.model.name = nominal.model.name + " (simulated)";
  t.S_T_B = S_T_B_true;
  // Every draw happens whether or not it is used, so that one robot's explicit values do not
  // shift the other's random ones.
  for (std::size_t i = 0; i < 6; ++i) {
    const std::array<double, 4> drawn = {
        s.dh_length_sigma_mm * rng.normal(), s.dh_angle_sigma_deg * rng.normal(),
        s.dh_length_sigma_mm * rng.normal(), s.joint_offset_sigma_deg * rng.normal()};
    t.dh_deltas[i] = s.has_dh_deltas ? s.dh_deltas[i] : drawn;
    DhRow& row = t.model.rows[i];
    row.a_mm += t.dh_deltas[i][0];
    row.alpha_deg += t.dh_deltas[i][1];
    row.d_mm += t.dh_deltas[i][2];
    row.theta0_deg += t.dh_deltas[i][3];
  }
  const Eigen::Vector3d drawn = rng.normal3();
  t.reflector_offset_mm = s.has_reflector_offset
                              ? s.reflector_offset_mm
                              : Eigen::Vector3d(s.reflector_offset_sigma_mm * drawn);
  t.F_T_R = Eigen::Translation3d(t.reflector_offset_mm) * nominal.F_T_R;
  return t;
}

}  // namespace

Rng::Rng(std::uint64_t seed, std::uint64_t stream) {
  std::seed_seq seq{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32),
                    static_cast<std::uint32_t>(stream), static_cast<std::uint32_t>(stream >> 32)};
  g_.seed(seq);
}

double Rng::uniform() {
  return static_cast<double>(g_() >> 11) * (1.0 / 9007199254740992.0);
}

double Rng::normal() {
  double u1 = 0;
  while (u1 <= 0) u1 = uniform();
  const double u2 = uniform();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
}

Eigen::Vector3d Rng::normal3() {
  const double z = normal();
  const double y = normal();
  const double x = normal();
  return {x, y, z};
}

Eigen::Vector3d Rng::unit() {
  Eigen::Vector3d v = Eigen::Vector3d::Zero();
  while (v.norm() < 1e-6) v = normal3();
  return v.normalized();
}

SimulationSpec simulation_from_json(const nlohmann::json& j, const std::string& where) {
  SimulationSpec s;
  if (j.is_null()) return s;
  if (!j.is_object()) throw InputError(where + ": expected an object");
  json_only_keys(j,
                 {"T_C", "tracker_noise_mm", "outlier_fraction", "outlier_min_mm", "outlier_max_mm",
                  "decimals", "robots"},
                 where);
  if (j.contains("T_C")) s.T_C = transform_from_json(j["T_C"], where + ": T_C");
  s.tracker_noise_mm =
      non_negative(j, "tracker_noise_mm", s.tracker_noise_mm, where, kMaxScatterMm, "mm");
  s.outlier_fraction = non_negative(j, "outlier_fraction", 0.0, where, 0.5, "(a share)");
  s.outlier_min_mm =
      non_negative(j, "outlier_min_mm", s.outlier_min_mm, where, kMaxErrorLengthMm, "mm");
  s.outlier_max_mm =
      non_negative(j, "outlier_max_mm", s.outlier_max_mm, where, kMaxErrorLengthMm, "mm");
  if (s.outlier_min_mm > s.outlier_max_mm)
    throw InputError(where + ": outlier_min_mm exceeds outlier_max_mm");
  if (j.contains("decimals")) {
    if (!j["decimals"].is_number_integer() || j["decimals"].get<int>() < 0 ||
        j["decimals"].get<int>() > 12)
      throw InputError(where + ": decimals: expected an integer 0..12");
    s.decimals = j["decimals"].get<int>();
  }
  if (j.contains("robots")) {
    const auto& r = j["robots"];
    if (!r.is_object()) throw InputError(where + ": robots: expected an object");
    json_only_keys(r, {"tool", "workpiece"}, where + ": robots");
    if (r.contains("tool")) s.tool = robot_sim_from_json(r["tool"], where + ": robots.tool");
    if (r.contains("workpiece"))
      s.workpiece = robot_sim_from_json(r["workpiece"], where + ": robots.workpiece");
  }
  return s;
}

nlohmann::json simulation_to_json(const SimulationSpec& s) {
  return {{"T_C", transform_to_json(s.T_C)},
          {"tracker_noise_mm", s.tracker_noise_mm},
          {"outlier_fraction", s.outlier_fraction},
          {"outlier_min_mm", s.outlier_min_mm},
          {"outlier_max_mm", s.outlier_max_mm},
          {"decimals", s.decimals},
          {"robots",
           {{"tool", robot_sim_to_json(s.tool)}, {"workpiece", robot_sim_to_json(s.workpiece)}}}};
}

TrueCell make_true_cell(const Cell& cell, const SimulationSpec& spec, std::uint64_t seed) {
  TrueCell t;
  t.seed = seed;
  t.spec = spec;
  Rng rng(seed, 1);
  // The tool robot's base is as calibrated; the workpiece robot's true base is
  // S_T_B_T * B_T_T_B_W * T_C (docs/frames.md, "Equations").
  t.tool = make_true_robot(cell.tool, cell.tool.S_T_B, spec.tool, rng);
  t.workpiece =
      make_true_robot(cell.workpiece, cell.workpiece.S_T_B * spec.T_C, spec.workpiece, rng);
  return t;
}

Joints gravity_deflection(const TrueRobot& r, const RobotSimulation& s, const Joints& q) {
  Joints dq = Joints::Zero();
  bool any = false;
  for (double c : s.compliance_deg_per_Nm) any = any || c != 0;
  if (!any) return dq;
  const JointAxes ax = joint_axes(r.model, q);
  // Lumped masses (kg) at points (m, base frame): link i between the axis points of joints i
  // and i + 1 (the last between joint 6 and the flange), the payload at the reflector.
  std::vector<std::pair<double, Eigen::Vector3d>> masses;
  for (std::size_t i = 0; i < 6; ++i) {
    const Eigen::Vector3d next = i + 1 < 6 ? ax.point[i + 1] : ax.flange.translation();
    masses.emplace_back(s.link_mass_kg[i], 0.5e-3 * (ax.point[i] + next));
  }
  masses.emplace_back(s.payload_kg, 1e-3 * (ax.flange * r.F_T_R).translation());
  const Eigen::Vector3d g(0, 0, -kGravity);  // floor-mounted: gravity along -z of the base
  for (std::size_t i = 0; i < 6; ++i) {
    const Eigen::Vector3d p = 1e-3 * ax.point[i];
    double tau = 0;  // N m about the joint's DH z axis
    // Masses beyond joint i: those of links i..6 and the payload.
    for (std::size_t k = i; k < masses.size(); ++k)
      tau += ((masses[k].second - p).cross(masses[k].first * g)).dot(ax.direction[i]);
    // The DH angle theta_i yields by compliance * torque; the commanded joint q_i = theta_i / sign.
    dq[static_cast<Eigen::Index>(i)] = s.compliance_deg_per_Nm[i] * tau * r.model.rows[i].sign;
  }
  return dq;
}

Eigen::Vector3d true_reflector(const TrueRobot& r, const RobotSimulation& s, const Joints& q) {
  const Joints q_loaded = q + gravity_deflection(r, s, q);
  return r.S_T_B * (forward_kinematics(r.model, q_loaded) * r.F_T_R).translation();
}

Measurement measure(const TrueCell& t, const std::vector<std::string>& ids,
                    const std::vector<Joints>& tool_q, const std::vector<Joints>& workpiece_q,
                    std::uint64_t stream) {
  const auto n = static_cast<Eigen::Index>(ids.size());
  Measurement m;
  m.ids = ids;
  m.tool_s.resize(3, n);
  m.workpiece_s.resize(3, n);
  m.tool_true.resize(3, n);
  m.workpiece_true.resize(3, n);
  if (tool_q.size() != ids.size() || workpiece_q.size() != ids.size())
    throw std::invalid_argument("measure: one joint set per id and robot is needed");
  Rng rng(t.seed, stream);
  const double sd_tracker = t.spec.tracker_noise_mm;
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto k = static_cast<std::size_t>(i);
    for (Role role : {Role::Tool, Role::Workpiece}) {
      const TrueRobot& r = t.robot(role);
      const RobotSimulation& s = t.spec.robot(role);
      const Joints& q = role == Role::Tool ? tool_q[k] : workpiece_q[k];
      const Eigen::Vector3d p = true_reflector(r, s, q);
      const Eigen::Vector3d scatter = rng.normal3();
      const Eigen::Vector3d noise = rng.normal3();
      // Repeatability is the robot's, in its base frame; the tracker's noise is in S.
      const Eigen::Vector3d measured =
          p + r.S_T_B.linear() * (s.repeatability_mm / kRpPerSigma * scatter) + sd_tracker * noise;
      (role == Role::Tool ? m.tool_true : m.workpiece_true).col(i) = p;
      (role == Role::Tool ? m.tool_s : m.workpiece_s).col(i) = measured;
    }
    // A gross error (a beam break, a reflector not settled) on one of the two measurements.
    const double u = rng.uniform();
    const double which = rng.uniform();
    const Eigen::Vector3d dir = rng.unit();
    const double size = rng.uniform(t.spec.outlier_min_mm, t.spec.outlier_max_mm);
    if (u < t.spec.outlier_fraction) {
      const bool tool = which < 0.5;
      (tool ? m.tool_s : m.workpiece_s).col(i) += size * dir;
      m.outlier_ids.push_back(ids[k]);
      m.outlier_robots.push_back(tool ? "tool" : "workpiece");
    }
  }
  return m;
}

Eigen::Isometry3d ideal_C(const Cell& cell, const Measurement& m) {
  const Eigen::Isometry3d B_T_T_S = cell.tool.S_T_B.inverse();
  const Eigen::Matrix3Xd src = B_T_T_S * m.tool_true;
  const Eigen::Matrix3Xd dst = B_T_T_S * m.workpiece_true;
  Eigen::Isometry3d C;
  C.matrix() = Eigen::umeyama(src, dst, false);
  return C;
}

std::vector<SweepSpec> calibration_sweeps() {
  auto range = [](double a, double b) {
    std::vector<double> v;
    for (double x = a; x <= b + 1e-9; x += 2) v.push_back(x);
    return v;
  };
  Joints home;
  home << 0, -90, 90, 0, 0, 0;
  SweepSpec a1{"a1", 1, 1, {150, -120, -150}, home, range(-120, 120)};
  SweepSpec a2{"a2", 2, 2, {250, 60, -150}, home, range(-150, -30)};
  SweepSpec a5{"a5", 5, 0, Eigen::Vector3d::Zero(), home, range(-90, 90)};
  return {a1, a2, a5};
}

Eigen::Matrix3Xd measure_sweep(const TrueCell& t, Role role, const SweepSpec& sw,
                               std::uint64_t stream) {
  const TrueRobot& r = t.robot(role);
  const RobotSimulation& s = t.spec.robot(role);
  Rng rng(t.seed, stream);
  Eigen::Matrix3Xd out(3, static_cast<Eigen::Index>(sw.angles_deg.size()));
  for (std::size_t i = 0; i < sw.angles_deg.size(); ++i) {
    Joints q = sw.q0;
    q[sw.joint - 1] = sw.angles_deg[i];
    if (!within_limits(r.model, q))
      throw InputError("sweep " + sw.name + " of the " + role_name(role) + " robot: A" +
                       std::to_string(sw.joint) + " = " + format_number(sw.angles_deg[i]) +
                       " deg is outside the joint limits of " + r.model.name +
                       " (the sweeps are laid out for the KR 6 R900 sixx)");
    const Joints ql = q + gravity_deflection(r, s, q);
    const Eigen::Vector3d p =
        sw.link == 0 ? Eigen::Vector3d((forward_kinematics(r.model, ql) * r.F_T_R).translation())
                     : Eigen::Vector3d(link_frame(r.model, ql, sw.link) * sw.local);
    const Eigen::Vector3d scatter = rng.normal3();
    const Eigen::Vector3d noise = rng.normal3();
    out.col(static_cast<Eigen::Index>(i)) =
        r.S_T_B * p + r.S_T_B.linear() * (s.repeatability_mm / kRpPerSigma * scatter) +
        t.spec.tracker_noise_mm * noise;
  }
  return out;
}

Eigen::Isometry3d axis_defined_base(const TrueCell& t, const Cell& c, Role role) {
  const TrueRobot& r = t.robot(role);
  const Joints q = Joints::Zero();  // the A2 axis as it lies with A1 at 0
  const JointAxes tru = joint_axes(r.model, q), nom = joint_axes(c.robot(role).model, q);
  const Line3 t1{r.S_T_B * tru.point[0], r.S_T_B.linear() * tru.direction[0]};
  const Line3 t2{r.S_T_B * tru.point[1], r.S_T_B.linear() * tru.direction[1]};
  return frame_from_axes(t1, t2) *
         frame_from_axes({nom.point[0], nom.direction[0]}, {nom.point[1], nom.direction[1]})
             .inverse();
}

double effective_reflector_offset(const TrueCell& t, const Cell& c, Role role,
                                  const SweepSpec& a5) {
  const TrueRobot& r = t.robot(role);
  const auto j = static_cast<std::size_t>(a5.joint - 1);
  const JointAxes tru = joint_axes(r.model, a5.q0);
  const Eigen::Vector3d p = (tru.flange * r.F_T_R).translation() - tru.point[j];
  const double radius = (p - p.dot(tru.direction[j]) * tru.direction[j]).norm();
  const JointAxes nom = joint_axes(c.robot(role).model, a5.q0);
  const Eigen::Vector3d f = nom.flange.translation() - nom.point[j];
  return radius - (f - f.dot(nom.direction[j]) * nom.direction[j]).norm();
}

}  // namespace coreg
