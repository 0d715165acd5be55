#include <dlfcn.h>

#include <cstring>
#include <stdexcept>
#include <string>

#include "pcl_backend.hpp"
#include "pcl_plugin.hpp"

namespace coreg::pcl_plugin {
namespace {

using NormalsFn = int (*)(const float*, std::size_t, int, int, float*, char*, std::size_t);
using VoxelFn = int (*)(const float*, std::size_t, float, float*, std::size_t*, char*, std::size_t);
using FpfhFn = int (*)(const float*, std::size_t, float, float, const float*, int, float*, char*,
                       std::size_t);
using FeatureSearchFn = int (*)(const float*, std::size_t, const float*, std::size_t, int*, float*,
                                char*, std::size_t);

constexpr const char* kName = "libcoreg_pcl_plugin.so";

struct Plugin {
  NormalsFn normals = nullptr;
  VoxelFn voxel = nullptr;
  FpfhFn fpfh = nullptr;
  FeatureSearchFn nearest_features = nullptr;
};

// dlsym's object pointer to a function pointer (POSIX guarantees that it converts).
template <typename Fn>
void bind(void* module, const char* name, Fn& fn) {
  void* p = dlsym(module, name);
  std::memcpy(&fn, &p, sizeof p);
}

// The plugin beside libcoreg_registration (the build tree's registration/, or the installed
// lib/), else wherever the loader finds it (pcl_backend.hpp's open_module).
const Plugin& plugin() {
  static const Plugin p = [] {
    void* h = detail::open_module(kName, "PCL's normal estimation, voxel grid and features");
    Plugin q;
    bind(h, "coreg_pcl_normals_v1", q.normals);
    bind(h, "coreg_pcl_voxel_grid_v1", q.voxel);
    bind(h, "coreg_pcl_fpfh_v1", q.fpfh);
    bind(h, "coreg_pcl_nearest_features_v1", q.nearest_features);
    if (!q.normals || !q.voxel || !q.fpfh || !q.nearest_features)
      throw std::runtime_error(std::string(kName) + " lacks its functions: another coreg's?");
    return q;
  }();
  return p;
}

}  // namespace

void normals(const float* xyz, std::size_t n, int k, int threads, float* out) {
  char error[512] = {0};
  if (plugin().normals(xyz, n, k, threads, out, error, sizeof error) != 0)
    throw std::runtime_error(std::string("PCL's normal estimation failed: ") + error);
}

std::size_t voxel_grid(const float* xyz, std::size_t n, float leaf, float* out) {
  char error[512] = {0};
  std::size_t m = 0;
  if (plugin().voxel(xyz, n, leaf, out, &m, error, sizeof error) != 0)
    throw std::runtime_error(std::string("PCL's voxel grid failed: ") + error);
  return m;
}

void fpfh(const float* xyz, std::size_t n, float normal_radius, float feature_radius,
          const float inside[3], int threads, float* features) {
  char error[512] = {0};
  if (plugin().fpfh(xyz, n, normal_radius, feature_radius, inside, threads, features, error,
                    sizeof error) != 0)
    throw std::runtime_error(std::string("PCL's FPFH estimation failed: ") + error);
}

void nearest_features(const float* query, std::size_t nq, const float* data, std::size_t nd,
                      int* nearest, float* ratio) {
  char error[512] = {0};
  if (plugin().nearest_features(query, nq, data, nd, nearest, ratio, error, sizeof error) != 0)
    throw std::runtime_error(std::string("PCL's feature search failed: ") + error);
}

}  // namespace coreg::pcl_plugin
