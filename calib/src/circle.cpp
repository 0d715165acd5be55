#include "coreg/calib/circle.hpp"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <unsupported/Eigen/NonLinearOptimization>

#include "coreg/core/error.hpp"
#include "coreg/io/text_table.hpp"

namespace coreg {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

void basis(const Eigen::Vector3d& n, Eigen::Vector3d& e1, Eigen::Vector3d& e2) {
  e1 = n.unitOrthogonal();
  e2 = n.cross(e1);
}

// Parameters x = (centre, tilt a, tilt b, radius); normal = normalize(n0 + a e1 + b e2).
// Residuals per point: the distance from the circle's plane and from its rim in the plane.
struct CircleResiduals {
  using Scalar = double;
  enum { InputsAtCompileTime = Eigen::Dynamic, ValuesAtCompileTime = Eigen::Dynamic };
  using InputType = Eigen::VectorXd;
  using ValueType = Eigen::VectorXd;
  using JacobianType = Eigen::MatrixXd;
  const Eigen::Matrix3Xd* p = nullptr;
  Eigen::Vector3d n0, e1, e2;
  int inputs() const { return 6; }
  int values() const { return static_cast<int>(2 * p->cols()); }
  Eigen::Vector3d normal(const Eigen::VectorXd& x) const {
    return (n0 + x[3] * e1 + x[4] * e2).normalized();
  }
  int operator()(const Eigen::VectorXd& x, Eigen::VectorXd& f) const {
    const Eigen::Vector3d c = x.head<3>(), n = normal(x);
    for (Eigen::Index i = 0; i < p->cols(); ++i) {
      const Eigen::Vector3d d = p->col(i) - c;
      const double h = d.dot(n);
      f[2 * i] = h;
      f[2 * i + 1] = (d - h * n).norm() - x[5];
    }
    return 0;
  }
  // Central differences at fixed steps (mm, rad): relative steps would vanish for the tilts,
  // which start at 0, and spoil the Jacobian the covariance comes from.
  int df(const Eigen::VectorXd& x, Eigen::MatrixXd& J) const {
    const double h = 1e-6;
    Eigen::VectorXd fa(values()), fb(values());
    for (int k = 0; k < 6; ++k) {
      Eigen::VectorXd a = x, b = x;
      a[k] += h;
      b[k] -= h;
      (*this)(a, fa);
      (*this)(b, fb);
      J.col(k) = (fa - fb) / (2 * h);
    }
    return 0;
  }
};

}  // namespace

CircleFit fit_circle(const Eigen::Matrix3Xd& p, const std::string& what) {
  const Eigen::Index n = p.cols();
  if (n < 3)
    throw NoResultError(what + ": " + std::to_string(n) + " points: a circle needs at least 3");
  if (!p.allFinite()) throw InputError(what + ": a coordinate is not finite");
  const Eigen::Vector3d m = p.rowwise().mean();
  const Eigen::Matrix3Xd q = p.colwise() - m;
  const Eigen::JacobiSVD<Eigen::Matrix3Xd> svd(q, Eigen::ComputeFullU);
  const Eigen::Vector3d s = svd.singularValues();
  if (s[0] <= 1e-9 * std::sqrt(static_cast<double>(n)))
    throw NoResultError(what + ": the points coincide: no circle");
  if (s[1] <= 1e-6 * s[0]) throw NoResultError(what + ": the points lie on a line: no circle");
  CircleResiduals fn;
  fn.p = &p;
  fn.n0 = svd.matrixU().col(2);
  basis(fn.n0, fn.e1, fn.e2);
  // Kasa: a^2 + b^2 + D a + E b + F = 0 in the plane.
  Eigen::MatrixXd A(n, 3);
  Eigen::VectorXd rhs(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double a = q.col(i).dot(fn.e1), b = q.col(i).dot(fn.e2);
    A(i, 0) = a, A(i, 1) = b, A(i, 2) = 1;
    rhs[i] = -(a * a + b * b);
  }
  const Eigen::Vector3d def = A.colPivHouseholderQr().solve(rhs);
  const double ca = -def[0] / 2, cb = -def[1] / 2;
  Eigen::VectorXd x(6);
  x.head<3>() = m + ca * fn.e1 + cb * fn.e2;
  x[3] = x[4] = 0;
  x[5] = std::sqrt(std::max(0.0, ca * ca + cb * cb - def[2]));
  Eigen::LevenbergMarquardt<CircleResiduals> lm(fn);
  lm.parameters.xtol = 1e-15;
  lm.parameters.ftol = 1e-15;
  lm.parameters.maxfev = 2000;
  const Eigen::LevenbergMarquardtSpace::Status status = lm.minimize(x);
  if (status == Eigen::LevenbergMarquardtSpace::TooManyFunctionEvaluation ||
      status == Eigen::LevenbergMarquardtSpace::ImproperInputParameters || !x.allFinite())
    throw NoResultError(what + ": the circle fit did not converge (Levenberg-Marquardt status " +
                     std::to_string(static_cast<int>(status)) + " after " +
                     std::to_string(lm.nfev) + " evaluations)");
  CircleFit c;
  c.n = static_cast<std::size_t>(n);
  c.centre = x.head<3>();
  c.normal = fn.normal(x);
  c.radius = x[5];
  c.iterations = static_cast<int>(lm.iter);
  Eigen::VectorXd f(2 * n);
  fn(x, f);
  double ssr = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double d2 = f[2 * i] * f[2 * i] + f[2 * i + 1] * f[2 * i + 1];
    ssr += d2;
    c.max_mm = std::max(c.max_mm, std::sqrt(d2));
  }
  c.rms_mm = std::sqrt(ssr / static_cast<double>(n));
  // The arc: 360 deg less the largest angular gap between neighbouring points.
  Eigen::Vector3d e1, e2;
  basis(c.normal, e1, e2);
  std::vector<double> ang;
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Vector3d d = p.col(i) - c.centre;
    ang.push_back(std::atan2(d.dot(e2), d.dot(e1)));
  }
  std::sort(ang.begin(), ang.end());
  double gap = ang.front() + 2 * kPi - ang.back();
  for (std::size_t i = 1; i < ang.size(); ++i) gap = std::max(gap, ang[i] - ang[i - 1]);
  c.arc_deg = (2 * kPi - gap) / kDeg;
  if (c.arc_deg < 10)
    throw NoResultError(what + ": the points span an arc of " + std::to_string(c.arc_deg) +
                     " deg: at least 10 deg are needed (30 and more for a reliable axis)");
  c.short_arc = c.arc_deg < 30;
  // Covariance at the solution: sigma^2 (J^T J)^-1 with 2N - 6 degrees of freedom.
  if (2 * n > 6) {
    Eigen::MatrixXd J(2 * n, 6);
    fn.df(x, J);
    const double sigma2 = ssr / static_cast<double>(2 * n - 6);
    const Eigen::MatrixXd cov = sigma2 * (J.transpose() * J).inverse();
    c.centre_u = cov.diagonal().head<3>().cwiseSqrt();
    c.radius_u = std::sqrt(cov(5, 5));
    c.normal_u_deg = std::sqrt(cov(3, 3) + cov(4, 4)) / kDeg;
  }
  return c;
}

void orient_by_angles(CircleFit& c, const Eigen::Matrix3Xd& p, const std::vector<double>& q,
                      const std::string& what) {
  if (q.size() != static_cast<std::size_t>(p.cols()))
    throw InputError(what + ": one joint angle per point is needed");
  Eigen::Vector3d e1, e2;
  basis(c.normal, e1, e2);
  // Phase of each point about the normal against the joint angle: the slope's sign orients it.
  double sum = 0, turned = 0;
  for (Eigen::Index i = 1; i < p.cols(); ++i) {
    const Eigen::Vector3d a = p.col(i - 1) - c.centre, b = p.col(i) - c.centre;
    const double dphi = std::atan2(c.normal.dot(a.cross(b)), a.dot(b));
    const double dq = (q[static_cast<std::size_t>(i)] - q[static_cast<std::size_t>(i - 1)]) * kDeg;
    sum += dphi * dq;
    turned += std::abs(dq);
    if (std::abs(std::abs(dphi) - std::abs(dq)) > 0.05 * std::abs(dq) + 0.01)
      throw InputError(
          what + ": point " + std::to_string(i + 1) + " turned by " +
          std::to_string(std::abs(dphi) / kDeg) + " deg about the fitted axis, its joint by " +
          std::to_string(std::abs(dq) / kDeg) + " deg: the angles do not follow the points");
  }
  if (!(turned > 0)) throw NoResultError(what + ": the joint angles do not change");
  if (sum < 0) c.normal = -c.normal;
}

CommonPerpendicular common_perpendicular(const Line3& a, const Line3& b) {
  CommonPerpendicular r;
  const Eigen::Vector3d da = a.direction.normalized(), db = b.direction.normalized();
  const Eigen::Vector3d w = a.point - b.point;
  const double c = da.dot(db), d = da.dot(w), e = db.dot(w);
  const double den = 1 - c * c;
  r.angle_deg = std::acos(std::clamp(std::abs(c), 0.0, 1.0)) / kDeg;
  r.near_parallel = r.angle_deg < 1.0;
  double ta = 0, tb = e;
  if (den > 1e-18) {
    ta = (c * e - d) / den;
    tb = (e - c * d) / den;
  }
  r.on_a = a.point + ta * da;
  r.on_b = b.point + tb * db;
  r.distance = (r.on_a - r.on_b).norm();
  return r;
}

Eigen::Isometry3d frame_from_axes(const Line3& a, const Line3& b) {
  const CommonPerpendicular cp = common_perpendicular(a, b);
  const Eigen::Vector3d z = a.direction.normalized();
  const Eigen::Vector3d y = (b.direction - b.direction.dot(z) * z).normalized();
  Eigen::Isometry3d F = Eigen::Isometry3d::Identity();
  F.linear().col(0) = y.cross(z);
  F.linear().col(1) = y;
  F.linear().col(2) = z;
  F.translation() = cp.on_a;
  return F;
}

BaseCalibration calibrate_base(const RobotModel& model, const Eigen::Matrix3Xd& a1p,
                               const std::vector<double>& a1q, const Eigen::Matrix3Xd& a2p,
                               const std::vector<double>& a2q, double a1_during_a2,
                               const std::string& what) {
  BaseCalibration r;
  r.a1 = fit_circle(a1p, what + ": A1 sweep");
  r.a2 = fit_circle(a2p, what + ": A2 sweep");
  orient_by_angles(r.a1, a1p, a1q, what + ": A1 sweep");
  orient_by_angles(r.a2, a2p, a2q, what + ": A2 sweep");
  // A joint turning by +q turns its link by sign * q about its DH z axis.
  const Line3 m1{r.a1.centre, model.rows[0].sign * r.a1.normal};
  const Line3 m2{r.a2.centre, model.rows[1].sign * r.a2.normal};
  Joints q = Joints::Zero();
  q[0] = a1_during_a2;
  const JointAxes ax = joint_axes(model, q);
  const Line3 n1{ax.point[0], ax.direction[0]}, n2{ax.point[1], ax.direction[1]};
  r.perpendicular = common_perpendicular(m1, m2);
  const CommonPerpendicular np = common_perpendicular(n1, n2);
  r.perpendicular_nominal_mm = np.distance;
  r.axis_angle_deg = r.perpendicular.angle_deg;
  r.axis_angle_nominal_deg = np.angle_deg;
  if (r.perpendicular.near_parallel || np.near_parallel)
    throw NoResultError(what + ": A1 and A2 are within 1 deg of parallel: they give no frame");
  r.S_T_B = frame_from_axes(m1, m2) * frame_from_axes(n1, n2).inverse();
  return r;
}

ReflectorCalibration calibrate_reflector(const RobotModel& model, const Eigen::Matrix3Xd& p,
                                         const Joints& q, int joint, const std::string& what) {
  if (joint < 1 || joint > 6) throw InputError(what + ": joint must be 1..6");
  ReflectorCalibration r;
  r.circle = fit_circle(p, what);
  const JointAxes ax = joint_axes(model, q);
  const auto j = static_cast<std::size_t>(joint - 1);
  const Eigen::Vector3d f = ax.flange.translation() - ax.point[j];
  r.axis_to_flange_mm = (f - f.dot(ax.direction[j]) * ax.direction[j]).norm();
  r.offset_mm = r.circle.radius - r.axis_to_flange_mm;
  return r;
}

Posedness base_posedness(const BaseCalibration& b, const PosednessPolicy& policy) {
  Posedness p;
  p.n = b.a1.n + b.a2.n;
  p.extent = std::min(b.a1.radius, b.a2.radius);
  p.rotation_deg = std::max(b.a1.normal_u_deg, b.a2.normal_u_deg);
  p.translation = std::max(b.a1.centre_u.norm(), b.a2.centre_u.norm());
  p.sigma_fit = p.sigma = std::max(b.a1.rms_mm, b.a2.rms_mm);
  p.max_rotation_deg = policy.max_rotation_deg;
  p.max_translation =
      policy.max_translation > 0 ? policy.max_translation : policy.translation_share * p.extent;
  p.ill_conditioned =
      !(p.rotation_deg <= p.max_rotation_deg) || !(p.translation <= p.max_translation);
  if (p.ill_conditioned)
    p.message = "ill-conditioned: the A1 and A2 circles fix the base's axes only to +-" +
                format_fixed(p.rotation_deg, 4) + " deg (tolerance " +
                format_number(p.max_rotation_deg) + " deg) and its origin to +-" +
                format_fixed(p.translation, 4) + " mm (tolerance " +
                format_fixed(p.max_translation, 4) + " mm), 1 sigma: arcs of " +
                format_fixed(b.a1.arc_deg, 1) + " and " + format_fixed(b.a2.arc_deg, 1) +
                " deg, rms " + format_fixed(b.a1.rms_mm, 4) + " and " +
                format_fixed(b.a2.rms_mm, 4) + " mm";
  return p;
}

}  // namespace coreg
