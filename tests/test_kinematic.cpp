// Kinematic calibration (issue 8): noise-free recovery of every identifiable parameter, the
// identifiability analysis against the redundancies that the geometry implies, and held-out
// accuracy on the Fraunhofer IPA UR10 measured by a laser tracker.
#include <unistd.h>

#include <array>
#include <filesystem>
#include <fstream>
#include <map>
#include <numeric>
#include <random>

#include "coreg/calib/kinematic.hpp"
#include "coreg/io/text_table.hpp"
#include "coreg/io/transform_file.hpp"
#include "support/cli.hpp"
#include "support/support.hpp"

namespace coreg {
namespace {
namespace fs = std::filesystem;
namespace ki = kinematic_index;

constexpr double kDeg = 3.14159265358979323846 / 180.0;

struct Data {
  std::vector<Joints> q;
  Eigen::Matrix3Xd p;
};

// Random configurations within the limits, measured exactly through a perturbed "true" robot, a
// base pose and a point offset.
Data synthetic(const RobotModel& truth, const Eigen::Isometry3d& S_T_B, const Eigen::Vector3d& u,
               std::size_t n, std::mt19937_64& g) {
  Data d;
  d.p.resize(3, static_cast<Eigen::Index>(n));
  for (std::size_t i = 0; i < n; ++i) {
    Joints q;
    for (int k = 0; k < 6; ++k) {
      const DhRow& r = truth.rows[static_cast<std::size_t>(k)];
      q[k] = test::uniform(g, std::max(r.min_deg, -170.0), std::min(r.max_deg, 170.0));
    }
    d.q.push_back(q);
    d.p.col(static_cast<Eigen::Index>(i)) = S_T_B * (forward_kinematics(truth, q) * u);
  }
  return d;
}

const KinematicParameter& param(const KinematicCalibration& c, const std::string& name) {
  for (const auto& p : c.parameters)
    if (p.name == name) return p;
  throw std::runtime_error("no parameter " + name);
}

// Noise-free data with only geometric errors: every parameter the analysis keeps is recovered to
// 1e-6 (mm, deg), the residual vanishes, and the redundancies are those of the geometry.
TEST(KinematicCalibration, NoiseFreeDataGiveEveryIdentifiableParameterBack) {
  for (const std::string robot : {"ur10", "kr6-r900-sixx"}) {
    const RobotModel nominal = robot_preset(robot);
    std::mt19937_64 g(robot == "ur10" ? 11 : 12);
    const Eigen::Isometry3d S_T_B =
        Eigen::Translation3d(2000, -1500, 300) *
        Eigen::AngleAxisd(2.5, Eigen::Vector3d(0.1, 0.2, 1).normalized());
    const Eigen::Vector3d u(3, -2, 110);
    // Which parameters are identifiable: the analysis on the nominal robot.
    Data probe = synthetic(nominal, S_T_B, u, 300, g);
    KinematicSettings s;
    s.tool_start = Eigen::Vector3d(0, 0, 100);
    const KinematicCalibration plain = calibrate_kinematics(nominal, probe.q, probe.p, s);
    EXPECT_LT(plain.fit.max, 1e-9) << robot;  // the nominal robot is its own best model
    // Perturb only those, so that the truth lies in the identified model.
    RobotModel truth = nominal;
    std::map<std::string, double> want;
    for (int j = 0; j < 6; ++j) {
      DhRow& r = truth.rows[static_cast<std::size_t>(j)];
      const char* dh[] = {"a", "alpha", "d", "theta0", "beta"};
      for (int k = 0; k < ki::kPerJoint; ++k) {
        const std::string name = "J" + std::to_string(j + 1) + "." + dh[k];
        if (param(plain, name).status != ParameterStatus::Free) continue;
        const double v = test::uniform(g, -1, 1) * ((k == 0 || k == 2) ? 0.8 : 0.05);
        want[name] = v;
        double* field[] = {&r.a_mm, &r.alpha_deg, &r.d_mm, &r.theta0_deg, &r.beta_deg};
        *field[k] += v;
      }
    }
    const Data d = synthetic(truth, S_T_B, u, 300, g);
    const KinematicCalibration c = calibrate_kinematics(nominal, d.q, d.p, s);
    EXPECT_TRUE(c.converged) << c.termination;
    EXPECT_GT(c.start.mean, 0.3) << robot;
    EXPECT_LT(c.fit.max, 1e-7) << robot;
    for (const auto& [name, v] : want)
      EXPECT_NEAR(param(c, name).value, v, 1e-6) << robot << " " << name;
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(c.tool[k], u[k], 1e-6) << robot;
    EXPECT_TRUE(test::near_transform(c.S_T_B, S_T_B, 1e-9, 1e-6)) << robot;
    // The calibrated model, through coreg's forward kinematics, predicts the points.
    EXPECT_LT((predict_points(c, d.q) - d.p).colwise().norm().maxCoeff(), 1e-7) << robot;
    // What the geometry makes redundant with a position-only measurement: the first joint's
    // offset and length (and with the modified convention its row's a and alpha, which place
    // the first axis) are the base's; the last joint's zero offset and length (and with the
    // standard convention its a and alpha, which come after the last axis) move the point as
    // the offset does.
    std::vector<std::string> redundant = {"J1.theta0", "J1.d", "J6.theta0", "J6.d"};
    for (const char* n : {"J1.a", "J1.alpha", "J6.a", "J6.alpha"})
      if ((n[1] == '1') == (nominal.convention == DhConvention::Modified)) redundant.push_back(n);
    for (const std::string& name : redundant)
      EXPECT_EQ(param(c, name).status, ParameterStatus::Redundant) << robot << " " << name;
    EXPECT_EQ(param(c, "J2.theta0").status, ParameterStatus::Free) << robot;
    std::cerr << robot << ": " << c.n_free << " free parameters, condition " << c.condition_number
              << ", " << c.iterations << " iterations\n";
    for (const auto& p : c.parameters)
      if (p.status != ParameterStatus::Free && p.why.rfind("not modelled", 0) != 0)
        std::cerr << "  " << p.name << ": " << status_name(p.status) << ", " << p.why << "\n";
  }
}

// Noise-free data from a robot with geometric errors, joint compliance under gravity and a
// thermal drift and scale, the deflections written out here from their definition (each joint
// turned by c_tip x the lever of the point's weight about its axis + c_link x that of the next
// axis point; the point moved by k dT + s dT (R p_B)): every identifiable term back to 1e-6.
TEST(KinematicCalibration, NoiseFreeComplianceAndThermalTermsComeBack) {
  for (const std::string robot : {"ur10", "kr6-r900-sixx"}) {
    const RobotModel nominal = robot_preset(robot);
    std::mt19937_64 g(robot == "ur10" ? 21 : 22);
    const Eigen::Isometry3d S_T_B =
        Eigen::Translation3d(1800, 900, -200) * Eigen::AngleAxisd(-1.2, Eigen::Vector3d::UnitZ());
    const Eigen::Vector3d u(2, 1, 95);
    KinematicSettings s;
    s.tool_start = u;  // the levers' point
    s.compliance = s.thermal = true;
    Data probe = synthetic(nominal, S_T_B, u, 400, g);
    std::vector<double> temp;
    for (std::size_t i = 0; i < probe.q.size(); ++i) temp.push_back(test::uniform(g, 20, 26));
    const KinematicCalibration plain = calibrate_kinematics(nominal, probe.q, probe.p, s, &temp);
    // The truth: a geometric error and every free compliance and thermal term.
    RobotModel truth = nominal;
    truth.rows[2].a_mm += 0.5;
    truth.rows[1].theta0_deg -= 0.02;
    std::map<std::string, double> want;  // in the parameters' units
    std::array<double, 12> c{};          // rad per m
    for (int j = 0; j < 6; ++j)
      for (int k = 0; k < 2; ++k) {
        const std::string name =
            "J" + std::to_string(j + 1) + (k == 0 ? ".compliance_tip" : ".compliance_link");
        if (param(plain, name).status != ParameterStatus::Free) continue;
        want[name] = test::uniform(g, -0.1, 0.1);
        c[static_cast<std::size_t>(2 * j + k)] = want[name] * kDeg;
      }
    const Eigen::Vector3d drift(0.05, -0.03, 0.08);  // mm/K
    const double scale = 20e-6;                      // per K
    for (int k = 0; k < 3; ++k) want[std::string("thermal.") + "xyz"[k]] = drift[k];
    want["thermal.scale"] = scale * 1e6;
    double mean_t = 0;
    for (const double t : temp) mean_t += t / static_cast<double>(temp.size());
    Data d = probe;
    for (std::size_t i = 0; i < d.q.size(); ++i) {
      const JointAxes ax = joint_axes(nominal, d.q[i]);
      const Eigen::Vector3d tip = ax.flange * u, down(0, 0, -1);
      Joints q = d.q[i];
      for (std::size_t j = 0; j < 6; ++j) {
        const Eigen::Vector3d next = j < 5 ? ax.point[j + 1] : ax.flange.translation();
        const double lt = ax.direction[j].dot((tip - ax.point[j]).cross(down)) / 1000;
        const double ll = ax.direction[j].dot((next - ax.point[j]).cross(down)) / 1000;
        q[static_cast<Eigen::Index>(j)] +=
            nominal.rows[j].sign * (c[2 * j] * lt + c[2 * j + 1] * ll) / kDeg;
      }
      const double dT = temp[i] - mean_t;
      const Eigen::Vector3d pb = forward_kinematics(truth, q) * u;
      d.p.col(static_cast<Eigen::Index>(i)) =
          (1 + scale * dT) * (S_T_B.linear() * pb) + S_T_B.translation() + drift * dT;
    }
    const KinematicCalibration fit = calibrate_kinematics(nominal, d.q, d.p, s, &temp);
    EXPECT_TRUE(fit.converged) << robot << " " << fit.termination;
    EXPECT_LT(fit.fit.max, 1e-7) << robot;
    EXPECT_NEAR(fit.reference_temperature, mean_t, 1e-12);
    for (const auto& [name, v] : want)
      EXPECT_NEAR(param(fit, name).value, v, 1e-6) << robot << " " << name;
    EXPECT_LT((predict_points(fit, d.q, &temp) - d.p).colwise().norm().maxCoeff(), 1e-7) << robot;
    // A lever that is zero by the geometry (a vertical first axis, a point on the axis) is
    // found so, not fitted to round-off.
    EXPECT_EQ(param(fit, "J1.compliance_tip").status, ParameterStatus::Redundant) << robot;
    EXPECT_EQ(param(fit, "J1.compliance_tip").why, "does not move the measured point");
    EXPECT_GE(want.size(), 8u) << robot;
    // Held-out predictions do not depend on how many folds are fitted at a time.
    std::vector<std::size_t> group(d.q.size());
    for (std::size_t i = 0; i < group.size(); ++i) group[i] = i / 3;
    Data noisy = d;
    for (Eigen::Index i = 0; i < noisy.p.size(); ++i)
      noisy.p.data()[i] += test::uniform(g, -0.05, 0.05);
    KinematicSettings one = s, two = s;
    one.threads = 1;
    two.threads = 2;
    const KinematicCrossValidation a =
        cross_validate_kinematics(nominal, noisy.q, noisy.p, group, 4, 3, one, &temp);
    const KinematicCrossValidation b =
        cross_validate_kinematics(nominal, noisy.q, noisy.p, group, 4, 3, two, &temp);
    EXPECT_EQ(a.fold, b.fold);
    EXPECT_EQ(a.predicted, b.predicted) << robot;
    EXPECT_EQ(a.held_out.mean, b.held_out.mean) << robot;
    std::cerr << robot << ": " << want.size() - 4 << " compliance terms free, " << fit.n_free
              << " parameters, condition " << fit.condition_number << "\n";
  }
}

// The IPA UR10 (../shared/datasets/ipa-ur10): 5 folds by commanded position; the held-out mean
// error after the full calibration is at most 0.42 mm and at most 0.55 of the base + offset
// fit's (issue 8; a scipy fit of 23 geometric parameters reached 0.40 against 0.75 mm).
const std::string kIpa = std::string(COREG_SHARED_DATASETS) + "/ipa-ur10/measurements_grid.csv";

// Series A of the IPA UR10: joints (deg), temperatures, measured points (mm) and each row's
// commanded position (its group for folds by position).
struct Ipa {
  std::vector<Joints> q;
  std::vector<double> temperature;
  Eigen::Matrix3Xd P;
  std::vector<std::size_t> group;
  std::size_t groups = 0;
};

Ipa read_ipa() {
  std::ifstream in(kIpa);
  std::string line;
  std::getline(in, line);
  const auto header = test::split_fields(line, ';');
  auto col = [&](const std::string& name) {
    return static_cast<std::size_t>(std::find(header.begin(), header.end(), name) - header.begin());
  };
  const std::size_t gx = col("Goal x"), j1 = col("shoulder_pan_joint"), mx = col("measurement_x"),
                    tc = col("measurement_temperature");
  Ipa d;
  std::vector<Eigen::Vector3d> p;
  std::map<std::string, std::size_t> groups;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    const auto f = test::split_fields(line, ';');
    Joints qi;
    for (int k = 0; k < 6; ++k)
      qi[k] = test::comma_number(f[j1 + static_cast<std::size_t>(k)]) / kDeg;
    d.q.push_back(qi);
    d.temperature.push_back(test::comma_number(f[tc]));
    p.emplace_back(test::comma_number(f[mx]), test::comma_number(f[mx + 1]),
                   test::comma_number(f[mx + 2]));
    const std::string key = f[gx] + ";" + f[gx + 1] + ";" + f[gx + 2];
    d.group.push_back(groups.emplace(key, groups.size()).first->second);
  }
  d.groups = groups.size();
  d.P.resize(3, static_cast<Eigen::Index>(p.size()));
  for (std::size_t i = 0; i < p.size(); ++i) d.P.col(static_cast<Eigen::Index>(i)) = p[i];
  return d;
}

TEST(KinematicCalibration, IpaUr10HeldOutErrorHalvesWithTheGeometricModel) {
  if (!fs::exists(kIpa))
    GTEST_SKIP() << "skipped: " << kIpa << " is missing (../shared/datasets not present)";
  const Ipa ipa = read_ipa();
  const std::vector<Joints>& q = ipa.q;
  const std::vector<double>& temperature = ipa.temperature;
  const std::vector<std::size_t>& group = ipa.group;
  const Eigen::Matrix3Xd& P = ipa.P;
  ASSERT_EQ(q.size(), 11911u);
  EXPECT_EQ(ipa.groups, 619u);
  const RobotModel ur10 = robot_preset("ur10");
  KinematicSettings s;
  s.tool_start = Eigen::Vector3d(0, 0, 100);
  KinematicSettings base = s;
  base.model = KinematicModel::Base;
  const KinematicCrossValidation full = cross_validate_kinematics(ur10, q, P, group, 5, 1, s);
  const KinematicCrossValidation rigid = cross_validate_kinematics(ur10, q, P, group, 5, 1, base);
  // Beyond the geometry, on the same folds: joint compliance under gravity, and thermal drift and
  // scale on the recorded temperature (22.9 to 23.7 deg C over 12.4 h). Compliance buys 4.5 %
  // held-out (0.401 -> 0.383 mm); the thermal terms about 0.001 mm (0.383 -> 0.381) and their
  // scale comes out at an unphysical ~380 ppm/K: what the temperature tracks is a slow drift,
  // which a linear temperature term takes up only in part. Each term must not make the held-out
  // error worse, and compliance must buy at least 3 %.
  KinematicSettings comp = s;
  comp.compliance = true;
  KinematicSettings both = comp;
  both.thermal = true;
  const KinematicCrossValidation with_c = cross_validate_kinematics(ur10, q, P, group, 5, 1, comp);
  const KinematicCrossValidation with_ct =
      cross_validate_kinematics(ur10, q, P, group, 5, 1, both, &temperature);
  std::cerr << "held-out mean with compliance " << with_c.held_out.mean << " mm (rms "
            << with_c.held_out.rms << "), with compliance and thermal terms "
            << with_ct.held_out.mean << " mm (rms " << with_ct.held_out.rms << ")\n";
  EXPECT_TRUE(with_c.all_converged && with_ct.all_converged);
  EXPECT_LE(with_c.held_out.mean, 0.97 * full.held_out.mean);
  EXPECT_LE(with_ct.held_out.mean, with_c.held_out.mean);
  // The prior (on by default) costs nothing where the data are rich: as plain least squares.
  EXPECT_LE(with_c.held_out.mean, 0.383);
  std::cerr << "IPA UR10, 5 folds by position: held-out mean " << full.held_out.mean << " mm (rms "
            << full.held_out.rms << ", max " << full.held_out.max << "), base + offset "
            << rigid.held_out.mean << " mm (rms " << rigid.held_out.rms << ", max "
            << rigid.held_out.max << ")\n";
  EXPECT_TRUE(full.all_converged);
  EXPECT_EQ(full.held_out.n, q.size());
  EXPECT_LE(full.held_out.mean, 0.401);
  EXPECT_LE(full.held_out.mean, 0.55 * rigid.held_out.mean);
  const KinematicCalibration c = calibrate_kinematics(ur10, q, P, s);
  std::cerr << "all points: " << c.n_free << " free, condition " << c.condition_number
            << ", fit mean " << c.fit.mean << " mm, " << c.iterations << " iterations\n";
  for (const auto& pr : c.parameters)
    std::cerr << "  " << pr.name << " " << pr.value << " +- " << pr.uncertainty << " " << pr.unit
              << " " << status_name(pr.status) << " " << pr.why << "\n";
}

// Configurations in a small region of the joint space (each joint within +-`span` deg of q0),
// measured through `truth` with Gaussian noise.
Data compact(const RobotModel& truth, const Eigen::Isometry3d& S_T_B, const Eigen::Vector3d& u,
             const Joints& q0, double span, double noise, std::size_t n, std::mt19937_64& g) {
  std::normal_distribution<double> N(0, noise);
  Data d;
  d.p.resize(3, static_cast<Eigen::Index>(n));
  for (std::size_t i = 0; i < n; ++i) {
    Joints q = q0;
    for (int k = 0; k < 6; ++k) q[k] += test::uniform(g, -span, span);
    d.q.push_back(q);
    d.p.col(static_cast<Eigen::Index>(i)) =
        S_T_B * (forward_kinematics(truth, q) * u) + Eigen::Vector3d(N(g), N(g), N(g));
  }
  return d;
}

// Data from a small region leave some combinations of parameters free: plain least squares lets
// them run far from any real robot, and its model predicts the rest of the workspace badly; the
// prior keeps them near nominal, says which it determined, and predicts the workspace better.
TEST(KinematicCalibration, ThePriorHoldsWhatTheDataDoNotDetermine) {
  const RobotModel nominal = robot_preset("kr6-r900-sixx");
  RobotModel truth = nominal;
  const double da[6] = {0.3, -0.5, 0.4, 0.2, -0.3, 0.1}, dt[6] = {0.02, -0.03, 0.04, 0, 0.05, 0};
  for (std::size_t j = 0; j < 6; ++j) {
    truth.rows[j].a_mm += da[j];
    truth.rows[j].d_mm -= 0.5 * da[j];
    truth.rows[j].theta0_deg += dt[j];
  }
  std::mt19937_64 g(21);
  const Eigen::Isometry3d S_T_B =
      Eigen::Translation3d(1800, -300, -200) * Eigen::AngleAxisd(2.9, Eigen::Vector3d::UnitZ());
  const Eigen::Vector3d u(0, 0, 37);
  Joints q0;
  q0 << 10, -80, 80, 20, 40, 30;
  const Data few = compact(truth, S_T_B, u, q0, 6, 0.02, 150, g);
  const Data wide = synthetic(truth, S_T_B, u, 400, g);
  KinematicSettings with;
  with.tool_start = Eigen::Vector3d(0, 0, 37);
  KinematicSettings without = with;
  without.prior.enabled = false;
  const KinematicCalibration a = calibrate_kinematics(nominal, few.q, few.p, with);
  const KinematicCalibration b = calibrate_kinematics(nominal, few.q, few.p, without);
  auto worst_deviation = [](const KinematicCalibration& c) {
    double w = 0;  // in prior sigmas, over the DH deltas
    for (const auto& p : c.parameters)
      if (p.status == ParameterStatus::Free && p.name[0] == 'J' && p.unit != "deg/m")
        w = std::max(w, std::abs(p.value) / (p.unit == "mm" ? 1.0 : 0.1));
    return w;
  };
  std::cerr << "compact data: condition " << b.condition_number << ", worst deviation "
            << worst_deviation(b) << " prior sigmas without the prior, " << worst_deviation(a)
            << " with it\n";
  EXPECT_GT(b.condition_number, 2000);
  EXPECT_GT(worst_deviation(b), 3 * worst_deviation(a));
  EXPECT_LT(worst_deviation(a), 1);
  int by_prior = 0;
  for (const auto& p : a.parameters) {
    if (p.status != ParameterStatus::Free || p.prior_sigma == 0) continue;
    EXPECT_LE(p.uncertainty, p.prior_sigma * (1 + 1e-9)) << p.name;  // the posterior is tighter
    by_prior += p.by_data ? 0 : 1;
  }
  EXPECT_GT(by_prior, 0);
  // The warnings name what the data leave loose without the prior.
  const auto warnings = calibration_warnings(b);
  ASSERT_GE(warnings.size(), 2u);
  EXPECT_EQ(warnings[0].rfind("condition number ", 0), 0u) << warnings[0];
  EXPECT_EQ(warnings.back().rfind("determined more loosely than a prior sigma", 0), 0u)
      << warnings.back();
  EXPECT_NE(warnings.back().find("J4.a +-"), std::string::npos) << warnings.back();
  // Across the workspace (the same tracker set-up: no refit) the prior's model is the better.
  const KinematicValidation va =
      validate_kinematics(a.robot, a.S_T_B, a.tool, nominal, wide.q, wide.p, Refit::None);
  const KinematicValidation vb =
      validate_kinematics(b.robot, b.S_T_B, b.tool, nominal, wide.q, wide.p, Refit::None);
  std::cerr << "the workspace: " << va.error.mean << " mm with the prior, " << vb.error.mean
            << " without, nominal (base and offset fitted there) " << va.nominal.mean << "\n";
  EXPECT_LT(va.error.mean, vb.error.mean);
}

// --model auto: each nested model cross-validated on the same folds, the lowest held-out mean
// chosen; with only zero-offset errors in the robot, base alone is not enough.
TEST(KinematicCalibration, ModelSelectionTakesTheLowestHeldOutError) {
  const RobotModel nominal = robot_preset("ur10");
  RobotModel truth = nominal;
  for (std::size_t j = 1; j < 5; ++j) truth.rows[j].theta0_deg += 0.05 * static_cast<double>(j);
  std::mt19937_64 g(4);
  const Eigen::Isometry3d S_T_B =
      Eigen::Translation3d(2000, -1500, 300) * Eigen::AngleAxisd(1.0, Eigen::Vector3d::UnitZ());
  Data d = synthetic(truth, S_T_B, Eigen::Vector3d(0, 0, 100), 200, g);
  std::normal_distribution<double> N(0, 0.02);
  for (Eigen::Index i = 0; i < d.p.cols(); ++i) d.p.col(i) += Eigen::Vector3d(N(g), N(g), N(g));
  std::vector<std::size_t> group(d.q.size());
  std::iota(group.begin(), group.end(), 0);
  KinematicSettings s;
  s.tool_start = Eigen::Vector3d(0, 0, 100);
  const KinematicModelChoice c = select_kinematic_model(nominal, d.q, d.p, group, 5, 1, s);
  ASSERT_EQ(c.models.size(), 4u);
  for (std::size_t k = 0; k < 4; ++k)
    EXPECT_GE(c.held_out[k].held_out.mean, c.held_out[c.chosen].held_out.mean);
  EXPECT_NE(c.models[c.chosen], KinematicModel::Base);
  EXPECT_GT(c.held_out[0].held_out.mean, 5 * c.held_out[c.chosen].held_out.mean);
  EXPECT_LT(c.held_out[c.chosen].held_out.mean, 0.05);  // noise 0.02 mm per axis: ~0.03
}

// Validation with each refit: another tracker set-up (the base moved) is predicted only once
// the base is refit; with the base refit the model is as good as on its own set-up.
TEST(KinematicCalibration, ValidationRefitsWhatTheSetUpChanged) {
  const RobotModel nominal = robot_preset("kr6-r900-sixx");
  RobotModel truth = nominal;
  truth.rows[2].a_mm += 0.6;
  truth.rows[1].theta0_deg -= 0.04;
  std::mt19937_64 g(8);
  const Eigen::Isometry3d A =
      Eigen::Translation3d(1500, 200, -300) * Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ());
  const Eigen::Isometry3d B =
      Eigen::Translation3d(900, -700, -250) * Eigen::AngleAxisd(-1.1, Eigen::Vector3d::UnitZ());
  const Eigen::Vector3d u(0, 0, 37);
  const Data a = synthetic(truth, A, u, 150, g), b = synthetic(truth, B, u, 150, g);
  KinematicSettings s;
  s.tool_start = Eigen::Vector3d(0, 0, 30);
  const KinematicCalibration c = calibrate_kinematics(nominal, a.q, a.p, s);
  const auto none = validate_kinematics(c.robot, c.S_T_B, c.tool, nominal, b.q, b.p, Refit::None);
  const auto base = validate_kinematics(c.robot, c.S_T_B, c.tool, nominal, b.q, b.p, Refit::Base);
  const auto both =
      validate_kinematics(c.robot, c.S_T_B, c.tool, nominal, b.q, b.p, Refit::BaseAndOffset);
  EXPECT_GT(none.error.mean, 100);  // the tracker moved by a metre
  EXPECT_LT(base.error.max, 1e-6);  // noise-free: the calibrated robot predicts exactly
  EXPECT_LT(both.error.max, 1e-6);
  EXPECT_GT(base.nominal.mean, 0.05);
  EXPECT_TRUE(test::near_transform(base.S_T_B, B, 1e-6, 1e-6));
  EXPECT_NEAR((base.tool - u).norm(), 0, 1e-6);
}

// A calibration on a few percent of the grid transfers to the rest: 5 % of the positions (about
// 600 points, chosen by position as the folds are, three seeds), calibrated with the default
// prior and validated on the other 95 % with the tracker base refit, is never worse than the
// nominal model there (base and offset fitted to those very points) and within 25 % of the
// model calibrated on all of series A. The validation of A's own model on A reproduces its
// fitting figures.
TEST(KinematicCalibration, IpaUr10HeldOutTransfersFromFivePercentOfThePositions) {
  if (!fs::exists(kIpa))
    GTEST_SKIP() << "skipped: " << kIpa << " is missing (../shared/datasets not present)";
  const Ipa ipa = read_ipa();
  const RobotModel ur10 = robot_preset("ur10");
  KinematicSettings s;
  s.tool_start = Eigen::Vector3d(0, 0, 100);
  const KinematicCalibration all = calibrate_kinematics(ur10, ipa.q, ipa.P, s);
  const KinematicValidation self =
      validate_kinematics(all.robot, all.S_T_B, all.tool, ur10, ipa.q, ipa.P, Refit::None);
  EXPECT_NEAR(self.error.mean, all.fit.mean, 1e-9);
  EXPECT_NEAR(self.error.max, all.fit.max, 1e-9);
  EXPECT_NEAR(self.nominal.mean, all.start.mean, 1e-6);  // the base + offset fit of the nominal
  for (const std::uint64_t seed : {1, 2, 3}) {
    const std::vector<int> fold = kinematic_folds(ipa.group, 20, seed);
    std::vector<Joints> qa, qb;
    std::vector<Eigen::Index> ia, ib;
    for (std::size_t i = 0; i < ipa.q.size(); ++i) {
      (fold[i] == 0 ? qa : qb).push_back(ipa.q[i]);
      (fold[i] == 0 ? ia : ib).push_back(static_cast<Eigen::Index>(i));
    }
    const Eigen::Matrix3Xd pa = ipa.P(Eigen::all, ia), pb = ipa.P(Eigen::all, ib);
    const KinematicCalibration part = calibrate_kinematics(ur10, qa, pa, s);
    const KinematicValidation v =
        validate_kinematics(part.robot, part.S_T_B, part.tool, ur10, qb, pb, Refit::Base);
    const KinematicValidation ref =
        validate_kinematics(all.robot, all.S_T_B, all.tool, ur10, qb, pb, Refit::Base);
    std::cerr << "seed " << seed << ": " << qa.size() << " points calibrate, " << qb.size()
              << " validate: " << v.error.mean << " mm (nominal " << v.nominal.mean << ", all of A "
              << ref.error.mean << "), condition " << part.condition_number << "\n";
    EXPECT_GT(qa.size(), 450u);
    EXPECT_LT(qa.size(), 750u);
    EXPECT_LE(v.error.mean, v.nominal.mean);
    EXPECT_LE(v.error.rms, v.nominal.rms);
    EXPECT_LE(v.error.mean, 1.25 * ref.error.mean);
  }
}

// calibrate validate on series A: A's own model with --refit none reproduces its fitting
// figures; the nominal preset with --refit base (no probe of its own: base and offset refit) its
// base + offset figures, 0.751 mm.
TEST(KinematicCalibration, IpaUr10HeldOutValidatesThroughTheCommand) {
  if (!fs::exists(kIpa))
    GTEST_SKIP() << "skipped: " << kIpa << " is missing (../shared/datasets not present)";
  const std::string dir =
      (fs::temp_directory_path() / ("coreg_ipa_validate_" + std::to_string(::getpid()))).string();
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string files =
      " --joints '" + kIpa + "' --measured '" + kIpa +
      "' --joint-columns shoulder_pan_joint,shoulder_lift_joint,elbow_joint,wrist_1_joint,"
      "wrist_2_joint,wrist_3_joint --joint-unit rad --measured-columns "
      "measurement_x,measurement_y,measurement_z";
  auto r = test::run(
      COREG_BINARY,
      "calibrate kinematics --robot ur10 --tool-offset 0,0,100 --json k.json -o a.json" + files,
      dir);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto k = nlohmann::json::parse(test::slurp(dir + "/k.json"));
  r = test::run(COREG_BINARY,
                "calibrate validate --robot a.json --refit none --json v.json" + files, dir);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto v = nlohmann::json::parse(test::slurp(dir + "/v.json"));
  EXPECT_NEAR(v["error"]["mean"].get<double>(), k["fit"]["calibrated"]["mean"].get<double>(), 1e-9);
  EXPECT_NEAR(v["error"]["rms"].get<double>(), k["fit"]["calibrated"]["rms"].get<double>(), 1e-9);
  EXPECT_NEAR(v["nominal"]["error"]["mean"].get<double>(),
              k["fit"]["nominal"]["mean"].get<double>(), 1e-6);
  r = test::run(COREG_BINARY, "calibrate validate --robot ur10 --refit base --json n.json" + files,
                dir);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("the model has no point offset of its own: base and offset refit"),
            std::string::npos)
      << r.err;
  const auto n = nlohmann::json::parse(test::slurp(dir + "/n.json"));
  EXPECT_NEAR(n["error"]["mean"].get<double>(), 0.751, 0.0005);
  EXPECT_EQ(n["refit"], "base+offset");
  fs::remove_all(dir);
}

// The command: joints (rad) and measured points (m) in two files paired by id, the rows in a
// different order; the model it writes is a robot description that coreg reads again, and its
// rows, base and offset reproduce the measurements. Bad input names file, line and field, exits
// with 2 and writes nothing.
class CalibrateKinematicsCli : public test::FolderTest {};

TEST_F(CalibrateKinematicsCli, WritesARobotThatPredictsTheMeasurements) {
  const RobotModel nominal = robot_preset("kr6-r900-sixx");
  RobotModel truth = nominal;
  truth.rows[1].theta0_deg += 0.03;
  truth.rows[2].a_mm += 0.4;
  truth.rows[3].alpha_deg -= 0.02;
  std::mt19937_64 g(5);
  const Eigen::Isometry3d S_T_B =
      Eigen::Translation3d(1500, 200, -300) * Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ());
  const Eigen::Vector3d u(0, 0, 37);
  const Data d = synthetic(truth, S_T_B, u, 120, g);
  std::string joints = "id;A1;A2;A3;A4;A5;A6;pos\n", meas = "id,x,y,z\n";
  for (std::size_t i = 0; i < d.q.size(); ++i) {
    joints += "P" + std::to_string(i);
    for (int k = 0; k < 6; ++k) {
      std::string v = format_number(d.q[i][k] * kDeg);
      std::replace(v.begin(), v.end(), '.', ',');  // decimal commas, as the IPA file
      joints += ";" + v;
    }
    joints += ";" + std::to_string(i / 4) + "\n";
  }
  for (std::size_t r = d.q.size(); r-- > 0;) {
    const Eigen::Vector3d p = d.p.col(static_cast<Eigen::Index>(r)) / 1000;
    meas += "P" + std::to_string(r) + "," + format_number(p.x()) + "," + format_number(p.y()) +
            "," + format_number(p.z()) + "\n";
  }
  write("joints.csv", joints);
  write("points.csv", meas);
  const std::string common =
      "calibrate kinematics --robot kr6-r900-sixx --joints joints.csv --joint-columns "
      "A1,A2,A3,A4,A5,A6 --joint-unit rad --measured points.csv --measured-unit m --id-column id "
      "--tool-offset 0,0,30 ";
  const auto r = coreg(common + "--folds 3 --fold-by pos --json cal.json -o model.json");
  ASSERT_EQ(r.code, 0) << r.err;
  const nlohmann::json cal = nlohmann::json::parse(test::slurp(path("cal.json")));
  EXPECT_LT(cal["fit"]["calibrated"]["max"].get<double>(), 1e-6);
  EXPECT_GT(cal["fit"]["nominal"]["mean"].get<double>(), 0.1);
  EXPECT_EQ(cal["held_out"]["points"], "held-out");
  EXPECT_EQ(cal["held_out"]["groups"].get<int>(), 30);
  EXPECT_LT(cal["held_out"]["full"]["max"].get<double>(), 1e-6);
  EXPECT_GT(cal["held_out"]["base_only"]["mean"].get<double>(), 0.1);
  EXPECT_TRUE(cal["converged"].get<bool>());
  const RobotModel back = load_robot(path("model.json"));
  const Eigen::Isometry3d S = transform_from_json(cal["S_T_B"], "cal.json");
  const Eigen::Vector3d t(cal["tool_mm"][0].get<double>(), cal["tool_mm"][1].get<double>(),
                          cal["tool_mm"][2].get<double>());
  double worst = 0;
  for (std::size_t i = 0; i < d.q.size(); ++i)
    worst = std::max(
        worst, (S * (forward_kinematics(back, d.q[i]) * t) - d.p.col(static_cast<Eigen::Index>(i)))
                   .norm());
  EXPECT_LT(worst, 1e-6);
  EXPECT_NEAR(back.rows[2].a_mm - nominal.rows[2].a_mm, 0.4, 1e-6);
  EXPECT_TRUE(back.opw.has_value());  // the closed form's start, for IK with the model
  // Bad input: a joint value that is not a number, an id the points do not hold, a missing
  // column; nothing written.
  write("bad.csv", "id;A1;A2;A3;A4;A5;A6;pos\nP0;0;0;x;0;0;0;0\n");
  test::Run b = coreg(
      "calibrate kinematics --joints bad.csv --joint-columns A1,A2,A3,A4,A5,A6 "
      "--measured points.csv --id-column id -o out.json");
  EXPECT_EQ(b.code, 2);
  EXPECT_NE(b.err.find("bad.csv:2: field 'A3': 'x' is not a number"), std::string::npos) << b.err;
  write("bad2.csv", "id;A1;A2;A3;A4;A5;A6;pos\nQ9;0;0;0;0;0;0;0\n");
  b = coreg(
      "calibrate kinematics --joints bad2.csv --joint-columns A1,A2,A3,A4,A5,A6 "
      "--measured points.csv --id-column id -o out.json");
  EXPECT_EQ(b.code, 2);
  EXPECT_NE(b.err.find("'Q9' is not in points.csv; --allow-unpaired leaves such rows out"),
            std::string::npos)
      << b.err;
  // A lost beam need not end the calibration: the row is left out and listed.
  std::string more = test::slurp(path("joints.csv"));
  more += "Q9;0;0;0;0;0;0;99\n";
  write("more.csv", more);
  b = coreg(common.substr(0, common.find("--joints")) + "--joints more.csv" +
            common.substr(common.find(" --joint-columns")) + "--allow-unpaired -o more.json");
  EXPECT_EQ(b.code, 0) << b.err;
  EXPECT_NE(b.err.find("skipped: Q9 (not in points.csv)"), std::string::npos) << b.err;
  b = coreg(
      "calibrate kinematics --joints joints.csv --joint-columns A1,A2,A3,A4,A5,A7 "
      "--measured points.csv --id-column id -o out.json");
  EXPECT_EQ(b.code, 2);
  EXPECT_NE(b.err.find("A7"), std::string::npos) << b.err;
  EXPECT_FALSE(exists("out.json"));
}

}  // namespace
}  // namespace coreg
