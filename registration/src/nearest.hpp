// Exact nearest-neighbour search for coreg's ICP and distance reports: a k-d tree built once on
// the target's points (a leaf's points side by side, leaves in Morton order, so that neighbours
// share cache lines), queried in Morton order from several threads; queries that move a little
// between calls (ICP's source points) are answered from the points they kept at their last
// search while that decides. Coordinates are floats, as in PCL's own search (FLANN works in
// float); callers recompute any distance they report in double. The answer is exact and
// canonical: the smallest squared float distance, and among equal ones the point given first,
// whatever the order of the queries, the threads or what was kept. nanoflann's search (used
// before) has neither that tie rule nor a way to keep a query's neighbours between calls.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

#include "coreg/core/morton.hpp"
#include "coreg/core/parallel.hpp"

namespace coreg::detail {

// The float bound the search compares squared float distances with, so that a point counts as
// within reach exactly when its squared distance, as a double, is at most `max_sq` (PCL's test).
float search_bound(double max_sq);

class NearestIndex {
 public:
  // `xyz`: x, y, z of each point in turn (all finite); more than kMaxPoints: InputError.
  static constexpr std::size_t kMaxPoints = 0x7fffffff;
  explicit NearestIndex(std::vector<float> xyz);
  ~NearestIndex();
  NearestIndex(const NearestIndex&) = delete;
  NearestIndex& operator=(const NearestIndex&) = delete;

  std::size_t size() const { return order_.size(); }

  // The index (in the constructor's order) of the point nearest q whose squared distance is
  // below `bound` (see search_bound), or -1 when there is none; `d2` gets its squared distance.
  // Among points at the same distance, the one with the smallest index. Thread-safe.
  std::int64_t nearest(const float q[3], float bound, float& d2) const;

  // A point's place in the index (an opaque token; kNone for none); its index is index_of(slot).
  static constexpr std::uint32_t kNone = 0xffffffffu;
  std::int64_t index_of(std::uint32_t slot) const {
    return slot == kNone ? -1 : static_cast<std::int64_t>(order_[slot]);
  }

  // What queries that move a little between calls (ICP's source points) keep of their last
  // search: each query's kKept nearest points, the squared distance r2 within which there are
  // no others (the next nearest's, or the bound), and where the query was. While a query has
  // moved by less than the margin between its best kept point and r2, its answer is among the
  // kept ones and no search is needed (exactly: the margins cover the float round-off).
  struct Tracks {
    static constexpr std::size_t kKept = 8;
    std::vector<std::uint32_t> slots;  // kKept a query, kNone past the last
    std::vector<float> r2, at;         // at: x, y, z a query
    std::vector<unsigned char> valid;
    float bound = 0;           // the bound the kept points were searched with
    std::size_t searched = 0;  // queries searched in the last call (the rest: kept)
    std::uint64_t index = 0;   // the id() of the index the slots are in (0: none yet)
  };

  // This index among every NearestIndex of the process (never 0, never reused): Tracks kept
  // in one index are dropped, not read, by another, even one built at the same address.
  std::uint64_t id() const { return id_; }

  // nearest() for n queries (query(i, q) fills q[0..2] for query i), run on the team's threads
  // in Morton order of the queries (`visit`, from morton_order, or empty for 0..n-1); index[i]
  // and d2[i] receive query i's answer. With `tracks`, query i first tries what tracks kept of
  // it and searches only when that cannot decide; ICP hands the same Tracks back each
  // iteration, with the same visit and team. The answers do not depend on the order, the
  // threads or the tracks.
  template <typename Query>
  void nearest_all(std::size_t n, const Query& query, const std::vector<std::uint32_t>& visit,
                   float bound, ThreadTeam& team, std::vector<std::int64_t>& index,
                   std::vector<float>& d2, Tracks* tracks = nullptr) const;

 private:
  struct Tree;
  // nearest(), returning the slot.
  std::uint32_t nearest_slot(const float q[3], float bound, float& d2) const;
  // The answer for the query visited k-th from tracks (which are in the order of the visit, so
  // that they are read and written in turn), searching and keeping anew when they cannot
  // decide, the search bounded by what k and `previous` (the query visited before it in this
  // thread) kept; returns whether it searched.
  static constexpr std::size_t kNoQuery = ~std::size_t{0};
  bool nearest_tracked(const float q[3], std::size_t k, std::size_t previous, Tracks& t,
                       std::uint32_t& slot, float& d2) const;
  std::vector<float> xyz_;            // in leaf order (the slots)
  std::vector<std::uint32_t> order_;  // order_[k]: the constructor's index of xyz_'s point k
  std::uint64_t id_ = 0;
  std::unique_ptr<Tree> tree_;
};

template <typename Query>
void NearestIndex::nearest_all(std::size_t n, const Query& query,
                               const std::vector<std::uint32_t>& visit, float bound,
                               ThreadTeam& team, std::vector<std::int64_t>& index,
                               std::vector<float>& d2, Tracks* tracks) const {
  index.resize(n);
  d2.resize(n);
  if (tracks && (tracks->valid.size() != n || tracks->bound != bound || tracks->index != id_)) {
    tracks->slots.assign(n * Tracks::kKept, kNone);
    tracks->r2.assign(n, 0.0f);
    tracks->at.assign(3 * n, 0.0f);
    tracks->valid.assign(n, 0);
    tracks->bound = bound;
    tracks->index = id_;
  }
  const bool ordered = visit.size() == n;
  std::atomic<std::size_t> searched{0};
  const auto part = [&](std::size_t b, std::size_t e) {
    float q[3];
    std::size_t count = 0, previous = kNoQuery;
    for (std::size_t k = b; k < e; ++k) {
      const std::size_t i = ordered ? visit[k] : k;
      query(i, q);
      std::uint32_t slot = kNone;
      if (tracks)
        count += nearest_tracked(q, k, std::exchange(previous, k), *tracks, slot, d2[i]);
      else
        slot = nearest_slot(q, bound, d2[i]);
      index[i] = index_of(slot);
    }
    searched += count;
  };
  team.chunks(n, 4096, part);
  if (tracks) tracks->searched = searched;
}

}  // namespace coreg::detail
