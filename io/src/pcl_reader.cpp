#include "pcl_reader.hpp"

#include <pcl/PCLPointCloud2.h>
#include <pcl/console/print.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <cstring>
#include <filesystem>

#include "coreg/io/error.hpp"

namespace coreg::detail {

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
  const pcl::PCLPointField* fields[3] = {nullptr, nullptr, nullptr};
  for (const auto& f : cloud.fields)
    for (int k = 0; k < 3; ++k)
      if (f.name == std::string(1, static_cast<char>('x' + k))) fields[k] = &f;
  PointSet ps;
  ps.source = path;
  ps.xyz.resize(3, static_cast<Eigen::Index>(n));
  ps.lines.resize(n);
  for (int k = 0; k < 3; ++k) {
    const auto* f = fields[k];
    const std::string name(1, static_cast<char>('x' + k));
    if (!f) throw InputError(path, 0, name, "the file has no field " + name);
    if (f->datatype != pcl::PCLPointField::FLOAT32 && f->datatype != pcl::PCLPointField::FLOAT64)
      throw InputError(path, 0, name, "field " + name + " is not a float or double field");
    const std::size_t width = f->datatype == pcl::PCLPointField::FLOAT32 ? 4 : 8;
    if (static_cast<std::size_t>(f->offset) + width > cloud.point_step ||
        cloud.data.size() < n * cloud.point_step)
      throw InputError(path, 0, name, "field layout does not fit the point data");
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint8_t* p = cloud.data.data() + i * cloud.point_step + f->offset;
      double v = 0;
      if (width == 4) {
        float fv = 0;
        std::memcpy(&fv, p, 4);
        v = static_cast<double>(fv);
      } else {
        std::memcpy(&v, p, 8);
      }
      ps.xyz(k, static_cast<Eigen::Index>(i)) = v;
    }
  }
  for (std::size_t i = 0; i < n; ++i) ps.lines[i] = i + 1;
  return ps;
}

}  // namespace coreg::detail
