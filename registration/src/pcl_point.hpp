#pragma once
// A double-precision point type for PCL's templated registration code, so that estimation runs
// on doubles end to end (pcl::PointXYZ would round every coordinate to float).
#define PCL_NO_PRECOMPILE
#include <pcl/point_cloud.h>
#include <pcl/point_representation.h>
#include <pcl/point_types.h>
#include <pcl/register_point_struct.h>

namespace coreg::detail {
// PCL's registration writes point.data[3] = 1 before it aligns, so the layout is PCL's own:
// x, y, z overlaid on data[0..2] (an anonymous struct in a union, as PCL's point types do).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpedantic"
struct PointXYZD {
  union {
    double data[4];
    struct {
      double x;
      double y;
      double z;
    };
  };
  PointXYZD() : data{0, 0, 0, 1} {}
};
#pragma GCC diagnostic pop
}  // namespace coreg::detail

// clang-format off
POINT_CLOUD_REGISTER_POINT_STRUCT(coreg::detail::PointXYZD,
                                  (double, x, x)(double, y, y)(double, z, z))
// clang-format on

namespace pcl {
// The generic DefaultPointRepresentation reads a point as floats; this one converts the doubles.
// Used only for nearest-neighbour search (FLANN works in float), never for the estimate itself.
template <>
class DefaultPointRepresentation<coreg::detail::PointXYZD>
    : public PointRepresentation<coreg::detail::PointXYZD> {
 public:
  using Ptr = shared_ptr<DefaultPointRepresentation<coreg::detail::PointXYZD>>;
  using ConstPtr = shared_ptr<const DefaultPointRepresentation<coreg::detail::PointXYZD>>;
  DefaultPointRepresentation() {
    nr_dimensions_ = 3;
    trivial_ = false;
  }
  void copyToFloatArray(const coreg::detail::PointXYZD& p, float* out) const override {
    out[0] = static_cast<float>(p.x);
    out[1] = static_cast<float>(p.y);
    out[2] = static_cast<float>(p.z);
  }
};
}  // namespace pcl

namespace coreg::detail {
using CloudD = pcl::PointCloud<PointXYZD>;

inline CloudD::Ptr to_cloud(const Eigen::Matrix3Xd& m) {
  CloudD::Ptr c(new CloudD);
  c->resize(static_cast<std::size_t>(m.cols()));
  for (Eigen::Index i = 0; i < m.cols(); ++i) {
    auto& p = (*c)[static_cast<std::size_t>(i)];
    p.x = m(0, i);
    p.y = m(1, i);
    p.z = m(2, i);
  }
  c->width = static_cast<std::uint32_t>(m.cols());
  c->height = 1;
  c->is_dense = true;
  return c;
}
}  // namespace coreg::detail
