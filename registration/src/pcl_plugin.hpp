#pragma once
// PCL's normal estimation and voxel grid, loaded on first use: libpcl_features and
// libpcl_filters cost every coreg process about 0.1 s of symbol relocation at start-up (2/3 of
// `coreg --version`), though only `register` with point-to-plane methods or --voxel uses them.
// The plugin (pcl_plugin.cpp, libcoreg_pcl_plugin.so next to libcoreg_registration) holds
// them behind a C interface; coreg loads it with dlopen when a command first needs it.
#include <cstddef>

namespace coreg::pcl_plugin {

/// Unit normals of n points (xyz: 3n floats) from their k nearest neighbours
/// (pcl::NormalEstimationOMP, `threads` threads) into `normals` (3n floats, NaN where PCL
/// could fit no plane). Throws std::runtime_error when the plugin cannot be loaded.
void normals(const float* xyz, std::size_t n, int k, int threads, float* normals);

/// pcl::VoxelGrid with cubic cells of `leaf`: the centroid of each occupied cell into `out`
/// (room for 3n floats); returns how many.
std::size_t voxel_grid(const float* xyz, std::size_t n, float leaf, float* out);

}  // namespace coreg::pcl_plugin
