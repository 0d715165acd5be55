// Cloud registration through PCL (register_clouds() of cloud.hpp), the backend's half
// (pcl_backend.hpp): in libcoreg_registration_pcl.so, loaded when a command first registers.
#include "coreg/registration/cloud.hpp"

#include <pcl/common/common.h>
#include <pcl/common/io.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_types.h>
#include <pcl/registration/correspondence_estimation.h>
#include <pcl/registration/correspondence_rejection_distance.h>
#include <pcl/registration/correspondence_rejection_median_distance.h>
#include <pcl/registration/correspondence_rejection_sample_consensus.h>
#include <pcl/registration/correspondence_rejection_trimmed.h>
#include <pcl/registration/gicp.h>
#include <pcl/registration/icp.h>
#include <pcl/registration/icp_nl.h>
#include <pcl/registration/ndt.h>
#include <pcl/registration/transformation_estimation.h>
#include <pcl/search/kdtree.h>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <numeric>
#include <thread>
#include <tuple>

#include "coreg/core/error.hpp"
#include "coreg/core/parallel.hpp"
#include "coreg/core/progress.hpp"
#include "coreg/io/text_table.hpp"
#include "coreg/registration/geometry.hpp"
#include "coreg/registration/statistics.hpp"
#include "icp_termination.hpp"
#include "moments.hpp"
#include "nearest.hpp"
#include "pcl_backend.hpp"
#include "pcl_plugin.hpp"
#include "spacing.hpp"

namespace coreg {
namespace {

using Cloud = pcl::PointCloud<pcl::PointXYZ>;
using NormalCloud = pcl::PointCloud<pcl::PointNormal>;
using Matrix4f = Eigen::Matrix4f;

// PCL keeps nr_iterations_ to itself; every method here reads it through this.
template <typename Base>
class Counted : public Base {
 public:
  int iterations() const { return this->nr_iterations_; }
  /// The ICP family keeps its last incremental step in transformation_.
  Eigen::Matrix4f last_step() const { return this->transformation_; }
};

// PCL's measures of a converged step from the settings' mm and deg. The ICP family and NDT
// compare the step's squared translation and the cosine of its angle (PCL would take 1 -
// transformation epsilon for the cosine, a cosine from a squared length: coreg's default is
// cos(1.4e-4 rad)); GICP compares each entry's change, the rotation's in radians.
constexpr double kIcpRotationCosine = 1 - 1e-8, kPclTranslationEpsilon = 1e-6;
constexpr double kRadPerDeg = 3.14159265358979323846 / 180;
double squared_translation_epsilon(const CloudSettings& s) {
  const double t = s.translation_epsilon_mm;
  return t > 0 ? t * t : kPclTranslationEpsilon;
}
double rotation_cosine(const CloudSettings& s, double fallback) {
  return s.rotation_epsilon_deg > 0 ? std::cos(s.rotation_epsilon_deg * kRadPerDeg) : fallback;
}
double icp_rotation_epsilon(const CloudSettings& s) {
  return rotation_cosine(s, kIcpRotationCosine);
}

// GICP decides convergence inside its loop and calls a run at its cap "converged". This one
// watches each step through the estimator hook and keeps the step's size in PCL's own measure
// (the largest entry change over its epsilon: below 1 is converged) and its pair count.
class Gicp : public pcl::GeneralizedIterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> {
 public:
  Gicp() {
    auto inner = rigid_transformation_estimation_;
    rigid_transformation_estimation_ =
        [this, inner](const PointCloudSource& cs, const pcl::Indices& is,
                      const PointCloudTarget& ct, const pcl::Indices& it, Matrix4& T) {
          last_pairs = is.size();
          const Matrix4 before = T;
          inner(cs, is, ct, it, T);
          last_step = 0;
          for (int k = 0; k < 4; ++k)
            for (int l = 0; l < 4; ++l) {
              const double eps = k < 3 && l < 3 ? rotation_epsilon_ : transformation_epsilon_;
              last_step =
                  std::max(last_step, std::abs(static_cast<double>(before(k, l) - T(k, l))) / eps);
            }
        };
  }
  int iterations() const { return nr_iterations_; }
  // PCL's covariance of every point from its k nearest neighbours, found among the distinct
  // points (see distinct_points) and shared by the copies.
  MatricesVectorPtr covariances_of(const Cloud::Ptr& cloud, const Cloud::Ptr& distinct,
                                   const std::vector<std::uint32_t>& of) {
    const auto tree = std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>();
    tree->setInputCloud(distinct);
    MatricesVector own(distinct->size());
    computeCovariances<pcl::PointXYZ>(distinct, tree, own);
    auto all = std::make_shared<MatricesVector>(cloud->size());
    for (std::size_t i = 0; i < cloud->size(); ++i) (*all)[i] = own[of[i]];
    return all;
  }
  std::size_t last_pairs = 0;
  double last_step = -1;
};

// NDT's last Newton step is in transformation_ when align returns.
class Ndt : public pcl::NormalDistributionsTransform<pcl::PointXYZ, pcl::PointXYZ> {
 public:
  int iterations() const { return nr_iterations_; }
  Eigen::Matrix4f last_step() const { return transformation_; }
};

using detail::NearestIndex;

// x, y, z of every point of a PCL cloud, for a NearestIndex.
template <typename Point>
std::vector<float> xyz_of(const pcl::PointCloud<Point>& cloud) {
  std::vector<float> xyz(3 * cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    xyz[3 * i] = cloud[i].x;
    xyz[3 * i + 1] = cloud[i].y;
    xyz[3 * i + 2] = cloud[i].z;
  }
  return xyz;
}

// The nearest target point of every source point within the distance, as PCL's
// CorrespondenceEstimation finds it (same pairs in the same order, by source index), on coreg's
// own index: a k-d tree built once per target (or handed in), queried in Morton order of the
// source from `threads` threads, its buffers and each source point's nearest target points
// kept from one iteration to the next (a point that moved less than the margin they leave is
// answered from them, without a search). The result does not depend on the thread count.
// PCL's own search tree is never built.
template <typename Point>
class ParallelCorrespondences
    : public pcl::registration::CorrespondenceEstimation<Point, Point, float> {
  using Base = pcl::registration::CorrespondenceEstimation<Point, Point, float>;

 public:
  // `index`, when given, was built on the points of `indexed` (the target, in that order).
  // Each search is one ICP iteration: its progress (of `max_iterations`) is reported with the
  // RMS distance of the correspondences found (the data's unit).
  // `in_order`: the source comes in_visit_order already (no order of its own to find).
  // `team`: the threads the searches run on, kept from one iteration to the next.
  ParallelCorrespondences(std::shared_ptr<ThreadTeam> team,
                          std::shared_ptr<const NearestIndex> index,
                          const pcl::PointCloud<Point>* indexed, int max_iterations,
                          bool in_order = false)
      : in_order_(in_order),
        team_(std::move(team)),
        index_(std::move(index)),
        indexed_(indexed),
        progress_(progress_wanted() ? std::make_shared<ProgressStep>(
                                          "icp", static_cast<std::size_t>(max_iterations))
                                    : nullptr) {}
  void determineCorrespondences(pcl::Correspondences& out, double max_distance) override {
    if (!this->target_) return out.clear();
    if (!index_ || indexed_ != this->target_.get()) {
      index_ = std::make_shared<const NearestIndex>(xyz_of(*this->target_));
      indexed_ = this->target_.get();  // tracks_ of the old index are dropped by the new one
    }
    if (!pcl::PCLBase<Point>::initCompute()) return out.clear();
    const pcl::Indices& idx = *this->indices_;
    const pcl::PointCloud<Point>& src = *this->input_;
    const auto query = [&](std::size_t i, float q[3]) {
      const Point& p = src[static_cast<std::size_t>(idx[i])];
      q[0] = p.x;
      q[1] = p.y;
      q[2] = p.z;
    };
    // ICP moves the source rigidly: the order found on its first position stays a good one.
    if (!in_order_ && visit_.size() != idx.size()) {
      std::vector<float> xyz(3 * idx.size());
      for (std::size_t i = 0; i < idx.size(); ++i) query(i, &xyz[3 * i]);
      visit_ = morton_order(xyz);
    }
    // ICP's steps are small: most source points' answers are among the target points kept
    // nearest to them at their last search.
    index_->nearest_all(idx.size(), query, visit_,
                        detail::search_bound(max_distance * max_distance), *team_, nn_, d2_,
                        &tracks_);
    write_found(idx, out);
    this->deinitCompute();
    if (progress_) report(out);
  }
  typename pcl::registration::CorrespondenceEstimationBase<Point, Point, float>::Ptr clone()
      const override {
    return std::make_shared<ParallelCorrespondences>(*this);
  }

 private:
  // The pairs found, by source index, written on the team: each block's count, then its pairs
  // at the block's offset (the same list on any number of threads).
  void write_found(const pcl::Indices& idx, pcl::Correspondences& out) const {
    constexpr std::size_t kBlock = std::size_t{1} << 15;
    const std::size_t blocks = (idx.size() + kBlock - 1) / kBlock;
    std::vector<std::size_t> offset(blocks + 1, 0);
    const auto each_block = [&](const auto& body) {
      team_->chunks(blocks, 1, [&](std::size_t k0, std::size_t k1) {
        for (std::size_t k = k0; k < k1; ++k)
          body(k, k * kBlock, std::min(idx.size(), (k + 1) * kBlock));
      });
    };
    each_block([&](std::size_t k, std::size_t b, std::size_t e) {
      offset[k + 1] = static_cast<std::size_t>(std::count_if(
          nn_.begin() + static_cast<std::ptrdiff_t>(b),
          nn_.begin() + static_cast<std::ptrdiff_t>(e), [](auto m) { return m >= 0; }));
    });
    std::partial_sum(offset.begin(), offset.end(), offset.begin());
    out.resize(offset.back());  // the last iteration's elements are overwritten, not made anew
    each_block([&](std::size_t k, std::size_t b, std::size_t e) {
      for (std::size_t i = b, j = offset[k]; i < e; ++i)
        if (nn_[i] >= 0) out[j++] = {idx[i], static_cast<pcl::index_t>(nn_[i]), d2_[i]};
    });
  }

  void report(const pcl::Correspondences& found) {
    double sum = 0;
    for (const auto& c : found) sum += c.distance;
    const double rms = found.empty() ? 0 : std::sqrt(sum / static_cast<double>(found.size()));
    (*progress_)(++iteration_, "correspondence rms " + format_number(rms));
  }

  bool in_order_;
  std::shared_ptr<ThreadTeam> team_;
  std::shared_ptr<const NearestIndex> index_;
  const pcl::PointCloud<Point>* indexed_;
  std::shared_ptr<ProgressStep> progress_;
  std::size_t iteration_ = 0;
  std::vector<std::uint32_t> visit_;
  NearestIndex::Tracks tracks_;
  std::vector<std::int64_t> nn_;
  std::vector<float> d2_;
};

// The closed-form point-to-point step of ICP (Arun/Umeyama, no scale) in one streaming pass in
// double precision: PCL's TransformationEstimationSVD copies every pair into float matrices
// first, and on large clouds that copy (its allocations and page faults) costs as much as the
// nearest-neighbour search. Same solution, fewer round-offs. Fewer than 3 pairs: identity, as
// PCL's (ICP checks the count before it calls this). With a robust kernel, each correspondence
// is weighed by its distance (one reweighting a step: ICP's iterations are the IRLS's).
class StreamingSvd
    : public pcl::registration::TransformationEstimation<pcl::PointXYZ, pcl::PointXYZ, float> {
 public:
  using Cloud3 = pcl::PointCloud<pcl::PointXYZ>;
  // `team`: the threads the sums run on (the run's --threads), kept between iterations.
  StreamingSvd(const RobustSettings& robust, std::shared_ptr<ThreadTeam> team)
      : robust_(robust), team_(std::move(team)) {}
  void estimateRigidTransformation(const Cloud3& s, const Cloud3& t, Matrix4& T) const override {
    solve(
        s.size(), [&](std::size_t i) { return std::pair{i, i}; }, s, t, T);
  }
  void estimateRigidTransformation(const Cloud3& s, const pcl::Indices& is, const Cloud3& t,
                                   Matrix4& T) const override {
    solve(
        is.size(),
        [&](std::size_t i) {
          return std::pair{static_cast<std::size_t>(is[i]), i};
        },
        s, t, T);
  }
  void estimateRigidTransformation(const Cloud3& s, const pcl::Indices& is, const Cloud3& t,
                                   const pcl::Indices& it, Matrix4& T) const override {
    solve(
        is.size(),
        [&](std::size_t i) {
          return std::pair{static_cast<std::size_t>(is[i]), static_cast<std::size_t>(it[i])};
        },
        s, t, T);
  }
  void estimateRigidTransformation(const Cloud3& s, const Cloud3& t, const pcl::Correspondences& c,
                                   Matrix4& T) const override {
    // A correspondence's distance is squared (PCL's, and coreg's search's).
    const auto weight = [&](std::size_t i) {
      return robust_weight(robust_.kernel, std::sqrt(static_cast<double>(c[i].distance)),
                           robust_.scale_mm);
    };
    solve(
        c.size(),
        [&](std::size_t i) {
          return std::pair{static_cast<std::size_t>(c[i].index_query),
                           static_cast<std::size_t>(c[i].index_match)};
        },
        s, t, T, robust_.active() ? std::function<double(std::size_t)>(weight) : nullptr);
  }

 private:
  template <typename Pair>
  void solve(std::size_t n, const Pair& pair, const Cloud3& s, const Cloud3& t, Matrix4& T,
             const std::function<double(std::size_t)>& weight = nullptr) const {
    T.setIdentity();
    if (n < 3) return;
    // Sums about the first pair's points, so that the covariance keeps its digits.
    const auto [s0, t0] = pair(0);
    const double a0[3] = {s[s0].x, s[s0].y, s[s0].z};
    const double b0[3] = {t[t0].x, t[t0].y, t[t0].z};
    // A block's sums each, on every core, added in the blocks' order: the same step on any
    // number of threads, and one block (a plain loop) below kBlock pairs.
    constexpr std::size_t kBlock = std::size_t{1} << 15;
    std::vector<detail::PairMoments> part((n + kBlock - 1) / kBlock);
    team_->chunks(part.size(), 1, [&](std::size_t k0, std::size_t k1) {
      for (std::size_t k = k0; k < k1; ++k) {
        detail::PairMoments sums;  // here, not in part[k]: neighbours in part share cache lines
        for (std::size_t i = k * kBlock; i < std::min(n, (k + 1) * kBlock); ++i) {
          const auto [si, ti] = pair(i);
          const pcl::PointXYZ &p = s[si], &q = t[ti];
          const double a[3] = {p.x - a0[0], p.y - a0[1], p.z - a0[2]};
          const double b[3] = {q.x - b0[0], q.y - b0[1], q.z - b0[2]};
          if (!weight)
            sums.add(a, b);
          else if (const double w = weight(i); w > 0)
            sums.add(a, b, w);
        }
        part[k] = sums;
      }
    });
    detail::PairMoments m;
    for (const detail::PairMoments& block : part) m.merge(block);
    // Fewer than 3 correspondences of positive weight: no step, which PCL would take for
    // convergence; starved() tells the run it was not.
    starved_ = weight && m.n < 3;
    if (m.n < 3) return;
    T = m.solve(Eigen::Vector3d(a0[0], a0[1], a0[2]), Eigen::Vector3d(b0[0], b0[1], b0[2]))
            .matrix()
            .cast<float>();
  }

 public:
  /// The last step had fewer than 3 correspondences of positive weight under the kernel.
  bool starved() const { return starved_; }

 private:
  RobustSettings robust_;
  std::shared_ptr<ThreadTeam> team_;
  mutable bool starved_ = false;
};

Eigen::Isometry3d to_iso(const Eigen::Matrix4d& M) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.matrix() = M;
  return T;
}

Eigen::Isometry3d shift(const Eigen::Vector3d& t) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = t;
  return T;
}

Cloud::Ptr to_cloud(const Eigen::Matrix3Xd& p, const Eigen::Vector3d& c) {
  Cloud::Ptr out(new Cloud);
  out->resize(static_cast<std::size_t>(p.cols()));
  for (Eigen::Index i = 0; i < p.cols(); ++i) {
    const Eigen::Vector3f q = (p.col(i) - c).cast<float>();
    (*out)[static_cast<std::size_t>(i)] = pcl::PointXYZ(q.x(), q.y(), q.z());
  }
  out->width = static_cast<std::uint32_t>(p.cols());
  out->height = 1;
  out->is_dense = true;
  return out;
}

Eigen::Matrix3Xd from_cloud(const Cloud& cloud) {
  Eigen::Matrix3Xd out(3, static_cast<Eigen::Index>(cloud.size()));
  for (std::size_t i = 0; i < cloud.size(); ++i)
    out.col(static_cast<Eigen::Index>(i)) = cloud[i].getVector3fMap().cast<double>();
  return out;
}

// The voxel grid's cell count must fit PCL's 32-bit index, or PCL warns and hands the cloud
// back unfiltered.
Cloud::Ptr thin(const Cloud::Ptr& in, double leaf, const std::string& what) {
  if (leaf <= 0) return in;
  Eigen::Vector4f lo, hi;
  pcl::getMinMax3D(*in, lo, hi);
  double cells = 1;
  for (int k = 0; k < 3; ++k) cells *= std::floor((hi[k] - lo[k]) / leaf) + 1;
  if (cells > 2147483647.0)
    throw InputError("--voxel " + format_number(leaf) + " mm is too small for the " + what +
                     " cloud (" + format_number(static_cast<double>((hi - lo).head<3>().norm())) +
                     " mm across): PCL's voxel grid holds at most 2^31 cells");
  const std::vector<float> xyz = xyz_of(*in);
  std::vector<float> thinned(xyz.size());
  const std::size_t m =
      pcl_plugin::voxel_grid(xyz.data(), in->size(), static_cast<float>(leaf), thinned.data());
  Cloud::Ptr out(new Cloud);
  out->resize(m);
  for (std::size_t i = 0; i < m; ++i)
    (*out)[i].getVector3fMap() = Eigen::Map<const Eigen::Vector3f>(&thinned[3 * i]);
  return out;
}

// The distinct points of a cloud (in the order first seen) and, for each point, the index of
// its own among them. An organised scan marks invalid depth as one point, often 1e5 times: a
// k-nearest search from a copy, or near one, visits every copy, so neighbourhoods (normals,
// GICP's covariances) are found among the distinct points and shared by the copies.
struct DistinctPoints {
  Cloud::Ptr cloud;
  std::vector<std::uint32_t> of;
};

DistinctPoints distinct_points(const Cloud::Ptr& in) {
  const std::size_t n = in->size();
  const auto xyz = [&](std::uint32_t i) {
    const auto& q = (*in)[i];
    return std::make_tuple(q.x, q.y, q.z);
  };
  std::vector<std::uint32_t> order(n);
  std::iota(order.begin(), order.end(), 0u);
  std::stable_sort(order.begin(), order.end(),
                   [&](std::uint32_t a, std::uint32_t b) { return xyz(a) < xyz(b); });
  std::vector<std::uint32_t> first(n);  // the first copy of each point
  for (std::size_t k = 0; k < n; ++k)
    first[order[k]] = k > 0 && xyz(order[k]) == xyz(order[k - 1]) ? first[order[k - 1]] : order[k];
  DistinctPoints d;
  d.of.resize(n);
  std::uint32_t m = 0;
  for (std::size_t i = 0; i < n; ++i) d.of[i] = first[i] == i ? m++ : d.of[first[i]];
  if (m == n) {
    d.cloud = in;
    return d;
  }
  d.cloud.reset(new Cloud);
  d.cloud->reserve(m);
  for (std::size_t i = 0; i < n; ++i)
    if (first[i] == i) d.cloud->push_back((*in)[i]);
  return d;
}

NormalCloud::Ptr with_normals(const Cloud::Ptr& xyz, const Eigen::Matrix3Xd& normals, int k,
                              int threads, bool& estimated) {
  NormalCloud::Ptr out(new NormalCloud);
  out->resize(xyz->size());
  if (normals.cols() == static_cast<Eigen::Index>(xyz->size())) {
    for (std::size_t i = 0; i < xyz->size(); ++i) {
      auto& p = (*out)[i];
      p.getVector3fMap() = (*xyz)[i].getVector3fMap();
      p.getNormalVector3fMap() = normals.col(static_cast<Eigen::Index>(i)).cast<float>();
    }
    return out;
  }
  const DistinctPoints d = distinct_points(xyz);
  if (static_cast<std::size_t>(k) >= d.cloud->size())
    throw InputError("--normal-neighbours " + std::to_string(k) + ": the cloud has only " +
                     std::to_string(d.cloud->size()) + " distinct points");
  const std::vector<float> flat = xyz_of(*d.cloud);
  std::vector<float> nrm(flat.size());
  pcl_plugin::normals(flat.data(), d.cloud->size(), k, threads, nrm.data());
  std::size_t bad = 0;
  for (std::size_t i = 0; i < xyz->size(); ++i) {
    auto& p = (*out)[i];
    p.getVector3fMap() = (*xyz)[i].getVector3fMap();
    p.getNormalVector3fMap() = Eigen::Map<const Eigen::Vector3f>(&nrm[3 * std::size_t{d.of[i]}]);
    if (!std::isfinite(p.normal_x)) {
      // Too few neighbours for a plane: the point still takes part, with no plane to pull to.
      p.normal_x = p.normal_y = p.normal_z = 0;
      ++bad;
    }
  }
  if (bad == xyz->size())
    throw InputError("no normal could be estimated from " + std::to_string(k) +
                     " neighbours: the cloud is too small or flat in a way PCL cannot fit");
  estimated = true;
  return out;
}

// A rule without a PCL counterpart (a user's) inside PCL's ICP loop: it judges the
// correspondences by their distances, as it judges pairs by their residuals.
class RuleRejector final : public pcl::registration::CorrespondenceRejector {
 public:
  explicit RuleRejector(std::shared_ptr<const Rejector> rule) : rule_(std::move(rule)) {
    rejection_name_ = "coreg " + rule_->name();
  }
  void getRemainingCorrespondences(const pcl::Correspondences& original,
                                   pcl::Correspondences& remaining) override {
    Eigen::VectorXd d(static_cast<Eigen::Index>(original.size()));
    for (std::size_t i = 0; i < original.size(); ++i)  // PCL's distances are squared
      d[static_cast<Eigen::Index>(i)] =
          std::max(std::sqrt(static_cast<double>(original[i].distance)), 1e-9);
    const std::vector<bool> keep = rule_->keep(d);
    remaining.clear();
    for (std::size_t i = 0; i < original.size(); ++i)
      if (keep[i]) remaining.push_back(original[i]);
  }

 private:
  void applyRejection(pcl::Correspondences& correspondences) override {
    getRemainingCorrespondences(*input_correspondences_, correspondences);
  }
  std::shared_ptr<const Rejector> rule_;
};

template <typename Reg, typename Point>
void add_rejector(Reg& reg, const RejectionSettings& r) {
  if (!r.rule) return;
  const PclRejection p = r.rule->pcl();
  switch (p.kind) {
    case PclRejection::None:
      reg.addCorrespondenceRejector(std::make_shared<RuleRejector>(r.rule));
      return;
    case PclRejection::Distance: {
      auto rej = std::make_shared<pcl::registration::CorrespondenceRejectorDistance>();
      rej->setMaximumDistance(static_cast<float>(p.value));
      reg.addCorrespondenceRejector(rej);
      return;
    }
    case PclRejection::Median: {
      auto rej = std::make_shared<pcl::registration::CorrespondenceRejectorMedianDistance>();
      rej->setMedianFactor(p.value);
      reg.addCorrespondenceRejector(rej);
      return;
    }
    case PclRejection::Ransac: {
      auto rej =
          std::make_shared<pcl::registration::CorrespondenceRejectorSampleConsensus<Point>>();
      rej->setInlierThreshold(p.value);
      rej->setMaximumIterations(p.iterations);
      rej->setRefineModel(false);
      reg.addCorrespondenceRejector(rej);
      return;
    }
    case PclRejection::Trimmed: {
      auto rej = std::make_shared<pcl::registration::CorrespondenceRejectorTrimmed>();
      rej->setOverlapRatio(static_cast<float>(p.value));
      rej->setMinCorrespondences(3);
      reg.addCorrespondenceRejector(rej);
      return;
    }
  }
}

template <typename Reg>
void set_common(Reg& reg, const CloudSettings& s) {
  reg.setMaximumIterations(s.max_iterations);
  reg.setMaxCorrespondenceDistance(s.max_correspondence_distance_mm);
  reg.setTransformationEpsilon(squared_translation_epsilon(s));
}

// Why a method found fewer than `fewest` correspondences, from what limited them.
std::string too_few_pairs(const std::string& name, int fewest, const CloudSettings& s,
                          const Eigen::Matrix4d& T, int iterations) {
  std::string d = name + " found fewer than " + std::to_string(fewest) + " correspondences after " +
                  std::to_string(iterations) + " iterations: ";
  if (!T.allFinite())
    return d +
           "its transform was no longer finite (a step the correspondences did not "
           "determine)";
  if (std::isfinite(s.max_correspondence_distance_mm))
    d += "too few source points within the maximum correspondence distance of " +
         format_number(s.max_correspondence_distance_mm) + " mm";
  else
    d += "with no maximum correspondence distance set";
  if (s.rejection.active()) d += "; the rejection " + rejection_name(s.rejection) + " kept too few";
  return d;
}

// Whether a rejection keeps the same correspondences in whatever order they come: none, a
// distance or a median. PCL's RANSAC draws its samples by place in the list and its trimmed
// rejector breaks ties by it; a rule of the caller's sees the distances in that order.
bool order_free(const RejectionSettings& r) {
  if (!r.rule) return true;
  const PclRejection::Kind k = r.rule->pcl().kind;
  return k == PclRejection::Distance || k == PclRejection::Median;
}

// The source in the order of a Morton curve of its points, the order coreg's search visits it
// in (a rigid guess keeps neighbours neighbours): each iteration's queries, answers and kept
// neighbours are then read and written in turn, where a scan's row order sent each to another
// cache line. Only the order of the correspondences' sums changes (used where the rejection
// is order_free).
template <typename Point>
typename pcl::PointCloud<Point>::Ptr in_visit_order(const pcl::PointCloud<Point>& src) {
  const std::vector<std::uint32_t> order = morton_order(xyz_of(src));
  auto out = std::make_shared<pcl::PointCloud<Point>>();
  pcl::copyPointCloud(src, pcl::Indices(order.begin(), order.end()), *out);
  return out;
}

// The ICP family: PCL's convergence criteria say why it stopped.
// `index`: a NearestIndex on tgt's points, or null.
template <typename Reg, typename Point>
void run_icp(Reg& reg, const typename pcl::PointCloud<Point>::Ptr& src,
             const typename pcl::PointCloud<Point>::Ptr& tgt, const Matrix4f& guess,
             const CloudSettings& s, const std::shared_ptr<ThreadTeam>& team,
             std::shared_ptr<const NearestIndex> index, const std::string& name, CloudResult& r,
             Eigen::Matrix4d& T) {
  set_common(reg, s);
  reg.setTransformationRotationEpsilon(icp_rotation_epsilon(s));
  reg.setEuclideanFitnessEpsilon(s.fitness_epsilon > 0 ? s.fitness_epsilon
                                                       : -std::numeric_limits<double>::max());
  reg.setUseReciprocalCorrespondences(s.reciprocal);
  // Reciprocal search is PCL's own (it queries both ways); the one-way search is coreg's, and
  // PCL's k-d tree of the target (which nothing else here reads) is handed over unbuilt.
  const bool reorder = !s.reciprocal && order_free(s.rejection);
  if (!s.reciprocal) {
    reg.setCorrespondenceEstimation(std::make_shared<ParallelCorrespondences<Point>>(
        team, std::move(index), tgt.get(), s.max_iterations, reorder));
    reg.setSearchMethodTarget(std::make_shared<pcl::search::KdTree<Point>>(), true);
  }
  add_rejector<Reg, Point>(reg, s.rejection);
  reg.setInputSource(reorder ? in_visit_order(*src) : src);
  reg.setInputTarget(tgt);
  pcl::PointCloud<Point> aligned;
  reg.align(aligned, guess);
  r.iterations = reg.iterations();
  T = reg.getFinalTransformation().template cast<double>();
  // PCL tests its cap before the epsilons: a last step that also met them converged.
  const Eigen::Matrix4f step = reg.last_step();
  const double cos_angle = 0.5 * (static_cast<double>(step.topLeftCorner<3, 3>().trace()) - 1);
  const double t2 = static_cast<double>(step.topRightCorner<3, 1>().squaredNorm());
  const bool small = t2 <= squared_translation_epsilon(s) && cos_angle >= icp_rotation_epsilon(s);
  detail::icp_termination<float>(reg.getConvergeCriteria(), name, r.iterations, s.max_iterations,
                                 small, r.termination, r.detail);
  if (r.termination == Termination::TooFewCorrespondences)
    r.detail = too_few_pairs(name, 3, s, T, r.iterations);
}

std::string its(int n) {
  return " after " + std::to_string(n) + " iterations";
}

constexpr double kMaxSpanMm = 1e15;

double median_of(const Eigen::VectorXd& v) {
  return median(std::vector<double>(v.data(), v.data() + v.size()));
}

}  // namespace

namespace {
// Distances (mm, double) of the points to their nearest target point, found in `index` (built
// on the target centred at c) on the team's threads.
Eigen::VectorXd distances_in(const NearestIndex& index, const Eigen::Vector3d& c,
                             const Eigen::Matrix3Xd& points, const Eigen::Matrix3Xd& target,
                             ThreadTeam& team) {
  const auto n = static_cast<std::size_t>(points.cols());
  std::vector<std::int64_t> nn;
  std::vector<float> d2;
  index.nearest_all(
      n,
      [&](std::size_t i, float q[3]) {
        const Eigen::Vector3f p = (points.col(static_cast<Eigen::Index>(i)) - c).cast<float>();
        q[0] = p.x();
        q[1] = p.y();
        q[2] = p.z();
      },
      {}, std::numeric_limits<float>::infinity(), team, nn, d2);
  Eigen::VectorXd d(points.cols());
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    const auto k = nn[static_cast<std::size_t>(i)];
    d[i] = k < 0 ? std::numeric_limits<double>::infinity()
                 : (points.col(i) - target.col(static_cast<Eigen::Index>(k))).norm();
  }
  return d;
}
}  // namespace

namespace {

// The clouds as PCL sees them: about the target's centroid c, thinned, with the initial guess;
// one k-d tree of the whole target for the distances before and after (and the ICP search when
// no voxel grid thins the target); an even sample of the source for the divergence check; the
// threads coreg's own steps run on, from the distances before to those after (PCL's methods
// are given `threads`).
struct Prepared {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  int threads = 1;
  std::shared_ptr<ThreadTeam> team;
  Cloud::Ptr target_cloud, src, tgt;
  std::shared_ptr<const NearestIndex> full_tree;
  std::vector<Eigen::Index> sample;
  double median_before = 0;
  double spacing = 0;  // the target's point spacing: the divergence test's floor
  Matrix4f guess_f = Matrix4f::Identity();
};

// InputError for spans PCL's float search cannot hold; false (with r's termination) for too few
// or degenerate points.
bool inputs_usable(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                   const Eigen::Isometry3d& initial, const Eigen::Vector3d& c, CloudResult& r) {
  // PCL searches in float and squares distances: spans beyond 1e15 mm would overflow it.
  for (const bool is_source : {true, false}) {
    if (source.cols() == 0 || target.cols() == 0) break;
    const Eigen::Matrix3Xd moved = is_source ? Eigen::Matrix3Xd(initial * source) : target;
    const double span = (moved.colwise() - c).cwiseAbs().maxCoeff();
    if (!(span <= kMaxSpanMm))
      throw InputError(std::string(is_source ? "the source" : "the target") + " reaches " +
                       format_number(span) +
                       " mm from the target's centroid: more than the 1e15 mm PCL's float "
                       "search can hold");
  }
  for (const auto* cloud : {&source, &target}) {
    const GeometryCheck g = check_geometry(*cloud, cloud == &source ? "the source" : "the target");
    if (!g.ok()) {
      r.termination = g.kind == GeometryKind::TooFew ? Termination::TooFewCorrespondences
                                                     : Termination::Degenerate;
      r.detail = g.message;
      return false;
    }
  }
  return true;
}

// false (with r's termination) when the voxel grid leaves degenerate clouds.
bool prepare(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
             const Eigen::Isometry3d& initial, const CloudSettings& s, Prepared& p,
             CloudResult& r) {
  const Eigen::Vector3d& c = p.c;
  p.threads = s.threads > 0 ? s.threads
                            : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  // One k-d tree of the whole target: the distances before and after, and the ICP search when
  // no voxel grid thins the target.
  p.target_cloud = to_cloud(target, c);
  p.full_tree = std::make_shared<const NearestIndex>(xyz_of(*p.target_cloud));
  // The divergence check looks at an even sample of the source (at most 1 in 16, at least 64).
  const Eigen::Index stride =
      std::max<Eigen::Index>(1, std::min<Eigen::Index>(16, source.cols() / 64));
  for (Eigen::Index i = 0; i < source.cols(); i += stride) p.sample.push_back(i);
  const Eigen::Matrix3Xd sampled = source(Eigen::all, p.sample);
  p.team = std::make_shared<ThreadTeam>(p.threads);
  p.median_before = median_of(distances_in(*p.full_tree, c, initial * sampled, target, *p.team));
  p.spacing = detail::point_spacing(target);
  p.src = thin(to_cloud(source, c), s.voxel_mm, "source");
  p.tgt = thin(p.target_cloud, s.voxel_mm, "target");
  r.source_used = p.src->size();
  r.target_used = p.tgt->size();
  if (s.voxel_mm > 0)
    for (const auto* cloud : {p.src.get(), p.tgt.get()}) {
      const GeometryCheck g = check_geometry(
          from_cloud(*cloud), cloud == p.src.get() ? "the thinned source" : "the thinned target");
      if (!g.ok()) {
        r.termination = Termination::Degenerate;
        r.detail = g.message + " (after the voxel grid of " + format_number(s.voxel_mm) + " mm)";
        return false;
      }
    }
  const Eigen::Isometry3d guess = shift(-c) * initial * shift(c);
  p.guess_f = guess.matrix().cast<float>();
  return true;
}

bool run_gicp(const Prepared& p, const CloudSettings& s, CloudResult& r, Eigen::Matrix4d& T) {
  const Cloud::Ptr& src = p.src;
  Gicp g;
  set_common(g, s);
  // GICP compares each entry's change, not the squared step set_common gives the ICP family.
  g.setTransformationEpsilon(s.translation_epsilon_mm > 0 ? s.translation_epsilon_mm
                                                          : kPclTranslationEpsilon);
  g.setRotationEpsilon(s.rotation_epsilon_deg > 0 ? s.rotation_epsilon_deg * kRadPerDeg : 1e-6);
  g.setCorrespondenceRandomness(s.gicp_neighbours);
  // Every source point is a residual, copies too; a target copy adds nothing (a source point
  // pairs with one of them, any one), so the target is its distinct points.
  const DistinctPoints ds = distinct_points(src), dt = distinct_points(p.tgt);
  if (static_cast<std::size_t>(s.gicp_neighbours) > std::min(ds.cloud->size(), dt.cloud->size())) {
    r.termination = Termination::TooFewCorrespondences;
    r.detail = "GICP needs more distinct points than --gicp-neighbours (" +
               std::to_string(s.gicp_neighbours) + ") in each cloud";
    return false;
  }
  std::vector<std::uint32_t> itself(dt.cloud->size());
  std::iota(itself.begin(), itself.end(), 0u);
  const auto source_covariances = g.covariances_of(src, ds.cloud, ds.of);
  const auto target_covariances = g.covariances_of(dt.cloud, dt.cloud, itself);
  g.setInputSource(src);
  g.setInputTarget(dt.cloud);
  g.setSourceCovariances(source_covariances);
  g.setTargetCovariances(target_covariances);
  Cloud aligned;
  g.align(aligned, p.guess_f);
  r.iterations = g.iterations();
  T = g.getFinalTransformation().cast<double>();
  if (g.last_pairs < 4) {
    r.termination = Termination::TooFewCorrespondences;
    r.detail = too_few_pairs("GICP", 4, s, T, r.iterations);
  } else if (!g.hasConverged()) {
    r.termination = Termination::Failed;
    r.detail = "GICP's optimiser failed" + its(r.iterations);
  } else if (g.last_step >= 1) {
    r.termination = Termination::MaxIterations;
    r.detail = "GICP stopped at its iteration cap (" + std::to_string(s.max_iterations) +
               ") before it converged";
  } else {
    r.termination = Termination::Converged;
    r.detail =
        "GICP: the last step changed no entry of the transform by more than the "
        "epsilons" +
        its(r.iterations);
  }
  return true;
}

void run_ndt(const Prepared& p, const Eigen::Matrix3Xd& target, const CloudSettings& s,
             CloudResult& r, Eigen::Matrix4d& T) {
  const Cloud::Ptr& src = p.src;
  const Cloud::Ptr& tgt = p.tgt;
  const Matrix4f& guess_f = p.guess_f;
  Ndt ndt;
  const double diag = (target.rowwise().maxCoeff() - target.rowwise().minCoeff()).norm();
  r.ndt_resolution_mm = s.ndt_resolution_mm > 0 ? s.ndt_resolution_mm : diag / 10;
  r.ndt_step_size_mm = s.ndt_step_size_mm > 0 ? s.ndt_step_size_mm : r.ndt_resolution_mm;
  set_common(ndt, s);
  if (s.rotation_epsilon_deg > 0) ndt.setTransformationRotationEpsilon(rotation_cosine(s, 0));
  ndt.setResolution(static_cast<float>(r.ndt_resolution_mm));
  ndt.setStepSize(r.ndt_step_size_mm);
  ndt.setOulierRatio(  // sic: PCL 1.13 spells it so
      s.ndt_outlier_ratio);
  ndt.setInputSource(src);
  ndt.setInputTarget(tgt);
  Cloud aligned;
  ndt.align(aligned, guess_f);
  r.iterations = ndt.iterations();
  T = ndt.getFinalTransformation().cast<double>();
  const Eigen::Matrix4f step = ndt.last_step();
  const double cos_angle = 0.5 * (static_cast<double>(step.topLeftCorner<3, 3>().trace()) - 1);
  const double t2 = static_cast<double>(step.topRightCorner<3, 1>().squaredNorm());
  const bool small = t2 <= squared_translation_epsilon(s) && cos_angle >= rotation_cosine(s, -1);
  if (!T.allFinite() || !ndt.hasConverged()) {
    r.termination = Termination::Failed;
    r.detail = "NDT's Newton step failed (no finite descent direction)" + its(r.iterations) +
               ": at a resolution of " + format_number(r.ndt_resolution_mm) +
               " mm too few target voxels may hold enough points; try a larger "
               "--ndt-resolution";
  } else if (r.iterations == 0) {
    // PCL returns at once when the score's gradient is zero: no source point is near a voxel.
    r.termination = Termination::TooFewCorrespondences;
    r.detail = "NDT found no source point near the target's voxels (resolution " +
               format_number(r.ndt_resolution_mm) + " mm)";
  } else if (r.iterations >= s.max_iterations && !small) {
    r.termination = Termination::MaxIterations;
    r.detail = "NDT stopped at its iteration cap (" + std::to_string(s.max_iterations) +
               ") before it converged";
  } else {
    r.termination = Termination::Converged;
    r.detail = r.iterations < s.max_iterations && !small
                   ? "NDT: the gradient vanished" + its(r.iterations)
                   : "NDT: the last step moved less than the epsilons" + its(r.iterations);
  }
}

// false when the method gave no transform to finish (its termination says why).
bool run_method(const Prepared& p, const Eigen::Matrix3Xd& source_normals,
                const Eigen::Matrix3Xd& target_normals, const Eigen::Matrix3Xd& target,
                const CloudSettings& s, CloudResult& r, Eigen::Matrix4d& T) {
  switch (s.method) {
    case CloudMethod::Icp: {
      Counted<pcl::IterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ>> icp;
      const auto step = std::make_shared<StreamingSvd>(s.robust, p.team);
      icp.setTransformationEstimation(step);
      run_icp<decltype(icp), pcl::PointXYZ>(icp, p.src, p.tgt, p.guess_f, s, p.team,
                                            p.tgt == p.target_cloud ? p.full_tree : nullptr, "ICP",
                                            r, T);
      if (step->starved()) {
        r.termination = Termination::TooFewCorrespondences;
        r.detail = "ICP: fewer than 3 correspondences kept a positive weight under --robust " +
                   robust_name(s.robust) +
                   " (K below the correspondences' distances at the start?); no step was made";
      }
      break;
    }
    case CloudMethod::IcpNonLinear: {
      Counted<pcl::IterativeClosestPointNonLinear<pcl::PointXYZ, pcl::PointXYZ>> icp;
      run_icp<decltype(icp), pcl::PointXYZ>(icp, p.src, p.tgt, p.guess_f, s, p.team,
                                            p.tgt == p.target_cloud ? p.full_tree : nullptr,
                                            "ICP-NL", r, T);
      break;
    }
    case CloudMethod::PointToPlane: {
      // File normals are used as they are unless the voxel grid moved the points.
      const Eigen::Matrix3Xd none;
      bool est_s = false, est_t = false;
      auto srcn = with_normals(p.src, s.voxel_mm > 0 ? none : source_normals, s.normal_neighbours,
                               p.threads, est_s);
      // A target copy adds nothing (a source point pairs with one of them, any one): the
      // distinct target points, unless the file gave every point a normal of its own.
      const bool file_normals =
          s.voxel_mm <= 0 && target_normals.cols() == static_cast<Eigen::Index>(p.tgt->size());
      auto tgtn =
          with_normals(file_normals ? p.tgt : distinct_points(p.tgt).cloud,
                       file_normals ? target_normals : none, s.normal_neighbours, p.threads, est_t);
      r.normals_estimated = est_s || est_t;
      Counted<pcl::IterativeClosestPointWithNormals<pcl::PointNormal, pcl::PointNormal>> icp;
      run_icp<decltype(icp), pcl::PointNormal>(icp, srcn, tgtn, p.guess_f, s, p.team, nullptr,
                                               "point-to-plane ICP", r, T);
      break;
    }
    case CloudMethod::Gicp:
      return run_gicp(p, s, r, T);
    case CloudMethod::Ndt:
      run_ndt(p, target, s, r, T);
      break;
  }
  return true;
}

// The transform made exactly rigid, its fitness on the full clouds in double precision, and a
// run that diverged or kept no inlier said to be so.
void finish(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target, const CloudSettings& s,
            const Prepared& p, const std::string& name, Eigen::Matrix4d T, CloudResult& r) {
  if (!T.allFinite() || std::abs(T.topLeftCorner<3, 3>().determinant() - 1) > 1e-3) {
    r.termination = Termination::Failed;
    r.detail = name + " returned no rigid transform (" + r.detail + ")";
    return;
  }
  // PCL's float arithmetic leaves the rotation orthonormal to about 1e-7; make it exact.
  Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(R, Eigen::ComputeFullU | Eigen::ComputeFullV);
  R = svd.matrixU() * svd.matrixV().transpose();
  T.topLeftCorner<3, 3>() = R;
  r.T_target_source = shift(p.c) * to_iso(T) * shift(-p.c);
  // Fitness on the full clouds, in double precision.
  r.distance_mm = distances_in(*p.full_tree, p.c, r.T_target_source * source, target, *p.team);
  double sum = 0;
  for (Eigen::Index i = 0; i < r.distance_mm.size(); ++i)
    if (r.distance_mm[i] <= s.max_correspondence_distance_mm) {
      sum += r.distance_mm[i] * r.distance_mm[i];
      ++r.inliers;
    }
  r.fitness_mm2 = r.inliers ? sum / static_cast<double>(r.inliers) : 0;
  r.inlier_rmse_mm = std::sqrt(r.fitness_mm2);
  r.inlier_fraction = static_cast<double>(r.inliers) / static_cast<double>(source.cols());
  r.low_overlap = r.inlier_fraction < s.min_inlier_fraction;
  // A run that ends farther from the target than it started diverged, whatever PCL says; but
  // one that ends within the target's point spacing is still on its surface (an exact start,
  // median 0, that a method's own model moves by a fraction of the spacing has not diverged).
  const double median_after = median_of(Eigen::VectorXd(r.distance_mm(p.sample)));
  if (median_after > 1.5 * p.median_before + p.spacing) {
    r.termination = Termination::Failed;
    r.detail = name + " diverged: the median distance to the target grew from " +
               format_number(p.median_before) + " to " + format_number(median_after) + " mm (" +
               r.detail + ")";
    return;
  }
  if (r.inliers == 0) {
    r.termination = Termination::TooFewCorrespondences;
    r.detail =
        "no source point lies within the maximum correspondence distance of the target "
        "after " +
        name + " (" + r.detail + ")";
  }
}

// The origin of the frame the methods work in: the target's centroid. GICP's optimiser turns the
// source about it, and 1e5 copies of one point (an organised scan's invalid depth) would pull
// it off the surface, where the optimiser stops short: for GICP, the centroid of the distinct
// target points.
Eigen::Vector3d frame_origin(const Eigen::Matrix3Xd& target, CloudMethod method) {
  if (target.cols() == 0) return Eigen::Vector3d::Zero();
  if (method != CloudMethod::Gicp) return target.rowwise().mean();
  const auto xyz = [&](Eigen::Index i) {
    return std::make_tuple(target(0, i), target(1, i), target(2, i));
  };
  std::vector<Eigen::Index> order(static_cast<std::size_t>(target.cols()));
  std::iota(order.begin(), order.end(), Eigen::Index{0});
  std::sort(order.begin(), order.end(), [&](Eigen::Index a, Eigen::Index b) {
    return xyz(a) < xyz(b) || (xyz(a) == xyz(b) && a < b);
  });
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  double n = 0;
  for (std::size_t k = 0; k < order.size(); ++k)
    if (k == 0 || xyz(order[k]) != xyz(order[k - 1])) sum += target.col(order[k]), ++n;
  return sum / n;
}

}  // namespace

CloudResult detail::register_clouds_pcl(const Eigen::Matrix3Xd& source,
                                        const Eigen::Matrix3Xd& source_normals,
                                        const Eigen::Matrix3Xd& target,
                                        const Eigen::Matrix3Xd& target_normals,
                                        const Eigen::Isometry3d& initial, const CloudSettings& s) {
  CloudResult r;
  if (!source.allFinite() || !target.allFinite())
    throw InputError("register_clouds: the clouds hold NaN or infinite coordinates");
  Prepared p;
  p.c = frame_origin(target, s.method);
  if (!inputs_usable(source, target, initial, p.c, r)) return r;
  const auto t0 = std::chrono::steady_clock::now();
  if (!prepare(source, target, initial, s, p, r)) return r;
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  if (!run_method(p, source_normals, target_normals, target, s, r, T)) return r;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  finish(source, target, s, p, cloud_method_name(s.method), T, r);
  return r;
}

}  // namespace coreg
