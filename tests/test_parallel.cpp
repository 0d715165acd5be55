// parallel_in_order (core/parallel.hpp): every chunk used once, in order, never more than
// `slots` made ahead of the last used, and a failure in either half stops both and reaches the
// caller (no hang, no chunk used after it).
#include <atomic>
#include <chrono>
#include <stdexcept>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "coreg/core/parallel.hpp"

namespace coreg {
namespace {

// Chunks take uneven times (a pseudo-random pause), so that later chunks often finish first.
void uneven_pause(std::size_t c) {
  std::this_thread::sleep_for(std::chrono::microseconds((c * 7919) % 200));
}

TEST(ParallelInOrder, UsesEveryChunkOnceInOrderWithinItsSlots) {
  constexpr std::size_t kChunks = 400, kSlots = 3;
  std::vector<std::size_t> slot(kSlots, 0), used;
  std::atomic<std::size_t> used_count{0}, most_ahead{0};
  parallel_in_order(
      kChunks, 4, kSlots,
      [&](std::size_t c, std::size_t s) {
        EXPECT_EQ(s, c % kSlots);
        const std::size_t ahead = c - used_count.load();
        for (std::size_t m = most_ahead.load(); ahead > m && !most_ahead.compare_exchange_weak(m, ahead);) {
        }
        uneven_pause(c);
        slot[s] = c;
      },
      [&](std::size_t s) {
        used.push_back(slot[s]);
        ++used_count;
      });
  ASSERT_EQ(used.size(), kChunks);
  for (std::size_t c = 0; c < kChunks; ++c) EXPECT_EQ(used[c], c);
  EXPECT_LT(most_ahead.load(), kSlots);  // chunk c starts only once c - slots + 1 are used
}

TEST(ParallelInOrder, AFailedMakeStopsTheRestAndIsRethrown) {
  std::vector<std::size_t> used;
  std::vector<std::size_t> slot(4, 0);
  EXPECT_THROW(parallel_in_order(
                   1000, 3, 4,
                   [&](std::size_t c, std::size_t s) {
                     if (c == 37) throw std::runtime_error("chunk 37");
                     uneven_pause(c);
                     slot[s] = c;
                   },
                   [&](std::size_t s) { used.push_back(slot[s]); }),
               std::runtime_error);
  ASSERT_LE(used.size(), 37u);  // nothing at or after the failed chunk
  for (std::size_t c = 0; c < used.size(); ++c) EXPECT_EQ(used[c], c);
}

TEST(ParallelInOrder, AFailedUseStopsTheMakers) {
  std::atomic<std::size_t> made{0};
  std::size_t used = 0;
  EXPECT_THROW(parallel_in_order(
                   1000, 2, 2, [&](std::size_t, std::size_t) { ++made; },
                   [&](std::size_t) {
                     if (++used == 5) throw std::invalid_argument("disk full");
                   }),
               std::invalid_argument);
  EXPECT_EQ(used, 5u);
  EXPECT_LE(made.load(), 5u + 2u);  // at most the slots made past the failed use
}

TEST(ParallelInOrder, NoChunksUsesNothing) {
  bool touched = false;
  parallel_in_order(
      0, 2, 2, [&](std::size_t, std::size_t) { touched = true; },
      [&](std::size_t) { touched = true; });
  EXPECT_FALSE(touched);
}

}  // namespace
}  // namespace coreg
