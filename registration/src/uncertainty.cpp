#include "coreg/registration/uncertainty.hpp"

#include "coreg/core/memory.hpp"

#include "coreg/registration/statistics.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <thread>

#include "coreg/core/parallel.hpp"
#include "coreg/core/progress.hpp"
#include "moments.hpp"
#include "coreg/registration/pairs.hpp"
#include "coreg/registration/weighted.hpp"
#include "skew.hpp"

namespace coreg {
namespace {

using detail::skew;

// The value below which the share p of the sorted values lies (linear between neighbours).
double quantile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  const double at = p * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(at));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (at - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

}  // namespace

Eigen::Matrix<double, 6, 1> motion_between(const Eigen::Isometry3d& T,
                                           const Eigen::Isometry3d& T2) {
  const Eigen::Isometry3d E = T2 * T.inverse();
  const Eigen::AngleAxisd aa(E.linear());
  Eigen::Matrix<double, 6, 1> x;
  x.head<3>() = aa.angle() * aa.axis();
  x.tail<3>() = E.translation();
  return x;
}

namespace {

// u.covariance and u.std_dev from the normal matrix N of the motion about c, scaled by s2, for
// inverse(A) T A.
void set_covariance(const Eigen::Matrix<double, 6, 6>& N, const Eigen::Vector3d& c, double s2,
                    const Eigen::Isometry3d& A, RigidUncertainty& u) {
  // About the centroid c: E_c x = exp(w)(x - c) + c + v_c, so v = v_c + (I - exp(w)) c, to
  // first order v = v_c + [c]x w.
  Eigen::Matrix<double, 6, 6> toOrigin = Eigen::Matrix<double, 6, 6>::Identity();
  toOrigin.bottomLeftCorner<3, 3>() = skew(c);
  const Eigen::Matrix<double, 6, 6> cov_c =
      N.ldlt().solve(Eigen::Matrix<double, 6, 6>::Identity()) * s2;
  const Eigen::Matrix<double, 6, 6> cov = toOrigin * cov_c * toOrigin.transpose();
  // For inverse(A) T A: w' = R_A^T w, v' = R_A^T (v + w x t_A).
  const Eigen::Matrix3d Rt = A.linear().transpose();
  Eigen::Matrix<double, 6, 6> M = Eigen::Matrix<double, 6, 6>::Zero();
  M.topLeftCorner<3, 3>() = Rt;
  M.bottomLeftCorner<3, 3>() = -Rt * skew(A.translation());
  M.bottomRightCorner<3, 3>() = Rt;
  u.covariance = M * cov * M.transpose();
  u.std_dev = u.covariance.diagonal().cwiseMax(0.0).cwiseSqrt();
}

// The covariance of the fit at its solution (Gauss-Newton, isotropic residuals), for
// inverse(A) T A: u.sigma_mm, u.covariance, u.std_dev.
void covariance_at_solution(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                            const std::vector<Eigen::Index>& use, const double* weight,
                            const Eigen::Isometry3d& T, const Eigen::Isometry3d& A,
                            RigidUncertainty& u) {
  // Gauss-Newton at the solution: d(E T s)/d(w, v) = [-[x]x, I] with x = T s - c, the points
  // about their centroid c (the motion about c, moved back to the origin below). Summed over
  // the pairs, J^T J = [tr(S) I - S, 0; 0, n I] with S = sum (x x^T): one pass of moments
  // about the first point (for the sums' accuracy), in blocks on the machine's cores, the same
  // on any number of them.
  struct Moments {
    Eigen::Vector3d s1 = Eigen::Vector3d::Zero();
    Eigen::Matrix3d s2 = Eigen::Matrix3d::Zero();
    double ssr = 0, w = 0;
  };
  const Eigen::Vector3d c0 = T * source.col(use.front());
  const std::size_t blocks = (use.size() + detail::kStatsBlock - 1) / detail::kStatsBlock;
  std::vector<Moments> part(blocks);
  detail::for_each_block(blocks, [&](std::size_t b) {
    Moments m;  // stored once: blocks side by side in part share cache lines
    const std::size_t end = std::min(use.size(), (b + 1) * detail::kStatsBlock);
    for (std::size_t k = b * detail::kStatsBlock; k < end; ++k) {
      const Eigen::Vector3d q = T * source.col(use[k]);
      const Eigen::Vector3d x = q - c0;
      const double w = weight ? weight[use[k]] : 1.0;
      m.s1 += w * x;
      m.s2 += w * x * x.transpose();
      m.ssr += w * (target.col(use[k]) - q).squaredNorm();
      m.w += w;
    }
    part[b] = m;
  });
  Moments all;
  for (const Moments& m : part) {
    all.s1 += m.s1;
    all.s2 += m.s2;
    all.ssr += m.ssr;
    all.w += m.w;
  }
  // Weighted pairs: sigma is the deviation of unit weight, sqrt(sum w r^2 / (3n - 6)), and
  // J^T W J the normal matrix; for weights 0 or 1 the fit of the pairs of weight 1.
  const double count = all.w;
  const Eigen::Vector3d c = c0 + all.s1 / count;
  const Eigen::Matrix3d S = all.s2 - all.s1 * all.s1.transpose() / count;
  Eigen::Matrix<double, 6, 6> N = Eigen::Matrix<double, 6, 6>::Zero();
  N.topLeftCorner<3, 3>() = S.trace() * Eigen::Matrix3d::Identity() - S;
  N.bottomRightCorner<3, 3>() = count * Eigen::Matrix3d::Identity();
  const double ssr = all.ssr;
  const double dof = 3.0 * static_cast<double>(use.size()) - 6.0;
  u.sigma_mm = dof > 0 ? std::sqrt(ssr / dof) : 0.0;
  set_covariance(N, c, u.sigma_mm * u.sigma_mm, A, u);
}

// SplitMix64's output for position `i` of the stream `key`: a pure function, so that any
// thread may draw any pair's weight (Steele, Lea and Flood 2014).
std::uint64_t splitmix(std::uint64_t key, std::uint64_t i) {
  std::uint64_t z = key + (i + 1) * 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// Poisson(1) counts by inversion of 32-bit uniform draws, two from each SplitMix64 output: a
// count is the number of the CDF's steps (scaled to 2^32) at or below its draw. The steps'
// spacing of 2^-32 is far below the bootstrap's Monte-Carlo error; e^-1 is a literal, so the
// steps are the same on every platform. A table of the draws' top 12 bits gives the count at
// once for every cell of 2^20 draws that no step divides (4,083 of the 4,096); a divided cell
// counts the steps, so the counts are exactly those of the steps.
class PoissonOne {
 public:
  PoissonOne() {
    double p = 0.36787944117144233, c = 0;
    for (int k = 0; k < kSteps; ++k, p /= k) {
      c += p;
      step_[k] = static_cast<std::uint32_t>(std::min(std::ldexp(c, 32), 4294967295.0));
    }
    for (std::uint32_t cell = 0; cell < kCells; ++cell) {
      const int lo = by_steps(cell << kShift), hi = by_steps(((cell + 1) << kShift) - 1);
      cell_[cell] = lo == hi ? lo : -1.0;  // a count is monotone in u
    }
  }
  // The counts of pairs i0 .. i0 + n - 1 (i0 even) of the stream `key`, into w.
  void counts(std::uint64_t key, std::size_t i0, std::size_t n, double* w) const {
    std::size_t i = 0;
    for (; i + 1 < n; i += 2) {
      const std::uint64_t z = splitmix(key, (i0 + i) / 2);
      w[i] = count(static_cast<std::uint32_t>(z));
      w[i + 1] = count(static_cast<std::uint32_t>(z >> 32));
    }
    if (i < n) w[i] = count(static_cast<std::uint32_t>(splitmix(key, (i0 + i) / 2)));
  }

 private:
  static constexpr int kSteps = 13;  // P(count > 13) = 3e-11 < 2^-32
  static constexpr int kShift = 20;
  static constexpr std::uint32_t kCells = 1u << (32 - kShift);
  int by_steps(std::uint32_t u) const {
    int k = 0;
    while (k < kSteps && u >= step_[k]) ++k;
    return k;
  }
  double count(std::uint32_t u) const {
    const double k = cell_[u >> kShift];
    return k >= 0 ? k : by_steps(u);
  }
  std::uint32_t step_[kSteps];
  double cell_[kCells];  // the count as the sums take it (no conversion a draw); -1: divided
};

// Four doubles: one AVX register in the AVX2 clone below, two SSE2 registers in the other.
typedef double Quad __attribute__((vector_size(32), aligned(8)));

// sums[16 r + k] = sum over the block's pairs i of counts[r * stride + i] * terms[16 i + k], for
// each of the resamples r: two resamples at a time, so that a pair's terms are loaded once for
// both. A sum is a product and then an add a pair, in the pairs' order, with no fused
// multiply-add (AVX2 does not have it), so that both clones give the same bits: a seeded
// bootstrap gives the same intervals on every x86-64. Eigen's matrix product did this work at
// about half the speed, its build being for the SSE2 baseline.
__attribute__((target_clones("avx2", "default"))) void block_sums(
    const double* terms, std::size_t len, const double* counts, std::size_t stride,
    std::size_t resamples, double* sums) {
  for (std::size_t r = 0; r < resamples; r += 2) {
    const bool pair = r + 1 < resamples;
    const double* w0 = counts + r * stride;
    const double* w1 = pair ? w0 + stride : w0;
    // Eight named sums, not arrays: they stay in registers.
    Quad a0 = {}, a1 = {}, a2 = {}, a3 = {}, b0 = {}, b1 = {}, b2 = {}, b3 = {};
    for (std::size_t i = 0; i < len; ++i) {
      const Quad* v = reinterpret_cast<const Quad*>(terms + 16 * i);
      const double x = w0[i], y = w1[i];
      a0 += x * v[0], a1 += x * v[1], a2 += x * v[2], a3 += x * v[3];
      b0 += y * v[0], b1 += y * v[1], b2 += y * v[2], b3 += y * v[3];
    }
    Quad* out = reinterpret_cast<Quad*>(sums + 16 * r);
    out[0] = a0, out[1] = a1, out[2] = a2, out[3] = a3;
    if (pair) out[4] = b0, out[5] = b1, out[6] = b2, out[7] = b3;
  }
}

// The Poisson bootstrap (Hanley and MacGibbon 2006; Chamandy et al. 2012): each resample weighs
// every pair by its own Poisson(1) count, the large-sample form of drawing n pairs with
// replacement (whose counts are multinomial, and Poisson(1) each as n grows). A count is a pure
// function of (seed, resample, pair), so the pairs are visited block by block, each block's
// terms (a, b about the reference pair, and b a^T) in cache for every resample, on every core;
// a resample's sums over a block are added to its group's in the blocks' order, and the groups are
// reduced in a fixed order of groups of blocks, so the result does not depend on the number of
// threads.
std::vector<detail::PairMoments> bootstrap_moments(const Eigen::Matrix3Xd& source,
                                                   const Eigen::Matrix3Xd& target,
                                                   const std::vector<Eigen::Index>& use,
                                                   const double* weight, const double a0[3],
                                                   const double b0[3],
                                                   int resamples, std::uint64_t seed) {
  // kBatch resamples' counts at a time, their sums over a block in one pass (block_sums).
  constexpr std::size_t kBlock = 1024, kGroups = 64, kBatch = 16;
  const std::size_t n = use.size(), blocks = (n + kBlock - 1) / kBlock;
  const std::size_t groups = std::min(kGroups, blocks);
  const auto R = static_cast<std::size_t>(resamples);
  std::vector<std::uint64_t> key(R);
  for (std::size_t r = 0; r < R; ++r) key[r] = splitmix(seed, r);
  // Per group and resample: count, then the 15 sums.
  Eigen::MatrixXd part = Eigen::MatrixXd::Zero(16, static_cast<Eigen::Index>(groups * R));
  const PoissonOne poisson;
  ProgressStep progress("bootstrap", groups);
  std::atomic<std::size_t> done{0};
  const int threads = hardware_threads();
  parallel_chunks(groups, threads, 1, [&](std::size_t g0, std::size_t g1) {
    Eigen::Matrix<double, 16, Eigen::Dynamic> terms(16, static_cast<Eigen::Index>(kBlock));
    Eigen::MatrixXd w(static_cast<Eigen::Index>(kBlock), static_cast<Eigen::Index>(kBatch));
    std::vector<double> sums(16 * kBatch);
    for (std::size_t g = g0; g < g1; ++g) {
      for (std::size_t blk = g * blocks / groups; blk < (g + 1) * blocks / groups; ++blk) {
        const std::size_t i0 = blk * kBlock, len = std::min(n, i0 + kBlock) - i0;
        for (std::size_t i = 0; i < len; ++i) {
          const double* s = source.data() + 3 * use[i0 + i];
          const double* t = target.data() + 3 * use[i0 + i];
          double* v = terms.col(static_cast<Eigen::Index>(i)).data();
          v[0] = 1;
          for (int k = 0; k < 3; ++k) v[1 + k] = s[k] - a0[k], v[4 + k] = t[k] - b0[k];
          for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 3; ++c) v[7 + 3 * r + c] = v[4 + r] * v[1 + c];
          // A weighted fit's pair counts its weight times its resample count.
          if (weight)
            for (int k = 0; k < 16; ++k) v[k] *= weight[use[i0 + i]];
        }
        for (std::size_t r0 = 0; r0 < R; r0 += kBatch) {
          const std::size_t b = std::min(kBatch, R - r0);
          for (std::size_t r = 0; r < b; ++r)
            poisson.counts(key[r0 + r], i0, len, w.col(static_cast<Eigen::Index>(r)).data());
          block_sums(terms.data(), len, w.data(), kBlock, b, sums.data());
          for (std::size_t r = 0; r < b; ++r)
            part.col(static_cast<Eigen::Index>(g * R + r0 + r)) +=
                Eigen::Map<const Eigen::Matrix<double, 16, 1>>(sums.data() + 16 * r);
        }
      }
      progress(++done);
    }
  });
  std::vector<detail::PairMoments> total(R);
  for (std::size_t r = 0; r < R; ++r) {
    Eigen::Matrix<double, 16, 1> sum = Eigen::Matrix<double, 16, 1>::Zero();
    for (std::size_t g = 0; g < groups; ++g) sum += part.col(static_cast<Eigen::Index>(g * R + r));
    detail::PairMoments& m = total[r];
    m.weight = sum[0];
    m.n = weight ? 0 : static_cast<std::size_t>(std::llround(sum[0]));  // a count if unweighted
    for (int k = 0; k < 3; ++k) m.sa[k] = sum[1 + k], m.sb[k] = sum[4 + k];
    for (int k = 0; k < 9; ++k) m.sba[k] = sum[7 + k];
  }
  return total;
}

// Percentile intervals of inverse(A) T_b A's motion from inverse(A) T A over the resamples' fits.
void set_intervals(const std::vector<Eigen::Isometry3d>& fits, const Eigen::Isometry3d& T,
                   const Eigen::Isometry3d& A, RigidUncertainty& u) {
  const Eigen::Isometry3d TA = A.inverse() * T * A;
  std::vector<std::vector<double>> par(6);
  std::vector<double> angle, shift;
  for (const Eigen::Isometry3d& Tb : fits) {
    const Eigen::Matrix<double, 6, 1> x = motion_between(TA, A.inverse() * Tb * A);
    for (int k = 0; k < 6; ++k) par[static_cast<std::size_t>(k)].push_back(x[k]);
    angle.push_back(x.head<3>().norm() * 180.0 / 3.14159265358979323846);
    shift.push_back(x.tail<3>().norm());
  }
  const double tail = (1 - u.level) / 2;
  for (int k = 0; k < 6; ++k) {
    u.lower[k] = quantile(par[static_cast<std::size_t>(k)], tail);
    u.upper[k] = quantile(par[static_cast<std::size_t>(k)], 1 - tail);
  }
  u.rotation_deg = quantile(angle, u.level);
  u.translation_mm = quantile(shift, u.level);
}

// The seeded bootstrap over the pairs `use`: each resample's least-squares refit from its
// moments (bootstrap_moments); percentile intervals of inverse(A) T A's motion.
void bootstrap_intervals(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                         const std::vector<Eigen::Index>& use, const double* weight,
                         const Eigen::Isometry3d& T, const Eigen::Isometry3d& A,
                         RigidUncertainty& u) {
  const Eigen::Index r0 = use.front();
  const double a0[3] = {source(0, r0), source(1, r0), source(2, r0)};
  const double b0[3] = {target(0, r0), target(1, r0), target(2, r0)};
  const std::vector<detail::PairMoments> moments =
      bootstrap_moments(source, target, use, weight, a0, b0, u.bootstrap, u.seed);
  std::vector<Eigen::Isometry3d> fits;
  for (const detail::PairMoments& m : moments)
    fits.push_back(
        m.solve(Eigen::Vector3d(a0[0], a0[1], a0[2]), Eigen::Vector3d(b0[0], b0[1], b0[2])));
  set_intervals(fits, T, A, u);
}

}  // namespace

RigidUncertainty rigid_uncertainty(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                                   const std::vector<bool>* keep, const Eigen::Isometry3d& T,
                                   const Eigen::Isometry3d& A, int bootstrap, std::uint64_t seed,
                                   double level, const Eigen::VectorXd* weight) {
  if (source.cols() != target.cols())
    throw std::invalid_argument("rigid_uncertainty: source and target differ in size");
  std::vector<Eigen::Index> use;
  reserve_huge(use, keep ? static_cast<std::size_t>(std::count(keep->begin(), keep->end(), true))
                         : static_cast<std::size_t>(source.cols()));
  for (Eigen::Index i = 0; i < source.cols(); ++i)
    if (!keep || (*keep)[static_cast<std::size_t>(i)]) use.push_back(i);
  if (use.size() < 3) throw std::invalid_argument("rigid_uncertainty: fewer than 3 pairs");
  RigidUncertainty u;
  u.n = use.size();
  u.bootstrap = bootstrap;
  u.seed = seed;
  u.level = level;

  if (weight && weight->size() != source.cols())
    throw std::invalid_argument("rigid_uncertainty: a weight for every pair, or none");
  const double* w = weight ? weight->data() : nullptr;
  covariance_at_solution(source, target, use, w, T, A, u);
  if (bootstrap > 0) bootstrap_intervals(source, target, use, w, T, A, u);
  return u;
}

RigidUncertainty rigid_uncertainty(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                                   const std::vector<bool>* keep, const PairCovariances& cov,
                                   const Eigen::Isometry3d& T, const Eigen::Isometry3d& A,
                                   int bootstrap, std::uint64_t seed, double level) {
  if (source.cols() != target.cols())
    throw std::invalid_argument("rigid_uncertainty: source and target differ in size");
  std::vector<bool> all(static_cast<std::size_t>(source.cols()), true);
  const std::vector<bool>& k = keep ? *keep : all;
  const Eigen::Matrix3Xd s = select_columns(source, k), t = select_columns(target, k);
  const PairCovariances c = cov.select(k);
  if (s.cols() < 3) throw std::invalid_argument("rigid_uncertainty: fewer than 3 pairs");
  RigidUncertainty u;
  u.n = static_cast<std::size_t>(s.cols());
  u.bootstrap = bootstrap;
  u.seed = seed;
  u.level = level;
  // The deviation of unit weight: how far the residuals exceed what the covariances say.
  const double chi2 = mahalanobis_distances(s, t, c, T).squaredNorm();
  const double dof = 3.0 * static_cast<double>(u.n) - 6.0;
  u.unit_weight_sd = dof > 0 ? std::sqrt(chi2 / dof) : 0.0;
  u.sigma_mm = dof > 0 ? std::sqrt((T * s - t).colwise().squaredNorm().sum() / dof) : 0.0;
  const Eigen::Vector3d about = T * Eigen::Vector3d(s.rowwise().mean());
  // Scaled by s0 where the residuals exceed what the covariances say, never narrowed below the
  // covariances' own (a small s0 of few pairs is chance more often than better measurements).
  const double scale = std::max(1.0, u.unit_weight_sd);
  set_covariance(mahalanobis_normal(s, c, T, about), about, scale * scale, A, u);
  if (bootstrap <= 0) return u;
  // Each resample is one Gauss-Newton step from T with its Poisson counts (T is the fit of
  // counts of 1, so one step lands within second order of the resample's own fit): the pairs'
  // terms a block at a time, kBatch resamples' counts one matrix product, batches on every core.
  constexpr Eigen::Index kBlock = 1024, kBatch = 16;
  const Eigen::Index n = s.cols();
  const auto R = static_cast<Eigen::Index>(bootstrap);
  std::vector<Eigen::Isometry3d> fits(static_cast<std::size_t>(bootstrap));
  const PoissonOne poisson;
  const std::size_t batches = static_cast<std::size_t>((R + kBatch - 1) / kBatch);
  ProgressStep progress("bootstrap", batches);
  std::atomic<std::size_t> done{0};
  parallel_chunks(batches, hardware_threads(), 1, [&](std::size_t b0, std::size_t b1) {
    Eigen::Matrix<double, kGaussNewtonTerms, Eigen::Dynamic> terms(kGaussNewtonTerms, kBlock);
    Eigen::MatrixXd counts(kBlock, kBatch);
    for (std::size_t b = b0; b < b1; ++b) {
      const Eigen::Index r0 = static_cast<Eigen::Index>(b) * kBatch;
      const Eigen::Index m = std::min(kBatch, R - r0);
      Eigen::MatrixXd sums = Eigen::MatrixXd::Zero(kGaussNewtonTerms, m);
      for (Eigen::Index i0 = 0; i0 < n; i0 += kBlock) {
        const Eigen::Index len = std::min(kBlock, n - i0);
        gauss_newton_terms(s, t, c, T, about, i0, len, terms.data());
        for (Eigen::Index r = 0; r < m; ++r)
          poisson.counts(splitmix(seed, static_cast<std::uint64_t>(r0 + r)),
                         static_cast<std::size_t>(i0), static_cast<std::size_t>(len),
                         counts.col(r).data());
        sums.noalias() += terms.leftCols(len) * counts.topLeftCorner(len, m);
      }
      for (Eigen::Index r = 0; r < m; ++r)
        fits[static_cast<std::size_t>(r0 + r)] = gauss_newton_update(sums.col(r).data(), T, about);
      progress(++done);
    }
  });
  set_intervals(fits, T, A, u);
  return u;
}

}  // namespace coreg
