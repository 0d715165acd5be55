#include "consensus.hpp"

#include <algorithm>
#include <cmath>

#include "coreg/core/parallel.hpp"
#include "coreg/registration/estimation.hpp"

namespace coreg::detail {
namespace {

// SplitMix64's finaliser: draws from (seed, index) alone, the same on every platform.
std::uint64_t mix(std::uint64_t z) {
  z += 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// Three distinct correspondences of draw `it`, or false when its draws collide.
bool sample(std::uint64_t seed, std::uint64_t it, std::size_t m, std::size_t out[3]) {
  std::uint64_t h = mix(seed ^ mix(it));
  for (int k = 0; k < 3; ++k, h = mix(h)) out[k] = static_cast<std::size_t>(h % m);
  return out[0] != out[1] && out[1] != out[2] && out[0] != out[2];
}

// A rigid motion keeps lengths: every edge must agree within the similarity, and the triangle
// must not be flat (a flat one fixes no rotation about its line).
bool plausible(const Eigen::Matrix3Xd& s, const Eigen::Matrix3Xd& t, const std::size_t id[3],
               double similarity, double min_edge) {
  for (int a = 0; a < 3; ++a) {
    const int b = (a + 1) % 3;
    const double ls = (s.col(id[a]) - s.col(id[b])).norm();
    const double lt = (t.col(id[a]) - t.col(id[b])).norm();
    if (ls < min_edge || lt < min_edge || ls < similarity * lt || lt < similarity * ls)
      return false;
  }
  const Eigen::Vector3d n =
      (s.col(id[1]) - s.col(id[0])).cross(s.col(id[2]) - s.col(id[0]));
  return n.norm() > min_edge * min_edge;
}

std::size_t support(const Eigen::Matrix3Xd& s, const Eigen::Matrix3Xd& t,
                    const Eigen::Isometry3d& T, double d2) {
  std::size_t n = 0;
  for (Eigen::Index i = 0; i < s.cols(); ++i) n += (T * s.col(i) - t.col(i)).squaredNorm() <= d2;
  return n;
}

struct Hypothesis {
  std::size_t support = 0;
  std::uint64_t index = 0;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
};

Hypothesis try_draw(const Eigen::Matrix3Xd& s, const Eigen::Matrix3Xd& t,
                    const ConsensusSettings& cs, std::uint64_t it) {
  Hypothesis h;
  h.index = it;
  std::size_t id[3];
  const auto m = static_cast<std::size_t>(s.cols());
  if (!sample(cs.seed, it, m, id) ||
      !plausible(s, t, id, cs.edge_similarity, cs.inlier_distance_mm))
    return h;
  Eigen::Matrix3d a, b;
  for (int k = 0; k < 3; ++k) a.col(k) = s.col(id[k]), b.col(k) = t.col(id[k]);
  h.T = kabsch(a, b, 1);
  h.support = support(s, t, h.T, cs.inlier_distance_mm * cs.inlier_distance_mm);
  return h;
}

// How far apart two hypotheses put the matched source points (RMS), from the points'
// centroid and scatter alone: |dR c + dt|^2 + tr(dR S dR^T) / n.
struct Spread {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  Eigen::Matrix3d S = Eigen::Matrix3d::Zero();  // scatter about c, over n
};

Spread spread_of(const Eigen::Matrix3Xd& s) {
  Spread sp;
  sp.c = s.rowwise().mean();
  const Eigen::Matrix3Xd d = s.colwise() - sp.c;
  sp.S = d * d.transpose() / static_cast<double>(s.cols());
  return sp;
}

double apart(const Spread& sp, const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  const Eigen::Matrix3d dR = a.linear() - b.linear();
  const Eigen::Vector3d at_c = a * sp.c - b * sp.c;
  return std::sqrt(at_c.squaredNorm() + (dR * sp.S * dR.transpose()).trace());
}

// The best hypotheses seen, one for each region of the motions (hypotheses closer than the
// distinct distance to a kept one improve it or are dropped), at most kModes, best first; among
// equal support the earliest draw.
class Modes {
 public:
  Modes(const Eigen::Matrix3Xd& s, double distinct) : spread_(spread_of(s)), distinct_(distinct) {}
  void add(const Hypothesis& h) {
    if (h.support < 3) return;
    for (Hypothesis& m : modes_)
      if (apart(spread_, m.T, h.T) <= distinct_) {
        if (better(h, m)) m = h;
        settle();
        return;
      }
    modes_.push_back(h);
    settle();
    if (modes_.size() > kModes) modes_.pop_back();
  }
  const Hypothesis* best() const { return modes_.empty() ? nullptr : &modes_[0]; }
  // The best kept hypothesis distinct from the best (modes merged into a better one may have
  // drifted within its distance: skipped).
  const Hypothesis* runner_up() const {
    for (std::size_t k = 1; k < modes_.size(); ++k)
      if (apart(spread_, modes_[0].T, modes_[k].T) > distinct_) return &modes_[k];
    return nullptr;
  }

 private:
  static constexpr std::size_t kModes = 16;
  static bool better(const Hypothesis& x, const Hypothesis& y) {
    return x.support > y.support || (x.support == y.support && x.index < y.index);
  }
  void settle() { std::stable_sort(modes_.begin(), modes_.end(), better); }
  Spread spread_;
  double distinct_;
  std::vector<Hypothesis> modes_;
};

// Draws [begin, end), each into the modes in index order.
void draw_block(const Eigen::Matrix3Xd& s, const Eigen::Matrix3Xd& t, const ConsensusSettings& cs,
                std::uint64_t begin, std::uint64_t end, Modes& modes) {
  const std::size_t n = end - begin;
  std::vector<Hypothesis> drawn(n);
  parallel_chunks(n, cs.threads, 64, [&](std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i) drawn[i] = try_draw(s, t, cs, begin + i);
  });
  for (const Hypothesis& h : drawn) modes.add(h);
}

// Draws needed to see an all-inlier sample with the confidence, at inlier share w.
double draws_needed(double w, double confidence) {
  const double p = w * w * w;
  if (p >= 1) return 1;
  if (p <= 0) return INFINITY;
  return std::log(1 - confidence) / std::log(1 - p);
}

// The least-squares fit on the hypothesis' inliers, twice (the refit's inliers may differ).
void refit(const Eigen::Matrix3Xd& s, const Eigen::Matrix3Xd& t, double d2, Consensus& c) {
  for (int round = 0; round < 2; ++round) {
    std::vector<Eigen::Index> in;
    for (Eigen::Index i = 0; i < s.cols(); ++i)
      if ((c.T * s.col(i) - t.col(i)).squaredNorm() <= d2) in.push_back(i);
    if (in.size() < 3) break;
    c.T = kabsch(s(Eigen::all, in), t(Eigen::all, in), 1);
  }
  c.inlier.assign(static_cast<std::size_t>(s.cols()), false);
  c.inliers = 0;
  double sq = 0;
  for (Eigen::Index i = 0; i < s.cols(); ++i) {
    const double r2 = (c.T * s.col(i) - t.col(i)).squaredNorm();
    if (r2 > d2) continue;
    c.inlier[static_cast<std::size_t>(i)] = true;
    ++c.inliers;
    sq += r2;
  }
  c.fitness_mm2 = c.inliers ? sq / static_cast<double>(c.inliers) : 0;
}

}  // namespace

Consensus find_consensus(const Eigen::Matrix3Xd& s, const Eigen::Matrix3Xd& t,
                         const ConsensusSettings& cs) {
  constexpr std::uint64_t kBlock = 256;
  Consensus c;
  if (s.cols() < 3) return c;
  Modes modes(s, cs.distinct_mm);
  double needed = cs.max_iterations;
  std::uint64_t done = 0;
  while (static_cast<double>(done) < needed) {
    const std::uint64_t end =
        std::min<std::uint64_t>(done + kBlock, static_cast<std::uint64_t>(cs.max_iterations));
    draw_block(s, t, cs, done, end, modes);
    done = end;
    const std::size_t best = modes.best() ? modes.best()->support : 0;
    const double w = static_cast<double>(best) / static_cast<double>(s.cols());
    needed = std::min<double>(cs.max_iterations, draws_needed(w, cs.confidence));
  }
  c.iterations = static_cast<int>(done);
  if (!modes.best()) return c;
  c.confident = needed < cs.max_iterations;
  c.T = modes.best()->T;
  c.support = modes.best()->support;
  refit(s, t, cs.inlier_distance_mm * cs.inlier_distance_mm, c);
  if (const Hypothesis* r = modes.runner_up()) {
    c.runner_up_support = r->support;
    c.runner_up = r->T;
  }
  return c;
}

}  // namespace coreg::detail
