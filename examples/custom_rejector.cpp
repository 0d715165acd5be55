// A rejection rule of one's own, known to coreg by one registration line: here the median
// absolute deviation (a pair is rejected when its residual exceeds the median by more than K
// robust standard deviations, 1.4826 MAD). It then works wherever coreg's rules do: in
// estimate_rigid's fit-reject rounds below, and in compensate, register and compare.
// Usage: example_custom_rejector (prints the rejected pairs of a cell with 5 gross outliers).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "coreg/core/error.hpp"
#include "coreg/io/text_table.hpp"
#include "coreg/registration/estimation.hpp"
#include "coreg/registration/rejection.hpp"

namespace {

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t m = v.size() / 2;
  return v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

class Mad final : public coreg::Rejector {
 public:
  explicit Mad(double k) : k_(k) {}
  std::string name() const override { return "mad:" + coreg::format_number(k_); }
  std::vector<bool> keep(const Eigen::VectorXd& r) const override {
    const double limit = this->limit(r);
    std::vector<bool> in(static_cast<std::size_t>(r.size()));
    for (Eigen::Index i = 0; i < r.size(); ++i) in[static_cast<std::size_t>(i)] = r[i] <= limit;
    return in;
  }
  std::string reason(double r, const Eigen::VectorXd& all) const override {
    return "residual " + coreg::format_fixed(r, 4) + " mm > median + " + coreg::format_number(k_) +
           " x 1.4826 MAD = " + coreg::format_fixed(limit(all), 4) + " mm";
  }

 private:
  double limit(const Eigen::VectorXd& r) const {
    std::vector<double> v(r.data(), r.data() + r.size());
    const double m = median(v);
    for (double& x : v) x = std::abs(x - m);
    return m + k_ * 1.4826 * median(v);
  }
  double k_;
};

}  // namespace

int main() {
  // The registration line.
  coreg::register_rejector({"mad", "<k>", "mad:3.5", "residual beyond median + k x 1.4826 MAD",
                            [](double k, const std::string& spec, const coreg::RejectorOptions&) {
                              if (!(k > 0)) throw coreg::InputError(spec + ": k must be positive");
                              return std::make_shared<const Mad>(k);
                            }});
  // A workspace of 125 pairs, 0.02 mm noise, pairs 10, 40, 70, 100 and 120 moved by 5 mm.
  std::mt19937_64 g(7);
  std::normal_distribution<double> N(0, 0.02);
  Eigen::Matrix3Xd s(3, 125), t(3, 125);
  const Eigen::Isometry3d T = Eigen::Translation3d(3, -2, 1) *
                              Eigen::AngleAxisd(0.01, Eigen::Vector3d(1, 2, 3).normalized());
  for (int i = 0; i < 125; ++i) {
    s.col(i) = Eigen::Vector3d(100.0 * (i % 5), 100.0 * (i / 5 % 5), 100.0 * (i / 25));
    t.col(i) = T * s.col(i) + Eigen::Vector3d(N(g), N(g), N(g));
  }
  for (const int i : {10, 40, 70, 100, 120}) t(2, i) += 5;
  coreg::EstimationSettings es;
  es.method = coreg::Method::Kabsch;
  es.rejection = coreg::parse_rejection("mad:3.5");
  const coreg::RegistrationResult r = coreg::estimate_rigid(s, t, es);
  std::printf("%s: %s, %zu of 125 pairs kept\n", coreg::rejection_name(es.rejection).c_str(),
              coreg::termination_name(r.termination).c_str(), r.n_inliers());
  for (const auto& p : r.rejected) std::printf("  rejected %zu: %s\n", p.index, p.reason.c_str());
  const Eigen::Isometry3d E = r.T_target_source * T.inverse();
  std::printf("error against the truth: %.4f mm\n", E.translation().norm());
  return 0;
}
