#include "coreg/robot/kinematics.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>

#include "coreg/core/error.hpp"
#include "coreg/io/transform_file.hpp"

namespace coreg {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

Eigen::Matrix3d ry(double beta) {
  return Eigen::AngleAxisd(beta, Eigen::Vector3d::UnitY()).toRotationMatrix();
}

// One DH row as one rigid transform, written out: Rx(alpha) Tx(a) Rz(theta) Tz(d) (modified) or
// Rz(theta) Tz(d) Tx(a) Rx(alpha) (standard), each entry a product of the two angles' sines and
// cosines, so that a chain costs one transform product a joint instead of four; a tilt beta
// (DhConvention) is one more product where it is not zero.
Eigen::Isometry3d dh_transform(DhConvention c, const DhRow& r, double theta) {
  const double ct = std::cos(theta), st = std::sin(theta);
  const double ca = std::cos(r.alpha_deg * kDeg), sa = std::sin(r.alpha_deg * kDeg);
  Eigen::Isometry3d A = Eigen::Isometry3d::Identity();
  if (c == DhConvention::Modified) {
    A.linear() << ct, -st, 0, ca * st, ca * ct, -sa, sa * st, sa * ct, ca;
    A.translation() << r.a_mm, -sa * r.d_mm, ca * r.d_mm;
    if (r.beta_deg != 0) {
      // Rx(alpha) Tx(a) Ry(beta) Rz(theta) Tz(d): the tilt turns what follows Tx(a).
      const Eigen::Matrix3d Ra =
          Eigen::AngleAxisd(r.alpha_deg * kDeg, Eigen::Vector3d::UnitX()).toRotationMatrix();
      const Eigen::Matrix3d Rb = Ra * ry(r.beta_deg * kDeg);
      const Eigen::Matrix3d Rt =
          Eigen::AngleAxisd(theta, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      A.linear() = Rb * Rt;
      A.translation() = Ra.col(0) * r.a_mm + Rb.col(2) * r.d_mm;
    }
  } else {
    A.linear() << ct, -st * ca, st * sa, st, ct * ca, -ct * sa, 0, sa, ca;
    A.translation() << r.a_mm * ct, r.a_mm * st, r.d_mm;
    if (r.beta_deg != 0) A.linear() = A.linear() * ry(r.beta_deg * kDeg);
  }
  return A;
}

double joint_theta(const DhRow& r, const Joints& q, std::size_t i) {
  return (r.sign * q[static_cast<Eigen::Index>(i)] + r.theta0_deg) * kDeg;
}

// acos, with arguments up to 1 % past +-1 taken as a triangle 1 deg short of flat: a calibrated
// model's arm reaches a little farther (or less far) than the nominal geometry of the closed
// form, so that a pose near the stretched arm may lie just outside the nominal reach. The
// solutions start from an elbow bent 1 deg either way (at the stretched arm itself the Jacobian
// is singular and Gauss-Newton cannot leave it), are polished onto the model, and are kept only
// if they reach the pose.
double acos_near(double x) {
  if (x > 1 && x <= 1.01) return kDeg;
  if (x < -1 && x >= -1.01) return kPi - kDeg;
  return std::acos(x);
}

double wrap_pi(double a) {
  return std::remainder(a, 2 * kPi);
}

// Turns of 360 deg to move a joint value by, toward a limit `to_near` (> 0) away, without going
// past the other limit `to_far` away: the fewest that reach the near limit, at most as many as
// stay short of the far one (none when even one would pass it).
double whole_turns(double to_near, double to_far) {
  return std::max(0.0, std::min(std::ceil(to_near / 360), std::floor(to_far / 360)));
}

// The pose error of flange pose F against the target T: translation (mm) and rotation vector
// (rad, as mm at 1 m), both in the base frame.
Eigen::Matrix<double, 6, 1> pose_error(const Eigen::Isometry3d& T, const Eigen::Isometry3d& F) {
  Eigen::Matrix<double, 6, 1> e;
  e.head<3>() = T.translation() - F.translation();
  const Eigen::AngleAxisd aa(T.linear() * F.linear().transpose());
  e.tail<3>() = aa.angle() * aa.axis() * 1000.0;  // rad -> mm at 1 m
  return e;
}

// Gauss-Newton steps on the pose error with the geometric Jacobian (joint i's axis w_i moves the
// flange by w_i x (p_F - p_i) and turns it by w_i). The closed form loses digits near the
// stretched-arm singularity (acos of a number next to 1), where one step brings FK(IK(T)) back to
// T to round-off; for a calibrated model, whose rows are no longer the OPW geometry exactly, the
// closed form of the nominal geometry is the start and a few steps converge. A step is kept only
// when it makes the error smaller; the steps stop at 1e-9 mm, or after 20.
Joints polish(const RobotModel& m, const Eigen::Isometry3d& T, const Joints& q_start) {
  Joints q0 = q_start;
  for (int step = 0; step < 20; ++step) {
    const JointAxes ax = joint_axes(m, q0);
    const Eigen::Matrix<double, 6, 1> e0 = pose_error(T, ax.flange);
    if (e0.norm() == 0 || (step > 0 && e0.norm() < 1e-9)) break;
    Eigen::Matrix<double, 6, 6> J;  // d(flange)/dq, per degree
    for (std::size_t i = 0; i < 6; ++i) {
      const Eigen::Vector3d w = ax.direction[i] * (m.rows[i].sign * kDeg);
      J.col(static_cast<Eigen::Index>(i)) << w.cross(ax.flange.translation() - ax.point[i]),
          w * 1000.0;
    }
    // The full step, or half of it, or a quarter, whichever first makes the error smaller.
    const Joints dq = J.colPivHouseholderQr().solve(e0);
    bool better = false;
    for (double f = 1; f >= 0.25 && !better; f /= 2) {
      const Joints q1 = q0 + f * dq;
      if (q1.allFinite() && pose_error(T, forward_kinematics(m, q1)).norm() < e0.norm()) {
        q0 = q1;
        better = true;
      }
    }
    if (!better) break;
  }
  return q0;
}

}  // namespace

void RobotModel::validate(const std::string& where) const {
  for (std::size_t i = 0; i < 6; ++i) {
    const auto& r = rows[i];
    const std::string j = where + ": joint " + std::to_string(i + 1);
    if (r.sign != 1 && r.sign != -1) throw InputError(j + ": sign must be 1 or -1");
    if (!(r.min_deg < r.max_deg)) throw InputError(j + ": min_deg must be below max_deg");
    if (!std::isfinite(r.a_mm + r.alpha_deg + r.d_mm + r.theta0_deg + r.beta_deg))
      throw InputError(j + ": non-finite DH parameter");
  }
}

RobotModel robot_preset(const std::string& name) {
  RobotModel m;
  m.name = name;
  if (name == "kr6-r900-sixx") {
    // kr6-r900-sixx.md: modified DH (Craig), limits and OPW set of the KR 6 R900 sixx (KR AGILUS).
    m.convention = DhConvention::Modified;
    m.rows = {{{0, 0, 400, 0, -1, -170, 170},
               {25, -90, 0, 0, 1, -190, 45},
               {455, 0, 0, -90, 1, -120, 156},
               {35, -90, 420, 0, -1, -185, 185},
               {0, 90, 0, 0, 1, -120, 120},
               {0, -90, 80, 180, -1, -350, 350}}};
    OpwParameters p;
    p.a1 = 25;
    p.a2 = -35;
    p.b = 0;
    p.c1 = 400;
    p.c2 = 455;
    p.c3 = 420;
    p.c4 = 80;
    p.offsets_deg = {0, -90, 0, 0, 0, 0};
    p.signs = {-1, 1, 1, -1, 1, -1};
    m.opw = p;
    return m;
  }
  if (name == "ur10") {
    // Standard DH of the UR10 (../shared/datasets/README.md), mm.
    m.convention = DhConvention::Standard;
    m.rows = {{{0, 90, 127.3, 0, 1, -360, 360},
               {-612, 0, 0, 0, 1, -360, 360},
               {-572.3, 0, 0, 0, 1, -360, 360},
               {0, 90, 163.941, 0, 1, -360, 360},
               {0, -90, 115.7, 0, 1, -360, 360},
               {0, 0, 92.2, 0, 1, -360, 360}}};
    return m;
  }
  std::string names;
  for (const auto& n : robot_preset_names()) names += (names.empty() ? "" : ", ") + n;
  throw InputError("robot '" + name + "' is neither a file nor a preset (" + names + ")");
}

std::vector<std::string> robot_preset_names() {
  return {"kr6-r900-sixx", "ur10"};
}

Eigen::Isometry3d forward_kinematics(const RobotModel& m, const Joints& q) {
  return link_frame(m, q, 6) * m.flange;
}

Eigen::Isometry3d link_frame(const RobotModel& m, const Joints& q, int link) {
  if (link < 1 || link > 6) throw InputError("link_frame: link must be 1..6");
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (std::size_t i = 0; i < static_cast<std::size_t>(link); ++i)
    T = T * dh_transform(m.convention, m.rows[i], joint_theta(m.rows[i], q, i));
  return T;
}

JointAxes joint_axes(const RobotModel& m, const Joints& q) {
  JointAxes out;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (std::size_t i = 0; i < 6; ++i) {
    const DhRow& r = m.rows[i];
    if (m.convention == DhConvention::Modified) {
      // Joint i turns about the z axis of the frame after Rx(alpha) Tx(a) Ry(beta).
      const double ca = std::cos(r.alpha_deg * kDeg), sa = std::sin(r.alpha_deg * kDeg);
      out.point[i] = T.translation() + T.linear().col(0) * r.a_mm;
      if (r.beta_deg == 0)
        out.direction[i] = T.linear() * Eigen::Vector3d(0, -sa, ca);
      else
        out.direction[i] =
            T.linear() * (Eigen::AngleAxisd(r.alpha_deg * kDeg, Eigen::Vector3d::UnitX()) *
                          ry(r.beta_deg * kDeg).col(2));
    } else {
      out.point[i] = T.translation();  // joint i turns about the previous frame's z
      out.direction[i] = T.linear().col(2);
    }
    T = T * dh_transform(m.convention, r, joint_theta(r, q, i));
  }
  out.flange = T * m.flange;
  return out;
}

bool within_limits(const RobotModel& m, const Joints& q, double margin) {
  for (std::size_t i = 0; i < 6; ++i) {
    const double v = q[static_cast<Eigen::Index>(i)];
    if (!(v >= m.rows[i].min_deg + margin && v <= m.rows[i].max_deg - margin)) return false;
  }
  return true;
}

IkSolutions inverse_kinematics(const RobotModel& m, const Eigen::Isometry3d& T, double margin) {
  if (!m.opw)
    throw InputError("robot '" + m.name +
                     "' has no OPW parameters: no analytic inverse kinematics");
  const OpwParameters& p = *m.opw;
  const Eigen::Isometry3d F = T * m.flange.inverse();
  const Eigen::Matrix3d R = F.linear();
  const Eigen::Vector3d c = F.translation() - p.c4 * R.col(2);  // wrist centre
  const double nx1 = std::sqrt(c.x() * c.x() + c.y() * c.y() - p.b * p.b) - p.a1;
  const double s1_2 = nx1 * nx1 + (c.z() - p.c1) * (c.z() - p.c1);
  const double s2_2 = (nx1 + 2 * p.a1) * (nx1 + 2 * p.a1) + (c.z() - p.c1) * (c.z() - p.c1);
  const double kappa_2 = p.a2 * p.a2 + p.c3 * p.c3;
  const double c2_2 = p.c2 * p.c2;
  const double t1a = std::atan2(c.y(), c.x()) - std::atan2(p.b, nx1 + p.a1);
  const double t1b = std::atan2(c.y(), c.x()) + std::atan2(p.b, nx1 + p.a1) - kPi;
  const double tmp3 = acos_near((s1_2 + c2_2 - kappa_2) / (2 * std::sqrt(s1_2) * p.c2));
  const double tmp4 = std::atan2(nx1, c.z() - p.c1);
  const double tmp5 = acos_near((s2_2 + c2_2 - kappa_2) / (2 * std::sqrt(s2_2) * p.c2));
  const double tmp6 = std::atan2(nx1 + 2 * p.a1, c.z() - p.c1);
  const double tmp7 = acos_near((s1_2 - c2_2 - kappa_2) / (2 * p.c2 * std::sqrt(kappa_2)));
  const double tmp8 = acos_near((s2_2 - c2_2 - kappa_2) / (2 * p.c2 * std::sqrt(kappa_2)));
  const double tmp9 = std::atan2(p.a2, p.c3);
  const double arm[4][3] = {{t1a, -tmp3 + tmp4, tmp7 - tmp9},
                            {t1a, tmp3 + tmp4, -tmp7 - tmp9},
                            {t1b, -tmp5 - tmp6, tmp8 - tmp9},
                            {t1b, tmp5 - tmp6, -tmp8 - tmp9}};
  IkSolutions out;
  for (const auto& a : arm) {
    const double th1 = a[0], th2 = a[1], th3 = a[2];
    if (!std::isfinite(th1) || !std::isfinite(th2) || !std::isfinite(th3))
      continue;  // out of reach
    const double s1 = std::sin(th1), c1 = std::cos(th1);
    const double s23 = std::sin(th2 + th3), c23 = std::cos(th2 + th3);
    const double mm = R(0, 2) * s23 * c1 + R(1, 2) * s23 * s1 + R(2, 2) * c23;
    const double th5 = std::atan2(std::sqrt(std::max(0.0, 1 - mm * mm)), mm);
    const double th4 = std::atan2(R(1, 2) * c1 - R(0, 2) * s1,
                                  R(0, 2) * c23 * c1 + R(1, 2) * c23 * s1 - R(2, 2) * s23);
    const double th6 = std::atan2(R(0, 1) * s23 * c1 + R(1, 1) * s23 * s1 + R(2, 1) * c23,
                                  -R(0, 0) * s23 * c1 - R(1, 0) * s23 * s1 - R(2, 0) * c23);
    const double wrist[2][3] = {{th4, th5, th6}, {th4 + kPi, -th5, th6 - kPi}};
    for (const auto& w : wrist) {
      const double th[6] = {th1, th2, th3, w[0], w[1], w[2]};
      Joints q;
      for (int i = 0; i < 6; ++i)
        q[i] = wrap_pi(th[i] + p.offsets_deg[static_cast<std::size_t>(i)] * kDeg) *
               p.signs[static_cast<std::size_t>(i)] / kDeg;
      q = polish(m, T, q);
      if (!(pose_error(T, forward_kinematics(m, q)).norm() < 1e-6)) continue;  // not reached
      out.all.push_back(q);
      // Whole turns that bring a joint into its limits (A6 of the KR 6 turns +-350 deg): as
      // many as take it to the limit without passing the other one, counted rather than
      // stepped, since a model's limits may lie any number of turns away.
      Joints best = q;
      bool ok = true;
      for (int i = 0; i < 6; ++i) {
        const DhRow& r = m.rows[static_cast<std::size_t>(i)];
        const double lo = r.min_deg + margin, hi = r.max_deg - margin;
        double v = q[i];
        if (v > hi) v -= 360 * whole_turns(v - hi, v - lo);
        if (v < lo) v += 360 * whole_turns(lo - v, hi - v);
        best[i] = v;
        ok = ok && v >= lo && v <= hi;
      }
      if (ok) out.in_limits.push_back(best);
    }
  }
  return out;
}

std::optional<Joints> inverse_kinematics_from(const RobotModel& m, const Eigen::Isometry3d& T,
                                              const Joints& start, double margin_deg) {
  const Joints q = polish(m, T, start);
  if (!(pose_error(T, forward_kinematics(m, q)).norm() < 1e-6) || !within_limits(m, q, margin_deg))
    return std::nullopt;
  return q;
}

std::optional<Joints> nearest_solution(const IkSolutions& s, const Joints& ref) {
  std::optional<Joints> best;
  double d_best = 0;
  for (const auto& q : s.in_limits) {
    const double d = (q - ref).cwiseAbs().maxCoeff();
    if (!best || d < d_best) {
      best = q;
      d_best = d;
    }
  }
  return best;
}

RobotModel robot_from_json(const nlohmann::json& j, const std::string& where) {
  RobotModel m;
  try {
    m.name = j.value("name", std::string("robot"));
    const std::string conv = j.at("convention").get<std::string>();
    if (conv == "modified")
      m.convention = DhConvention::Modified;
    else if (conv == "standard")
      m.convention = DhConvention::Standard;
    else
      throw InputError(where + ": convention '" + conv + "' is not modified or standard");
    const auto& rows = j.at("joints");
    if (!rows.is_array() || rows.size() != 6) throw InputError(where + ": joints must hold 6 rows");
    for (std::size_t i = 0; i < 6; ++i) {
      const auto& r = rows[i];
      m.rows[i] = {r.at("a_mm").get<double>(),   r.at("alpha_deg").get<double>(),
                   r.at("d_mm").get<double>(),   r.value("theta0_deg", 0.0),
                   r.value("sign", 1.0),         r.at("min_deg").get<double>(),
                   r.at("max_deg").get<double>()};
      m.rows[i].beta_deg = r.value("beta_deg", 0.0);
    }
    if (j.contains("flange")) m.flange = transform_from_json(j["flange"], where + ": flange");
    if (j.contains("opw")) {
      const auto& o = j["opw"];
      OpwParameters p;
      p.a1 = o.at("a1_mm").get<double>();
      p.a2 = o.at("a2_mm").get<double>();
      p.b = o.at("b_mm").get<double>();
      p.c1 = o.at("c1_mm").get<double>();
      p.c2 = o.at("c2_mm").get<double>();
      p.c3 = o.at("c3_mm").get<double>();
      p.c4 = o.at("c4_mm").get<double>();
      p.offsets_deg = o.at("offsets_deg").get<std::array<double, 6>>();
      p.signs = o.at("signs").get<std::array<double, 6>>();
      m.opw = p;
    }
  } catch (const nlohmann::json::exception& e) {
    throw InputError(where + ": " + e.what());
  }
  m.validate(where);
  return m;
}

nlohmann::json robot_to_json(const RobotModel& m) {
  nlohmann::json j;
  j["name"] = m.name;
  j["convention"] = m.convention == DhConvention::Modified ? "modified" : "standard";
  j["joints"] = nlohmann::json::array();
  for (const auto& r : m.rows)
    j["joints"].push_back({{"a_mm", r.a_mm},
                           {"alpha_deg", r.alpha_deg},
                           {"d_mm", r.d_mm},
                           {"theta0_deg", r.theta0_deg},
                           {"sign", r.sign},
                           {"min_deg", r.min_deg},
                           {"max_deg", r.max_deg}});
  for (std::size_t i = 0; i < 6; ++i)
    if (m.rows[i].beta_deg != 0) j["joints"][i]["beta_deg"] = m.rows[i].beta_deg;
  j["flange"] = transform_to_json(m.flange);
  if (m.opw) {
    const auto& p = *m.opw;
    j["opw"] = {{"a1_mm", p.a1},   {"a2_mm", p.a2}, {"b_mm", p.b},   {"c1_mm", p.c1},
                {"c2_mm", p.c2},   {"c3_mm", p.c3}, {"c4_mm", p.c4}, {"offsets_deg", p.offsets_deg},
                {"signs", p.signs}};
  }
  return j;
}

RobotModel load_robot(const std::string& s) {
  if (!std::ifstream(s)) return robot_preset(s);
  return robot_from_json(read_json_file(s), s);
}

}  // namespace coreg
