#include "nearest.hpp"

#include "coreg/core/error.hpp"

#include <cmath>
#include <limits>
#include <numeric>
#include <string>
#include <utility>

namespace coreg::detail {
float search_bound(double max_sq) {
  if (!(max_sq >= 0)) return 0.0f;
  if (max_sq >= static_cast<double>(std::numeric_limits<float>::max()))
    return std::numeric_limits<float>::infinity();
  const auto f = static_cast<float>(max_sq);
  // The search keeps d < bound: the bound is the smallest float above max_sq.
  return static_cast<double>(f) > max_sq
             ? f
             : std::nextafter(f, std::numeric_limits<float>::infinity());
}

namespace {

// Squared distance in float, the axes summed in order (the search's bounds below are sums of
// the same shape, term by term no larger, so that they never exceed a point's distance).
inline float squared(const float q[3], const float* p) {
  const float e0 = q[0] - p[0], e1 = q[1] - p[1], e2 = q[2] - p[2];
  float s = e0 * e0;
  s += e1 * e1;
  s += e2 * e2;
  return s;
}

}  // namespace

// A k-d tree on the slots: each inner node splits its points at the middle of their extent
// along the axis they spread most (FLANN's and nanoflann's split: cells stay compact where the
// points are dense, where a median split would make long slivers), its children side by side in
// `nodes`; a leaf holds a range of slots. `lo` is the largest coordinate in the first child,
// `hi` the smallest in the second.
struct NearestIndex::Tree {
  struct Node {
    float lo, hi;
    std::uint32_t first;  // inner: the first child's node (the second follows); leaf: first slot
    std::uint32_t last;   // inner: kInner + axis; leaf: one past the last slot
  };
  static constexpr std::uint32_t kInner = 0x80000000u;
  // Up to 16 points a leaf: fewer nodes to descend, each leaf scanned in one run (the Kinect
  // ICP's registration measured about 4 % faster than with 8, and 4 slower).
  static constexpr std::size_t kLeaf = 16;
  // Midpoint splits of float coordinates end within 3 x 278 levels (each halves an axis's
  // extent, which a float can do 278 times); the cap only bounds the search's stack.
  static constexpr std::size_t kMaxDepth = 1000;
  std::vector<Node> nodes;

  void build(const std::vector<float>& xyz, std::vector<std::uint32_t>& slots, std::size_t node,
             std::size_t b, std::size_t e, std::size_t depth) {
    const auto leaf = [&] {
      nodes[node] = {0, 0, static_cast<std::uint32_t>(b), static_cast<std::uint32_t>(e)};
    };
    if (e - b <= kLeaf || depth == kMaxDepth) return leaf();
    float lo[3], hi[3];
    for (int d = 0; d < 3; ++d) lo[d] = hi[d] = xyz[3 * slots[b] + static_cast<std::size_t>(d)];
    for (std::size_t k = b + 1; k < e; ++k)
      for (int d = 0; d < 3; ++d) {
        const float v = xyz[3 * slots[k] + static_cast<std::size_t>(d)];
        lo[d] = std::min(lo[d], v);
        hi[d] = std::max(hi[d], v);
      }
    int axis = 0;
    for (int d = 1; d < 3; ++d)
      if (hi[d] - lo[d] > hi[axis] - lo[axis]) axis = d;
    if (!(hi[axis] > lo[axis])) return leaf();  // all at one place, however many
    const auto at = [&](std::uint32_t i) { return xyz[3 * i + static_cast<std::size_t>(axis)]; };
    // Halves first: lo + (hi - lo) / 2 overflows when the extent passes the float range.
    const float mid = lo[axis] * 0.5f + hi[axis] * 0.5f;
    const float cut = mid > lo[axis] ? mid : hi[axis];
    const auto m = static_cast<std::size_t>(
        std::stable_partition(slots.begin() + static_cast<std::ptrdiff_t>(b),
                              slots.begin() + static_cast<std::ptrdiff_t>(e),
                              [&](std::uint32_t i) { return at(i) < cut; }) -
        slots.begin());
    float first_max = lo[axis], second_min = hi[axis];
    for (std::size_t k = b; k < m; ++k) first_max = std::max(first_max, at(slots[k]));
    for (std::size_t k = m; k < e; ++k) second_min = std::min(second_min, at(slots[k]));
    const auto child = static_cast<std::uint32_t>(nodes.size());
    nodes.resize(nodes.size() + 2);
    nodes[node] = {first_max, second_min, child, kInner + static_cast<std::uint32_t>(axis)};
    build(xyz, slots, child, b, m, depth + 1);
    build(xyz, slots, child + 1, m, e, depth + 1);
  }

  // Visits every leaf that may hold a point nearer to q than r.worst(): depth first, the
  // nearer child first, the farther one deferred with its lower bound on the distance (the
  // squares of how far q lies outside the cell along each axis, summed as squared() sums, so
  // that it never exceeds the distance of a point inside) and skipped when that is above
  // r.worst() by the time it comes up. R: worst(), leaf(first, last).
  template <typename R>
  void visit(const float q[3], R& r) const {
    struct Deferred {
      float m, gap[3];
      std::uint32_t node;
    };
    Deferred stack[kMaxDepth + 1];
    std::size_t top = 0;
    float gap[3] = {0, 0, 0};
    const Node* n = &nodes[0];
    for (;;) {
      while (n->last >= kInner) {
        const std::uint32_t axis = n->last - kInner;
        const float v = q[axis];
        const float to_first = v - n->lo;   // > 0: q beyond the first child's points
        const float to_second = n->hi - v;  // > 0: q short of the second child's points
        const bool first_near = to_first < to_second;
        Deferred& far = stack[top];
        far.gap[0] = gap[0];
        far.gap[1] = gap[1];
        far.gap[2] = gap[2];
        far.gap[axis] = std::max(gap[axis], first_near ? to_second : to_first);
        float m = far.gap[0] * far.gap[0];
        m += far.gap[1] * far.gap[1];
        m += far.gap[2] * far.gap[2];
        far.m = m;
        far.node = first_near ? n->first + 1 : n->first;
        if (m <= r.worst()) ++top;
        gap[axis] = std::max(gap[axis], first_near ? to_first : to_second);
        n = &nodes[first_near ? n->first : n->first + 1];
      }
      r.leaf(n->first, n->last);
      for (;;) {
        if (top == 0) return;
        const Deferred& d = stack[--top];
        if (d.m <= r.worst()) {
          gap[0] = d.gap[0];
          gap[1] = d.gap[1];
          gap[2] = d.gap[2];
          n = &nodes[d.node];
          break;
        }
      }
    }
  }

  // The nearest point below the bound, the first given among equally near ones.
  struct Best {
    const float* pts;
    const std::uint32_t* order;
    const float* q;
    float d2;
    std::uint32_t slot = kNone;
    float worst() const { return d2; }
    void leaf(std::uint32_t first, std::uint32_t last) {
      for (std::uint32_t k = first; k < last; ++k) {
        const float d = squared(q, pts + 3 * static_cast<std::size_t>(k));
        if (d < d2 || (d == d2 && slot != kNone && order[k] < order[slot])) {
          d2 = d;
          slot = k;
        }
      }
    }
  };

  // The kKept + 1 nearest points below the bound, by distance (ties in any order).
  struct Knn {
    static constexpr std::size_t kCap = Tracks::kKept + 1;
    const float* pts;
    const float* q;
    float bound;
    float d2[kCap] = {};
    std::uint32_t slot[kCap] = {};
    std::size_t n = 0;
    Knn(const float* p, const float* query, float b) : pts(p), q(query), bound(b) {}
    float worst() const { return n < kCap ? bound : d2[kCap - 1]; }
    void leaf(std::uint32_t first, std::uint32_t last) {
      for (std::uint32_t k = first; k < last; ++k) {
        const float d = squared(q, pts + 3 * static_cast<std::size_t>(k));
        if (!(d < worst())) continue;
        std::size_t j = n < kCap ? n++ : kCap - 1;
        for (; j > 0 && d2[j - 1] > d; --j) {
          d2[j] = d2[j - 1];
          slot[j] = slot[j - 1];
        }
        d2[j] = d;
        slot[j] = k;
      }
    }
  };
};

NearestIndex::NearestIndex(std::vector<float> xyz) {
  static std::atomic<std::uint64_t> made{0};
  id_ = ++made;
  const std::vector<std::uint32_t> morton = morton_order(xyz);
  const std::size_t n = morton.size();
  if (n > kMaxPoints)
    throw InputError("a cloud of " + std::to_string(n) +
                     " points: coreg's nearest-point search holds at most 2^31 - 1");
  tree_ = std::make_unique<Tree>();
  tree_->nodes.reserve(2 * (n / Tree::kLeaf + 1));
  tree_->nodes.resize(1);
  std::vector<std::uint32_t> slots = morton;
  if (n > 0) tree_->build(xyz, slots, 0, 0, n, 0);
  // Slots in leaf order: a leaf's points are side by side, and neighbouring leaves near.
  order_ = std::move(slots);
  xyz_.resize(xyz.size());
  for (std::size_t k = 0; k < n; ++k)
    for (std::size_t d = 0; d < 3; ++d) xyz_[3 * k + d] = xyz[3 * order_[k] + d];
}

NearestIndex::~NearestIndex() = default;

std::int64_t NearestIndex::nearest(const float q[3], float bound, float& d2) const {
  return index_of(nearest_slot(q, bound, d2));
}

std::uint32_t NearestIndex::nearest_slot(const float q[3], float bound, float& d2) const {
  Tree::Best best{xyz_.data(), order_.data(), q, bound};
  if (!order_.empty()) tree_->visit(q, best);
  if (best.slot == kNone) {
    d2 = std::numeric_limits<float>::infinity();
    return kNone;
  }
  d2 = best.d2;
  return best.slot;
}

bool NearestIndex::nearest_tracked(const float q[3], std::size_t k, std::size_t previous, Tracks& t,
                                   std::uint32_t& slot, float& d2) const {
  constexpr std::size_t K = Tracks::kKept;
  constexpr unsigned char kKept = 1, kFull = 2;  // t.valid: kept points, and kKept + 1 found
  // Round-off: a float squared distance is within 6 ulp (4e-7) of the exact one, so the
  // exact distance within 2e-7 of its root; 1e-6 covers both with room.
  constexpr double kSlack = 1e-6;
  const float bound = t.bound;
  std::uint32_t* kept = &t.slots[K * k];
  float* at = &t.at[3 * k];
  if (t.valid[k]) {
    double moved = 0;
    for (int d = 0; d < 3; ++d) {
      const double e = static_cast<double>(q[d]) - static_cast<double>(at[d]);
      moved += e * e;
    }
    // No point but the kept ones lies nearer than `reach` to q.
    const double reach =
        std::sqrt(static_cast<double>(t.r2[k])) * (1 - kSlack) - std::sqrt(moved) * (1 + 1e-12);
    float best = std::numeric_limits<float>::infinity();
    std::uint32_t best_slot = kNone;
    for (std::size_t c = 0; c < K && kept[c] != kNone; ++c) {
      const float d = squared(q, &xyz_[3 * static_cast<std::size_t>(kept[c])]);
      if (d < best || (d == best && order_[kept[c]] < order_[best_slot])) {
        best = d;
        best_slot = kept[c];
      }
    }
    if (best < bound && std::sqrt(static_cast<double>(best)) * (1 + kSlack) < reach) {
      slot = best_slot;
      d2 = best;
      return false;
    }
    if (!(best < bound) && reach > std::sqrt(static_cast<double>(bound)) * (1 + kSlack)) {
      slot = kNone;
      d2 = std::numeric_limits<float>::infinity();
      return false;
    }
  }
  // The points kept reach a quarter beyond the bound, so that a query with none within the
  // bound stays decided while it moves less than that. Any query's kKept + 1 points (its own
  // or its predecessor's, when they found that many) lie within sqrt(r2) of where it was, so
  // within sqrt(r2) + its distance from q: a bound on q's own (kKept + 1)-th distance, far
  // below the search's.
  const double wide_bound = static_cast<double>(bound) * 1.5625;
  const float wide = wide_bound < static_cast<double>(std::numeric_limits<float>::max())
                         ? static_cast<float>(wide_bound)
                         : std::numeric_limits<float>::infinity();
  float start = wide;
  for (const std::size_t j : {k, previous}) {
    if (j == kNoQuery || t.valid[j] != kFull) continue;
    double e2 = 0;
    for (int d = 0; d < 3; ++d) {
      const double e = static_cast<double>(q[d]) - static_cast<double>(t.at[3 * j + d]);
      e2 += e * e;
    }
    const double r = (std::sqrt(static_cast<double>(t.r2[j])) + std::sqrt(e2)) * (1 + kSlack);
    if (r * r < static_cast<double>(start)) start = static_cast<float>(r * r);
  }
  Tree::Knn r(xyz_.data(), q, start);
  for (;;) {
    if (!order_.empty()) tree_->visit(q, r);
    if (r.n == Tree::Knn::kCap || start == wide) break;
    r = Tree::Knn(xyz_.data(), q, start = wide);  // not reached: the bound above holds
  }
  for (std::size_t c = 0; c < K; ++c) kept[c] = c < r.n ? r.slot[c] : kNone;
  const bool full = r.n == Tree::Knn::kCap;
  t.r2[k] = full ? r.d2[Tree::Knn::kCap - 1] : start;
  for (int d = 0; d < 3; ++d) at[d] = q[d];
  t.valid[k] = full ? kFull : kKept;
  if (r.n == 0 || !(r.d2[0] < bound)) {
    slot = kNone;
    d2 = std::numeric_limits<float>::infinity();
  } else if (r.n == Tree::Knn::kCap && r.d2[Tree::Knn::kCap - 1] == r.d2[0]) {
    slot = nearest_slot(q, bound, d2);  // more points at the least distance than kept
  } else {
    // Every point at the least distance is among the found ones: the first given wins.
    slot = r.slot[0];
    for (std::size_t c = 1; c < r.n && r.d2[c] == r.d2[0]; ++c)
      if (order_[r.slot[c]] < order_[slot]) slot = r.slot[c];
    d2 = r.d2[0];
  }
  return true;
}

}  // namespace coreg::detail
