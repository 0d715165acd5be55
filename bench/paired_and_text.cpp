// coreg's paired estimator and point reader against their peers, in one process on the same
// data: medians of alternating repeats, ratios, and how far the results differ.
//
//   paired_and_text PAIRS REPEATS SCRATCH_DIR
//
// Paired: coreg::kabsch (the machine's cores, and one thread) against PCL's
// TransformationEstimationSVD<PointXYZ, PointXYZ> (what a PCL user calls; float clouds built
// beforehand, not timed) and Eigen::umeyama, on PAIRS noisy pairs 2 m from the origin; the
// memory-bound limit is one pass summing the same 6 x PAIRS doubles. Text: the same PAIRS points
// written as `id,x,y,z` CSV and as ASCII PCD into SCRATCH_DIR, read by coreg::read_points (the
// CSV in parts on every core, and on one thread, which must give the same bits) and by
// pcl::io::loadPCDFile.
#include <pcl/common/io.h>
#include <pcl/console/print.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>
#include <pcl/registration/transformation_estimation_svd.h>

#include <Eigen/Geometry>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <iostream>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "coreg/io/point_file.hpp"
#include "coreg/registration/estimation.hpp"
#include "coreg/registration/statistics.hpp"

namespace {

using Clock = std::chrono::steady_clock;

// Median seconds of `repeats` calls of each function, the calls alternating.
std::vector<double> race(int repeats, const std::vector<std::function<void()>>& fns) {
  std::vector<std::vector<double>> t(fns.size());
  for (int k = 0; k < repeats; ++k)
    for (std::size_t i = 0; i < fns.size(); ++i) {
      const auto t0 = Clock::now();
      fns[i]();
      t[i].push_back(std::chrono::duration<double>(Clock::now() - t0).count());
    }
  std::vector<double> m;
  for (auto& v : t) m.push_back(coreg::median(v));
  return m;
}

double angle(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  const Eigen::Matrix3d d = a * b.transpose();
  return std::atan2(
      0.5 * Eigen::Vector3d(d(2, 1) - d(1, 2), d(0, 2) - d(2, 0), d(1, 0) - d(0, 1)).norm(),
      0.5 * (d.trace() - 1));
}

void line(const char* what, double t, double base, const char* base_name) {
  std::printf("  %-34s %9.2f ms   %s / this: %6.2f\n", what, 1e3 * t, base_name, base / t);
}

void diff(const char* what, const Eigen::Matrix4d& a, const Eigen::Matrix4d& b) {
  std::printf("  difference %-23s rotation %.3g rad, translation %.3g mm\n", what,
              angle(a.topLeftCorner<3, 3>(), b.topLeftCorner<3, 3>()),
              (a.topRightCorner<3, 1>() - b.topRightCorner<3, 1>()).norm());
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 4) {
    std::cerr << "usage: paired_and_text PAIRS REPEATS SCRATCH_DIR\n";
    return 2;
  }
  pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
  const long n = std::stol(argv[1]);
  const int repeats = std::max(1, std::stoi(argv[2]));
  const std::string dir = argv[3];
  std::mt19937_64 g(20261216);
  std::uniform_real_distribution<double> u(-500, 500), e(-0.05, 0.05);
  Eigen::Matrix3Xd s(3, n), t(3, n);
  const Eigen::Isometry3d T(Eigen::Translation3d(3.4, 2.3, 2.7) *
                            Eigen::AngleAxisd(0.004, Eigen::Vector3d(0.3, -0.5, 0.8).normalized()));
  for (long i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) s(k, i) = u(g) + (k == 0 ? 2000 : 0);  // x, y, z in turn
    t.col(i) = T * s.col(i);
    for (int k = 0; k < 3; ++k) t(k, i) += e(g);
  }

  // --- paired estimation ---
  pcl::PointCloud<pcl::PointXYZ> ps(static_cast<std::uint32_t>(n), 1),
      pt(static_cast<std::uint32_t>(n), 1);
  for (long i = 0; i < n; ++i) {
    const Eigen::Vector3f a = s.col(i).cast<float>(), b = t.col(i).cast<float>();
    ps[static_cast<std::size_t>(i)] = pcl::PointXYZ(a.x(), a.y(), a.z());
    pt[static_cast<std::size_t>(i)] = pcl::PointXYZ(b.x(), b.y(), b.z());
  }
  volatile double sink = 0;
  Eigen::Matrix4d Kc, K1, P, U;
  const auto sum_pass = [&] {
    const double* a = s.data();
    const double* b = t.data();
    double acc[4] = {0, 0, 0, 0};
    for (long i = 0; i < 3 * n; i += 4)
      for (int k = 0; k < 4 && i + k < 3 * n; ++k) acc[k] += a[i + k] + b[i + k];
    sink = sink + acc[0] + acc[1] + acc[2] + acc[3];
  };
  const auto coreg_all = [&] { Kc = coreg::kabsch(s, t).matrix(); };
  const auto coreg_one = [&] { K1 = coreg::kabsch(s, t, 1).matrix(); };
  const auto pcl_svd = [&] {
    pcl::registration::TransformationEstimationSVD<pcl::PointXYZ, pcl::PointXYZ> est;
    Eigen::Matrix4f M;
    est.estimateRigidTransformation(ps, pt, M);
    P = M.cast<double>();
  };
  const auto umeyama = [&] { U = Eigen::umeyama(s, t, false); };
  const std::vector<double> m = race(repeats, {sum_pass, coreg_all, coreg_one, pcl_svd, umeyama});
  std::printf("# paired estimation, %ld pairs (%.0f MB of double coordinates), %d repeats\n", n,
              48e-6 * static_cast<double>(n), repeats);
  std::printf("  %-34s %9.2f ms   (one pass over the same doubles)\n", "memory-bound limit",
              1e3 * m[0]);
  line("coreg kabsch (all cores)", m[1], m[0], "limit");
  line("coreg kabsch (1 thread)", m[2], m[0], "limit");
  line("PCL TransformationEstimationSVD", m[3], m[1], "coreg");
  line("Eigen::umeyama", m[4], m[1], "coreg");
  std::printf("  ratio PCL SVD / coreg: %.1f, Eigen::umeyama / coreg: %.1f, coreg / limit: %.2f\n",
              m[3] / m[1], m[4] / m[1], m[1] / m[0]);
  diff("coreg vs truth", Kc, T.matrix());
  diff("coreg 1 vs all threads", K1, Kc);
  diff("PCL SVD vs coreg", P, Kc);
  diff("umeyama vs coreg", U, Kc);

  // --- text reading ---
  const std::string csv = dir + "/points.csv", pcd = dir + "/points_ascii.pcd";
  {
    std::FILE* f = std::fopen(csv.c_str(), "w");
    std::FILE* p = std::fopen(pcd.c_str(), "w");
    if (!f || !p) {
      std::cerr << "paired_and_text: cannot write into " << dir << "\n";
      return 2;
    }
    std::fprintf(f, "id,x,y,z\n");
    std::fprintf(p,
                 "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 "
                 "4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH %ld\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\n"
                 "POINTS %ld\nDATA ascii\n",
                 n, n);
    for (long i = 0; i < n; ++i) {
      std::fprintf(f, "%ld,%.4f,%.4f,%.4f\n", i + 1, s(0, i), s(1, i), s(2, i));
      std::fprintf(p, "%.4f %.4f %.4f\n", s(0, i), s(1, i), s(2, i));
    }
    std::fclose(f);
    std::fclose(p);
  }
  coreg::PointSet from_csv, from_csv1, from_pcd;
  pcl::PointCloud<pcl::PointXYZ> from_pcl;
  const coreg::PointReadOptions o;
  coreg::PointReadOptions one = o;
  one.threads = 1;
  const std::vector<double> r = race(repeats, {
                                                  [&] { from_csv = coreg::read_points(csv, o); },
                                                  [&] { from_pcd = coreg::read_points(pcd, o); },
                                                  [&] { pcl::io::loadPCDFile(pcd, from_pcl); },
                                                  [&] { from_csv1 = coreg::read_points(csv, one); },
                                              });
  double worst_csv = 0, worst_pcl = 0;
  for (long i = 0; i < n; ++i) {
    const Eigen::Vector3d q = from_pcd.xyz.col(i);
    worst_csv = std::max(worst_csv, (from_csv.xyz.col(i) - q).cwiseAbs().maxCoeff());
    const auto& f = from_pcl[static_cast<std::size_t>(i)];
    worst_pcl = std::max(worst_pcl, (Eigen::Vector3d(f.x, f.y, f.z) - q).cwiseAbs().maxCoeff());
  }
  std::printf("# reading %ld points of text (CSV %s, ASCII PCD %s), %d repeats\n", n, csv.c_str(),
              pcd.c_str(), repeats);
  std::printf("  %-34s %9.2f ms\n", "PCL loadPCDFile (ASCII PCD)", 1e3 * r[2]);
  line("coreg read_points (CSV with ids)", r[0], r[2], "PCL");
  line("coreg read_points (CSV, 1 thread)", r[3], r[2], "PCL");
  line("coreg read_points (ASCII PCD)", r[1], r[2], "PCL");
  std::printf("  difference: CSV vs PCD (coreg) %.3g mm, PCL (float) vs coreg %.3g mm\n", worst_csv,
              worst_pcl);
  const bool same = from_csv.xyz == from_csv1.xyz && from_csv.ids == from_csv1.ids &&
                    from_csv.lines == from_csv1.lines;
  std::printf("  CSV on all threads vs 1 thread: %s\n", same ? "identical" : "DIFFERENT");
  std::printf("  (%zu, %zu, %zu points read)\n", from_csv.size(), from_pcd.size(), from_pcl.size());
  return 0;
}
