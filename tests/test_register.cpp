// coreg register and the cloud registration behind it. References: transforms built here (the
// target is the source moved by a known T), PCL's own test expectation on bun0 -> bun4, Horn's
// closed form for known pairs, and distances computed here by brute force.
#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include "coreg/core/error.hpp"
#include "coreg/io/point_file.hpp"
#include "coreg/io/text_table.hpp"
#include "coreg/registration/cloud.hpp"
#include "support/cli.hpp"
#include "support/shapes.hpp"
#include "support/support.hpp"

namespace coreg {
namespace {
namespace fs = std::filesystem;

const std::string kPcl = std::string(COREG_SHARED_DATASETS) + "/pcl";

// A closed, bumpy, asymmetric surface (mm): an ellipsoid 240 x 160 x 100 mm with ripples, so
// that every one of the six degrees of freedom is fixed by the shape.
Eigen::Matrix3Xd bumpy_surface(Eigen::Index n, std::uint64_t seed) {
  std::mt19937_64 g(seed);
  Eigen::Matrix3Xd p(3, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Vector3d u = test::random_unit(g);
    const double r =
        1 + 0.12 * std::sin(3 * u.x() + 1) * std::cos(2 * u.y()) + 0.08 * u.z() * u.x();
    p.col(i) = Eigen::Vector3d(120 * u.x(), 80 * u.y(), 50 * u.z()) * r;
  }
  return p;
}

Eigen::Isometry3d known_motion() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() =
      Eigen::AngleAxisd(4.0 * test::kPi / 180, Eigen::Vector3d(0.3, -0.5, 0.8).normalized())
          .toRotationMatrix();
  T.translation() = Eigen::Vector3d(6, -4, 3);
  return T;
}

struct Case {
  CloudMethod method;
  double rot_tol, trans_tol_mm;
};

TEST(RegisterClouds, EveryMethodRecoversAKnownMotion) {
  const Eigen::Matrix3Xd src = bumpy_surface(4000, 1);
  const Eigen::Isometry3d T = known_motion();
  const Eigen::Matrix3Xd tgt = T * src;
  const Eigen::Matrix3Xd none;
  // Exact correspondences exist: ICP and point-to-plane land on them to PCL's float resolution
  // (a 240 mm cloud holds about 1.5e-5 mm; measured 2e-6 and 3e-7 mm, 7e-9 and 2e-8 rad); PCL's
  // float Levenberg-Marquardt in icp-nl takes ever shorter steps and meets the epsilon about
  // 2e-4 rad short; GICP and NDT fit local planes and Gaussians and stop within their models'
  // bias (measured: icp-nl 1.8e-4 rad, 4.7e-3 mm; GICP 9e-6 rad, 1.6e-3 mm; NDT at 15 mm voxels
  // 1.6e-3 rad, 0.08 mm, and about 0.4 deg at 30 mm).
  for (const Case& c :
       {Case{CloudMethod::Icp, 1e-7, 2e-5}, Case{CloudMethod::IcpNonLinear, 5e-4, 1e-2},
        Case{CloudMethod::PointToPlane, 1e-7, 2e-5}, Case{CloudMethod::Gicp, 3e-5, 5e-3},
        Case{CloudMethod::Ndt, 3e-3, 0.15}}) {
    CloudSettings s;
    s.method = c.method;
    s.max_iterations = 100;
    s.translation_epsilon_mm = 1e-5;
    s.max_correspondence_distance_mm = 30;
    s.ndt_resolution_mm = 15;
    const CloudResult r = register_clouds(src, none, tgt, none, Eigen::Isometry3d::Identity(), s);
    SCOPED_TRACE(cloud_method_name(c.method) + ": " + r.detail);
    ASSERT_TRUE(r.usable());
    EXPECT_TRUE(test::near_transform(r.T_target_source, T, c.rot_tol, c.trans_tol_mm));
    // The fitness is PCL's formula over the distances, checked by brute force.
    double sum = 0;
    for (Eigen::Index i = 0; i < src.cols(); ++i) {
      const Eigen::Vector3d q = r.T_target_source * src.col(i);
      const double d = (tgt.colwise() - q).colwise().norm().minCoeff();
      EXPECT_NEAR(r.distance_mm[i], d, 1e-9);
      sum += d * d;
    }
    EXPECT_NEAR(r.fitness_mm2, sum / static_cast<double>(src.cols()), 1e-9 + 1e-9 * sum);
    EXPECT_EQ(r.inliers, static_cast<std::size_t>(src.cols()));
  }
}

// An organised scan marks invalid depth as one point, often 1e5 times. Copies of a target point
// add nothing a source point could pair with: point-to-plane and GICP (normals and covariances
// from each point's neighbours, found among the distinct points: among the copies, each copy's
// search visited every copy) recover the known motion as they do without them. Copies of a
// source point are residuals, each: point-to-plane's linear step still lands on the exact
// correspondences; GICP's optimiser, with one point weighing 15 times the rest, stops within
// 6e-4 rad and 0.04 mm (measured), looser than without.
TEST(RegisterClouds, RepeatedPointsChangeNoResult) {
  const Eigen::Matrix3Xd src = bumpy_surface(4000, 1);
  const Eigen::Isometry3d T = known_motion();
  const Eigen::Matrix3Xd tgt = T * src;
  constexpr Eigen::Index kCopies = 60000;
  Eigen::Matrix3Xd tgt_copies(3, tgt.cols() + kCopies), src_copies(3, src.cols() + kCopies);
  tgt_copies << tgt, tgt.col(17).replicate(1, kCopies);
  src_copies << src, src.col(5).replicate(1, kCopies);
  const Eigen::Matrix3Xd none;
  for (const Case& c :
       {Case{CloudMethod::PointToPlane, 1e-7, 2e-5}, Case{CloudMethod::Gicp, 3e-5, 5e-3}}) {
    CloudSettings s;
    s.method = c.method;
    s.max_iterations = 100;
    s.translation_epsilon_mm = 1e-5;
    s.max_correspondence_distance_mm = 30;
    for (const int copies : {0, 1, 2}) {  // none, in the target, in the source
      const CloudResult r =
          register_clouds(copies == 2 ? src_copies : src, none, copies == 1 ? tgt_copies : tgt,
                          none, Eigen::Isometry3d::Identity(), s);
      SCOPED_TRACE(cloud_method_name(c.method) + ", copies " + std::to_string(copies) + ": " +
                   r.detail);
      ASSERT_TRUE(r.usable());
      const bool weighted = copies == 2 && c.method == CloudMethod::Gicp;
      EXPECT_TRUE(test::near_transform(r.T_target_source, T, weighted ? 1e-3 : c.rot_tol,
                                       weighted ? 0.1 : c.trans_tol_mm));
    }
  }
}

// --translation-epsilon and --rotation-epsilon are a length and an angle in degrees for every
// method, as for compensate: a bound the first step already meets stops the run after it, a
// tight one runs on; an angle beyond 90 deg (a cosine's range once) is refused.
TEST(RegisterClouds, EpsilonsAreALengthAndAnAngleInDegrees) {
  const Eigen::Matrix3Xd src = bumpy_surface(2000, 3);
  const Eigen::Matrix3Xd tgt = known_motion() * src;
  const Eigen::Matrix3Xd none;
  for (CloudMethod m : {CloudMethod::Icp, CloudMethod::Gicp}) {
    CloudSettings s;
    s.method = m;
    s.max_iterations = 100;
    s.max_correspondence_distance_mm = 30;
    s.translation_epsilon_mm = 1e4;  // any first step is shorter
    s.rotation_epsilon_deg = 89;     // and turns less
    const CloudResult loose =
        register_clouds(src, none, tgt, none, Eigen::Isometry3d::Identity(), s);
    SCOPED_TRACE(cloud_method_name(m) + ": " + loose.detail);
    EXPECT_EQ(loose.termination, Termination::Converged);
    EXPECT_EQ(loose.iterations, 1);
    s.translation_epsilon_mm = 1e-5;
    s.rotation_epsilon_deg = 1e-6;
    const CloudResult tight =
        register_clouds(src, none, tgt, none, Eigen::Isometry3d::Identity(), s);
    EXPECT_GT(tight.iterations, 3);
    EXPECT_TRUE(test::near_transform(tight.T_target_source, known_motion(), 5e-5, 5e-3));
  }
  CloudSettings bad;
  bad.rotation_epsilon_deg = 90;
  EXPECT_THROW(bad.validate(), InputError);
}

TEST(RegisterClouds, FarFromTheOriginKeepsItsAccuracy) {
  // 1e6 mm away: PCL's floats would hold 0.06 mm there; the shift to the centroid keeps the
  // result as good as near the origin.
  const Eigen::Vector3d far(1e6, -2e6, 5e5);
  const Eigen::Matrix3Xd src = bumpy_surface(3000, 2).colwise() + far;
  Eigen::Isometry3d T = known_motion();
  T.translation() += far - T.linear() * far;  // the same motion about the far centre
  const Eigen::Matrix3Xd tgt = T * src;
  CloudSettings s;
  s.translation_epsilon_mm = 1e-5;
  s.max_iterations = 100;
  const Eigen::Matrix3Xd none;
  const CloudResult r = register_clouds(src, none, tgt, none, Eigen::Isometry3d::Identity(), s);
  ASSERT_TRUE(r.usable()) << r.detail;
  // Where the motion moves the cloud's points, it is right to PCL's float resolution of the
  // centred cloud (2e-5 mm; measured 4e-6 mm), not of the 1e6 mm coordinates (0.06 mm).
  const Eigen::Matrix3Xd diff = r.T_target_source * src - tgt;
  EXPECT_LT(diff.colwise().norm().maxCoeff(), 2e-5);
}

TEST(RegisterClouds, OneThreadOrTwoGiveTheSameBytes) {
  const Eigen::Matrix3Xd src = bumpy_surface(20000, 7);  // above the threshold for threads
  const Eigen::Matrix3Xd tgt = known_motion() * bumpy_surface(20000, 8);
  const Eigen::Matrix3Xd none;
  for (CloudMethod m : {CloudMethod::Icp, CloudMethod::PointToPlane}) {
    CloudSettings s;
    s.method = m;
    s.max_correspondence_distance_mm = 20;
    s.threads = 1;
    const CloudResult a = register_clouds(src, none, tgt, none, Eigen::Isometry3d::Identity(), s);
    s.threads = 2;
    const CloudResult b = register_clouds(src, none, tgt, none, Eigen::Isometry3d::Identity(), s);
    ASSERT_TRUE(a.usable()) << a.detail;
    EXPECT_EQ(a.T_target_source.matrix(), b.T_target_source.matrix()) << cloud_method_name(m);
    EXPECT_EQ(a.iterations, b.iterations);
    EXPECT_EQ(a.distance_mm, b.distance_mm);
  }
}

TEST(RegisterClouds, TheIterationCapIsNotCalledConvergence) {
  const Eigen::Matrix3Xd src = bumpy_surface(2000, 3);
  const Eigen::Matrix3Xd tgt = known_motion() * src;
  const Eigen::Matrix3Xd none;
  for (CloudMethod m : {CloudMethod::Icp, CloudMethod::IcpNonLinear, CloudMethod::PointToPlane,
                        CloudMethod::Gicp, CloudMethod::Ndt}) {
    CloudSettings s;
    s.method = m;
    s.max_iterations = 2;
    s.translation_epsilon_mm = 1e-6;
    s.rotation_epsilon_deg = 2.5e-6;  // a cosine of 1 - 1e-15
    const CloudResult r = register_clouds(src, none, tgt, none, Eigen::Isometry3d::Identity(), s);
    EXPECT_EQ(r.termination, Termination::MaxIterations)
        << cloud_method_name(m) << ": " << r.detail;
    EXPECT_EQ(r.iterations, 2) << cloud_method_name(m);
  }
}

TEST(RegisterClouds, ConvergingOnTheLastIterationAllowedIsConvergence) {
  // PCL tests its cap before its epsilons; a run whose last allowed step met them converged.
  const Eigen::Matrix3Xd src = bumpy_surface(2000, 9);
  const Eigen::Matrix3Xd tgt = known_motion() * src;
  const Eigen::Matrix3Xd none;
  CloudSettings s;
  s.max_correspondence_distance_mm = 30;
  s.max_iterations = 200;
  const CloudResult free_run =
      register_clouds(src, none, tgt, none, Eigen::Isometry3d::Identity(), s);
  ASSERT_EQ(free_run.termination, Termination::Converged) << free_run.detail;
  ASSERT_GT(free_run.iterations, 1);
  s.max_iterations = free_run.iterations;
  const CloudResult capped =
      register_clouds(src, none, tgt, none, Eigen::Isometry3d::Identity(), s);
  EXPECT_EQ(capped.termination, Termination::Converged) << capped.detail;
  EXPECT_EQ(capped.T_target_source.matrix(), free_run.T_target_source.matrix());
  s.max_iterations = free_run.iterations - 1;
  const CloudResult short_run =
      register_clouds(src, none, tgt, none, Eigen::Isometry3d::Identity(), s);
  EXPECT_EQ(short_run.termination, Termination::MaxIterations) << short_run.detail;
}

TEST(RegisterClouds, FailuresAreSaidAsTheyAre) {
  const Eigen::Matrix3Xd src = bumpy_surface(500, 4);
  const Eigen::Matrix3Xd none;
  Eigen::Matrix3Xd far = src;
  far.row(0).array() += 10000;  // 10 m away: no correspondence within 5 mm
  CloudSettings s;
  s.max_correspondence_distance_mm = 5;
  for (CloudMethod m : {CloudMethod::Icp, CloudMethod::Gicp}) {
    s.method = m;
    const CloudResult r = register_clouds(src, none, far, none, Eigen::Isometry3d::Identity(), s);
    EXPECT_EQ(r.termination, Termination::TooFewCorrespondences)
        << cloud_method_name(m) << ": " << r.detail;
  }
  // Collinear and coincident clouds fix no rigid transform.
  Eigen::Matrix3Xd line(3, 50);
  for (Eigen::Index i = 0; i < 50; ++i)
    line.col(i) = Eigen::Vector3d(1, 2, 3) * static_cast<double>(i);
  s.method = CloudMethod::Icp;
  s.max_correspondence_distance_mm = std::numeric_limits<double>::infinity();
  CloudResult r = register_clouds(line, none, src, none, Eigen::Isometry3d::Identity(), s);
  EXPECT_EQ(r.termination, Termination::Degenerate) << r.detail;
  EXPECT_NE(r.detail.find("on one line"), std::string::npos) << r.detail;
  const Eigen::Matrix3Xd same = Eigen::Matrix3Xd::Constant(3, 20, 7.0);
  r = register_clouds(src, none, same, none, Eigen::Isometry3d::Identity(), s);
  EXPECT_EQ(r.termination, Termination::Degenerate) << r.detail;
  // Coordinates PCL's float search cannot hold are bad input, not "collinear".
  Eigen::Matrix3Xd huge = src;
  huge(0, 3) = 1e20;
  EXPECT_THROW(register_clouds(huge, none, src, none, Eigen::Isometry3d::Identity(), s),
               InputError);
  // Rejection where PCL has no correspondence step is refused, not ignored.
  s.method = CloudMethod::Ndt;
  s.rejection = parse_rejection("median:3");
  EXPECT_THROW(register_clouds(src, none, src, none, Eigen::Isometry3d::Identity(), s), InputError);
}

// ---- the command line ----

class Register : public test::FolderTest {};

// An ASCII PCD with x y z, for NaN handling (NaN is how organised clouds mark missing depth).
std::string ascii_pcd(const Eigen::Matrix3Xd& p, std::size_t nan_every) {
  std::ostringstream s;
  const auto n = static_cast<std::size_t>(p.cols());
  s << "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH " << n
    << "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << n << "\nDATA ascii\n";
  s.precision(9);
  for (std::size_t i = 0; i < n; ++i) {
    if (nan_every && i % nan_every == 0) {
      s << "nan nan nan\n";
      continue;
    }
    const auto c = static_cast<Eigen::Index>(i);
    s << p(0, c) << ' ' << p(1, c) << ' ' << p(2, c) << '\n';
  }
  return s.str();
}

// The binary's outputs, not only the library's matrices: every byte of the matrix, the moved
// cloud and the distances is the same with 1 thread and with 2 (the JSON differs in its run time).
TEST_F(Register, OneThreadOrTwoWriteTheSameBytes) {
  const Eigen::Matrix3Xd src = bumpy_surface(30000, 11);  // above the threshold for threads
  write("src.pcd", ascii_pcd(src, 0));
  write("tgt.pcd", ascii_pcd(known_motion() * bumpy_surface(30000, 12), 0));
  for (const char* method : {"icp", "point-to-plane"}) {
    for (const char* t : {"1", "2"}) {
      const auto r = coreg(std::string("register src.pcd tgt.pcd --method ") + method +
                           " --max-correspondence-distance 20 --threads " + t + " --matrix m" + t +
                           ".txt -o moved" + t + ".pcd --distances d" + t + ".csv");
      ASSERT_EQ(r.code, 0) << r.err;
    }
    for (const char* f : {"m%.txt", "moved%.pcd", "d%.csv"}) {
      std::string a(f), b(f);
      a.replace(a.find('%'), 1, "1");
      b.replace(b.find('%'), 1, "2");
      const std::string bytes = test::slurp(path(a));
      EXPECT_GT(bytes.size(), 40u) << a;
      EXPECT_EQ(bytes, test::slurp(path(b))) << method << ": " << a << " vs " << b;
    }
  }
}

TEST_F(Register, WritesEveryOutputAndReadsThemBack) {
  const Eigen::Matrix3Xd src = bumpy_surface(1500, 5);
  const Eigen::Isometry3d T = known_motion();
  write("src.pcd", ascii_pcd(src, 10));  // every 10th point NaN: 150 left out
  write("tgt.pcd", ascii_pcd(T * src, 0));
  const auto r = coreg(
      "register src.pcd tgt.pcd --translation-epsilon 1e-5 --max-iterations 100 "
      "--max-correspondence-distance 20 --json r.json -o moved.ply --distances d.csv --map m.png");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("150 points with a NaN or infinite coordinate left out, 1350 kept"),
            std::string::npos)
      << r.err;
  const auto j = nlohmann::json::parse(test::slurp(path("r.json")));
  EXPECT_EQ(j["termination"], "converged");
  EXPECT_EQ(j["source"]["nonfinite_removed"], 150);
  Eigen::Matrix4d M;
  for (int i = 0; i < 4; ++i)
    for (int k = 0; k < 4; ++k) M(i, k) = j["T_target_source"]["matrix"][i][k].get<double>();
  Eigen::Isometry3d got;
  got.matrix() = M;
  // The ascii PCD holds floats: 9 digits of 150 mm.
  EXPECT_TRUE(test::near_transform(got, T, 1e-5, 1e-3));
  // stdout holds the same 4x4 matrix.
  std::istringstream out(r.out);
  for (int i = 0; i < 4; ++i)
    for (int k = 0; k < 4; ++k) {
      double v = 0;
      out >> v;
      EXPECT_NEAR(v, M(i, k), 1e-12);
    }
  // The registered cloud is the kept source moved by the result, in double precision.
  PointReadOptions keep_finite;
  keep_finite.drop_nonfinite = true;
  const PointSet src_read = read_points(path("src.pcd"), keep_finite);
  const PointSet moved = read_points(path("moved.ply"), {});
  ASSERT_EQ(moved.size(), 1350u);
  EXPECT_LT((moved.xyz - got * src_read.xyz).cwiseAbs().maxCoeff(), 1e-9);
  // Distances: brute force against the target file's points.
  const PointSet tgt_read = read_points(path("tgt.pcd"), {});
  const TextTable d = read_text_table(path("d.csv"), {});
  ASSERT_EQ(d.rows.size(), 1350u);
  for (std::size_t i = 0; i < d.rows.size(); i += 97) {
    const Eigen::Vector3d q = moved.xyz.col(static_cast<Eigen::Index>(i));
    const double brute = (tgt_read.xyz.colwise() - q).colwise().norm().minCoeff();
    EXPECT_NEAR(std::stod(d.rows[i].fields[4]), brute, 1e-6);
  }
  EXPECT_TRUE(exists("m.png"));
}

TEST_F(Register, PcdOutputReadsBackAndLinksStayLinks) {
  const Eigen::Matrix3Xd src = bumpy_surface(800, 12);
  write("src.pcd", ascii_pcd(src, 0));
  write("tgt.pcd", ascii_pcd(known_motion() * src, 0));
  write("real.txt", "old\n");
  std::filesystem::create_symlink("real.txt", path("link.txt"));
  const auto r = coreg(
      "register src.pcd tgt.pcd --max-correspondence-distance 20 -o moved.pcd --matrix link.txt "
      "--distances D.CSV");
  ASSERT_EQ(r.code, 0) << r.err;
  const PointSet moved = read_points(path("moved.pcd"), {});
  ASSERT_EQ(moved.size(), 800u);
  EXPECT_TRUE(std::filesystem::is_symlink(path("link.txt")));
  EXPECT_NE(test::slurp(path("real.txt")), "old\n");
  // The same through the moved file: registering it again moves it by (almost) nothing.
  const auto again =
      coreg("register moved.pcd tgt.pcd --max-correspondence-distance 20 --json j.json");
  ASSERT_EQ(again.code, 0) << again.err;
  const auto j = nlohmann::json::parse(test::slurp(path("j.json")));
  // Float resolution of the centred cloud (measured 1.7e-6 mm).
  EXPECT_LT(std::abs(j["T_target_source"]["translation_mm"][0].get<double>()), 2e-5);
}

TEST_F(Register, NanRowsInTextAreLeftOutAndOrderPairingRefusesThem) {
  write("a.csv", "x,y,z\n0,0,0\nnan,nan,nan\n100,0,0\n0,100,0\n0,0,100\n");
  write("b.csv", "x,y,z\n1,0,0\n101,0,0\n1,100,0\n1,0,100\n");
  auto r = coreg("register a.csv b.csv --json j.json");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("1 points with a NaN"), std::string::npos) << r.err;
  r = coreg("register a.csv b.csv --method pairs --pair-by order");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("no longer line up"), std::string::npos) << r.err;
  // An infinity is not a missing point.
  write("inf.csv", "x,y,z\n0,0,0\n1e400,0,0\n100,0,0\n0,100,0\n");
  r = coreg("register inf.csv b.csv");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("inf.csv:3"), std::string::npos) << r.err;
}

TEST_F(Register, PairsMatchHornsClosedForm) {
  std::mt19937_64 g(11);
  const Eigen::Matrix3Xd src = test::random_points(g, 40, 300);
  const Eigen::Isometry3d T = test::random_transform(g, 30, 200);
  Eigen::Matrix3Xd tgt = T * src;
  for (Eigen::Index i = 0; i < tgt.cols(); ++i)
    tgt.col(i) +=
        Eigen::Vector3d(test::uniform(g, -1, 1), test::uniform(g, -1, 1), test::uniform(g, -1, 1)) *
        0.05;
  auto csv = [](const Eigen::Matrix3Xd& p, bool reversed) {
    std::string s = "id,x,y,z\n";
    for (Eigen::Index k = 0; k < p.cols(); ++k) {
      const Eigen::Index i = reversed ? p.cols() - 1 - k : k;
      s += "P" + std::to_string(i) + "," + format_number(p(0, i)) + "," + format_number(p(1, i)) +
           "," + format_number(p(2, i)) + "\n";
    }
    return s;
  };
  write("a.csv", csv(src, false));
  write("b.csv", csv(tgt, true));  // other order: pairing by id
  const auto r = coreg("register a.csv b.csv --method pairs --json r.json");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(test::slurp(path("r.json")));
  Eigen::Isometry3d got;
  for (int i = 0; i < 4; ++i)
    for (int k = 0; k < 4; ++k)
      got.matrix()(i, k) = j["T_target_source"]["matrix"][i][k].get<double>();
  EXPECT_TRUE(test::near_transform(got, test::horn(src, tgt), 1e-12, 1e-9));
}

TEST_F(Register, NothingIsWrittenWhenItFailsOrWouldOverwriteAnInput) {
  const Eigen::Matrix3Xd src = bumpy_surface(300, 6);
  write("src.pcd", ascii_pcd(src, 0));
  Eigen::Matrix3Xd far = src;
  far.row(2).array() += 5000;
  write("far.pcd", ascii_pcd(far, 0));
  auto r = coreg("register src.pcd far.pcd --max-correspondence-distance 1 --json r.json -o o.pcd");
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_NE(r.err.find("too_few_correspondences"), std::string::npos) << r.err;
  EXPECT_FALSE(exists("r.json"));
  EXPECT_FALSE(exists("o.pcd"));
  const std::string before = test::slurp(path("src.pcd"));
  // A missing output folder is found before any work, so no other output is written.
  r = coreg("register src.pcd far.pcd --matrix m.txt --map nofolder/m.png");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("nofolder"), std::string::npos) << r.err;
  EXPECT_FALSE(exists("m.txt"));
  r = coreg("register src.pcd far.pcd --matrix same.txt --distances same.txt");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("writes the same file"), std::string::npos) << r.err;
  r = coreg("register src.pcd src.pcd -o src.pcd");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("is an input file"), std::string::npos) << r.err;
  EXPECT_EQ(test::slurp(path("src.pcd")), before);
  // All-NaN input is an error that names the file.
  write("nan.pcd", ascii_pcd(src, 1));
  r = coreg("register nan.pcd src.pcd");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("nan.pcd"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("none of the 300 points is finite"), std::string::npos) << r.err;
}

// The shapes that fix no pose, on the command line: exit 3 naming what is free, and no output
// written (an earlier file left as it was); --allow-ill-conditioned gives the result with the
// per-motion figures in the JSON.
TEST_F(Register, ShapesThatFixNoPoseAreRefusedAndWriteNothing) {
  std::mt19937_64 g(21);
  const Eigen::Matrix3Xd sphere = test::with_noise(test::sphere(4000, 100, g), 0.2, g);
  const Eigen::Matrix3Xd cylinder = test::with_noise(test::cylinder(4000, 50, 300, g), 0.2, g);
  write("sphere.pcd", ascii_pcd(sphere, 0));
  write("sphere40.pcd", ascii_pcd(test::motion({0.3, 0.5, 0.8}, 40) *
                                      test::with_noise(test::sphere(4000, 100, g), 0.2, g), 0));
  write("cyl.pcd", ascii_pcd(cylinder, 0));
  write("cyl30.pcd", ascii_pcd(test::motion({0, 0, 1}, 30) *
                                   test::with_noise(test::cylinder(4000, 50, 300, g), 0.2, g), 0));
  write("r.json", "{\"earlier\": true}\n");
  const std::string earlier = test::slurp(path("r.json"));
  struct Refusal {
    std::string args, fragment;
  };
  for (const Refusal& c : {Refusal{"sphere40.pcd sphere.pcd --method global", "a sphere"},
                           Refusal{"sphere40.pcd sphere.pcd --method icp", "a sphere"},
                           Refusal{"cyl30.pcd cyl.pcd --method icp", "a cylinder"},
                           Refusal{"cyl30.pcd cyl.pcd --method point-to-plane", "a cylinder"},
                           Refusal{"cyl30.pcd cyl.pcd --method gicp", "a cylinder"}}) {
    const auto r = coreg("register " + c.args + " --json r.json -o moved.pcd --distances d.csv");
    EXPECT_EQ(r.code, 3) << c.args << ": " << r.err;
    EXPECT_NE(r.err.find(c.fragment), std::string::npos) << c.args << ": " << r.err;
    EXPECT_NE(r.err.find("--allow-ill-conditioned gives the result anyway"), std::string::npos)
        << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << "one line: " << r.err;
    EXPECT_EQ(test::slurp(path("r.json")), earlier) << c.args;
    EXPECT_FALSE(exists("moved.pcd")) << c.args;
    EXPECT_FALSE(exists("d.csv")) << c.args;
  }
  const auto r = coreg("register cyl30.pcd cyl.pcd --method icp --allow-ill-conditioned --json r.json");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("warning: register: undetermined by the surfaces"), std::string::npos)
      << r.err;
  const auto j = nlohmann::json::parse(test::slurp(path("r.json")));
  EXPECT_TRUE(j["ill_conditioned"].get<bool>());
  const auto& motions = j["posedness"]["surfaces"]["motions"];
  ASSERT_EQ(motions.size(), 6u);
  // The two least constrained: the turn about the axis (z) and the slide along it.
  EXPECT_NE(motions[0]["kind"], motions[1]["kind"]);
  for (int k = 0; k < 2; ++k) {
    EXPECT_GT(std::abs(motions[k]["axis"][2].get<double>()), 0.999) << motions[k];
    EXPECT_FALSE(motions[k]["determined"].get<bool>());
  }
  EXPECT_TRUE(motions[2]["determined"].get<bool>());
  EXPECT_LT(motions[0]["constraint"].get<double>(), 0.05);
  EXPECT_GT(motions[2]["constraint"].get<double>(), 0.3);
}

// An exact start is not divergence: NDT's Gaussians move an exact copy by a fraction of the
// point spacing, which a floor of one spacing does not call growth.
TEST_F(Register, AnExactCopyIsNotDivergence) {
  const std::string b0 = kPcl + "/bun0.pcd";
  if (!fs::exists(b0))
    GTEST_SKIP() << "skipped: " << kPcl << " is missing (../shared/datasets not present)";
  for (const char* method : {"ndt", "icp", "gicp", "point-to-plane"}) {
    const auto r = coreg("register " + b0 + " " + b0 + " --method " + method);
    EXPECT_EQ(r.code, 0) << method << ": " << r.err;
    EXPECT_EQ(r.err.find("diverged"), std::string::npos) << method << ": " << r.err;
  }
}

// PCL's own registration test: bun0 -> bun4 with IterativeClosestPoint, 50 iterations,
// transformation epsilon 1e-8, maximum correspondence distance 0.05, expects this within 1e-3.
TEST_F(Register, MatchesPclsOwnTestOnTheBunny) {
  const std::string b0 = kPcl + "/bun0.pcd", b4 = kPcl + "/bun4.pcd";
  if (!fs::exists(b0) || !fs::exists(b4))
    GTEST_SKIP() << "skipped: " << kPcl << " is missing (../shared/datasets not present)";
  // The files are in metres; read as they are, the lengths are PCL's numbers.
  const auto r = coreg("register '" + b0 + "' '" + b4 +
                       "' --max-iterations 50 --translation-epsilon 1e-4 "
                       "--max-correspondence-distance 0.05 --json r.json");
  ASSERT_EQ(r.code, 0) << r.err;
  const double expected[3][4] = {{0.8806, 0.0365, -0.4724, 0.03453},
                                 {-0.02354, 0.9992, 0.03326, -0.001519},
                                 {0.4732, -0.01817, 0.8808, 0.04116}};
  const auto j = nlohmann::json::parse(test::slurp(path("r.json")));
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 4; ++k)
      EXPECT_NEAR(j["T_target_source"]["matrix"][i][k].get<double>(), expected[i][k], 1e-3)
          << "element (" << i << ", " << k << ")";
  // A PCD file names no unit: the lengths are reported in the files' own, never as mm.
  EXPECT_EQ(j["unit"], "not given: the files' own (every _mm figure is in it)");
  EXPECT_NE(r.err.find("T_target_source: t = (0.0345, -0.0015, 0.0411) (the files' unit)"),
            std::string::npos)
      << r.err;
  EXPECT_EQ(r.err.find(" mm"), std::string::npos) << r.err;
  // In mm (--unit m) the same registration, translation scaled.
  const auto rm = coreg("register '" + b0 + "' '" + b4 +
                        "' --unit m --max-iterations 50 --translation-epsilon 0.1 "
                        "--max-correspondence-distance 50 --json rm.json");
  ASSERT_EQ(rm.code, 0) << rm.err;
  const auto jm = nlohmann::json::parse(test::slurp(path("rm.json")));
  EXPECT_EQ(jm["unit"], "mm");
  EXPECT_NE(rm.err.find("T_target_source: t = (34.5"), std::string::npos) << rm.err;
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 4; ++k)
      EXPECT_NEAR(jm["T_target_source"]["matrix"][i][k].get<double>(),
                  expected[i][k] * (k == 3 ? 1000 : 1), k == 3 ? 1.0 : 1e-3);
}

}  // namespace
}  // namespace coreg
