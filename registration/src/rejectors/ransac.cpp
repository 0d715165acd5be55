// ransac:<mm>: the largest consensus of pairs within the inlier threshold, from random 3-pair
// samples, on the raw pairs (PCL's CorrespondenceRejectorSampleConsensus; seeded).
#include "../pcl_backend.hpp"
#include "rejectors.hpp"

namespace coreg::detail {
namespace {

class Ransac final : public Rejector {
 public:
  Ransac(double mm, int iterations) : mm_(mm), iterations_(iterations) {}
  std::string name() const override { return "ransac:" + format_number(mm_); }
  bool one_shot() const override { return true; }
  std::vector<bool> keep_pairs(const Eigen::Matrix3Xd& s, const Eigen::Matrix3Xd& t,
                               bool& found) const override {
    return pcl_backend().ransac_inliers(s, t, pcl(), found);
  }
  std::string reason(double r, const Eigen::VectorXd&) const override {
    return "outside the RANSAC consensus (inlier threshold " + format_number(mm_) +
           " mm); residual " + residual_text(r) + " mm";
  }
  nlohmann::json settings() const override { return {{"ransac_iterations", iterations_}}; }
  PclRejection pcl() const override { return {PclRejection::Ransac, mm_, iterations_}; }

 private:
  double mm_;
  int iterations_;
};

}  // namespace

RejectorKind ransac_rejector() {
  return {"ransac", "<mm>", "ransac:0.5",
          "outside the RANSAC consensus with this inlier threshold (mm; PCL's "
          "CorrespondenceRejectorSampleConsensus)",
          [](double v, const std::string& spec, const RejectorOptions& o) {
            if (!(v > 0) || !std::isfinite(v))
              throw InputError("--reject " + spec + ": the threshold must be a positive number of mm");
            if (o.ransac_iterations < 1)
              throw InputError("--ransac-iterations must be at least 1");
            return std::make_shared<const Ransac>(v, o.ransac_iterations);
          }};
}

}  // namespace coreg::detail
