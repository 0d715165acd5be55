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

// Draws [begin, end): the best, the earliest among equals.
Hypothesis best_of_block(const Eigen::Matrix3Xd& s, const Eigen::Matrix3Xd& t,
                         const ConsensusSettings& cs, std::uint64_t begin, std::uint64_t end) {
  const std::size_t n = end - begin;
  std::vector<Hypothesis> best(n);
  parallel_chunks(n, cs.threads, 64, [&](std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i) best[i] = try_draw(s, t, cs, begin + i);
  });
  return *std::max_element(best.begin(), best.end(), [](const Hypothesis& x, const Hypothesis& y) {
    return x.support < y.support || (x.support == y.support && x.index > y.index);
  });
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
  Hypothesis best;
  double needed = cs.max_iterations;
  std::uint64_t done = 0;
  while (static_cast<double>(done) < needed) {
    const std::uint64_t end =
        std::min<std::uint64_t>(done + kBlock, static_cast<std::uint64_t>(cs.max_iterations));
    const Hypothesis h = best_of_block(s, t, cs, done, end);
    if (h.support > best.support) best = h;
    done = end;
    const double w = static_cast<double>(best.support) / static_cast<double>(s.cols());
    needed = std::min<double>(cs.max_iterations, draws_needed(w, cs.confidence));
  }
  c.iterations = static_cast<int>(done);
  c.confident = best.support >= 3 && needed < cs.max_iterations;
  c.T = best.T;
  if (best.support >= 3) refit(s, t, cs.inlier_distance_mm * cs.inlier_distance_mm, c);
  return c;
}

}  // namespace coreg::detail
