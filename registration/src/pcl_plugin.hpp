#pragma once
// PCL's normal estimation, voxel grid, FPFH features and feature search, loaded on first use: libpcl_features and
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

/// FPFH features of n points (xyz: 3n floats): normals from the neighbours within
/// `normal_radius` (pcl::NormalEstimationOMP, radius search), each turned to point away from
/// `inside` (a consistent side whatever pose the cloud is in), then pcl::FPFHEstimationOMP over
/// `feature_radius`; `threads` threads. `features` gets 33n floats, a point whose normal or
/// histogram PCL could not compute all NaN. The results do not depend on `threads`.
void fpfh(const float* xyz, std::size_t n, float normal_radius, float feature_radius,
          const float inside[3], int threads, float* features);

/// For each of nq query features (33 floats each) its nearest and second-nearest among nd data
/// features (pcl::KdTreeFLANN, exact search): the nearest's index into `nearest`, the ratio of
/// their Euclidean distances (nearest / second; 0 with a single data feature) into `ratio`.
void nearest_features(const float* query, std::size_t nq, const float* data, std::size_t nd,
                      int* nearest, float* ratio);

}  // namespace coreg::pcl_plugin
