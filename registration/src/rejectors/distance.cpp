// distance:<mm>: a pair whose residual exceeds the threshold (PCL's
// CorrespondenceRejectorDistance).
#include "../pcl_backend.hpp"
#include "rejectors.hpp"

namespace coreg::detail {
namespace {

class Distance final : public Rejector {
 public:
  explicit Distance(double mm) : mm_(mm) {}
  std::string name() const override { return "distance:" + format_number(mm_); }
  std::vector<bool> keep(const Eigen::VectorXd& r) const override {
    return pcl_backend().residual_inliers(r, pcl());
  }
  std::string reason(double r, const Eigen::VectorXd&) const override {
    return "residual " + residual_text(r) + " mm > " + format_number(mm_) + " mm";
  }
  PclRejection pcl() const override { return {PclRejection::Distance, mm_, 0}; }

 private:
  double mm_;
};

}  // namespace

RejectorKind distance_rejector() {
  return {"distance", "<mm>", "distance:0.5",
          "residual above the threshold (mm; PCL's CorrespondenceRejectorDistance)",
          [](double v, const std::string& spec, const RejectorOptions&) {
            if (!(v > 0) || !std::isfinite(v))
              throw InputError("--reject " + spec + ": the threshold must be a positive number of mm");
            return std::make_shared<const Distance>(v);
          }};
}

}  // namespace coreg::detail
