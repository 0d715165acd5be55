#include "pcl_reader.hpp"

#include <pcl/PCLPointCloud2.h>
#include <pcl/console/print.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <cstring>
#include <filesystem>
#include <sstream>

#include "coreg/io/error.hpp"

namespace coreg::detail {
namespace {

const pcl::PCLPointField* find_field(const pcl::PCLPointCloud2& cloud, const std::string& name) {
  for (const auto& f : cloud.fields)
    if (f.name == name) return &f;
  return nullptr;
}

// One float or double field of every point into row `row` of `out`.
void copy_field(const pcl::PCLPointCloud2& cloud, const pcl::PCLPointField& f,
                const std::string& path, std::size_t n, Eigen::Matrix3Xd& out, Eigen::Index row) {
  if (f.datatype != pcl::PCLPointField::FLOAT32 && f.datatype != pcl::PCLPointField::FLOAT64)
    throw InputError(path, 0, f.name, "field " + f.name + " is not a float or double field");
  const std::size_t width = f.datatype == pcl::PCLPointField::FLOAT32 ? 4 : 8;
  if (static_cast<std::size_t>(f.offset) + width > cloud.point_step ||
      cloud.data.size() < n * cloud.point_step)
    throw InputError(path, 0, f.name, "field layout does not fit the point data");
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint8_t* p = cloud.data.data() + i * cloud.point_step + f.offset;
    double v = 0;
    if (width == 4) {
      float fv = 0;
      std::memcpy(&fv, p, 4);
      v = static_cast<double>(fv);
    } else {
      std::memcpy(&v, p, 8);
    }
    out(row, static_cast<Eigen::Index>(i)) = v;
  }
}

}  // namespace

PointSet read_pcl_points(const std::string& path, bool pcd) {
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) throw InputError(path, 0, "", "cannot open the file");
  // PCL 1.13 crashes on an empty PCD file; catch it before PCL sees it.
  if (size == 0) throw InputError(path, 0, "", "the file is empty");
  pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
  pcl::PCLPointCloud2 cloud;
  int rc = -1;
  try {
    rc = pcd ? pcl::io::loadPCDFile(path, cloud) : pcl::io::loadPLYFile(path, cloud);
  } catch (const std::exception& e) {
    throw InputError(path, 0, "",
                     std::string("not a readable ") + (pcd ? "PCD" : "PLY") + " file: " + e.what());
  }
  if (rc < 0)
    throw InputError(path, 0, "", std::string("not a readable ") + (pcd ? "PCD" : "PLY") + " file");
  const std::size_t n = static_cast<std::size_t>(cloud.width) * cloud.height;
  if (n == 0) throw InputError(path, 0, "", "the file has no points");
  PointSet ps;
  ps.source = path;
  ps.format = pcd ? "pcd" : "ply";
  ps.xyz.resize(3, static_cast<Eigen::Index>(n));
  ps.lines.resize(n);
  for (int k = 0; k < 3; ++k) {
    const std::string name(1, static_cast<char>('x' + k));
    const pcl::PCLPointField* f = find_field(cloud, name);
    if (!f) throw InputError(path, 0, name, "the file has no field " + name);
    copy_field(cloud, *f, path, n, ps.xyz, k);
  }
  const pcl::PCLPointField* nf[3] = {find_field(cloud, "normal_x"), find_field(cloud, "normal_y"),
                                     find_field(cloud, "normal_z")};
  if (nf[0] && nf[1] && nf[2]) {
    ps.normals.resize(3, static_cast<Eigen::Index>(n));
    for (int k = 0; k < 3; ++k) copy_field(cloud, *nf[k], path, n, ps.normals, k);
  }
  for (std::size_t i = 0; i < n; ++i) ps.lines[i] = i + 1;
  return ps;
}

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
