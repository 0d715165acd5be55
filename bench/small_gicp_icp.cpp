// small_gicp's point-to-point ICP on a pair of PCD files, as its README sets it up (Gauss-Newton
// steps on the ICP factor, an OpenMP k-d tree and reduction, run to the iteration cap): the
// yardstick bench/run.sh times coreg's ICP against. Compiled against the headers in
// ../shared/third_party/small_gicp (never part of coreg).
// Usage: small_gicp_icp SOURCE.pcd TARGET.pcd ITERATIONS MAX_DISTANCE THREADS REPEATS
// Prints "small_gicp: <median seconds> (tree and registration) ..." and "T <16 numbers>".
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <small_gicp/ann/kdtree_omp.hpp>
#include <small_gicp/factors/icp_factor.hpp>
#include <small_gicp/points/point_cloud.hpp>
#include <small_gicp/registration/reduction_omp.hpp>
#include <small_gicp/registration/registration.hpp>
#include <vector>

namespace {

std::shared_ptr<small_gicp::PointCloud> read(const char* path) {
  pcl::PointCloud<pcl::PointXYZ> cloud;
  if (pcl::io::loadPCDFile(path, cloud) != 0) {
    std::fprintf(stderr, "small_gicp_icp: cannot read %s\n", path);
    std::exit(2);
  }
  std::vector<Eigen::Vector4d> points;
  for (const auto& p : cloud)
    if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z))
      points.emplace_back(p.x, p.y, p.z, 1.0);
  return std::make_shared<small_gicp::PointCloud>(points);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 7) {
    std::fprintf(stderr, "usage: small_gicp_icp SOURCE TARGET ITERATIONS MAX_DISTANCE THREADS REPEATS\n");
    return 2;
  }
  using namespace small_gicp;
  const auto source = read(argv[1]), target = read(argv[2]);
  const int iterations = std::atoi(argv[3]), threads = std::atoi(argv[5]);
  const double d = std::atof(argv[4]);
  std::vector<double> seconds;
  RegistrationResult result;
  for (int r = 0; r < std::atoi(argv[6]); ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    const auto tree = std::make_shared<KdTree<PointCloud>>(target, KdTreeBuilderOMP(threads));
    Registration<ICPFactor, ParallelReductionOMP, NullFactor, DistanceRejector, GaussNewtonOptimizer>
        reg;
    reg.reduction.num_threads = threads;
    reg.rejector.max_dist_sq = d * d;
    reg.criteria.translation_eps = 1e-15;  // to the iteration cap, as coreg's run is timed
    reg.criteria.rotation_eps = 1e-15;
    reg.optimizer.max_iterations = iterations;
    result = reg.align(*target, *source, *tree, Eigen::Isometry3d::Identity());
    seconds.push_back(
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(seconds.begin(), seconds.end());
  std::printf("small_gicp: %.3f s (tree and registration, median of %zu; %zu iterations, %zu inliers, %d threads)\n",
              seconds[seconds.size() / 2], seconds.size(), result.iterations, result.num_inliers,
              threads);
  std::printf("T");
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) std::printf(" %.17g", result.T_target_source.matrix()(i, j));
  std::printf("\n");
  return 0;
}
