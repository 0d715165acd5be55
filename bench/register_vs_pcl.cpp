// coreg's registration against stock PCL in one process, on the same files with the same
// parameters: time (median of repeats, the two alternating) and how far the transforms differ.
// "registration" is PCL's align plus its fitness score, against coreg's register_clouds (which
// also checks the geometry and reports the fitness and every point's distance).
//
//   register_vs_pcl SOURCE TARGET MAX_ITERATIONS MAX_CORRESPONDENCE_M EPSILON_M2 REPEATS
//
// Files in metres. coreg: read_points (NaN left out) + register_clouds, lengths in mm. PCL:
// loadPCDFile + removeNaNFromPointCloud + IterativeClosestPoint<PointXYZ, PointXYZ>::align +
// getFitnessScore (PCL compares squared distances with its argument: mcd^2 is coreg's limit).
// Then, once and untimed, PCL's ICP with Scalar = double for coreg's iteration count: how far
// coreg is from PCL's own algorithm in double, and how far PCL's float answer is from that.
#include <pcl/common/io.h>
#include <pcl/console/print.h>
#include <pcl/filters/filter.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>
#include <pcl/registration/icp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include "coreg/io/point_file.hpp"
#include "coreg/registration/cloud.hpp"
#include "coreg/registration/statistics.hpp"

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Stock PCL's ICP, only its iteration count read out. Scalar float is what PCL users run;
// double is the same algorithm summing its pairs in double, as coreg does.
template <typename Scalar>
class CountedIcp : public pcl::IterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ, Scalar> {
 public:
  int iterations() const { return this->nr_iterations_; }
};

template <typename Scalar>
std::string state_name(CountedIcp<Scalar>& icp) {
  using C = pcl::registration::DefaultConvergenceCriteria<Scalar>;
  switch (icp.getConvergeCriteria()->getConvergenceState()) {
    case C::CONVERGENCE_CRITERIA_ITERATIONS:
      return "stopped at the iteration cap; PCL says converged";
    case C::CONVERGENCE_CRITERIA_TRANSFORM:
      return "transformation epsilon";
    case C::CONVERGENCE_CRITERIA_ABS_MSE:
      return "absolute MSE";
    case C::CONVERGENCE_CRITERIA_REL_MSE:
      return "relative MSE";
    default:
      return icp.hasConverged() ? "converged" : "not converged";
  }
}

struct Timed {
  double total = 0, align = 0;
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  std::string state;
  int iterations = 0;
};

template <typename Scalar>
Timed run_pcl(const std::string& src, const std::string& tgt, int iters, double mcd, double eps) {
  const auto t0 = std::chrono::steady_clock::now();
  pcl::PointCloud<pcl::PointXYZ>::Ptr s(new pcl::PointCloud<pcl::PointXYZ>);
  pcl::PointCloud<pcl::PointXYZ>::Ptr t(new pcl::PointCloud<pcl::PointXYZ>);
  if (pcl::io::loadPCDFile(src, *s) < 0 || pcl::io::loadPCDFile(tgt, *t) < 0)
    throw std::runtime_error("PCL cannot read the files");
  pcl::Indices idx;
  s->is_dense = false;
  t->is_dense = false;
  pcl::removeNaNFromPointCloud(*s, *s, idx);
  pcl::removeNaNFromPointCloud(*t, *t, idx);
  const auto t1 = std::chrono::steady_clock::now();
  CountedIcp<Scalar> icp;
  icp.setMaximumIterations(iters);
  icp.setMaxCorrespondenceDistance(mcd);
  icp.setTransformationEpsilon(eps);
  icp.setTransformationRotationEpsilon(1 - eps);  // what PCL takes when none is set
  icp.setInputSource(s);
  icp.setInputTarget(t);
  pcl::PointCloud<pcl::PointXYZ> out;
  icp.align(out);
  // coreg reports the fitness of every result; a PCL user asks for it too.
  volatile double fitness = icp.getFitnessScore(mcd * mcd);
  (void)fitness;
  Timed r;
  r.align = seconds_since(t1);
  r.total = seconds_since(t0);
  r.T = icp.getFinalTransformation().template cast<double>();
  r.state = state_name(icp);
  r.iterations = icp.iterations();
  return r;
}

Timed run_coreg(const std::string& src, const std::string& tgt, int iters, double mcd, double eps) {
  const auto t0 = std::chrono::steady_clock::now();
  coreg::PointReadOptions o;
  o.unit_to_mm = 1000;
  o.drop_nonfinite = true;
  const coreg::PointSet s = coreg::read_points(src, o);
  const coreg::PointSet t = coreg::read_points(tgt, o);
  coreg::CloudSettings cs;
  cs.max_iterations = iters;
  cs.max_correspondence_distance_mm = mcd * 1000;
  cs.translation_epsilon_mm = std::sqrt(eps) * 1e3;              // PCL's m^2 -> mm
  cs.rotation_epsilon_deg = std::acos(1 - eps) * 180 / 3.14159265358979323846;  // PCL's cosine
  const auto t1 = std::chrono::steady_clock::now();
  const coreg::CloudResult r =
      coreg::register_clouds(s.xyz, s.normals, t.xyz, t.normals, Eigen::Isometry3d::Identity(), cs);
  Timed out;
  out.align = seconds_since(t1);
  out.total = seconds_since(t0);
  out.T = r.T_target_source.matrix();
  out.T.topRightCorner<3, 1>() /= 1000;  // mm -> m, as PCL's
  out.state = coreg::termination_name(r.termination);
  out.iterations = r.iterations;
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 7) {
    std::cerr << "usage: register_vs_pcl SOURCE TARGET MAX_ITERATIONS MAX_CORRESPONDENCE_M "
                 "EPSILON_M2 REPEATS\n";
    return 2;
  }
  pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
  const std::string src = argv[1], tgt = argv[2];
  const int iters = std::stoi(argv[3]);
  const double mcd = std::stod(argv[4]), eps = std::stod(argv[5]);
  const int repeats = std::max(1, std::stoi(argv[6]));
  std::vector<double> pt, pa, ct, ca;
  Timed p, c;
  // Alternate, so that both see the same cache and clock conditions.
  for (int k = 0; k < repeats; ++k) {
    p = run_pcl<float>(src, tgt, iters, mcd, eps);
    c = run_coreg(src, tgt, iters, mcd, eps);
    pt.push_back(p.total), pa.push_back(p.align), ct.push_back(c.total), ca.push_back(c.align);
  }
  // Once, apart from the timings: PCL's ICP in double for as many iterations as coreg took
  // (no epsilon stop), to tell how much of the difference to coreg is PCL's float arithmetic.
  const Timed pd = run_pcl<double>(src, tgt, c.iterations, mcd, 0);
  std::printf("%s -> %s, %d iterations, max correspondence %g m, epsilon %g m^2, %d repeats\n",
              src.c_str(), tgt.c_str(), iters, mcd, eps, repeats);
  std::printf(
      "  stock PCL ICP   : %10.2f ms end to end, %10.2f ms registration (%s after %d iterations)\n",
      1e3 * coreg::median(pt), 1e3 * coreg::median(pa), p.state.c_str(), p.iterations);
  std::printf(
      "  coreg icp       : %10.2f ms end to end, %10.2f ms registration (%s after %d iterations)\n",
      1e3 * coreg::median(ct), 1e3 * coreg::median(ca), c.state.c_str(), c.iterations);
  std::printf(
      "  ratio PCL/coreg : %10.2f end to end,    %10.2f registration,    %.2f per iteration\n",
      coreg::median(pt) / coreg::median(ct), coreg::median(pa) / coreg::median(ca),
      coreg::median(pa) / coreg::median(ca) * c.iterations / std::max(1, p.iterations));
  const auto difference = [](const Timed& a, const Timed& b) {
    const Eigen::Matrix3d dR = a.T.topLeftCorner<3, 3>() * b.T.topLeftCorner<3, 3>().transpose();
    const double angle = std::atan2(
        0.5 * Eigen::Vector3d(dR(2, 1) - dR(1, 2), dR(0, 2) - dR(2, 0), dR(1, 0) - dR(0, 1)).norm(),
        0.5 * (dR.trace() - 1));
    std::printf("rotation %.3g rad, translation %.3g m", angle,
                (a.T.topRightCorner<3, 1>() - b.T.topRightCorner<3, 1>()).norm());
  };
  std::printf("  difference      : ");
  difference(c, p);
  std::printf("\n  PCL in double   : %10.2f ms registration, %d iterations as coreg; to coreg ",
              1e3 * pd.align, pd.iterations);
  difference(c, pd);
  std::printf(", to PCL in float ");
  difference(pd, p);
  std::printf("\n");
  std::printf("T coreg");
  for (int i = 0; i < 4; ++i)
    for (int k = 0; k < 4; ++k) std::printf(" %.17g", c.T(i, k));
  std::printf("\n");
  return 0;
}
