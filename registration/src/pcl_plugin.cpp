// The plugin's side of pcl_plugin.hpp: PCL's NormalEstimationOMP and VoxelGrid behind a C
// interface (one function each, versioned by name), built as libcoreg_pcl_plugin.so.
#include <pcl/features/normal_3d_omp.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_types.h>

#include <cstddef>
#include <cstring>
#include <exception>
#include <stdexcept>
#include <string>

namespace {

pcl::PointCloud<pcl::PointXYZ>::Ptr cloud_of(const float* xyz, std::size_t n) {
  pcl::PointCloud<pcl::PointXYZ>::Ptr c(new pcl::PointCloud<pcl::PointXYZ>);
  c->resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    (*c)[i].x = xyz[3 * i];
    (*c)[i].y = xyz[3 * i + 1];
    (*c)[i].z = xyz[3 * i + 2];
  }
  return c;
}

// body() at the C boundary: 0, or 1 with what it threw in `error` (up to `size` bytes).
template <typename Body>
int guarded(char* error, std::size_t size, Body&& body) {
  const char* what = "an exception that is no std::exception";
  try {
    body();
    return 0;
  } catch (const std::exception& e) {
    what = e.what();
  } catch (...) {
  }
  std::strncpy(error, what, size - 1);
  error[size - 1] = 0;
  return 1;
}

}  // namespace

extern "C" {

// Both: 0 on success; otherwise what PCL threw is in `error` (up to `error_size` bytes).
int coreg_pcl_normals_v1(const float* xyz, std::size_t n, int k, int threads, float* normals,
                         char* error, std::size_t error_size) {
  return guarded(error, error_size, [&] {
    const auto c = cloud_of(xyz, n);
    pcl::PointCloud<pcl::Normal> out;
    pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> ne;
    ne.setNumberOfThreads(static_cast<unsigned>(threads));
    ne.setInputCloud(c);
    ne.setKSearch(k);
    ne.compute(out);
    if (out.size() != n)
      throw std::runtime_error("PCL returned " + std::to_string(out.size()) + " normals for " +
                               std::to_string(n) + " points");
    for (std::size_t i = 0; i < n; ++i) {
      normals[3 * i] = out[i].normal_x;
      normals[3 * i + 1] = out[i].normal_y;
      normals[3 * i + 2] = out[i].normal_z;
    }
  });
}

int coreg_pcl_voxel_grid_v1(const float* xyz, std::size_t n, float leaf, float* out, std::size_t* m,
                            char* error, std::size_t error_size) {
  return guarded(error, error_size, [&] {
    const auto c = cloud_of(xyz, n);
    pcl::VoxelGrid<pcl::PointXYZ> grid;
    grid.setInputCloud(c);
    grid.setLeafSize(leaf, leaf, leaf);
    pcl::PointCloud<pcl::PointXYZ> f;
    grid.filter(f);
    *m = f.size() < n ? f.size() : n;
    for (std::size_t i = 0; i < *m; ++i) {
      out[3 * i] = f[i].x;
      out[3 * i + 1] = f[i].y;
      out[3 * i + 2] = f[i].z;
    }
  });
}

}  // extern "C"
