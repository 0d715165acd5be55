// coreg's nearest-neighbour index (registration/src/nearest.hpp) against a brute-force search,
// and its paired estimator (kabsch) against Eigen::umeyama and exact transforms.
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <optional>
#include <vector>

#include "../registration/src/nearest.hpp"
#include "coreg/registration/estimation.hpp"
#include "support/support.hpp"

namespace coreg {
namespace {

// Points on a coarse lattice (so that many queries have several nearest points at one
// distance) plus uniform ones, as floats.
std::vector<float> test_points(std::mt19937_64& g, std::size_t n) {
  std::vector<float> xyz(3 * n);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t d = 0; d < 3; ++d)
      xyz[3 * i + d] = i % 3 == 0 ? static_cast<float>(std::floor(test::uniform(g, -20, 20)))
                                  : static_cast<float>(test::uniform(g, -20, 20));
  return xyz;
}

float sq(const std::vector<float>& xyz, std::size_t i, const float q[3]) {
  float s = 0;
  for (std::size_t d = 0; d < 3; ++d) {
    const float e = q[d] - xyz[3 * i + d];
    s += e * e;
  }
  return s;
}

TEST(Nearest, FindsWhatABruteForceSearchFinds) {
  std::mt19937_64 g(20261216);
  for (const std::size_t n : {1, 2, 13, 1000, 20000}) {
    const std::vector<float> xyz = test_points(g, n);
    const detail::NearestIndex index(xyz);
    ASSERT_EQ(index.size(), n);
    for (const double limit : {std::numeric_limits<double>::infinity(), 4.0, 1.0, 0.0}) {
      const float bound = detail::search_bound(limit * limit);
      for (int k = 0; k < 400; ++k) {
        float q[3];
        for (float& c : q) {
          c = k % 4 == 0 ? static_cast<float>(std::floor(test::uniform(g, -22, 22)))
                         : static_cast<float>(test::uniform(g, -22, 22));
        }
        float best = std::numeric_limits<float>::infinity();
        for (std::size_t i = 0; i < n; ++i) best = std::min(best, sq(xyz, i, q));
        float d2 = -1;
        const std::int64_t found = index.nearest(q, bound, d2);
        if (!(static_cast<double>(best) <= limit * limit)) {
          EXPECT_EQ(found, -1) << "n=" << n << " limit " << limit << " best " << best;
          continue;
        }
        ASSERT_GE(found, 0) << "n=" << n << " limit " << limit << " best " << best;
        ASSERT_LT(static_cast<std::size_t>(found), n);
        EXPECT_EQ(d2, best) << "n=" << n;
        // Among equally near points, the first given.
        std::size_t first = 0;
        while (sq(xyz, first, q) != best) ++first;
        EXPECT_EQ(static_cast<std::size_t>(found), first) << "n=" << n;
      }
    }
  }
}

// PCL's test: a pair is within reach when its squared float distance, as a double, is at most
// the squared limit. The float bound keeps exactly those.
TEST(Nearest, TheBoundKeepsExactlyWhatPclKeeps) {
  for (const double max_sq : {0.0, 1e-30, 0.1, 1.0, 2.5, 1e10, 3.4e38, 1e300}) {
    const float b = detail::search_bound(max_sq);
    const float below = std::nextafter(b, 0.0f);
    if (b > 0) {
      EXPECT_LE(static_cast<double>(below), max_sq) << max_sq;
    }
    EXPECT_GT(static_cast<double>(b), max_sq) << max_sq;
  }
  EXPECT_EQ(detail::search_bound(1e300), std::numeric_limits<float>::infinity());
}

TEST(Nearest, AnswersDoNotDependOnThreadsOrOrder) {
  ThreadTeam one_thread(1), two_threads(2);
  std::mt19937_64 g(42);
  const std::vector<float> xyz = test_points(g, 50000);
  const detail::NearestIndex index(xyz);
  const std::vector<float> queries = test_points(g, 30000);
  const auto query = [&](std::size_t i, float q[3]) {
    for (std::size_t d = 0; d < 3; ++d) q[d] = queries[3 * i + d];
  };
  const float bound = detail::search_bound(2.0);
  std::vector<std::int64_t> i1, i2;
  std::vector<float> d1, d2;
  index.nearest_all(30000, query, {}, bound, one_thread, i1, d1);
  index.nearest_all(30000, query, morton_order(queries), bound, two_threads, i2, d2);
  EXPECT_EQ(i1, i2);
  EXPECT_EQ(d1, d2);
  std::size_t found = 0;
  for (std::size_t i = 0; i < i1.size(); ++i) {
    float q[3];
    query(i, q);
    float d = 0;
    EXPECT_EQ(index.nearest(q, bound, d), i1[i]);
    found += i1[i] >= 0;
  }
  EXPECT_GT(found, 10000u);
  EXPECT_LT(found, 30000u);
}

// The first of the points nearest q below the bound, by brute force (-1: none).
std::int64_t brute_nearest(const std::vector<float>& xyz, const float q[3], float bound) {
  std::int64_t found = -1;
  float best = bound;
  for (std::size_t i = 0; i < xyz.size() / 3; ++i) {
    const float d = sq(xyz, i, q);
    if (d < best) {
      best = d;
      found = static_cast<std::int64_t>(i);
    }
  }
  return found;
}

// ICP's use: the same queries moved a little (and now and then a lot) call after call, answered
// from what the tracks kept where they can. Every answer is the brute force's, with one thread
// or two, through clusters of more equally near points than the tracks keep, and most queries
// are answered without a search once the steps are small.
TEST(Nearest, TrackedQueriesAnswerAsABruteForceSearch) {
  ThreadTeam one_thread(1), two_threads(2);
  std::mt19937_64 g(1216);
  std::vector<float> xyz = test_points(g, 2000);
  // 12 copies of one point, and 12 points on a sphere about another, for ties beyond kKept.
  for (int k = 0; k < 12; ++k)
    for (const float c : {3.0f, -4.0f, 5.0f}) xyz.push_back(c);
  for (int k = 0; k < 12; ++k) {
    const float u[3] = {k % 3 == 0 ? 1.0f : 0.0f, k % 3 == 1 ? 1.0f : 0.0f,
                        k % 3 == 2 ? 1.0f : 0.0f};
    const float sign = k % 6 < 3 ? 1.0f : -1.0f;
    for (int d = 0; d < 3; ++d) xyz.push_back((d == 0 ? -7.0f : 2.0f) + sign * 0.5f * u[d]);
  }
  const detail::NearestIndex index(xyz);
  std::vector<float> base = test_points(g, 1000);
  for (int d = 0; d < 3; ++d) {
    base[d] = std::vector<float>{3.0f, -4.0f, 5.0f}[static_cast<std::size_t>(d)] + 0.01f;
    base[3 + d] = d == 0 ? -7.0f : 2.0f;  // the sphere's centre: 12 at one distance
  }
  const std::size_t n = base.size() / 3;
  for (const double limit : {std::numeric_limits<double>::infinity(), 1.5}) {
    const float bound = detail::search_bound(limit * limit);
    detail::NearestIndex::Tracks one, two;
    std::vector<std::size_t> searched;
    for (int call = 0; call < 12; ++call) {
      // A rotation about z and a shift growing by 0.003 a call; call 6 jumps by 10.
      const double a = 0.0004 * call, shift = 0.003 * call + (call >= 6 ? 10.0 : 0.0);
      const auto query = [&](std::size_t i, float q[3]) {
        const double x = base[3 * i], y = base[3 * i + 1], z = base[3 * i + 2];
        const bool still = i < 2;  // the two tie makers stay where they are
        q[0] = static_cast<float>(still ? x : std::cos(a) * x - std::sin(a) * y + shift);
        q[1] = static_cast<float>(still ? y : std::sin(a) * x + std::cos(a) * y);
        q[2] = static_cast<float>(still ? z : z - 0.5 * shift);
      };
      const std::vector<std::uint32_t> visit = morton_order(base);
      std::vector<std::int64_t> i1, i2;
      std::vector<float> d1, d2;
      index.nearest_all(n, query, visit, bound, one_thread, i1, d1, &one);
      index.nearest_all(n, query, visit, bound, two_threads, i2, d2, &two);
      ASSERT_EQ(i1, i2) << "call " << call;
      ASSERT_EQ(d1, d2) << "call " << call;
      EXPECT_EQ(one.searched, two.searched);
      searched.push_back(one.searched);
      for (std::size_t i = 0; i < n; ++i) {
        float q[3];
        query(i, q);
        ASSERT_EQ(i1[i], brute_nearest(xyz, q, bound))
            << "call " << call << " query " << i << " limit " << limit;
        if (i1[i] >= 0) {
          EXPECT_EQ(d1[i], sq(xyz, static_cast<std::size_t>(i1[i]), q));
        }
      }
      float q[3];
      query(0, q);
      EXPECT_EQ(i1[0], 2000) << "the first of the 12 copies";
      query(1, q);
      EXPECT_EQ(i1[1], 2012) << "the first of the 12 on the sphere";
    }
    EXPECT_EQ(searched[0], n);
    EXPECT_LT(searched[1], n / 4) << "small steps are answered from the kept points";
    EXPECT_GT(searched[6], n / 2) << "a jump makes most queries search again";
  }
}

// Tracks kept in one index are dropped by another, even one built in the same place after the
// first is gone: its slots would name other points.
TEST(Nearest, TracksOfAnotherIndexAreNotRead) {
  ThreadTeam two_threads(2);
  std::mt19937_64 g(1217);
  const std::vector<float> a = test_points(g, 3000);
  std::vector<float> b = a;
  for (float& v : b) v = v * 1.01f + 0.37f;  // another cloud, the same size
  const std::vector<float> base = test_points(g, 800);
  const std::size_t n = base.size() / 3;
  const auto query = [&](std::size_t i, float q[3]) {
    for (std::size_t d = 0; d < 3; ++d) q[d] = base[3 * i + d];
  };
  const std::vector<std::uint32_t> visit = morton_order(base);
  const float bound = detail::search_bound(std::numeric_limits<double>::infinity());
  std::optional<detail::NearestIndex> index;
  index.emplace(a);
  const void* place = &*index;
  const std::uint64_t first = index->id();
  detail::NearestIndex::Tracks tracks;
  std::vector<std::int64_t> found;
  std::vector<float> d2;
  index->nearest_all(n, query, visit, bound, two_threads, found, d2, &tracks);
  EXPECT_EQ(tracks.searched, n);
  index.reset();
  index.emplace(b);
  ASSERT_EQ(&*index, place) << "the second index is built where the first was";
  EXPECT_NE(index->id(), first);
  index->nearest_all(n, query, visit, bound, two_threads, found, d2, &tracks);
  EXPECT_EQ(tracks.searched, n) << "every query searches the new index";
  for (std::size_t i = 0; i < n; ++i) {
    float q[3];
    query(i, q);
    ASSERT_EQ(found[i], brute_nearest(b, q, bound)) << "query " << i;
  }
  // Handed back to the same index, they are read (no query moved).
  index->nearest_all(n, query, visit, bound, two_threads, found, d2, &tracks);
  EXPECT_EQ(tracks.searched, 0u);
}

TEST(Nearest, MortonOrderIsAPermutationAlongTheCurve) {
  // The eight corners of a cube, given in reverse Z order, come back in Z order.
  std::vector<float> xyz;
  for (int k = 7; k >= 0; --k)
    for (int d = 0; d < 3; ++d) xyz.push_back(static_cast<float>((k >> d) & 1));
  const std::vector<std::uint32_t> o = morton_order(xyz);
  EXPECT_EQ(o, (std::vector<std::uint32_t>{7, 6, 5, 4, 3, 2, 1, 0}));
  // All points at one place: every order is Z order; the input's stays.
  const std::vector<std::uint32_t> same = morton_order(std::vector<float>(9, 1.5f));
  EXPECT_EQ(same, (std::vector<std::uint32_t>{0, 1, 2}));
}

// kabsch against Eigen's Umeyama (a peer) on noisy pairs, and against the exact transform
// on noise-free ones, from 3 pairs to 300,000 (several blocks and both threads).
TEST(Kabsch, AgreesWithEigensUmeyamaAndRecoversExactTransforms) {
  std::mt19937_64 g(1987);
  for (const Eigen::Index n : {3, 10, 1000, 40000, 300000}) {
    const Eigen::Isometry3d T = test::random_transform(g, 179, 1000);
    const Eigen::Matrix3Xd s = test::random_points(g, n, 500);
    const Eigen::Matrix3Xd exact = T * s;
    EXPECT_TRUE(test::near_transform(kabsch(s, exact), T, 1e-12, 1e-9)) << "n=" << n;
    const Eigen::Matrix3Xd noisy = exact + test::random_points(g, n, 0.5);
    const Eigen::Isometry3d K(kabsch(s, noisy));
    const Eigen::Isometry3d U(Eigen::Matrix4d(Eigen::umeyama(s, noisy, false)));
    EXPECT_TRUE(test::near_transform(K, U, 1e-11, 1e-8)) << "n=" << n;
  }
}

TEST(Kabsch, SameBytesWithOneThreadOrTwo) {
  std::mt19937_64 g(3);
  const Eigen::Index n = 500000;
  const Eigen::Isometry3d T = test::random_transform(g, 40, 200);
  const Eigen::Matrix3Xd s = test::random_points(g, n, 800);
  const Eigen::Matrix3Xd t = T * s + test::random_points(g, n, 0.1);
  const Eigen::Matrix4d one = kabsch(s, t, 1).matrix();
  const Eigen::Matrix4d two = kabsch(s, t, 2).matrix();
  EXPECT_EQ(std::memcmp(one.data(), two.data(), sizeof(double) * 16), 0) << one << "\n" << two;
}

// A mirror image is not a rotation: the reflection is excluded, det R = +1 (Umeyama's D).
TEST(Kabsch, NeverReturnsAReflection) {
  std::mt19937_64 g(5);
  // Spread unequally along the axes, so that the best rotation is unique.
  const Eigen::Matrix3Xd s =
      Eigen::Vector3d(1.0, 0.5, 0.2).asDiagonal() * test::random_points(g, 100, 100);
  Eigen::Matrix3Xd t = s;
  t.row(0) *= -1;
  const Eigen::Isometry3d K = kabsch(s, t);
  EXPECT_NEAR(K.linear().determinant(), 1.0, 1e-12);
  const Eigen::Isometry3d U(Eigen::Matrix4d(Eigen::umeyama(s, t, false)));
  EXPECT_TRUE(test::near_transform(K, U, 1e-12, 1e-9));
  EXPECT_THROW(kabsch(Eigen::Matrix3Xd(3, 0), Eigen::Matrix3Xd(3, 0)), std::invalid_argument);
  EXPECT_THROW(kabsch(s, Eigen::Matrix3Xd(3, 4)), std::invalid_argument);
}

}  // namespace
}  // namespace coreg
