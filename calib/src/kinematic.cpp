#include "coreg/core/progress.hpp"
#include "coreg/calib/kinematic.hpp"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <iomanip>
#include <memory>
#include <numeric>
#include <random>
#include <sstream>
#include <thread>

#include "coreg/core/error.hpp"
#include "coreg/io/text_table.hpp"
#include "coreg/registration/estimation.hpp"

namespace coreg {
namespace {
namespace ki = kinematic_index;

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

using Vec = Eigen::Matrix<double, ki::kCount, 1>;
using Jac = Eigen::Matrix<double, 3, ki::kCount>;

Eigen::Matrix3d rot(int axis, double a) {
  return Eigen::AngleAxisd(a, Eigen::Vector3d::Unit(axis)).toRotationMatrix();
}

// The point of the chain in the base frame for joint values q (deg) and parameters x, and its
// derivative by every parameter of the chain and the offset (the base columns stay zero). Each
// parameter is one elementary motion of the chain: a rotation about a frame's axis through its
// origin moves the point by axis x (point - origin), a translation along an axis by the axis.
struct ChainPoint {
  Eigen::Vector3d p;
  Jac d;
};

// One sample: commanded joints, the gravity levers of its compliance terms (m, [2 j + k]) and its
// temperature's departure from the reference.
struct Sample {
  Joints q;
  std::array<double, 12> lever{};
  double dT = 0;
};

// Levers (m) of unit weights (gravity along -z of the base) about each joint's axis at q, under
// the nominal model: at the point `tool` on the flange, and at the next joint's axis point (the
// flange for the last joint).
std::array<double, 12> gravity_levers(const RobotModel& nominal, const Joints& q,
                                      const Eigen::Vector3d& tool) {
  const JointAxes ax = joint_axes(nominal, q);
  const Eigen::Vector3d down = -Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d tip = ax.flange * tool;
  std::array<double, 12> l{};
  for (std::size_t j = 0; j < 6; ++j) {
    const Eigen::Vector3d link = j < 5 ? ax.point[j + 1] : ax.flange.translation();
    const Eigen::Vector3d& o = ax.point[j];
    const Eigen::Vector3d& w = ax.direction[j];
    l[2 * j] = w.dot((tip - o).cross(down)) / 1000;
    l[2 * j + 1] = w.dot((link - o).cross(down)) / 1000;
  }
  return l;
}

ChainPoint chain_point(const RobotModel& m, const Sample& s, const Vec& x) {
  const Joints& q = s.q;
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  struct Motion {
    int index;
    bool rotation;
    Eigen::Vector3d axis, origin;
  };
  Motion motion[6 * ki::kPerJoint];
  int n = 0;
  auto turn = [&](int index, int axis, double angle) {
    motion[n++] = {index, true, R.col(axis), t};
    R = R * rot(axis, angle);
  };
  auto move = [&](int index, int axis, double length) {
    motion[n++] = {index, false, R.col(axis), t};
    t += R.col(axis) * length;
  };
  for (int j = 0; j < 6; ++j) {
    const DhRow& r = m.rows[static_cast<std::size_t>(j)];
    const double a = r.a_mm + x[ki::joint(j, 0)];
    const double alpha = r.alpha_deg * kDeg + x[ki::joint(j, 1)];
    const double d = r.d_mm + x[ki::joint(j, 2)];
    const auto u = static_cast<std::size_t>(2 * j);
    const double theta = (r.sign * q[j] + r.theta0_deg) * kDeg + x[ki::joint(j, 3)] +
                         x[ki::compliance(j, 0)] * s.lever[u] +
                         x[ki::compliance(j, 1)] * s.lever[u + 1];
    const double beta = r.beta_deg * kDeg + x[ki::joint(j, 4)];
    if (m.convention == DhConvention::Modified) {  // Rx(alpha) Tx(a) Ry(beta) Rz(theta) Tz(d)
      turn(ki::joint(j, 1), 0, alpha);
      move(ki::joint(j, 0), 0, a);
      turn(ki::joint(j, 4), 1, beta);
      turn(ki::joint(j, 3), 2, theta);
      move(ki::joint(j, 2), 2, d);
    } else {  // Rz(theta) Tz(d) Tx(a) Rx(alpha) Ry(beta)
      turn(ki::joint(j, 3), 2, theta);
      move(ki::joint(j, 2), 2, d);
      move(ki::joint(j, 0), 0, a);
      turn(ki::joint(j, 1), 0, alpha);
      turn(ki::joint(j, 4), 1, beta);
    }
  }
  const Eigen::Matrix3d Rf = R * m.flange.linear();
  const Eigen::Vector3d u(x[ki::kTool], x[ki::kTool + 1], x[ki::kTool + 2]);
  ChainPoint out;
  out.p = t + R * m.flange.translation() + Rf * u;
  out.d.setZero();
  out.d.block<3, 3>(0, ki::kTool) = Rf;
  for (int k = 0; k < n; ++k) {
    const Motion& mo = motion[k];
    out.d.col(mo.index) = mo.rotation ? Eigen::Vector3d(mo.axis.cross(out.p - mo.origin)) : mo.axis;
  }
  // A compliance term turns its joint by lever x compliance: the joint's column times the lever.
  for (int j = 0; j < 6; ++j)
    for (int k = 0; k < 2; ++k)
      out.d.col(ki::compliance(j, k)) =
          s.lever[static_cast<std::size_t>(2 * j + k)] * out.d.col(ki::joint(j, 3));
  return out;
}

// The base: S_T_B = [exp(w) R0 | t0 + dt], w = x[0..2], dt = x[3..5].
struct Base {
  Eigen::Matrix3d R0;
  Eigen::Vector3d t0;
};

Eigen::Matrix3d exp_rotation(const double* w) {
  Eigen::Matrix3d R;
  ceres::AngleAxisToRotationMatrix(w, R.data());  // column-major, as Eigen's
  return R;
}

// The predicted point in the tracker frame, and its derivative by every parameter:
// p_S = (1 + s dT) exp(w) R0 p_B + t0 + dt + k dT (s, k: the thermal scale and drift).
Eigen::Vector3d predict(const RobotModel& m, const Base& b, const Sample& smp, const Vec& x,
                        Jac* jac) {
  const ChainPoint c = chain_point(m, smp, x);
  const Eigen::Vector3d pb = b.R0 * c.p;
  const Eigen::Matrix3d Rw = exp_rotation(x.data() + ki::kBaseRotation);
  const double grow = 1 + x[ki::kThermalScale] * smp.dT;
  const Eigen::Vector3d t =
      b.t0 + x.segment<3>(ki::kBaseTranslation) + x.segment<3>(ki::kThermal) * smp.dT;
  if (jac) {
    using J3 = ceres::Jet<double, 3>;
    J3 w[3], p[3], out[3];
    for (int k = 0; k < 3; ++k) {
      w[k] = J3(x[ki::kBaseRotation + k], k);
      p[k] = J3(pb[k]);
    }
    ceres::AngleAxisRotatePoint(w, p, out);
    for (int r = 0; r < 3; ++r)
      for (int k = 0; k < 3; ++k) (*jac)(r, ki::kBaseRotation + k) = grow * out[r].v[k];
    jac->block<3, 3>(0, ki::kBaseTranslation).setIdentity();
    const Eigen::Matrix3d RS = grow * Rw * b.R0;
    jac->rightCols<ki::kCount - ki::kTool>() = RS * c.d.rightCols<ki::kCount - ki::kTool>();
    jac->block<3, 3>(0, ki::kThermal) = smp.dT * Eigen::Matrix3d::Identity();
    jac->col(ki::kThermalScale) = smp.dT * (Rw * pb);
  }
  return grow * (Rw * pb) + t;
}

class PointCost final : public ceres::SizedCostFunction<3, ki::kCount> {
 public:
  PointCost(const RobotModel& m, const Base& b, const Sample& q, const Eigen::Vector3d& p)
      : m_(m), b_(b), q_(q), p_(p) {}
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const Eigen::Map<const Vec> x(parameters[0]);
    Jac J;
    const bool want = jacobians && jacobians[0];
    const Eigen::Vector3d e = predict(m_, b_, q_, x, want ? &J : nullptr) - p_;
    for (int k = 0; k < 3; ++k) residuals[k] = e[k];
    if (want) {
      Eigen::Map<Eigen::Matrix<double, 3, ki::kCount, Eigen::RowMajor>> out(jacobians[0]);
      out = J;
    }
    return true;
  }

 private:
  const RobotModel& m_;
  const Base& b_;
  Sample q_;
  Eigen::Vector3d p_;
};

struct Meta {
  std::string name, unit;
  double to_unit = 1;  ///< from the internal value (rad, mm, 1/K) to the unit shown
};
std::vector<Meta> parameter_meta() {
  std::vector<Meta> v(ki::kCount);
  const char* xyz[] = {"x", "y", "z"};
  for (int k = 0; k < 3; ++k) {
    v[static_cast<std::size_t>(ki::kBaseRotation + k)] = {std::string("base.r") + xyz[k], "deg",
                                                          1 / kDeg};
    v[static_cast<std::size_t>(ki::kBaseTranslation + k)] = {std::string("base.") + xyz[k], "mm"};
    v[static_cast<std::size_t>(ki::kTool + k)] = {std::string("tool.") + xyz[k], "mm"};
    v[static_cast<std::size_t>(ki::kThermal + k)] = {std::string("thermal.") + xyz[k], "mm/K"};
  }
  v[static_cast<std::size_t>(ki::kThermalScale)] = {"thermal.scale", "ppm/K", 1e6};
  for (int j = 0; j < 6; ++j)
    for (int k = 0; k < 2; ++k)
      v[static_cast<std::size_t>(ki::compliance(j, k))] = {
          "J" + std::to_string(j + 1) + (k == 0 ? ".compliance_tip" : ".compliance_link"), "deg/m",
          1 / kDeg};
  const char* dh[] = {"a", "alpha", "d", "theta0", "beta"};
  for (int j = 0; j < 6; ++j)
    for (int k = 0; k < ki::kPerJoint; ++k)
      v[static_cast<std::size_t>(ki::joint(j, k))] = {"J" + std::to_string(j + 1) + "." + dh[k],
                                                      (k == 0 || k == 2) ? "mm" : "deg",
                                                      (k == 0 || k == 2) ? 1.0 : 1 / kDeg};
  return v;
}

// The order in which columns are offered to the identifiability test: the base and the offset
// first (a robot's first joint offset and length are the base's rotation and height), then each
// joint from the base outward, its zero offset and lengths before its twist and tilt.
std::vector<int> priority() {
  std::vector<int> v;
  for (int k = 0; k < ki::kJoints; ++k) v.push_back(k);
  for (int j = 0; j < 6; ++j)
    for (const int k : {3, 2, 0, 1, 4}) v.push_back(ki::joint(j, k));
  for (int j = 0; j < 6; ++j)
    for (int k = 0; k < 2; ++k) v.push_back(ki::compliance(j, k));
  for (int k = 0; k < 4; ++k) v.push_back(ki::kThermal + k);
  return v;
}

Eigen::MatrixXd stacked_jacobian(const RobotModel& m, const Base& b, const std::vector<Sample>& q,
                                 const Vec& x) {
  Eigen::MatrixXd J(3 * static_cast<Eigen::Index>(q.size()), ki::kCount);
  for (std::size_t i = 0; i < q.size(); ++i) {
    Jac Ji;
    predict(m, b, q[i], x, &Ji);
    J.middleRows<3>(3 * static_cast<Eigen::Index>(i)) = Ji;
  }
  return J;
}

// Which parameters the data can separate: each column, in priority order, against the span of
// the columns kept before it (Gram-Schmidt, twice for round-off). Marks the others redundant and
// names the kept parameters that account for them.
void find_redundant(const Eigen::MatrixXd& J, std::vector<KinematicParameter>& par,
                    double tolerance) {
  std::vector<int> kept;
  Eigen::MatrixXd Q(J.rows(), 0);
  // A column this small is round-off (a compliance whose lever is zero by the geometry: a point
  // on the joint's own axis): no motion at all.
  const double floor = 1e-12 * J.colwise().norm().maxCoeff();
  for (const int c : priority()) {
    KinematicParameter& p = par[static_cast<std::size_t>(c)];
    if (p.status != ParameterStatus::Free) continue;
    const Eigen::VectorXd col = J.col(c);
    const double norm = col.norm() > floor ? col.norm() : 0.0;
    Eigen::VectorXd v = col;
    for (int pass = 0; pass < 2; ++pass) v -= Q * (Q.transpose() * v);
    if (norm > 0 && v.norm() > tolerance * norm) {
      kept.push_back(c);
      Q.conservativeResize(Eigen::NoChange, Q.cols() + 1);
      Q.col(Q.cols() - 1) = v / v.norm();
      continue;
    }
    p.status = ParameterStatus::Redundant;
    if (norm == 0) {
      p.why = "does not move the measured point";
      continue;
    }
    // The combination of kept columns that makes it: the largest contributions.
    Eigen::MatrixXd K(J.rows(), static_cast<Eigen::Index>(kept.size()));
    for (std::size_t k = 0; k < kept.size(); ++k)
      K.col(static_cast<Eigen::Index>(k)) = J.col(kept[k]);
    const Eigen::VectorXd w = K.colPivHouseholderQr().solve(col);
    std::vector<std::pair<double, int>> share;
    for (std::size_t k = 0; k < kept.size(); ++k)
      share.emplace_back(std::abs(w[static_cast<Eigen::Index>(k)]) * J.col(kept[k]).norm() / norm,
                         kept[k]);
    std::sort(share.rbegin(), share.rend());
    p.why = "a combination of";
    for (std::size_t k = 0; k < share.size() && k < 3 && share[k].first > 1e-3; ++k)
      p.why += (k ? ", " : " ") + par[static_cast<std::size_t>(share[k].second)].name;
    std::ostringstream share_text;
    share_text << std::setprecision(2) << v.norm() / norm;
    p.why += " (apart from " + share_text.str() + " of its size)";
  }
}

// Start: nominal rows; the base by a rigid fit of the chain's points to the measured ones, then
// the base translation and the offset by linear least squares at that rotation, alternated.
void start_pose(const RobotModel& m, const std::vector<Joints>& q, const Eigen::Matrix3Xd& meas,
                const Eigen::Vector3d& tool_start, bool fit_tool, Base& b, Vec& x) {
  x.setZero();
  x.segment<3>(ki::kTool) = tool_start;
  const auto n = static_cast<Eigen::Index>(q.size());
  std::vector<Eigen::Isometry3d> F(q.size());
  for (std::size_t i = 0; i < q.size(); ++i) F[i] = forward_kinematics(m, q[i]);
  Eigen::Vector3d u = tool_start;
  Eigen::Isometry3d S = Eigen::Isometry3d::Identity();
  for (int round = 0; round < 20; ++round) {
    Eigen::Matrix3Xd pb(3, n);
    for (Eigen::Index i = 0; i < n; ++i) pb.col(i) = F[static_cast<std::size_t>(i)] * u;
    S = kabsch(pb, meas, 1);
    if (!fit_tool) break;  // the offset is known: the rigid fit is the base
    // meas_i = R (F_i.R u + F_i.t) + t: normal equations in (u, t).
    Eigen::Matrix<double, 6, 6> N = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> rhs = Eigen::Matrix<double, 6, 1>::Zero();
    for (Eigen::Index i = 0; i < n; ++i) {
      const Eigen::Isometry3d& Fi = F[static_cast<std::size_t>(i)];
      Eigen::Matrix<double, 3, 6> A;
      A << S.linear() * Fi.linear(), Eigen::Matrix3d::Identity();
      N += A.transpose() * A;
      rhs += A.transpose() * (meas.col(i) - S.linear() * Fi.translation());
    }
    // A ridge toward the start offset: where the data cannot tell the offset from the base
    // translation (a grid measured at one flange orientation), the offset stays the start's.
    const double ridge = 1e-9 * N.trace();
    N.topLeftCorner<3, 3>() += ridge * Eigen::Matrix3d::Identity();
    rhs.head<3>() += ridge * tool_start;
    const Eigen::Matrix<double, 6, 1> s = N.ldlt().solve(rhs);
    const double change = (s.head<3>() - u).norm();
    u = s.head<3>();
    S.translation() = s.tail<3>();
    if (change < 1e-9) break;
  }
  b.R0 = S.linear();
  b.t0 = S.translation();
  x.segment<3>(ki::kTool) = u;
}

RobotModel apply_rows(const RobotModel& nominal, const Vec& x) {
  RobotModel m = nominal;
  for (int j = 0; j < 6; ++j) {
    DhRow& r = m.rows[static_cast<std::size_t>(j)];
    r.a_mm += x[ki::joint(j, 0)];
    r.alpha_deg += x[ki::joint(j, 1)] / kDeg;
    r.d_mm += x[ki::joint(j, 2)];
    r.theta0_deg += x[ki::joint(j, 3)] / kDeg;
    r.beta_deg += x[ki::joint(j, 4)] / kDeg;
  }
  return m;
}

void check_input(const std::vector<Joints>& q, const Eigen::Matrix3Xd& meas) {
  if (static_cast<Eigen::Index>(q.size()) != meas.cols())
    throw InputError("calibrate kinematics: " + std::to_string(q.size()) + " joint rows but " +
                     std::to_string(meas.cols()) + " measured points");
  if (q.size() < 10)
    throw InputError("calibrate kinematics: " + std::to_string(q.size()) +
                     " samples; at least 10 are needed");
  for (std::size_t i = 0; i < q.size(); ++i)
    if (!q[i].allFinite() || !meas.col(static_cast<Eigen::Index>(i)).allFinite())
      throw InputError("calibrate kinematics: sample " + std::to_string(i + 1) +
                       " holds a non-finite value");
}

}  // namespace

std::string status_name(ParameterStatus s) {
  switch (s) {
    case ParameterStatus::Free:
      return "free";
    case ParameterStatus::Redundant:
      return "redundant";
    case ParameterStatus::Fixed:
      return "fixed";
  }
  return "?";
}

ResidualSummary summarize_residuals(const Eigen::Matrix3Xd& measured,
                                    const Eigen::Matrix3Xd& predicted) {
  ResidualSummary s;
  s.n = static_cast<std::size_t>(measured.cols());
  if (s.n == 0) return s;
  double sum = 0, sq = 0;
  for (Eigen::Index i = 0; i < measured.cols(); ++i) {
    const double e = (measured.col(i) - predicted.col(i)).norm();
    sum += e;
    sq += e * e;
    s.max = std::max(s.max, e);
  }
  s.mean = sum / static_cast<double>(s.n);
  s.rms = std::sqrt(sq / static_cast<double>(s.n));
  return s;
}

namespace {

std::vector<Sample> make_samples(const RobotModel& nominal, const std::vector<Joints>& q,
                                 const KinematicSettings& settings,
                                 const std::vector<double>* temperature, double& reference) {
  std::vector<Sample> smp(q.size());
  reference = 0;
  if (temperature && !temperature->empty()) {
    double sum = 0;
    for (const double t : *temperature) {
      if (!std::isfinite(t)) throw InputError("calibrate kinematics: a non-finite temperature");
      sum += t;
    }
    reference = sum / static_cast<double>(temperature->size());
  }
  for (std::size_t i = 0; i < q.size(); ++i) {
    smp[i].q = q[i];
    if (settings.compliance) smp[i].lever = gravity_levers(nominal, q[i], settings.tool_start);
    if (settings.thermal) smp[i].dT = (*temperature)[i] - reference;
  }
  return smp;
}

// Whether the model frees DH parameter k (a, alpha, d, theta, beta) at all.
bool in_model(KinematicModel m, int k) {
  switch (m) {
    case KinematicModel::Base:
      return false;
    case KinematicModel::JointOffsets:
      return k == 3;
    case KinematicModel::Lengths:
      return k == 3 || k == 0 || k == 2;
    case KinematicModel::Full:
      return true;
  }
  return false;
}

// The parameters with their names, the statuses the model gives them (before the data are
// looked at), and their priors (internal units: rad, mm).
std::vector<KinematicParameter> initial_parameters(const RobotModel& nominal,
                                                   const KinematicSettings& settings,
                                                   Vec& prior_sigma, Vec& prior_centre) {
  const std::vector<Meta> meta = parameter_meta();
  std::vector<KinematicParameter> par(ki::kCount);
  for (std::size_t k = 0; k < par.size(); ++k) {
    par[k].name = meta[k].name;
    par[k].unit = meta[k].unit;
  }
  prior_sigma.setZero();
  prior_centre.setZero();
  const KinematicPrior& pr = settings.prior;
  for (int k = 0; k < 3; ++k) {
    prior_centre[ki::kTool + k] = settings.tool_start[k];
    if (pr.enabled) prior_sigma[ki::kTool + k] = pr.tool_mm;
    if (!settings.fit_tool) {
      par[static_cast<std::size_t>(ki::kTool + k)].status = ParameterStatus::Fixed;
      par[static_cast<std::size_t>(ki::kTool + k)].why = "held: the model's point offset";
    }
  }
  for (int j = 0; j < 6; ++j) {
    const DhRow& r = nominal.rows[static_cast<std::size_t>(j)];
    for (int k = 0; k < ki::kPerJoint; ++k) {
      const int i = ki::joint(j, k);
      KinematicParameter& p = par[static_cast<std::size_t>(i)];
      if (pr.enabled)
        prior_sigma[i] = k == 0 || k == 2 ? pr.length_mm
                         : k == 3         ? pr.joint_offset_deg * kDeg
                                          : pr.angle_deg * kDeg;
      if (!in_model(settings.model, k)) {
        p.status = ParameterStatus::Fixed;
        p.why = settings.model == KinematicModel::Base
                    ? "base + offset model"
                    : "not in the " + kinematic_model_name(settings.model) + " model";
      } else if (k == 4 && std::abs(std::remainder(r.alpha_deg, 180.0)) > 1) {
        p.status = ParameterStatus::Fixed;
        p.why = "the row's axes are not parallel (alpha " + format_number(r.alpha_deg) +
                " deg): a and alpha describe their misalignment";
      }
    }
    for (int k = 0; k < 2; ++k)
      if (!settings.compliance) {
        par[static_cast<std::size_t>(ki::compliance(j, k))].status = ParameterStatus::Fixed;
        par[static_cast<std::size_t>(ki::compliance(j, k))].why = "not modelled (compliance off)";
      }
  }
  for (int k = ki::kThermal; k <= ki::kThermalScale; ++k)
    if (!settings.thermal) {
      par[static_cast<std::size_t>(k)].status = ParameterStatus::Fixed;
      par[static_cast<std::size_t>(k)].why = "not modelled (no temperatures)";
    }
  return par;
}

// The prior as one residual: sigma_meas (x_k - centre) / sigma_k, so that the cost is
// sigma_meas^2 times the MAP objective sum |e|^2 / sigma_meas^2 + sum ((x - c) / s)^2.
class PriorCost final : public ceres::SizedCostFunction<1, ki::kCount> {
 public:
  PriorCost(int k, double weight, double centre) : k_(k), w_(weight), c_(centre) {}
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    residuals[0] = w_ * (parameters[0][k_] - c_);
    if (jacobians && jacobians[0]) {
      std::fill(jacobians[0], jacobians[0] + ki::kCount, 0.0);
      jacobians[0][k_] = w_;
    }
    return true;
  }

 private:
  int k_;
  double w_, c_;
};

struct Solved {
  int iterations = 0;
  bool converged = false;
  std::string termination;
};

// Levenberg-Marquardt (Ceres, dense QR) over the free parameters, with the prior weighted by
// sigma_meas.
Solved solve(const RobotModel& nominal, const Base& b, const std::vector<Sample>& smp,
             const Eigen::Matrix3Xd& meas, const std::vector<KinematicParameter>& par,
             const Vec& prior_sigma, const Vec& prior_centre, double sigma_meas,
             int max_iterations, Vec& x) {
  ceres::Problem::Options po;
  po.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  for (std::size_t i = 0; i < smp.size(); ++i)
    problem.AddResidualBlock(
        new PointCost(nominal, b, smp[i], meas.col(static_cast<Eigen::Index>(i))), nullptr,
        x.data());
  std::vector<int> constant;
  for (int k = 0; k < ki::kCount; ++k) {
    if (par[static_cast<std::size_t>(k)].status != ParameterStatus::Free) {
      constant.push_back(k);
    } else if (prior_sigma[k] > 0) {
      problem.AddResidualBlock(new PriorCost(k, sigma_meas / prior_sigma[k], prior_centre[k]),
                               nullptr, x.data());
    }
  }
  if (!constant.empty())
    problem.SetManifold(x.data(), new ceres::SubsetManifold(ki::kCount, constant));
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = max_iterations;
  so.num_threads = 1;
  so.function_tolerance = 1e-14;
  so.gradient_tolerance = 1e-14;
  so.parameter_tolerance = 1e-14;
  so.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  Solved out;
  out.iterations = static_cast<int>(summary.iterations.size()) - 1;
  out.converged = summary.termination_type == ceres::CONVERGENCE;
  out.termination = summary.message;
  return out;
}

Eigen::Matrix3Xd predicted_points(const RobotModel& nominal, const Base& b,
                                  const std::vector<Sample>& smp, const Vec& x) {
  Eigen::Matrix3Xd pred(3, static_cast<Eigen::Index>(smp.size()));
  for (std::size_t i = 0; i < smp.size(); ++i)
    pred.col(static_cast<Eigen::Index>(i)) = predict(nominal, b, smp[i], x, nullptr);
  return pred;
}

// sqrt(SSR / dof) per coordinate.
double residual_sigma(const Eigen::Matrix3Xd& meas, const Eigen::Matrix3Xd& pred, int n_free) {
  const double dof = 3.0 * static_cast<double>(meas.cols()) - n_free;
  return dof > 0 ? std::sqrt((meas - pred).squaredNorm() / dof) : 0.0;
}

// Uncertainties of the free parameters: the posterior (J^T J / sigma^2 + P^-1)^-1 (without a
// prior sigma^2 (J^T J)^-1), and the condition numbers with the columns scaled to unit norm.
void uncertainties(const Eigen::MatrixXd& J, const std::vector<int>& free, const Vec& prior_sigma,
                   const std::vector<Meta>& meta, double sigma, KinematicCalibration& out,
                   std::vector<KinematicParameter>& par) {
  const auto nf = static_cast<Eigen::Index>(free.size());
  Eigen::MatrixXd Jf(J.rows(), nf);
  for (Eigen::Index k = 0; k < nf; ++k) Jf.col(k) = J.col(free[static_cast<std::size_t>(k)]);
  const Eigen::MatrixXd N = Jf.transpose() * Jf;
  Eigen::MatrixXd info = N / std::max(sigma * sigma, 1e-300);
  bool any_prior = false;
  for (Eigen::Index k = 0; k < nf; ++k) {
    const double s = prior_sigma[free[static_cast<std::size_t>(k)]];
    if (s > 0) info(k, k) += 1 / (s * s), any_prior = true;
  }
  const Eigen::MatrixXd cov = info.ldlt().solve(Eigen::MatrixXd::Identity(nf, nf));
  auto condition = [](const Eigen::MatrixXd& M) {
    if (M.rows() == 0) return 0.0;
    const Eigen::VectorXd d = M.diagonal().cwiseSqrt().cwiseInverse();
    const Eigen::VectorXd ev =
        Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(d.asDiagonal() * M * d.asDiagonal())
            .eigenvalues();
    return std::sqrt(ev.maxCoeff() / ev.minCoeff());
  };
  out.condition_number = condition(N);
  out.condition_number_with_prior = any_prior ? condition(info) : 0.0;
  for (Eigen::Index k = 0; k < nf; ++k) {
    const int i = free[static_cast<std::size_t>(k)];
    KinematicParameter& p = par[static_cast<std::size_t>(i)];
    const double to_unit = meta[static_cast<std::size_t>(i)].to_unit;
    const double u = std::sqrt(std::max(0.0, cov(k, k)));
    p.uncertainty = u * to_unit;
    p.by_data = !(prior_sigma[i] > 0) || u < 0.5 * prior_sigma[i];
  }
}

// The solution in the calibration's terms: base, offset, rows, and every parameter's value.
void fill_result(const RobotModel& nominal, const Base& b, const Vec& x, const Vec& prior_sigma,
                 const Vec& prior_centre, const std::vector<Meta>& meta,
                 std::vector<KinematicParameter>& par, KinematicCalibration& out) {
  const Eigen::Matrix3d Rw = exp_rotation(x.data() + ki::kBaseRotation);
  out.S_T_B.linear() = Rw * b.R0;
  out.S_T_B.translation() = b.t0 + x.segment<3>(ki::kBaseTranslation);
  out.tool = x.segment<3>(ki::kTool);
  out.robot = apply_rows(nominal, x);
  for (std::size_t k = 0; k < 12; ++k)
    out.compliance_rad_per_m[k] = x[ki::kCompliance + static_cast<Eigen::Index>(k)];
  out.thermal_mm_per_K = x.segment<3>(ki::kThermal);
  out.thermal_scale_per_K = x[ki::kThermalScale];
  const Eigen::AngleAxisd aa(out.S_T_B.linear());
  const Eigen::Vector3d rv = aa.angle() * aa.axis();
  for (int k = 0; k < ki::kCount; ++k) {
    KinematicParameter& p = par[static_cast<std::size_t>(k)];
    const double to_unit = meta[static_cast<std::size_t>(k)].to_unit;
    if (k < ki::kBaseTranslation)
      p.value = rv[k] / kDeg;
    else if (k < ki::kTool)
      p.value = out.S_T_B.translation()[k - ki::kBaseTranslation];
    else
      p.value = x[k] * to_unit;
    p.prior_sigma = prior_sigma[k] * to_unit;
    p.prior_centre = prior_centre[k] * to_unit;
  }
}

}  // namespace

KinematicCalibration calibrate_kinematics(const RobotModel& nominal, const std::vector<Joints>& q,
                                          const Eigen::Matrix3Xd& meas,
                                          const KinematicSettings& settings,
                                          const std::vector<double>* temperature) {
  check_input(q, meas);
  settings.prior.validate();
  if (settings.thermal && (!temperature || temperature->size() != q.size()))
    throw InputError("calibrate kinematics: the thermal terms need a temperature for every sample");
  KinematicCalibration out;
  out.nominal = nominal;
  out.lever_tool = settings.tool_start;
  const std::vector<Sample> smp =
      make_samples(nominal, q, settings, temperature, out.reference_temperature);
  Base b;
  Vec x;
  start_pose(nominal, q, meas, settings.tool_start, settings.fit_tool, b, x);
  Vec prior_sigma, prior_centre;
  std::vector<KinematicParameter> par =
      initial_parameters(nominal, settings, prior_sigma, prior_centre);
  find_redundant(stacked_jacobian(nominal, b, smp, x), par, settings.redundancy_tolerance);
  std::vector<int> free;
  for (int k = 0; k < ki::kCount; ++k)
    if (par[static_cast<std::size_t>(k)].status == ParameterStatus::Free) free.push_back(k);
  out.n_free = static_cast<int>(free.size());

  Eigen::Matrix3Xd pred = predicted_points(nominal, b, smp, x);
  out.start = summarize_residuals(meas, pred);
  // The prior's weight is the residuals' own scatter: from the start, then from the fit until
  // it agrees with the scatter it was weighted by (within 10 %; usually one more solve).
  double sigma = residual_sigma(meas, pred, settings.fit_tool ? 9 : 6);
  Solved solved;
  for (int round = 0; round < 4; ++round) {
    solved = solve(nominal, b, smp, meas, par, prior_sigma, prior_centre, sigma,
                   settings.max_iterations, x);
    out.iterations += solved.iterations;
    pred = predicted_points(nominal, b, smp, x);
    const double fitted = residual_sigma(meas, pred, out.n_free);
    const bool settled = !settings.prior.enabled || std::abs(fitted - sigma) <= 0.1 * sigma;
    sigma = fitted;
    if (settled) break;
  }
  out.converged = solved.converged;
  out.termination = solved.termination;
  out.fit = summarize_residuals(meas, pred);
  out.sigma_mm = sigma;
  const std::vector<Meta> meta = parameter_meta();
  uncertainties(stacked_jacobian(nominal, b, smp, x), free, prior_sigma, meta, sigma, out, par);
  fill_result(nominal, b, x, prior_sigma, prior_centre, meta, par, out);
  out.parameters = std::move(par);
  return out;
}

Eigen::Matrix3Xd predict_points(const KinematicCalibration& c, const std::vector<Joints>& q,
                                const std::vector<double>* temperature) {
  if (temperature && temperature->size() != q.size())
    throw InputError("calibrate kinematics: a temperature is needed for every sample");
  const bool compliant = std::any_of(c.compliance_rad_per_m.begin(), c.compliance_rad_per_m.end(),
                                     [](double v) { return v != 0; });
  Eigen::Matrix3Xd p(3, static_cast<Eigen::Index>(q.size()));
  for (std::size_t i = 0; i < q.size(); ++i) {
    Joints qe = q[i];
    if (compliant) {  // theta = sign q + theta0: the yield in theta is sign x yield in q
      const std::array<double, 12> l = gravity_levers(c.nominal, q[i], c.lever_tool);
      for (std::size_t j = 0; j < 6; ++j)
        qe[static_cast<Eigen::Index>(j)] += c.robot.rows[j].sign *
                                            (c.compliance_rad_per_m[2 * j] * l[2 * j] +
                                             c.compliance_rad_per_m[2 * j + 1] * l[2 * j + 1]) /
                                            kDeg;
    }
    const double dT = temperature ? (*temperature)[i] - c.reference_temperature : 0.0;
    const Eigen::Vector3d pb = forward_kinematics(c.robot, qe) * c.tool;
    p.col(static_cast<Eigen::Index>(i)) =
        (1 + c.thermal_scale_per_K * dT) * (c.S_T_B.linear() * pb) + c.S_T_B.translation() +
        c.thermal_mm_per_K * dT;
  }
  return p;
}

std::vector<int> kinematic_folds(const std::vector<std::size_t>& group, int folds,
                                 std::uint64_t seed) {
  std::vector<std::size_t> ids(group);
  std::sort(ids.begin(), ids.end());
  ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
  if (folds < 2 || static_cast<std::size_t>(folds) > ids.size())
    throw InputError("calibrate kinematics: --folds " + std::to_string(folds) +
                     " needs between 2 and the number of groups (" + std::to_string(ids.size()) +
                     ")");
  // A seeded Fisher-Yates shuffle of the groups, dealt round-robin (portable: no std
  // distribution).
  std::mt19937_64 g(seed);
  for (std::size_t i = ids.size(); i > 1; --i) std::swap(ids[i - 1], ids[g() % i]);
  std::vector<std::pair<std::size_t, int>> fold_of;  // (group, fold), sorted by group
  for (std::size_t i = 0; i < ids.size(); ++i)
    fold_of.emplace_back(ids[i], static_cast<int>(i % static_cast<std::size_t>(folds)));
  std::sort(fold_of.begin(), fold_of.end());
  std::vector<int> fold(group.size());
  for (std::size_t i = 0; i < group.size(); ++i)
    fold[i] = std::lower_bound(fold_of.begin(), fold_of.end(), std::make_pair(group[i], 0))->second;
  return fold;
}

KinematicCrossValidation cross_validate_kinematics(
    const RobotModel& nominal, const std::vector<Joints>& q, const Eigen::Matrix3Xd& meas,
    const std::vector<std::size_t>& group, int folds, std::uint64_t seed,
    const KinematicSettings& settings, const std::vector<double>* temperature) {
  check_input(q, meas);
  if (temperature && temperature->size() != q.size())
    throw InputError("calibrate kinematics: a temperature is needed for every sample");
  if (group.size() != q.size())
    throw InputError("calibrate kinematics: a group is needed for every sample");
  KinematicCrossValidation cv;
  cv.fold = kinematic_folds(group, folds, seed);
  cv.folds = folds;
  cv.seed = seed;
  {
    std::vector<std::size_t> ids(group);
    std::sort(ids.begin(), ids.end());
    cv.groups = static_cast<std::size_t>(std::unique(ids.begin(), ids.end()) - ids.begin());
  }
  cv.predicted.resize(3, meas.cols());
  cv.per_fold.resize(static_cast<std::size_t>(folds));
  std::vector<char> converged(static_cast<std::size_t>(folds), 1);
  // Each fold on its own, `settings.threads` workers taking the next fold as they finish; every
  // fold writes only its own samples' columns, so the result is that of any thread count.
  auto run_fold = [&](int f) {
    std::vector<Joints> qt, qh;
    std::vector<Eigen::Index> ti, hi;
    std::vector<double> tt, th;
    for (std::size_t i = 0; i < q.size(); ++i) {
      (cv.fold[i] == f ? qh : qt).push_back(q[i]);
      (cv.fold[i] == f ? hi : ti).push_back(static_cast<Eigen::Index>(i));
      if (temperature) (cv.fold[i] == f ? th : tt).push_back((*temperature)[i]);
    }
    Eigen::Matrix3Xd mt(3, static_cast<Eigen::Index>(ti.size()));
    Eigen::Matrix3Xd mh(3, static_cast<Eigen::Index>(hi.size()));
    for (std::size_t k = 0; k < ti.size(); ++k)
      mt.col(static_cast<Eigen::Index>(k)) = meas.col(ti[k]);
    for (std::size_t k = 0; k < hi.size(); ++k)
      mh.col(static_cast<Eigen::Index>(k)) = meas.col(hi[k]);
    const KinematicCalibration c =
        calibrate_kinematics(nominal, qt, mt, settings, temperature ? &tt : nullptr);
    const Eigen::Matrix3Xd ph = predict_points(c, qh, temperature ? &th : nullptr);
    for (std::size_t k = 0; k < hi.size(); ++k)
      cv.predicted.col(hi[k]) = ph.col(static_cast<Eigen::Index>(k));
    cv.per_fold[static_cast<std::size_t>(f)] = summarize_residuals(mh, ph);
    converged[static_cast<std::size_t>(f)] = c.converged ? 1 : 0;
  };
  std::atomic<int> next{0}, done{0};
  std::vector<std::exception_ptr> errors(static_cast<std::size_t>(folds));
  ProgressStep progress("calibration folds", static_cast<std::size_t>(folds));
  auto worker = [&]() {
    for (int f = next++; f < folds; f = next++) {
      try {
        run_fold(f);
      } catch (...) {
        errors[static_cast<std::size_t>(f)] = std::current_exception();
      }
      progress(static_cast<std::size_t>(++done));
    }
  };
  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const int workers = std::min(folds, settings.threads > 0 ? settings.threads : cores);
  std::vector<std::thread> pool;
  for (int w = 1; w < workers; ++w) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  for (const auto& e : errors)
    if (e) std::rethrow_exception(e);
  for (const char c : converged) cv.all_converged = cv.all_converged && c != 0;
  cv.held_out = summarize_residuals(meas, cv.predicted);
  return cv;
}

std::string kinematic_model_name(KinematicModel m) {
  switch (m) {
    case KinematicModel::Base:
      return "base";
    case KinematicModel::JointOffsets:
      return "offsets";
    case KinematicModel::Lengths:
      return "lengths";
    case KinematicModel::Full:
      return "full";
  }
  return "?";
}

KinematicModel parse_kinematic_model(const std::string& name) {
  for (const KinematicModel m : {KinematicModel::Base, KinematicModel::JointOffsets,
                                 KinematicModel::Lengths, KinematicModel::Full})
    if (kinematic_model_name(m) == name) return m;
  throw InputError("--model: '" + name + "' is not one of base, offsets, lengths, full, auto");
}

void KinematicPrior::validate() const {
  for (const double v : {length_mm, angle_deg, joint_offset_deg, tool_mm})
    if (!(v > 0) || !std::isfinite(v))
      throw InputError("--prior: every standard deviation must be a positive number");
}

std::vector<std::string> calibration_warnings(const KinematicCalibration& c) {
  std::vector<std::string> w;
  if (c.condition_number > 2000)
    w.push_back("condition number " + format_fixed(c.condition_number, 0) +
                ": the data barely separate the " + std::to_string(c.n_free) +
                " free parameters" +
                (c.condition_number_with_prior > 0
                     ? "; the prior holds the weak ones near nominal (condition " +
                           format_fixed(c.condition_number_with_prior, 0) + " with it)"
                     : "; a prior (the default) or a smaller --model keeps them from running away"));
  std::string far, loose;
  for (const KinematicParameter& p : c.parameters) {
    if (p.status != ParameterStatus::Free || p.unit == "deg/m" || p.name.rfind("base.", 0) == 0)
      continue;
    // The bounds are the prior's, or its defaults where it is off.
    const KinematicPrior d;
    const double bound = p.prior_sigma > 0 ? p.prior_sigma
                         : p.name.rfind("tool.", 0) == 0 ? d.tool_mm
                         : p.unit == "mm"                ? d.length_mm
                         : p.name.find("theta0") != std::string::npos ? d.joint_offset_deg
                                                                      : d.angle_deg;
    const double dev = p.value - p.prior_centre;
    if (std::abs(dev) > 3 * bound)
      far += (far.empty() ? "" : ", ") + p.name + " " + format_fixed(dev, 4) + " " + p.unit;
    if (p.uncertainty > bound)
      loose += (loose.empty() ? "" : ", ") + p.name + " +-" + format_fixed(p.uncertainty, 4) +
               " " + p.unit;
  }
  if (!far.empty())
    w.push_back("beyond 3 prior sigmas from the nominal robot (implausible for a sound robot; "
                "an overfit, or the wrong nominal model?): " + far);
  if (!loose.empty())
    w.push_back("determined more loosely than a prior sigma (the data do not fix them): " + loose);
  return w;
}

KinematicModelChoice select_kinematic_model(const RobotModel& nominal,
                                            const std::vector<Joints>& q,
                                            const Eigen::Matrix3Xd& measured,
                                            const std::vector<std::size_t>& group, int folds,
                                            std::uint64_t seed, const KinematicSettings& settings,
                                            const std::vector<double>* temperature) {
  KinematicModelChoice choice;
  for (const KinematicModel m : {KinematicModel::Base, KinematicModel::JointOffsets,
                                 KinematicModel::Lengths, KinematicModel::Full}) {
    KinematicSettings s = settings;
    s.model = m;
    if (m == KinematicModel::Base) s.compliance = s.thermal = false;
    choice.models.push_back(m);
    choice.held_out.push_back(cross_validate_kinematics(nominal, q, measured, group, folds, seed,
                                                        s, s.thermal ? temperature : nullptr));
    if (choice.held_out.back().held_out.mean < choice.held_out[choice.chosen].held_out.mean)
      choice.chosen = choice.models.size() - 1;
  }
  return choice;
}

std::string refit_name(Refit r) {
  switch (r) {
    case Refit::None:
      return "none";
    case Refit::Base:
      return "base";
    case Refit::BaseAndOffset:
      return "base+offset";
  }
  return "?";
}

Refit parse_refit(const std::string& name) {
  for (const Refit r : {Refit::None, Refit::Base, Refit::BaseAndOffset})
    if (refit_name(r) == name) return r;
  throw InputError("--refit: '" + name + "' is not one of none, base, base+offset");
}

KinematicValidation validate_kinematics(const RobotModel& model, const Eigen::Isometry3d& S_T_B,
                                        const Eigen::Vector3d& tool, const RobotModel& nominal,
                                        const std::vector<Joints>& q,
                                        const Eigen::Matrix3Xd& measured, Refit refit) {
  check_input(q, measured);
  KinematicValidation v;
  v.refit = refit;
  // A base (and offset) fit of the model's geometry: its rows held, no prior needed.
  auto refitted = [&](const RobotModel& m, bool fit_tool) {
    KinematicSettings s;
    s.model = KinematicModel::Base;
    s.prior.enabled = false;
    s.fit_tool = fit_tool;
    s.tool_start = tool;
    return calibrate_kinematics(m, q, measured, s);
  };
  KinematicCalibration c;
  if (refit == Refit::None) {
    c.robot = c.nominal = model;
    c.S_T_B = S_T_B;
    c.tool = c.lever_tool = tool;
  } else {
    c = refitted(model, refit == Refit::BaseAndOffset);
  }
  v.S_T_B = c.S_T_B;
  v.tool = c.tool;
  v.predicted = predict_points(c, q);
  v.error = summarize_residuals(measured, v.predicted);
  const KinematicCalibration n = refitted(nominal, true);
  v.predicted_nominal = predict_points(n, q);
  v.nominal = summarize_residuals(measured, v.predicted_nominal);
  return v;
}

KinematicPrior parse_kinematic_prior(const std::string& spec) {
  KinematicPrior p;
  if (spec == "default") return p;
  if (spec == "none") {
    p.enabled = false;
    return p;
  }
  const std::vector<std::string> v = split_list(spec);
  if (v.size() != 4)
    throw InputError("{prior} '" + spec.substr(0, 80) +
                     "': expected none, default or LENGTH_MM,ANGLE_DEG,OFFSET_DEG,TOOL_MM");
  TextFormat f;
  f.decimal = Decimal::Point;
  double* fields[4] = {&p.length_mm, &p.angle_deg, &p.joint_offset_deg, &p.tool_mm};
  const char* names[4] = {"LENGTH_MM", "ANGLE_DEG", "OFFSET_DEG", "TOOL_MM"};
  for (int k = 0; k < 4; ++k)
    *fields[k] = parse_number(v[static_cast<std::size_t>(k)], f, "{prior}", 0, names[k]);
  p.validate();
  return p;
}

}  // namespace coreg
