#include "pcl_reader.hpp"

#include <pcl/PCLPointCloud2.h>
#include <pcl/io/pcd_io.h>

namespace coreg::detail {

std::string pcd_header_double(std::size_t n, bool normals) {
  pcl::PCLPointCloud2 cloud;
  const char* names[6] = {"x", "y", "z", "normal_x", "normal_y", "normal_z"};
  const int nf = normals ? 6 : 3;
  for (int k = 0; k < nf; ++k) {
    pcl::PCLPointField f;
    f.name = names[k];
    f.offset = static_cast<pcl::uindex_t>(8 * k);
    f.datatype = pcl::PCLPointField::FLOAT64;
    f.count = 1;
    cloud.fields.push_back(f);
  }
  cloud.width = static_cast<pcl::uindex_t>(n);
  cloud.height = 1;
  cloud.point_step = static_cast<pcl::uindex_t>(8 * nf);
  cloud.row_step = static_cast<pcl::uindex_t>(cloud.point_step * n);
  cloud.is_dense = true;
  // PCL's writer adds the DATA line after the header it generates.
  return pcl::PCDWriter().generateHeaderBinary(cloud, Eigen::Vector4f::Zero(),
                                               Eigen::Quaternionf::Identity()) +
         "DATA binary\n";
}

}  // namespace coreg::detail
