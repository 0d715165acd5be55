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

constexpr const char* kName = "libcoreg_pcl_plugin.so";

struct Plugin {
  NormalsFn normals = nullptr;
  VoxelFn voxel = nullptr;
};

// The plugin beside libcoreg_registration (the build tree's registration/, or the installed
// lib/), else wherever the loader finds it (pcl_backend.hpp's open_module).
const Plugin& plugin() {
  static const Plugin p = [] {
    void* h = detail::open_module(kName, "PCL's normal estimation and voxel grid");
    Plugin q;
    // dlsym's object pointers to function pointers (POSIX guarantees that they convert).
    void* fn = dlsym(h, "coreg_pcl_normals_v1");
    std::memcpy(&q.normals, &fn, sizeof fn);
    fn = dlsym(h, "coreg_pcl_voxel_grid_v1");
    std::memcpy(&q.voxel, &fn, sizeof fn);
    if (!q.normals || !q.voxel)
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

}  // namespace coreg::pcl_plugin
