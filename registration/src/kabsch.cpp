#include <algorithm>
#include <stdexcept>
#include <thread>
#include <vector>

#include "coreg/registration/estimation.hpp"
#include "moments.hpp"
#include "coreg/core/parallel.hpp"

namespace coreg {

Eigen::Isometry3d kabsch(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                         int threads) {
  if (source.cols() != target.cols())
    throw std::invalid_argument("kabsch: source and target differ in size");
  const auto n = static_cast<std::size_t>(source.cols());
  if (n == 0) throw std::invalid_argument("kabsch: no pairs");
  // Sums about the first pair, in fixed blocks added up in block order: the digits do not
  // depend on the thread count, and no sum runs over more than a block before it is merged.
  constexpr std::size_t kBlock = std::size_t{1} << 15;
  const std::size_t blocks = (n + kBlock - 1) / kBlock;
  std::vector<detail::PairMoments> part(blocks);
  const double* s = source.data();
  const double* t = target.data();
  const double a0[3] = {s[0], s[1], s[2]};
  const double b0[3] = {t[0], t[1], t[2]};
  if (threads <= 0) threads = hardware_threads();
  const auto sum_block = [&](std::size_t k) {
    detail::PairMoments m;
    const std::size_t end = std::min(n, (k + 1) * kBlock);
    for (std::size_t i = k * kBlock; i < end; ++i) {
      const double a[3] = {s[3 * i] - a0[0], s[3 * i + 1] - a0[1], s[3 * i + 2] - a0[2]};
      const double b[3] = {t[3 * i] - b0[0], t[3 * i + 1] - b0[1], t[3 * i + 2] - b0[2]};
      m.add(a, b);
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
  return all.solve(Eigen::Vector3d(a0[0], a0[1], a0[2]), Eigen::Vector3d(b0[0], b0[1], b0[2]));
}

}  // namespace coreg
