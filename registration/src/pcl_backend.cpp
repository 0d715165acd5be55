#include "pcl_backend.hpp"

#include <dlfcn.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <stdexcept>

#include "coreg/core/parallel.hpp"
#include "coreg/registration/determinacy.hpp"

namespace coreg {
namespace detail {

void* open_module(const std::string& name, const std::string& what) {
  std::string tried;
  void* h = nullptr;
  static const int anchor = 0;  // an object of this library, for dladdr
  Dl_info info;
  if (dladdr(&anchor, &info) != 0 && info.dli_fname) {
    const std::string here = (std::filesystem::path(info.dli_fname).parent_path() / name).string();
    h = dlopen(here.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!h) tried = std::string(dlerror()) + "; ";
  }
  // Then the installed and the built folder (a static build links this library into the
  // executable), then wherever the loader finds it.
  const std::string dirs = COREG_PLUGIN_DIRS;
  for (std::size_t b = 0; !h && b <= dirs.size();) {
    const std::size_t e = std::min(dirs.find(':', b), dirs.size());
    const std::string path = (std::filesystem::path(dirs.substr(b, e - b)) / name).string();
    h = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!h) tried += std::string(dlerror()) + "; ";
    b = e + 1;
  }
  if (!h) h = dlopen(name.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!h) throw std::runtime_error("cannot load " + name + " (" + what + "): " + tried + dlerror());
  return h;
}

const PclBackend& pcl_backend() {
  static const PclBackend* const b = [] {
#ifdef COREG_PCL_LINKED
    return coreg_pcl_backend_v2();
#else
    constexpr const char* kName = "libcoreg_registration_pcl.so";
    void* h = open_module(kName, "PCL's estimators, rejectors and cloud registration");
    using Get = const PclBackend* (*)();
    Get get = nullptr;
    // dlsym's object pointer to a function pointer (POSIX guarantees that it converts).
    void* fn = dlsym(h, "coreg_pcl_backend_v2");
    std::memcpy(&get, &fn, sizeof fn);
    if (!get)
      throw std::runtime_error(std::string(kName) +
                               " lacks coreg_pcl_backend_v2: another coreg's?");
    return get();
#endif
  }();
  return *b;
}

}  // namespace detail

namespace {

// The final pairs are not known correspondences: what the target's surface fixes where the
// source overlaps it is judged too (determinacy.hpp), and a motion it leaves free makes the
// result ill-conditioned.
void judge_surfaces(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                    const std::vector<bool>& inlier, const CloudSettings& s, CloudResult& r) {
  const int threads = s.threads > 0 ? s.threads : hardware_threads();
  Posedness& p = r.posedness;
  p.surfaces = assess_surface_determinacy(r.T_target_source * source, inlier,
                                          target, s.posedness, threads);
  if (!p.surfaces.undetermined) return;
  p.message = p.ill_conditioned ? p.message + "; " + p.surfaces.message : p.surfaces.message;
  p.ill_conditioned = true;
}

}  // namespace

CloudResult register_clouds(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& source_normals,
                            const Eigen::Matrix3Xd& target, const Eigen::Matrix3Xd& target_normals,
                            const Eigen::Isometry3d& initial, const CloudSettings& s) {
  s.validate();
  CloudResult r = detail::pcl_backend().register_clouds(source, source_normals, target,
                                                        target_normals, initial, s);
  if (r.usable() && r.inliers > 0) {
    // The final step's point-to-point correspondences: each source point within the distance
    // and its nearest target point (the scatter of the source is that of the moved source).
    std::vector<bool> inlier(static_cast<std::size_t>(r.distance_mm.size()));
    for (Eigen::Index i = 0; i < r.distance_mm.size(); ++i)
      inlier[static_cast<std::size_t>(i)] = r.distance_mm[i] <= s.max_correspondence_distance_mm;
    r.posedness = assess_posedness(source, r.distance_mm, &inlier, s.posedness);
    judge_surfaces(source, target, inlier, s, r);
  }
  return r;
}

}  // namespace coreg
