// The plugin's side of pcl_plugin.hpp: PCL's NormalEstimationOMP, VoxelGrid, FPFHEstimationOMP
// and a KdTreeFLANN over features behind a C interface (one function each, versioned by name),
// built as libcoreg_pcl_plugin.so.
#include <pcl/features/fpfh_omp.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_types.h>

#include <cstddef>
#include <cmath>
#include <cstring>
#include <exception>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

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

using Features = pcl::PointCloud<pcl::FPFHSignature33>;

Features::Ptr features_of(const float* f, std::size_t n) {
  Features::Ptr c(new Features);
  c->resize(n);
  for (std::size_t i = 0; i < n; ++i) std::memcpy((*c)[i].histogram, f + 33 * i, 33 * sizeof(float));
  return c;
}

// Radius normals turned away from `inside`: PCL turns them towards a viewpoint, so they are
// turned towards `inside` and flipped. FPFH's angles depend on the normals' signs, so both
// clouds need a rule that moves with them; a scanner's viewpoint is not known after a move.
pcl::PointCloud<pcl::Normal>::Ptr outward_normals(const pcl::PointCloud<pcl::PointXYZ>::Ptr& c,
                                                  float radius, const float inside[3],
                                                  int threads) {
  pcl::PointCloud<pcl::Normal>::Ptr normals(new pcl::PointCloud<pcl::Normal>);
  pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> ne;
  ne.setNumberOfThreads(static_cast<unsigned>(threads));
  ne.setInputCloud(c);
  ne.setRadiusSearch(radius);
  ne.setViewPoint(inside[0], inside[1], inside[2]);
  ne.compute(*normals);
  for (auto& q : *normals) q.getNormalVector3fMap() *= -1.0f;
  return normals;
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

int coreg_pcl_fpfh_v1(const float* xyz, std::size_t n, float normal_radius, float feature_radius,
                      const float inside[3], int threads, float* features, char* error,
                      std::size_t error_size) {
  return guarded(error, error_size, [&] {
    const auto c = cloud_of(xyz, n);
    const auto normals = outward_normals(c, normal_radius, inside, threads);
    Features out;
    pcl::FPFHEstimationOMP<pcl::PointXYZ, pcl::Normal, pcl::FPFHSignature33> fe;
    fe.setNumberOfThreads(static_cast<unsigned>(threads));
    fe.setInputCloud(c);
    fe.setInputNormals(normals);
    fe.setRadiusSearch(feature_radius);
    fe.compute(out);
    if (out.size() != n)
      throw std::runtime_error("PCL returned " + std::to_string(out.size()) + " features for " +
                               std::to_string(n) + " points");
    const float nan = std::numeric_limits<float>::quiet_NaN();
    for (std::size_t i = 0; i < n; ++i) {
      // A point without a normal has a histogram of its neighbours' pairs only: not comparable.
      const bool ok = std::isfinite((*normals)[i].normal_x);
      for (int k = 0; k < 33; ++k) features[33 * i + k] = ok ? out[i].histogram[k] : nan;
    }
  });
}

int coreg_pcl_nearest_features_v1(const float* query, std::size_t nq, const float* data,
                                  std::size_t nd, int* nearest, float* ratio, char* error,
                                  std::size_t error_size) {
  return guarded(error, error_size, [&] {
    pcl::KdTreeFLANN<pcl::FPFHSignature33> tree;
    tree.setInputCloud(features_of(data, nd));
    const auto q = features_of(query, nq);
    const int k = nd > 1 ? 2 : 1;
    std::vector<int> idx(2);
    std::vector<float> d2(2);
    for (std::size_t i = 0; i < nq; ++i) {
      if (tree.nearestKSearch((*q)[i], k, idx, d2) < 1)
        throw std::runtime_error("the feature search found no neighbour");
      nearest[i] = idx[0];
      ratio[i] = k < 2 ? 0.0f : d2[1] > 0 ? std::sqrt(d2[0] / d2[1]) : 1.0f;
    }
  });
}

}  // extern "C"
