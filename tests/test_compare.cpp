// coreg compare and the validation behind it. References: leave-one-out residuals recomputed
// here with Horn's closed form, rotations of known angle, and the simulator's truth for the
// shipped paper cell.
#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <map>
#include <random>

#include "coreg/core/error.hpp"
#include "coreg/io/text_table.hpp"
#include "coreg/jobs/compare.hpp"
#include "coreg/registration/statistics.hpp"
#include "coreg/registration/validation.hpp"
#include "support/cli.hpp"
#include "support/support.hpp"

namespace coreg {
namespace {

TEST(Validation, TransformErrorIsTheAngleAndTheDistance) {
  for (double deg : {1e-7, 1e-3, 0.5, 30.0, 179.0}) {
    const Eigen::Vector3d axis = Eigen::Vector3d(1, -2, 0.5).normalized();
    Eigen::Isometry3d truth = Eigen::Isometry3d::Identity();
    truth.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    truth.translation() = Eigen::Vector3d(10, 20, 30);
    Eigen::Isometry3d est = truth;
    est.linear() =
        Eigen::AngleAxisd(deg * test::kPi / 180, axis).toRotationMatrix() * truth.linear();
    est.translation() += Eigen::Vector3d(3, 4, 12);  // 13 mm
    const TransformError e = transform_error(est, truth);
    EXPECT_NEAR(e.rotation_deg, deg, 1e-12 + 1e-9 * deg);
    EXPECT_NEAR(e.translation_mm, 13.0, 1e-12);
  }
}

TEST(Validation, MedianIsTheMiddleOrTheMeanOfTheTwoMiddleValues) {
  EXPECT_EQ(median({3, 1, 2}), 2);
  EXPECT_EQ(median({4, 1, 3, 2}), 2.5);
  EXPECT_EQ(median({7}), 7);
  EXPECT_TRUE(std::isnan(median({})));
}

TEST(Validation, FoldsAreBalancedAndSeeded) {
  const auto a = make_folds(103, 5, 7), b = make_folds(103, 5, 7), c = make_folds(103, 5, 8);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
  std::map<int, int> size;
  for (int f : a) ++size[f];
  ASSERT_EQ(size.size(), 5u);
  for (const auto& [f, n] : size) EXPECT_TRUE(n == 20 || n == 21) << "fold " << f << ": " << n;
  EXPECT_THROW(make_folds(4, 5, 1), InputError);
  EXPECT_THROW(make_folds(10, 1, 1), InputError);
}

// The folds are defined as the seeded draws sorted in full (ties by index) and dealt in turn;
// make_folds sorts in buckets of the draws' top bits. Sizes around its bucket counts, and
// draws that tie, must give the definition's folds.
TEST(Validation, FoldsAreTheFullSortOfTheSeededDraws) {
  for (const std::size_t n : {2, 3, 64, 1000, 4097, 300000}) {
    for (const std::uint64_t seed : {1u, 99u}) {
      std::mt19937_64 g(seed);
      std::vector<std::pair<std::uint64_t, std::size_t>> order(n);
      for (std::size_t i = 0; i < n; ++i) order[i] = {g(), i};
      std::sort(order.begin(), order.end());
      std::vector<int> fold(n);
      for (std::size_t i = 0; i < n; ++i) fold[order[i].second] = static_cast<int>(i % 2);
      EXPECT_EQ(make_folds(n, 2, seed), fold) << n << " items, seed " << seed;
    }
  }
}

// compare --seeds N keeps a method's residuals for its chart in memory that does not grow with
// N: every one up to the capacity (their pooled values exactly), beyond it a uniform sample.
TEST(ResidualSampleTest, KeepsAllUpToItsCapacityThenAUniformSample) {
  const std::size_t cap = ResidualSample::kCapacity;
  ResidualSample few;
  const std::vector<double> a = {3, 1, 2}, b = {7, 5};
  few.add(a);
  few.add(b);
  EXPECT_EQ(few.values(), (std::vector<double>{3, 1, 2, 7, 5}));
  ResidualSample many, again;
  std::vector<double> seed(cap / 4);
  double total = 0;
  for (int s = 0; s < 40; ++s) {  // 10 times the capacity, a seed at a time
    for (std::size_t i = 0; i < seed.size(); ++i)
      seed[i] = static_cast<double>(s * seed.size() + i), total += seed[i];
    many.add(seed);
    again.add(seed);
  }
  ASSERT_EQ(many.values().size(), cap);
  EXPECT_EQ(many.seen(), 10 * cap);
  EXPECT_EQ(many.values(), again.values());  // seeded
  // A uniform sample of 65,536 from 0 .. N-1: its mean within 5 standard errors of (N-1)/2
  // (N / sqrt(12 x 65,536) each), and values from every tenth of the range.
  const double n = static_cast<double>(10 * cap);
  double mean = 0;
  std::vector<int> tenth(10, 0);
  for (const double v : many.values()) {
    mean += v / static_cast<double>(cap);
    ++tenth[static_cast<std::size_t>(10 * v / n)];
  }
  EXPECT_NEAR(mean, total / n, 5 * n / std::sqrt(12.0 * static_cast<double>(cap)));
  for (int t : tenth) EXPECT_NEAR(t, static_cast<double>(cap) / 10, 5 * std::sqrt(cap / 10.0));
}

class Compare : public test::FolderTest {
 protected:
  static std::string csv(const Eigen::Matrix3Xd& p) {
    std::string s = "id,x,y,z\n";
    for (Eigen::Index i = 0; i < p.cols(); ++i)
      s += "P" + std::to_string(i) + "," + format_number(p(0, i)) + "," + format_number(p(1, i)) +
           "," + format_number(p(2, i)) + "\n";
    return s;
  }
  // The rows of compare's CSV by method and seed, each column by name.
  std::map<std::string, std::map<std::string, std::string>> rows(const std::string& file) const {
    const TextTable t = read_text_table(path(file), {});
    std::map<std::string, std::map<std::string, std::string>> out;
    for (const TextRow& r : t.rows) {
      std::map<std::string, std::string> m;
      for (std::size_t k = 0; k < t.header.size(); ++k) m[t.header[k]] = r.fields.at(k);
      out[m["method"] + "#" + m["seed"]] = m;
    }
    return out;
  }
};

TEST_F(Compare, HeldOutResidualsAreLeaveOneOutWhenEveryPairIsAFold) {
  std::mt19937_64 g(3);
  const Eigen::Index n = 12;
  const Eigen::Matrix3Xd s = test::random_points(g, n, 200);
  const Eigen::Isometry3d T = test::random_transform(g, 20, 100);
  Eigen::Matrix3Xd t = T * s;
  for (Eigen::Index i = 0; i < n; ++i)
    t.col(i) +=
        Eigen::Vector3d(test::uniform(g, -1, 1), test::uniform(g, -1, 1), test::uniform(g, -1, 1)) *
        0.3;
  write("s.csv", csv(s));
  write("t.csv", csv(t));
  const auto r = coreg("compare s.csv t.csv --methods svd,dq --folds 12 --csv out.csv");
  ASSERT_EQ(r.code, 0) << r.err;
  // Leave one out, by brute force with Horn's quaternion fit.
  double sum = 0, sq = 0, mx = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    std::vector<Eigen::Index> keep;
    for (Eigen::Index k = 0; k < n; ++k)
      if (k != i) keep.push_back(k);
    const Eigen::Isometry3d Ti = test::horn(s(Eigen::all, keep), t(Eigen::all, keep));
    const double d = (Ti * s.col(i) - t.col(i)).norm();
    sum += d, sq += d * d, mx = std::max(mx, d);
  }
  const auto m = rows("out.csv");
  for (const std::string method : {"svd", "dq"}) {
    const auto& row = m.at(method + "#1");
    EXPECT_NEAR(std::stod(row.at("heldout_mean_mm")), sum / n, 1e-9) << method;
    EXPECT_NEAR(std::stod(row.at("heldout_rms_mm")), std::sqrt(sq / n), 1e-9) << method;
    EXPECT_NEAR(std::stod(row.at("heldout_max_mm")), mx, 1e-9) << method;
    // The held-out residuals are larger than the fitted ones: the fit saw its own points.
    EXPECT_GT(std::stod(row.at("heldout_rms_mm")), std::stod(row.at("residual_rms_mm")));
  }
}

// The paper cell with 5 % gross outliers: the rejecting methods find the truth, the plain
// ones are pulled off it, on every seed.
TEST_F(Compare, RejectingMethodsBeatPlainOnesOnThePaperCellWithOutliers) {
  const std::string d = std::string(COREG_SOURCE_DIR) + "/datasets/paper-cell/";
  const auto r = coreg("compare " + d + "tool.csv " + d + "workpiece.csv --into " + d +
                       "tool_base.json --truth " + d +
                       "truth.json --truth-key C_ideal_B_T --outliers 0.05 --seeds 3 "
                       "--csv out.csv --json out.json --chart chart.png");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("svd+median:3"), std::string::npos) << r.out;
  const auto m = rows("out.csv");
  ASSERT_EQ(m.size(), 18u);  // 6 default methods x 3 seeds
  for (int seed = 1; seed <= 3; ++seed) {
    const std::string k = "#" + std::to_string(seed);
    for (const std::string plain : {"svd", "dq", "lm"})
      for (const std::string rej : {"svd+median:3", "svd+trimmed:0.9"}) {
        SCOPED_TRACE(plain + " vs " + rej + k);
        EXPECT_LT(std::stod(m.at(rej + k).at("translation_error_mm")),
                  0.1 * std::stod(m.at(plain + k).at("translation_error_mm")));
        EXPECT_LT(std::stod(m.at(rej + k).at("rotation_error_deg")),
                  0.1 * std::stod(m.at(plain + k).at("rotation_error_deg")));
      }
    // Without outliers the fit agrees with the ideal T_C to 0.006 mm; with them rejected, the
    // median rejection stays within 0.05 mm, and 26 of 511 pairs (5 %) are outliers.
    EXPECT_LT(std::stod(m.at("svd+median:3" + k).at("translation_error_mm")), 0.05);
    EXPECT_LE(std::stoi(m.at("svd+median:3" + k).at("inliers")), 511 - 26);
  }
  const auto j = nlohmann::json::parse(test::slurp(path("out.json")));
  EXPECT_EQ(j["rows"].size(), 18u);
  EXPECT_EQ(j["problem"], "pairs");
  EXPECT_TRUE(exists("chart.png"));
}

TEST_F(Compare, CloudsFromAPerturbedStart) {
  std::mt19937_64 g(5);
  Eigen::Matrix3Xd s(3, 3000);
  for (Eigen::Index i = 0; i < s.cols(); ++i) {  // a bumpy, asymmetric closed surface
    const Eigen::Vector3d u = test::random_unit(g);
    s.col(i) = Eigen::Vector3d(120 * u.x(), 80 * u.y(), 50 * u.z()) *
               (1 + 0.12 * std::sin(3 * u.x() + 1) * std::cos(2 * u.y()));
  }
  const Eigen::Isometry3d T = test::random_transform(g, 10, 20);
  auto xyz = [](const Eigen::Matrix3Xd& p) {
    std::string out = "x,y,z\n";
    for (Eigen::Index i = 0; i < p.cols(); ++i)
      out += format_number(p(0, i)) + "," + format_number(p(1, i)) + "," + format_number(p(2, i)) +
             "\n";
    return out;
  };
  write("s.csv", xyz(s));
  write("t.csv", xyz(T * s));
  std::ofstream(path("truth.txt")) << T.matrix().format(Eigen::IOFormat(Eigen::FullPrecision));
  const auto r = coreg(
      "compare s.csv t.csv --methods icp,point-to-plane,gicp --truth truth.txt --initial-error 3,5 "
      "--seeds 2 --max-correspondence-distance 30 --translation-epsilon 1e-5 --max-iterations "
      "100 --csv out.csv");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto m = rows("out.csv");
  ASSERT_EQ(m.size(), 6u);
  for (const auto& [key, row] : m) {
    EXPECT_EQ(row.at("termination"), "converged") << key;
    EXPECT_LT(std::stod(row.at("rotation_error_deg")), 0.01) << key;
    EXPECT_LT(std::stod(row.at("translation_error_mm")), 0.05) << key;
    EXPECT_EQ(row.at("heldout_rms_mm"), "") << key;  // no folds for clouds
  }
  // Stopped at its cap (2 iterations from 3 deg off): a result, but not "ok" in the table,
  // whose columns line up with their header however wide a cell is.
  const auto capped = coreg(
      "compare s.csv t.csv --methods icp,gicp --truth truth.txt --initial-error 3,5 "
      "--max-correspondence-distance 30 --max-iterations 2");
  ASSERT_EQ(capped.code, 0) << capped.err;
  std::istringstream lines(capped.out);
  std::string line, header;
  std::vector<std::string> table;
  while (std::getline(lines, line)) {
    if (line.rfind("method", 0) == 0) header = line;
    if (!header.empty() && line.rfind("ok:", 0) == 0) break;
    if (!header.empty()) table.push_back(line);
  }
  ASSERT_EQ(table.size(), 3u) << capped.out;
  for (const auto& row : table) EXPECT_EQ(row.size(), header.size()) << row;
  EXPECT_NE(table[1].find(" 0/1 "), std::string::npos) << table[1];
  EXPECT_NE(capped.out.find("icp, seed 1: max_iterations"), std::string::npos) << capped.out;
  EXPECT_EQ(capped.out.find("ho_rms"), std::string::npos);  // clouds: no held-out column
}

TEST_F(Compare, BadRequestsAreRefused) {
  write("s.csv", "id,x,y,z\nA,0,0,0\nB,1,0,0\nC,0,1,0\nD,0,0,1\n");
  auto r = coreg("compare s.csv s.csv --methods svd,bogus");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("'bogus'"), std::string::npos) << r.err;
  r = coreg("compare s.csv s.csv --initial-error 5,5");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("paired problem"), std::string::npos) << r.err;
  r = coreg("compare s.csv s.csv --methods ndt+median:3 --problem clouds");
  EXPECT_EQ(r.code, 2);
  r = coreg("compare s.csv s.csv --methods svd,svd");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("listed twice"), std::string::npos) << r.err;
  r = coreg("compare s.csv s.csv --truth-key C_ideal_B_T");
  EXPECT_EQ(r.code, 2);
  // Nothing usable is exit 3: every pair lies on one line.
  write("line.csv", "id,x,y,z\nA,0,0,0\nB,1,0,0\nC,2,0,0\nD,3,0,0\n");
  r = coreg("compare line.csv line.csv --methods svd,dq --folds 2");
  EXPECT_EQ(r.code, 3) << r.out << r.err;
  EXPECT_NE(r.err.find("no method gave a well-posed transform (svd, seed 1: degenerate"),
            std::string::npos)
      << r.err;
  EXPECT_EQ(r.out, "");
  r = coreg("compare s.csv s.csv --folds 9 --csv s.csv");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("is an input file"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace coreg
