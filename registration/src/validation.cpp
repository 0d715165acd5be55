#include "coreg/registration/validation.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <thread>

#include "coreg/core/error.hpp"
#include "coreg/core/memory.hpp"
#include "coreg/core/parallel.hpp"
#include "moments.hpp"
#include "coreg/registration/weighted.hpp"

namespace coreg {

TransformError transform_error(const Eigen::Isometry3d& estimate, const Eigen::Isometry3d& truth) {
  TransformError e;
  const Eigen::Matrix3d d = estimate.linear() * truth.linear().transpose();
  // acos of (trace - 1) / 2 loses half the digits near 0; atan2 of the axis part keeps them.
  const Eigen::Vector3d axis(d(2, 1) - d(1, 2), d(0, 2) - d(2, 0), d(1, 0) - d(0, 1));
  e.rotation_deg =
      std::atan2(0.5 * axis.norm(), 0.5 * (d.trace() - 1)) * 180.0 / 3.14159265358979323846;
  e.translation_mm = (estimate.translation() - truth.translation()).norm();
  return e;
}

std::vector<int> make_folds(std::size_t n, int k, std::uint64_t seed) {
  if (k < 2 || static_cast<std::size_t>(k) > n)
    throw InputError("{folds}: " + std::to_string(k) + " folds need at least 2 and at most the " +
                     std::to_string(n) + " pairs");
  // A permutation from sorting by 64-bit draws (ties by index): portable, unlike std::shuffle.
  // The draws are dealt by their top 12 bits into 4,096 buckets, in index order (the counts
  // and the buckets' write positions stay in the cache, where a bucket a draw sent every draw
  // to another cache line; the generator runs twice, to count and to deal, rather than keep
  // its draws), and each bucket is sorted by (draw, index) on every core: a full sort's order.
  constexpr int kBits = 12;
  constexpr std::size_t kBuckets = std::size_t{1} << kBits;
  std::vector<std::size_t> start(kBuckets + 1, 0);
  std::mt19937_64 g(seed);
  for (std::size_t i = 0; i < n; ++i) ++start[(g() >> (64 - kBits)) + 1];
  std::partial_sum(start.begin(), start.end(), start.begin());
  std::vector<std::pair<std::uint64_t, std::size_t>> order;
  resize_huge(order, n);
  std::vector<std::size_t> next(start.begin(), start.end() - 1);
  g.seed(seed);
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint64_t d = g();
    order[next[d >> (64 - kBits)]++] = {d, i};
  }
  std::vector<int> fold;
  resize_huge(fold, n);
  parallel_chunks(kBuckets, hardware_threads(), 64, [&](std::size_t b0, std::size_t b1) {
    for (std::size_t b = b0; b < b1; ++b) {
      std::sort(order.begin() + static_cast<std::ptrdiff_t>(start[b]),
                order.begin() + static_cast<std::ptrdiff_t>(start[b + 1]));
      for (std::size_t r = start[b]; r < start[b + 1]; ++r)
        fold[order[r].second] = static_cast<int>(r % static_cast<std::size_t>(k));
    }
  });
  return fold;
}

namespace {

constexpr std::size_t kBlock = 1 << 16;  // pairs a core takes at a time

// A fold's sums about the reference pair (a = source - a0, b = target - b0): what a closed-form
// fit and its posedness need, so that the fit without fold f is the total less fold f's sums.
struct FoldSums {
  detail::PairMoments m;
  Eigen::Matrix3d saa = Eigen::Matrix3d::Zero();  // sum of a a^T
  double sbb = 0;                                 // sum of |b|^2
  void add(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    m.add(a.data(), b.data());
    saa.noalias() += a * a.transpose();
    sbb += b.squaredNorm();
  }
  void merge(const FoldSums& o) {
    m.merge(o.m);
    saa += o.saa;
    sbb += o.sbb;
  }
  FoldSums minus(const FoldSums& o) const {
    FoldSums d = *this;
    for (int k = 0; k < 3; ++k) d.m.sa[k] -= o.m.sa[k], d.m.sb[k] -= o.m.sb[k];
    for (int k = 0; k < 9; ++k) d.m.sba[k] -= o.m.sba[k];
    d.m.n -= o.m.n;
    d.m.weight -= o.m.weight;
    d.saa -= o.saa;
    d.sbb -= o.sbb;
    return d;
  }
};

// The posedness of the least-squares fit T (rotation R) of these sums: the source's scatter and
// the residuals' sum of squares, sum |R (a - ma) - (b - mb)|^2, both from the sums.
Posedness posedness_of(const FoldSums& s, const Eigen::Matrix3d& R, const PosednessPolicy& p) {
  const double n = static_cast<double>(s.m.n);
  const Eigen::Vector3d ma = Eigen::Vector3d(s.m.sa[0], s.m.sa[1], s.m.sa[2]) / n;
  const Eigen::Vector3d mb = Eigen::Vector3d(s.m.sb[0], s.m.sb[1], s.m.sb[2]) / n;
  Eigen::Matrix3d H;  // sum (b - mb)(a - ma)^T
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) H(r, c) = s.m.sba[3 * r + c] - n * mb[r] * ma[c];
  const Eigen::Matrix3d S = s.saa - n * ma * ma.transpose();
  const double ssr = S.trace() + (s.sbb - n * mb.squaredNorm()) - 2 * (R.transpose() * H).trace();
  return assess_posedness(s.m.n, S, std::max(0.0, ssr), p);
}

// Closed-form fits without rejection: every fold's fit from the sums, in one pass over the pairs.
bool by_subtraction(const EstimationSettings& s) {
  return !s.rejection.active() && !s.robust.active() && (s.method == Method::Kabsch || s.method == Method::Svd ||
                                   s.method == Method::DualQuaternion);
}

std::vector<Eigen::Isometry3d> fits_by_subtraction(const Eigen::Matrix3Xd& source,
                                                   const Eigen::Matrix3Xd& target,
                                                   const std::vector<int>& fold, int k,
                                                   const PosednessPolicy& policy,
                                                   CrossValidation& cv) {
  const Eigen::Vector3d a0 = source.col(0), b0 = target.col(0);
  const auto K = static_cast<std::size_t>(k);
  // Each block of pairs sums its folds on whichever core, merged in block order: the same
  // sums for any number of threads.
  const auto n = static_cast<std::size_t>(source.cols());
  const std::size_t blocks = (n + kBlock - 1) / kBlock;
  std::vector<FoldSums> block_sums(blocks * K);
  parallel_chunks(blocks, hardware_threads(), 1, [&](std::size_t b0_, std::size_t b1_) {
    for (std::size_t blk = b0_; blk < b1_; ++blk)
      for (std::size_t i = blk * kBlock; i < std::min(n, (blk + 1) * kBlock); ++i) {
        const auto c = static_cast<Eigen::Index>(i);
        block_sums[blk * K + static_cast<std::size_t>(fold[i])].add(source.col(c) - a0,
                                                                    target.col(c) - b0);
      }
  });
  std::vector<FoldSums> part(K);
  for (std::size_t blk = 0; blk < blocks; ++blk)
    for (std::size_t f = 0; f < K; ++f) part[f].merge(block_sums[blk * K + f]);
  FoldSums total;
  for (const FoldSums& p : part) total.merge(p);
  std::vector<Eigen::Isometry3d> T(static_cast<std::size_t>(k));
  std::vector<bool> usable(static_cast<std::size_t>(k), false);
  for (int f = 0; f < k; ++f) {
    const FoldSums train = total.minus(part[static_cast<std::size_t>(f)]);
    std::string why;
    if (train.m.n < 3) {
      why = "fewer than 3 pairs to fit";
    } else {
      T[static_cast<std::size_t>(f)] = train.m.solve(a0, b0);
      const Posedness p = posedness_of(train, T[static_cast<std::size_t>(f)].linear(), policy);
      if (p.ill_conditioned && !policy.allow_ill_conditioned) why = p.message;
    }
    if (why.empty()) continue;
    if (cv.failed++ == 0) cv.detail = "fold " + std::to_string(f + 1) + ": " + why;
    T[static_cast<std::size_t>(f)].matrix().setConstant(std::numeric_limits<double>::quiet_NaN());
  }
  return T;
}

}  // namespace

CrossValidation cross_validate(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                               const EstimationSettings& settings, int k, std::uint64_t seed,
                               const PairCovariances* covariances) {
  const auto n = static_cast<std::size_t>(source.cols());
  const std::vector<int> fold = make_folds(n, k, seed);
  CrossValidation cv;
  cv.folds = k;
  resize_huge(cv.residual_mm, source.cols(), 1);
  resize_huge(cv.source_residual, 3, source.cols());
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();  // not predicted
  if (!covariances && by_subtraction(settings)) {
    const std::vector<Eigen::Isometry3d> T =
        fits_by_subtraction(source, target, fold, k, settings.posedness, cv);
    std::vector<Eigen::Isometry3d> inv;
    for (const Eigen::Isometry3d& t : T) inv.push_back(t.inverse());
    // Every pair written once, on every core (a failed fold's NaN here too: no serial fill).
    parallel_chunks(n, hardware_threads(), kBlock, [&](std::size_t i0, std::size_t i1) {
      for (auto i = static_cast<Eigen::Index>(i0); i < static_cast<Eigen::Index>(i1); ++i) {
        const auto f = static_cast<std::size_t>(fold[static_cast<std::size_t>(i)]);
        const bool failed = std::isnan(T[f](0, 0));
        cv.residual_mm[i] = failed ? kNaN : (T[f] * source.col(i) - target.col(i)).norm();
        if (failed)
          cv.source_residual.col(i).setConstant(kNaN);
        else
          cv.source_residual.col(i) = source.col(i) - inv[f] * target.col(i);
      }
    });
    return cv;
  }
  cv.residual_mm.setConstant(kNaN);
  cv.source_residual.setConstant(kNaN);
  for (int f = 0; f < k; ++f) {
    std::vector<Eigen::Index> train, test;
    for (std::size_t i = 0; i < n; ++i)
      (fold[i] == f ? test : train).push_back(static_cast<Eigen::Index>(i));
    PairCovariances train_cov;
    if (covariances) {
      std::vector<bool> in_train(n, false);
      for (Eigen::Index i : train) in_train[static_cast<std::size_t>(i)] = true;
      train_cov = covariances->select(in_train);
    }
    const RegistrationResult r =
        estimate_rigid(source(Eigen::all, train), target(Eigen::all, train), settings,
                       covariances ? &train_cov : nullptr);
    // A fold's fit that its own data do not determine predicts nothing (unless the caller
    // takes ill-conditioned fits).
    const bool ill =
        r.usable() && r.posedness.ill_conditioned && !settings.posedness.allow_ill_conditioned;
    if (!r.usable() || ill) {
      if (cv.failed++ == 0)
        cv.detail = "fold " + std::to_string(f + 1) + ": " + (ill ? r.posedness.message : r.detail);
      continue;
    }
    const Eigen::Isometry3d inv = r.T_target_source.inverse();
    for (Eigen::Index i : test) {
      cv.residual_mm[i] = (r.T_target_source * source.col(i) - target.col(i)).norm();
      cv.source_residual.col(i) = source.col(i) - inv * target.col(i);
    }
  }
  return cv;
}

}  // namespace coreg
