#include <algorithm>
#include <stdexcept>
#include <thread>
#include <vector>

#include "coreg/registration/estimation.hpp"
#include "coreg/registration/robust.hpp"
#include "moments.hpp"
#include "coreg/core/parallel.hpp"

namespace coreg {

namespace {

// The moments of the pairs `add(m, i, a, b)` adds (a, b: pair i about the reference pair), in
// fixed blocks added up in block order: the digits do not depend on the thread count, and no
// sum runs over more than a block before it is merged.
template <class Add>
detail::PairMoments block_moments(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                                  const double a0[3], const double b0[3], int threads,
                                  const Add& add) {
  const auto n = static_cast<std::size_t>(source.cols());
  constexpr std::size_t kBlock = std::size_t{1} << 15;
  const std::size_t blocks = (n + kBlock - 1) / kBlock;
  std::vector<detail::PairMoments> part(blocks);
  const double* s = source.data();
  const double* t = target.data();
  if (threads <= 0) threads = hardware_threads();
  const auto sum_block = [&](std::size_t k) {
    detail::PairMoments m;
    const std::size_t end = std::min(n, (k + 1) * kBlock);
    for (std::size_t i = k * kBlock; i < end; ++i) {
      const double a[3] = {s[3 * i] - a0[0], s[3 * i + 1] - a0[1], s[3 * i + 2] - a0[2]};
      const double b[3] = {t[3 * i] - b0[0], t[3 * i + 1] - b0[1], t[3 * i + 2] - b0[2]};
      add(m, i, a, b);
    }
    part[k] = m;
  };
  // Threads only pay off once the pairs no longer fit in the cache.
  parallel_chunks(blocks, n < (std::size_t{1} << 17) ? 1 : threads, 1,
                  [&](std::size_t b, std::size_t e) {
                    for (std::size_t k = b; k < e; ++k) sum_block(k);
                  });
  detail::PairMoments all;
  for (const auto& m : part) all.merge(m);
  return all;
}

}  // namespace

Eigen::Isometry3d kabsch(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                         int threads) {
  if (source.cols() != target.cols())
    throw std::invalid_argument("kabsch: source and target differ in size");
  if (source.cols() == 0) throw std::invalid_argument("kabsch: no pairs");
  const double a0[3] = {source(0, 0), source(1, 0), source(2, 0)};
  const double b0[3] = {target(0, 0), target(1, 0), target(2, 0)};
  const detail::PairMoments all =
      block_moments(source, target, a0, b0, threads,
                    [](detail::PairMoments& m, std::size_t, const double* a, const double* b) {
                      m.add(a, b);
                    });
  return all.solve(Eigen::Vector3d(a0[0], a0[1], a0[2]), Eigen::Vector3d(b0[0], b0[1], b0[2]));
}

Eigen::Isometry3d weighted_kabsch(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                                  const Eigen::VectorXd& weights) {
  if (source.cols() != target.cols() || weights.size() != source.cols())
    throw std::invalid_argument("weighted_kabsch: source, target and weights differ in size");
  if (!weights.allFinite() || (weights.array() < 0).any())
    throw std::invalid_argument("weighted_kabsch: a weight is negative or not finite");
  // About the first pair that counts: the sums stay of the size of the pairs' spread.
  Eigen::Index first = 0;
  while (first < weights.size() && !(weights[first] > 0)) ++first;
  if (first == weights.size()) throw std::invalid_argument("weighted_kabsch: no positive weight");
  const double a0[3] = {source(0, first), source(1, first), source(2, first)};
  const double b0[3] = {target(0, first), target(1, first), target(2, first)};
  const double* w = weights.data();
  const detail::PairMoments all = block_moments(
      source, target, a0, b0, 0,
      [w](detail::PairMoments& m, std::size_t i, const double* a, const double* b) {
        if (w[i] > 0) m.add(a, b, w[i]);
      });
  return all.solve(Eigen::Vector3d(a0[0], a0[1], a0[2]), Eigen::Vector3d(b0[0], b0[1], b0[2]));
}

}  // namespace coreg
