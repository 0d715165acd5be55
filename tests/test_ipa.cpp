// Single-robot mode (paper section 2.3) on a real robot: the Fraunhofer IPA UR10 measured by a
// laser tracker (../shared/datasets/ipa-ur10, series A). The reference is an independent reading
// of the file and Horn's closed-form quaternion fit, written here without coreg's code.
#include <Eigen/Eigenvalues>
#include <nlohmann/json.hpp>

#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "support/cli.hpp"
#include "support/support.hpp"

namespace coreg {
namespace {
namespace fs = std::filesystem;

const std::string kFile = std::string(COREG_SHARED_DATASETS) + "/ipa-ur10/measurements_grid.csv";

TEST(Ipa, SingleRobotModeMatchesAnIndependentFit) {
  if (!fs::exists(kFile))
    GTEST_SKIP() << "skipped: " << kFile << " is missing (../shared/datasets not present)";
  std::ifstream in(kFile);
  std::string line;
  std::getline(in, line);
  const auto header = test::split_fields(line, ';');
  auto col = [&](const std::string& name) {
    return static_cast<std::size_t>(std::find(header.begin(), header.end(), name) - header.begin());
  };
  const std::size_t gx = col("Goal x"), mx = col("measurement_x");
  std::vector<Eigen::Vector3d> d, m;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    const auto f = test::split_fields(line, ';');
    d.emplace_back(test::comma_number(f[gx]) * 1000, test::comma_number(f[gx + 1]) * 1000,
                   test::comma_number(f[gx + 2]) * 1000);
    m.emplace_back(test::comma_number(f[mx]), test::comma_number(f[mx + 1]),
                   test::comma_number(f[mx + 2]));
  }
  const auto n = static_cast<Eigen::Index>(d.size());
  Eigen::Matrix3Xd D(3, n), M(3, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    D.col(i) = d[static_cast<std::size_t>(i)];
    M.col(i) = m[static_cast<std::size_t>(i)];
  }
  const Eigen::Isometry3d T = test::horn(D, M);
  const Eigen::Matrix3Xd e = M - T * D;
  const Eigen::VectorXd eps = e.colwise().norm().transpose();

  const std::string dir =
      (fs::temp_directory_path() / ("coreg_ipa_" + std::to_string(::getpid()))).string();
  fs::create_directories(dir);
  const auto r = test::run(COREG_BINARY,
                           "analyze --measured '" + kFile + "' --desired '" + kFile +
                               "' --desired-columns 'Goal x,Goal y,Goal z' --desired-unit m "
                               "--measured-columns measurement_x,measurement_y,measurement_z "
                               "--id-column Timestamp --json ipa.json",
                           dir);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(test::slurp(dir + "/ipa.json"));
  fs::remove_all(dir);
  EXPECT_EQ(j["n_pairs"].get<Eigen::Index>(), n);
  EXPECT_EQ(n, 11911);
  const auto& res = j["residual"];
  // Agreement with the reference to 1e-6 mm: both are exact least-squares fits of the same data.
  EXPECT_NEAR(res["eps"]["mean"].get<double>(), eps.mean(), 1e-6);
  EXPECT_NEAR(res["eps"]["max"].get<double>(), eps.maxCoeff(), 1e-6);
  EXPECT_NEAR(res["eps"]["min"].get<double>(), eps.minCoeff(), 1e-6);
  EXPECT_NEAR(res["x"]["min"].get<double>(), e.row(0).minCoeff(), 1e-6);
  EXPECT_NEAR(res["y"]["max"].get<double>(), e.row(1).maxCoeff(), 1e-6);
  const double mz = e.row(2).mean();
  EXPECT_NEAR(res["z"]["std"].get<double>(),
              std::sqrt((e.row(2).array() - mz).square().sum() / static_cast<double>(n - 1)), 1e-6);
  // The dataset's README: a fit of base and probe offset (9 parameters) leaves about 1.1 mm mean;
  // a rigid fit of positions alone (6 parameters) cannot do better.
  EXPECT_GT(res["eps"]["mean"].get<double>(), 1.1);
  std::cerr << "IPA series A, rigid fit of " << n << " positions: mean eps " << res["eps"]["mean"]
            << " mm, max " << res["eps"]["max"] << " mm, sigma " << res["eps"]["std"] << " mm\n";
}

}  // namespace
}  // namespace coreg
