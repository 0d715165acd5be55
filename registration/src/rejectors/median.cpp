// median:<factor>: a pair whose residual exceeds factor x the median residual (PCL's
// CorrespondenceRejectorMedianDistance).
#include <algorithm>
#include <vector>

#include "../pcl_backend.hpp"
#include "rejectors.hpp"

namespace coreg::detail {
namespace {

double median_of(const Eigen::VectorXd& v) {
  std::vector<double> s(v.data(), v.data() + v.size());
  const std::size_t m = s.size() / 2;
  std::nth_element(s.begin(), s.begin() + static_cast<std::ptrdiff_t>(m), s.end());
  if (s.size() % 2) return s[m];
  const double hi = s[m];
  return 0.5 * (*std::max_element(s.begin(), s.begin() + static_cast<std::ptrdiff_t>(m)) + hi);
}

class Median final : public Rejector {
 public:
  explicit Median(double factor) : factor_(factor) {}
  std::string name() const override { return "median:" + format_number(factor_); }
  std::vector<bool> keep(const Eigen::VectorXd& r) const override {
    return pcl_backend().residual_inliers(r, pcl());
  }
  std::string reason(double r, const Eigen::VectorXd& all) const override {
    return "residual " + residual_text(r) + " mm > " + format_number(factor_) +
           " x median residual " + residual_text(median_of(all)) + " mm";
  }
  PclRejection pcl() const override { return {PclRejection::Median, factor_, 0}; }

 private:
  double factor_;
};

}  // namespace

RejectorKind median_rejector() {
  return {"median", "<factor>", "median:3",
          "residual above factor x the median residual (PCL's "
          "CorrespondenceRejectorMedianDistance)",
          [](double v, const std::string& spec, const RejectorOptions&) {
            if (!(v >= 1) || !std::isfinite(v))
              throw InputError("--reject " + spec + ": the factor must be at least 1");
            return std::make_shared<const Median>(v);
          }};
}

}  // namespace coreg::detail
