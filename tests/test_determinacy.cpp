// Surface determinacy of cloud registration (determinacy.hpp). References: shapes built here
// whose free motions are known in closed form (support/shapes.hpp), and brute force: a motion
// the check names free, applied to the registered source, leaves its nearest-neighbour distances
// to the target as they were, while its most constrained motion of the same size does not.
// The good data (PCL's bunny pair, the Kinect pair, the shipped cell) stay far from the bound.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <functional>
#include <random>
#include <string>

#include "coreg/io/point_file.hpp"
#include "coreg/registration/cloud.hpp"
#include "coreg/registration/determinacy.hpp"
#include "support/shapes.hpp"

namespace coreg {
namespace {

const std::string kPcl = std::string(COREG_SHARED_DATASETS) + "/pcl";

struct FreeShape {
  std::string name;
  std::function<Eigen::Matrix3Xd(std::mt19937_64&)> sample;  // points on it, noise-free
  Eigen::Isometry3d T;  // a free motion of the shape: the source is T^-1 of a sample
  std::string hint;     // what the message calls it
  std::size_t free;     // how many motions it leaves free
  Eigen::Matrix3Xd target;
};

constexpr double kNoise = 0.2;  // mm; the shapes span 100 to 400 mm

std::vector<FreeShape> free_shapes() {
  std::vector<FreeShape> shapes = {
      {"sphere", [](std::mt19937_64& g) { return test::sphere(3000, 100, g); },
       test::motion({0.3, 0.5, 0.8}, 40), "a sphere", 3, {}},
      {"cylinder", [](std::mt19937_64& g) { return test::cylinder(3000, 50, 300, g); },
       test::motion({0, 0, 1}, 30, {0, 0, 5}), "a cylinder", 2, {}},
      {"plane", [](std::mt19937_64& g) { return test::plane(3000, 200, g); },
       test::motion({0, 0, 1}, 10, {5, 3, 0}), "a plane", 3, {}},
      {"corridor", [](std::mt19937_64& g) { return test::corridor(3000, 100, 80, 400, g); },
       test::motion({0, 0, 1}, 0, {10, 0, 0}), "extruded along it", 1, {}},
  };
  std::mt19937_64 g(37);
  for (FreeShape& s : shapes) s.target = test::with_noise(s.sample(g), kNoise, g);
  return shapes;
}

// Another sample of the same surface, with its own noise: what a second scan of it holds.
Eigen::Matrix3Xd second_scan(const FreeShape& s, std::mt19937_64& g) {
  return test::with_noise(s.sample(g), kNoise, g);
}

std::size_t undetermined(const SurfaceDeterminacy& d) {
  std::size_t n = 0;
  for (const SurfaceMotion& m : d.motions) n += !m.determined;
  return n;
}

// Every cloud method on every shape: no result is "determined". A method that ends usable is
// ill-conditioned, the message names the shape's free motions; one that does not is a refusal
// too.
TEST(Determinacy, EveryMethodRefusesWhatTheShapeLeavesFree) {
  std::mt19937_64 g(3);
  for (const FreeShape& s : free_shapes()) {
    const Eigen::Matrix3Xd source = s.T.inverse() * second_scan(s, g);
    for (const CloudMethod method : {CloudMethod::Icp, CloudMethod::IcpNonLinear,
                                     CloudMethod::PointToPlane, CloudMethod::Gicp,
                                     CloudMethod::Ndt}) {
      CloudSettings cs;
      cs.method = method;
      cs.max_correspondence_distance_mm = 30;
      cs.ndt_resolution_mm = 15;
      const CloudResult r = register_clouds(source, Eigen::Matrix3Xd(), s.target,
                                            Eigen::Matrix3Xd(), Eigen::Isometry3d::Identity(), cs);
      SCOPED_TRACE(s.name + ", " + cloud_method_name(method) + ": " + r.detail);
      if (!r.usable()) continue;
      const Posedness& p = r.posedness;
      ASSERT_TRUE(p.surfaces.assessed);
      EXPECT_TRUE(p.ill_conditioned);
      EXPECT_NE(p.message.find(s.hint), std::string::npos) << p.message;
      EXPECT_EQ(undetermined(p.surfaces), s.free) << p.message;
      EXPECT_LT(p.surfaces.motions[0].constraint, 0.05);
    }
  }
}

// The cylinder's free turn is about its axis (z through the origin) and its free slide along
// it, as the closed form says.
TEST(Determinacy, TheCylindersFreeMotionsAreItsAxis) {
  const FreeShape s = free_shapes()[1];
  const SurfaceDeterminacy d = assess_surface_determinacy(s.target, {}, s.target, {}, 1);
  ASSERT_EQ(undetermined(d), 2u);
  for (int k = 0; k < 2; ++k) {
    const SurfaceMotion& m = d.motions[static_cast<std::size_t>(k)];
    EXPECT_GT(std::abs(m.axis.z()), 0.999) << m.axis.transpose();
    if (m.rotation_share >= 0.5) {
      EXPECT_LT(m.point.head<2>().norm(), 1.0) << m.point.transpose();  // on the axis (mm)
    }
  }
  EXPECT_NE(d.message.find("the rotation about (0.000, 0.000, 1.000)"), std::string::npos)
      << d.message;
}

// The median distance from the points of `p` to their nearest points of `q`, by brute force
// (the median: a slide moves a patch's rim off the patch, which is no part of the shape).
double median_nearest(const Eigen::Matrix3Xd& p, const Eigen::Matrix3Xd& q) {
  std::vector<double> d(static_cast<std::size_t>(p.cols()));
  for (Eigen::Index i = 0; i < p.cols(); ++i)
    d[static_cast<std::size_t>(i)] =
        std::sqrt((q.colwise() - p.col(i)).colwise().squaredNorm().minCoeff());
  std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
  return d[d.size() / 2];
}

// The motion `m` of the check, scaled to move the points by `size` RMS.
Eigen::Isometry3d as_motion(const SurfaceMotion& m, const Eigen::Matrix3Xd& p, double size) {
  if (m.rotation_share < 0.5) return test::motion({0, 0, 1}, 0, size * m.axis);
  const Eigen::Matrix3Xd r = p.colwise() - m.point;
  const Eigen::Matrix3Xd lever = r - m.axis * (m.axis.transpose() * r);
  const double radius = std::sqrt(lever.colwise().squaredNorm().mean());
  return test::motion(m.axis, size / radius * 180 / test::kPi, Eigen::Vector3d::Zero(), m.point);
}

// Brute force: the free motions the check names move the points along the surface (their
// distances to the target stay at the noise), the best-constrained one off it.
TEST(Determinacy, FreeMotionsKeepTheDistancesAndTheRestDoNot) {
  std::mt19937_64 g(5);
  for (const FreeShape& s : free_shapes()) {
    const Eigen::Matrix3Xd source = second_scan(s, g);  // registered, exactly
    const SurfaceDeterminacy d = assess_surface_determinacy(source, {}, s.target, {}, 1);
    SCOPED_TRACE(s.name + ": " + d.message);
    const double before = median_nearest(source, s.target);
    for (const SurfaceMotion& m : d.motions) {
      if (!m.determined) {  // 5 mm along the surface: the distances stay within the noise
        const double after = median_nearest(as_motion(m, source, 5) * source, s.target);
        EXPECT_LT(after, before + 0.3) << "free motion along " << m.axis.transpose();
      }
    }
    // 10 mm of the best-constrained motion (constraint 0.58 to 1): 6 to 10 mm off the surface.
    const double across =
        median_nearest(as_motion(d.motions.back(), source, 10) * source, s.target);
    EXPECT_GT(across, before + 2) << "constrained motion along " << d.motions.back().axis;
  }
}

// A shape that fixes all six: every motion determined (the least, a turn an ellipsoid's
// unequal axes fix, measured 0.18).
TEST(Determinacy, AnAsymmetricShapeFixesEveryMotion) {
  std::mt19937_64 g(9);
  const Eigen::Matrix3Xd p = test::with_noise(test::bumpy_surface(4000, g), 0.2, g);
  const SurfaceDeterminacy d = assess_surface_determinacy(p, {}, p, {}, 1);
  ASSERT_TRUE(d.assessed);
  EXPECT_FALSE(d.undetermined) << d.message;
  EXPECT_GT(d.motions[0].constraint, 1.5 * PosednessPolicy{}.min_surface_constraint);
}

PointSet read_pcd(const std::string& path, bool metres) {
  PointReadOptions ro;
  ro.drop_nonfinite = true;
  if (metres) ro.unit_to_mm = 1000, ro.unit_given = true;
  return read_points(path, ro);
}

// The good data: their least-constrained motion at least twice the bound (measured: the bunny
// pair 0.29, the Kinect pair 0.23, the shipped cell 0.36).
TEST(Determinacy, TheGoodDataAreFarFromTheBound) {
  const double bound = PosednessPolicy{}.min_surface_constraint;
  const auto weakest = [](const CloudResult& r) {
    EXPECT_TRUE(r.usable()) << r.detail;
    EXPECT_FALSE(r.posedness.ill_conditioned) << r.posedness.message;
    return r.posedness.surfaces.motions.empty() ? 0.0
                                                : r.posedness.surfaces.motions[0].constraint;
  };
  const std::string cell = std::string(COREG_SOURCE_DIR) + "/datasets/paper-cell/";
  CloudSettings cs;
  cs.max_correspondence_distance_mm = 20;
  const CloudResult c = register_clouds(read_points(cell + "tool.csv", {}).xyz, {},
                                        read_points(cell + "workpiece.csv", {}).xyz, {},
                                        Eigen::Isometry3d::Identity(), cs);
  EXPECT_GT(weakest(c), 2 * bound) << "the shipped cell";
  if (!std::filesystem::exists(kPcl + "/bun0.pcd"))
    GTEST_SKIP() << "skipped: " << kPcl << " is missing (../shared/datasets not present)";
  cs.max_correspondence_distance_mm = 0.05;  // PCL's own test, in the files' metres
  cs.translation_epsilon_mm = 1e-4;
  const CloudResult b = register_clouds(read_pcd(kPcl + "/bun0.pcd", false).xyz, {},
                                        read_pcd(kPcl + "/bun4.pcd", false).xyz, {},
                                        Eigen::Isometry3d::Identity(), cs);
  EXPECT_GT(weakest(b), 2 * bound) << "the bunny pair";
  cs.max_iterations = 30;
  const CloudResult k =
      register_clouds(read_pcd(kPcl + "/kinect_frame_20121214T142255.814212.pcd", false).xyz, {},
                      read_pcd(kPcl + "/kinect_frame_20121214T142256.068683.pcd", false).xyz, {},
                      Eigen::Isometry3d::Identity(), cs);
  EXPECT_GT(weakest(k), 2 * bound) << "the Kinect pair";
}

}  // namespace
}  // namespace coreg
