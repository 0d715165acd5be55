// Exact nearest-neighbour search for coreg's ICP and distance reports: a nanoflann k-d tree built
// once on the target's points (kept in Morton order, so that neighbouring leaves share cache
// lines), queried in Morton order from several threads. Coordinates are floats, as in PCL's own
// search (FLANN works in float); callers recompute any distance they report in double.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <thread>
#include <vector>

namespace coreg::detail {

// The order that visits the points along a Morton (Z-order) curve of their bounding box (21 bits
// an axis up to 2^21 points, 10 at 2^32); `xyz` holds x, y, z of each point in turn (at most
// 2^32 - 1 points). Ties keep the input order.
std::vector<std::uint32_t> morton_order(const std::vector<float>& xyz);

// The float bound the search compares squared float distances with, so that a point counts as
// within reach exactly when its squared distance, as a double, is at most `max_sq` (PCL's test).
float search_bound(double max_sq);

class NearestIndex {
 public:
  // `xyz`: x, y, z of each point in turn (at most 2^32 - 1 points, all finite).
  explicit NearestIndex(std::vector<float> xyz);
  ~NearestIndex();
  NearestIndex(const NearestIndex&) = delete;
  NearestIndex& operator=(const NearestIndex&) = delete;

  std::size_t size() const { return order_.size(); }

  // The index (in the constructor's order) of the point nearest q whose squared distance is
  // below `bound` (see search_bound), or -1 when there is none; `d2` gets its squared distance.
  // Among points at the same distance the answer is always the same one. Thread-safe.
  std::int64_t nearest(const float q[3], float bound, float& d2) const;

  // nearest() for n queries (query(i, q) fills q[0..2] for query i), run over `threads` threads
  // in Morton order of the queries (`visit`, from morton_order, or empty for 0..n-1); index[i]
  // and d2[i] receive query i's answer. The answers do not depend on the order or the threads.
  template <typename Query>
  void nearest_all(std::size_t n, const Query& query, const std::vector<std::uint32_t>& visit,
                   float bound, int threads, std::vector<std::int64_t>& index,
                   std::vector<float>& d2) const;

 private:
  struct Tree;
  std::vector<float> xyz_;            // Morton order
  std::vector<std::uint32_t> order_;  // order_[k]: the constructor's index of xyz_'s point k
  std::unique_ptr<Tree> tree_;
};

// Runs body(begin, end) over [0, n) split into `threads` contiguous blocks, one a thread (one
// block in all below `min_items` items, where starting threads costs more than it saves).
template <typename Body>
void parallel_blocks(std::size_t n, int threads, const Body& body, std::size_t min_items = 4096) {
  const auto t = static_cast<std::size_t>(std::max(1, threads));
  if (t == 1 || n < min_items) {
    body(std::size_t{0}, n);
    return;
  }
  std::vector<std::thread> pool;
  for (std::size_t k = 1; k < t; ++k) pool.emplace_back(body, n * k / t, n * (k + 1) / t);
  body(std::size_t{0}, n / t);
  for (auto& th : pool) th.join();
}

template <typename Query>
void NearestIndex::nearest_all(std::size_t n, const Query& query,
                               const std::vector<std::uint32_t>& visit, float bound, int threads,
                               std::vector<std::int64_t>& index, std::vector<float>& d2) const {
  index.resize(n);
  d2.resize(n);
  const bool ordered = visit.size() == n;
  parallel_blocks(n, threads, [&](std::size_t b, std::size_t e) {
    float q[3];
    for (std::size_t k = b; k < e; ++k) {
      const std::size_t i = ordered ? visit[k] : k;
      query(i, q);
      index[i] = nearest(q, bound, d2[i]);
    }
  });
}

}  // namespace coreg::detail
