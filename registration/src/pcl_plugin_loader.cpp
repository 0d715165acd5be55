#include <dlfcn.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <stdexcept>
#include <string>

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

// The plugin next to the library this function is in (the build tree's registration/, or the
// installed lib/), else wherever the loader finds it.
const Plugin& plugin() {
  static const Plugin p = [] {
    std::string tried;
    void* h = nullptr;
    static const int anchor = 0;  // an object of this library, for dladdr
    Dl_info info;
    if (dladdr(&anchor, &info) != 0 && info.dli_fname) {
      const std::string here =
          (std::filesystem::path(info.dli_fname).parent_path() / kName).string();
      h = dlopen(here.c_str(), RTLD_NOW | RTLD_LOCAL);
      if (!h) tried = here + ": " + dlerror() + "; ";
    }
    // Then the installed and the built plugin (a static build links the library into the
    // executable), then wherever the loader finds it.
    const std::string dirs = COREG_PLUGIN_DIRS;
    for (std::size_t b = 0; !h && b <= dirs.size();) {
      const std::size_t e = std::min(dirs.find(':', b), dirs.size());
      const std::string path = (std::filesystem::path(dirs.substr(b, e - b)) / kName).string();
      h = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
      if (!h) tried += path + ": " + dlerror() + "; ";
      b = e + 1;
    }
    if (!h) h = dlopen(kName, RTLD_NOW | RTLD_LOCAL);
    if (!h)
      throw std::runtime_error("cannot load " + std::string(kName) +
                               " (PCL's normal estimation "
                               "and voxel grid): " +
                               tried + dlerror());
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
