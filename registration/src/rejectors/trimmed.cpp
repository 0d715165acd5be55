// trimmed:<ratio>: keep the best share of pairs (PCL's CorrespondenceRejectorTrimmed).
#include "../pcl_backend.hpp"
#include "rejectors.hpp"

namespace coreg::detail {
namespace {

class Trimmed final : public Rejector {
 public:
  explicit Trimmed(double ratio) : ratio_(ratio) {}
  std::string name() const override { return "trimmed:" + format_number(ratio_); }
  std::vector<bool> keep(const Eigen::VectorXd& r) const override {
    return pcl_backend().residual_inliers(r, pcl());
  }
  std::string reason(double r, const Eigen::VectorXd&) const override {
    return "among the worst " + format_number(std::round((1 - ratio_) * 1e4) / 1e2) +
           " % of pairs; residual " + residual_text(r) + " mm";
  }
  PclRejection pcl() const override { return {PclRejection::Trimmed, ratio_, 0}; }

 private:
  double ratio_;
};

}  // namespace

RejectorKind trimmed_rejector() {
  return {"trimmed", "<ratio>", "trimmed:0.95",
          "keep the best share of pairs (PCL's CorrespondenceRejectorTrimmed)",
          [](double v, const std::string& spec, const RejectorOptions&) {
            if (!(v > 0 && v <= 1))
              throw InputError("--reject " + spec + ": the ratio kept must be in (0, 1]");
            return std::make_shared<const Trimmed>(v);
          }};
}

}  // namespace coreg::detail
