// Cooperative kinematic calibration (issue 8): both robots of the simulated paper cell
// calibrated from one paired grid measurement, then driven by their calibrated models and
// measured again (the closed loop the simulator's truth decides, not the fit); the rigid T_C's
// closed loop beside it; and the bootstrap interval of T_C against the simulator's true T_C.
#include <filesystem>
#include <sstream>

#include "coreg/calib/cooperative.hpp"
#include "coreg/io/transform_file.hpp"
#include "coreg/registration/uncertainty.hpp"
#include "coreg/sim/simulate.hpp"
#include "support/cli.hpp"
#include "support/support.hpp"

namespace coreg {
namespace {

const std::string kPlan = std::string(COREG_SOURCE_DIR) + "/datasets/paper-cell/plan.csv";

struct Driven {
  std::vector<std::string> ids;
  std::vector<Joints> tool, workpiece;
};

Driven joints_of(const Plan& p) {
  Driven d;
  for (const auto& pt : p.points) {
    d.ids.push_back(pt.id);
    d.tool.push_back(pt.tool);
    d.workpiece.push_back(pt.workpiece);
  }
  return d;
}

// e = p_T - p_W (Eq. 3) of a measurement, in the B_T of `S_T_B_T`.
DeviationStats relative(const Measurement& m, const Eigen::Isometry3d& S_T_B_T) {
  return deviation_stats(S_T_B_T.linear().transpose() * (m.tool_s - m.workpiece_s));
}

// The paper cell (geometric errors, joint compliance under gravity that the identified model
// does not contain, reflector offsets, T_C, repeatability and tracker noise) as shipped (seed
// 472, the preset's fixed DH deltas) and with two other pairs of robots (DH deltas, joint
// offsets and reflector offsets drawn from the seed at the preset's sizes): calibrate both
// robots on the plan's 511 points, drive both by their calibrated models to the same points,
// measure again with fresh noise. The bar: a mean relative error of at most 0.1 mm and
// a max of at most 0.3 mm, against the rigid T_C's 0.25 to 0.55 mm mean closed loop (Eq. 6 for
// the workpiece robot; the preset's robots). The held-out e' the calibration predicts is what
// the closed loop measures (within 0.015 mm: fresh noise on 511 points; for the drawn pairs,
// the fitting points' e').
TEST(Cooperative, BothCalibratedRobotsMeetInTheClosedLoop) {
  const Cell cell = cell_preset("paper");
  const Plan plan = read_plan(kPlan);
  const SimulationSpec preset = simulation_from_json(cell.simulation, "paper");
  const Driven first = joints_of(plan);
  for (const std::uint64_t seed : {472u, 7u, 2026u}) {
    SimulationSpec spec = preset;
    if (seed != 472)
      for (Role r : {Role::Tool, Role::Workpiece}) {
        RobotSimulation& rs = spec.robot(r);
        rs.has_dh_deltas = rs.has_reflector_offset = false;
        rs.dh_length_sigma_mm = 0.4;
        rs.dh_angle_sigma_deg = rs.joint_offset_sigma_deg = 0.04;
        rs.reflector_offset_sigma_mm = 0.03;
      }
    const TrueCell truth = make_true_cell(cell, spec, seed);
    const Measurement m = measure(truth, first.ids, first.tool, first.workpiece, 2);
    CooperativeSettings s;
    s.kinematic.threads = 2;
    s.folds = seed == 472 ? 5 : 0;  // held-out figures once (the sanitized run's time)
    const CooperativeCalibration c = calibrate_cooperative(cell, plan, m.tool_s, m.workpiece_s, s);
    ASSERT_TRUE(c.tool.fit.converged && c.workpiece.fit.converged) << seed;
    const DeviationStats predicted =
        deviation_stats(s.folds > 0 ? c.e_kinematic_held_out : c.e_kinematic_fit);

    std::vector<std::string> unreachable;
    const Plan corrected = corrected_plan(cell, c.calibrated, plan, &unreachable);
    EXPECT_TRUE(unreachable.empty()) << seed << ": " << unreachable.size();
    check_plan_against_cell(corrected, c.calibrated, 0.01);  // what simulate --plan-cell checks
    const Driven d = joints_of(corrected);
    const DeviationStats kin =
        relative(measure(truth, d.ids, d.tool, d.workpiece, 3), c.calibrated.tool.S_T_B);

    // The rigid T_C of the same measurement, the workpiece robot driven by Eq. 6.
    Driven rigid;
    const Eigen::Isometry3d W_T_T = c.rigid.B_T_T_B_W_corrected.inverse();
    for (const auto& p : plan.points)
      if (const auto q =
              reflector_ik(cell.workpiece, W_T_T * p.p_b_t, p.workpiece, cell.joint_margin_deg)) {
        rigid.ids.push_back(p.id);
        rigid.tool.push_back(p.tool);
        rigid.workpiece.push_back(*q);
      }
    const DeviationStats rig =
        relative(measure(truth, rigid.ids, rigid.tool, rigid.workpiece, 3), cell.tool.S_T_B);
    std::cerr << "seed " << seed << ": closed loop, calibrated models: mean " << kin.eps.mean
              << " max " << kin.eps.max << " mm (" << kin.n << " points; predicted "
              << predicted.eps.mean << " / " << predicted.eps.max << "); rigid T_C: mean "
              << rig.eps.mean << " max " << rig.eps.max << " mm; before " << c.rigid.before.eps.mean
              << " mm\n";
    EXPECT_LE(kin.eps.mean, 0.1) << seed;
    EXPECT_LE(kin.eps.max, 0.3) << seed;
    if (seed == 472) {
      EXPECT_GE(rig.eps.mean, 0.25);
      EXPECT_LE(rig.eps.mean, 0.55);
    }
    EXPECT_LT(kin.eps.mean, 0.3 * rig.eps.mean) << seed;
    EXPECT_NEAR(kin.eps.mean, predicted.eps.mean, 0.015) << seed;
    // Held-out figures are not the fit's: each robot's are at least its fitting residual.
    if (s.folds > 0) {
      EXPECT_GE(c.tool.full->held_out.mean, c.tool.fit.fit.mean) << seed;
      EXPECT_LT(c.tool.full->held_out.mean, 0.5 * c.tool.base_only->held_out.mean) << seed;
    }
  }
}

// T_C's bootstrap interval (compensate's: least-squares refits of Poisson-weighted inliers) against
// the simulator's true T_C. With perfect robots the residuals are the repeatability and the
// tracker's noise alone, and the ideal C is the true one, so the 90 % intervals of the six
// parameters should hold the truth in 90 % of seeded measurements: binomial sd 2.1 % over 200
// trials, so each within 6.5 %, their mean within 3 %.
TEST(Cooperative, BootstrapIntervalHoldsTheSimulatorsTrueTC) {
  const Cell cell = cell_preset("paper");
  const Plan plan = read_plan(kPlan);
  SimulationSpec spec = simulation_from_json(cell.simulation, "paper");
  for (Role r : {Role::Tool, Role::Workpiece}) {
    const double rp = spec.robot(r).repeatability_mm;
    spec.robot(r) = RobotSimulation{};
    spec.robot(r).repeatability_mm = rp;
  }
  const Driven d = joints_of(plan);
  const Eigen::Isometry3d B = cell.B_T_T_B_W();
  const Eigen::Isometry3d B_T_T_S = cell.tool.S_T_B.inverse();
  const int trials = 200;
  Eigen::Matrix<double, 6, 1> inside = Eigen::Matrix<double, 6, 1>::Zero();
  for (int t = 0; t < trials; ++t) {
    const TrueCell truth = make_true_cell(cell, spec, static_cast<std::uint64_t>(1000 + t));
    const Measurement m = measure(truth, d.ids, d.tool, d.workpiece, 2);
    Pairs p;
    p.ids = IdList(d.ids);
    p.source = B_T_T_S * m.tool_s;
    p.target = B_T_T_S * m.workpiece_s;
    EstimationSettings es;
    es.method = Method::Kabsch;
    const CompensationResult r = compensate(p, B, es, false);
    ASSERT_TRUE(r.fit.usable());
    const RigidUncertainty u =
        rigid_uncertainty(p.source, p.target, &r.fit.inlier, r.fit.T_target_source, B, 200,
                          static_cast<std::uint64_t>(t), 0.9);
    // The motion from the estimate to the truth, in the parameters of the interval.
    const Eigen::Matrix<double, 6, 1> x = motion_between(r.T_C, spec.T_C);
    for (int k = 0; k < 6; ++k) inside[k] += (x[k] >= u.lower[k] && x[k] <= u.upper[k]) ? 1 : 0;
  }
  std::cerr << "share of trials whose 90 % interval holds the true T_C: "
            << (inside / trials).transpose() << "\n";
  EXPECT_NEAR(inside.mean() / trials, 0.9, 0.03);
  for (int k = 0; k < 6; ++k) EXPECT_NEAR(inside[k] / trials, 0.9, 0.065) << k;
}

// The command on the shipped paper cell, then the closed loop by coreg simulate --plan-cell with
// the corrected plan: the relative error measured again (from the files simulate writes) meets
// the bar, and the JSON holds every figure. Bad input names the file and the point,
// exits with 2 and writes nothing.
class CooperativeCli : public test::FolderTest {};

Eigen::Matrix3Xd read_xyz(const std::string& file) {
  std::istringstream in(test::slurp(file));
  std::string line;
  std::vector<Eigen::Vector3d> p;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#' || line.rfind("id,", 0) == 0) continue;
    const auto f = test::split_fields(line, ',');
    p.emplace_back(std::stod(f.at(1)), std::stod(f.at(2)), std::stod(f.at(3)));
  }
  Eigen::Matrix3Xd m(3, static_cast<Eigen::Index>(p.size()));
  for (std::size_t i = 0; i < p.size(); ++i) m.col(static_cast<Eigen::Index>(i)) = p[i];
  return m;
}

TEST_F(CooperativeCli, CalibratesTheShippedCellAndTheClosedLoopMeets) {
  const std::string d = std::string(COREG_SOURCE_DIR) + "/datasets/paper-cell/";
  const std::string args = "calibrate cooperative --cell paper --plan " + d + "plan.csv --tool " +
                           d + "tool.csv --workpiece " + d + "workpiece.csv ";
  auto r = coreg(args + "--json coop.json --corrected-plan plan2.csv -o cell.json");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("both robots' models calibrated"), std::string::npos) << r.out;
  const nlohmann::json j = nlohmann::json::parse(test::slurp(path("coop.json")));
  const auto& rel = j["relative_error"];
  EXPECT_EQ(rel["frame"], "B_T");
  EXPECT_NEAR(rel["before"]["eps"]["mean"].get<double>(), 5.9046, 1e-4);  // the README's Table 1
  EXPECT_NEAR(rel["rigid"]["fitting"]["eps"]["mean"].get<double>(), 0.4082, 1e-4);  // Table 2
  EXPECT_LE(rel["kinematic"]["held_out"]["eps"]["mean"].get<double>(), 0.1);
  EXPECT_GT(rel["rigid"]["held_out"]["eps"]["mean"].get<double>(), 0.25);
  for (const char* robot : {"tool", "workpiece"}) {
    const auto& h = j["robots"][robot]["held_out"];
    EXPECT_EQ(h["points"], "held-out");
    EXPECT_LT(h["full"]["mean"].get<double>(), 0.5 * h["base_only"]["mean"].get<double>());
  }
  EXPECT_EQ(j["corrected_plan"]["points"].get<int>(), 511);

  r = coreg("simulate --cell paper --plan-cell cell.json --plan plan2.csv --seed 472 -o closed");
  ASSERT_EQ(r.code, 0) << r.err;
  const Eigen::Matrix3Xd e =
      read_xyz(path("closed/tool.csv")) - read_xyz(path("closed/workpiece.csv"));
  ASSERT_EQ(e.cols(), 511);
  const double mean = e.colwise().norm().mean(), max = e.colwise().norm().maxCoeff();
  std::cerr << "closed loop through the commands: mean " << mean << " mm, max " << max << " mm\n";
  EXPECT_LE(mean, 0.1);
  EXPECT_LE(max, 0.3);
  // The calibrated cell validated on another measurement of the same cell (another seed: new
  // scatter, the same robots and set-up), pair by pair: its relative error is the calibration's,
  // far below the nominal models' even with their bases and offsets fitted to these points.
  r = coreg("simulate --cell paper --plan " + d + "plan.csv --seed 9 -o series-c");
  ASSERT_EQ(r.code, 0) << r.err;
  r = coreg("calibrate validate --cell cell.json --plan " + d +
            "plan.csv --tool series-c/tool.csv --workpiece series-c/workpiece.csv --refit none "
            "--json val.json");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto val = nlohmann::json::parse(test::slurp(path("val.json")));
  EXPECT_LE(val["relative_error"]["model"]["eps"]["mean"].get<double>(), 0.07);
  EXPECT_GE(val["relative_error"]["nominal"]["eps"]["mean"].get<double>(), 0.3);
  EXPECT_LE(val["robots"]["tool"]["error"]["mean"].get<double>(), 0.06);
  // The corrected plan makes programs.
  r = coreg("program --plan plan2.csv --robot workpiece --format krl -o programs");
  EXPECT_EQ(r.code, 0) << r.err;

  // Bad input: a point the workpiece file lacks; an output that is an input.
  std::string w = test::slurp(d + "workpiece.csv");
  w.erase(w.find("P007,"), w.find('\n', w.find("P007,")) - w.find("P007,") + 1);
  write("short.csv", w);
  const std::string bad = "calibrate cooperative --cell paper --plan " + d + "plan.csv --tool " +
                          d + "tool.csv --workpiece short.csv --json b.json -o b_cell.json";
  r = coreg(bad);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(
      r.err.find("short.csv: the plan's point 'P007' (" + d +
                 "plan.csv line 12) is not measured; --allow-unpaired leaves such points out"),
      std::string::npos)
      << r.err;
  EXPECT_FALSE(exists("b.json") || exists("b_cell.json"));
  // One lost beam need not end the calibration: the point is left out and listed.
  r = coreg(bad + " --folds 0 --allow-unpaired");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("skipped: P007 (not measured by both robots)"), std::string::npos) << r.err;
  const auto skipped = nlohmann::json::parse(test::slurp(path("b.json")))["skipped_unpaired"];
  EXPECT_EQ(skipped, nlohmann::json::array({"P007"}));
  r = coreg(args + "-o " + d + "tool.csv");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("tool.csv"), std::string::npos) << r.err;
}

// compensate --folds: with as many folds as pairs (leave-one-out, where the shuffle does not
// matter) the held-out e' of each pair is that of Horn's quaternion fit of the other 510 pairs.
TEST_F(CooperativeCli, CompensateHeldOutIsLeaveOneOutByHorn) {
  const std::string d = std::string(COREG_SOURCE_DIR) + "/datasets/paper-cell/";
  const auto r = coreg("compensate --tool " + d + "tool.csv --workpiece " + d +
                       "workpiece.csv --tool-base " + d + "tool_base.json --workpiece-base " + d +
                       "workpiece_base.json --method kabsch --folds 511 --json comp.json");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("Held-out: e' of each pair with C fitted without its fold (511 folds"),
            std::string::npos)
      << r.out;
  const nlohmann::json j = nlohmann::json::parse(test::slurp(path("comp.json")));
  EXPECT_EQ(j["after_points"], "fitting");
  EXPECT_EQ(j["held_out"]["points"], "held-out");
  const Eigen::Isometry3d B_T_T_S =
      transform_from_json(nlohmann::json::parse(test::slurp(d + "tool_base.json")), "tool_base")
          .inverse();
  const Eigen::Matrix3Xd pt = B_T_T_S * read_xyz(d + "tool.csv");
  const Eigen::Matrix3Xd pw = B_T_T_S * read_xyz(d + "workpiece.csv");
  const Eigen::Index n = pt.cols();
  ASSERT_EQ(n, 511);
  Eigen::Matrix3Xd e(3, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    Eigen::Matrix3Xd a(3, n - 1), b(3, n - 1);
    a << pt.leftCols(i), pt.rightCols(n - 1 - i);
    b << pw.leftCols(i), pw.rightCols(n - 1 - i);
    const Eigen::Isometry3d C = test::horn(a, b);
    e.col(i) = pt.col(i) - C.inverse() * pw.col(i);
  }
  const DeviationStats s = deviation_stats(e);
  const auto& h = j["held_out"]["stats"];
  EXPECT_NEAR(h["eps"]["mean"].get<double>(), s.eps.mean, 1e-9);
  EXPECT_NEAR(h["eps"]["max"].get<double>(), s.eps.max, 1e-9);
  EXPECT_NEAR(h["x"]["std"].get<double>(), s.x.std, 1e-9);
  EXPECT_NEAR(h["z"]["min"].get<double>(), s.z.min, 1e-9);
  EXPECT_GT(s.eps.mean, j["after"]["eps"]["mean"].get<double>());  // held-out is the harder test

  // Three pairs: the default 5 folds become 3 (one a pair), whose fits of 2 pairs fail; the
  // command says so and still gives its result. One fold holds out nothing: refused.
  write("t3.csv", "id,x,y,z\n1,0,0,0\n2,100,0,0\n3,0,100,0\n");
  write("w3.csv", "id,x,y,z\n1,1,0,0\n2,101,0,0\n3,1,100,0\n");
  write("id.txt", "1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
  const auto r3 =
      coreg("compensate --tool t3.csv --workpiece w3.csv --frame B_T --base id.txt --json c3.json");
  EXPECT_EQ(r3.code, 0) << r3.err;
  EXPECT_NE(r3.err.find("3 of 3 folds gave no usable fit"), std::string::npos) << r3.err;
  EXPECT_TRUE(exists("c3.json"));
  const auto r1 =
      coreg("compensate --tool t3.csv --workpiece w3.csv --frame B_T --base id.txt --folds 1");
  EXPECT_EQ(r1.code, 2);
  EXPECT_NE(r1.err.find("1 fold holds out nothing"), std::string::npos) << r1.err;
}

}  // namespace
}  // namespace coreg
