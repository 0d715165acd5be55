// parallel_in_order (core/parallel.hpp): every chunk used once, in order, never more than
// `slots` made ahead of the last used, and a failure in either half stops both and reaches the
// caller (no hang, no chunk used after it). ThreadTeam: every item of every step run once, on
// more than one thread, a failure rethrown to the caller (from either thread) and the team still
// usable after it, a step asked within a step run on its caller. parallel_chunks: a failed chunk
// reaches the caller from either thread.
#include <atomic>
#include <chrono>
#include <cstdint>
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

// Many short steps, as ICP's iterations: each item of each step exactly once (the sum of the
// items' squares against the closed form n(n-1)(2n-1)/6).
TEST(ThreadTeam, RunsEveryItemOfEveryStepOnce) {
  ThreadTeam team(3);
  ASSERT_EQ(team.threads(), 3);
  for (std::size_t n : {0u, 1u, 7u, 1000u, 4097u, 100000u}) {
    for (int step = 0; step < 20; ++step) {
      std::vector<unsigned char> seen(n, 0);
      std::atomic<std::uint64_t> sum{0};
      team.chunks(n, 64, [&](std::size_t b, std::size_t e) {
        std::uint64_t s = 0;
        for (std::size_t i = b; i < e; ++i) {
          ++seen[i];
          s += static_cast<std::uint64_t>(i) * i;
        }
        sum += s;
      });
      const std::uint64_t m = n;
      EXPECT_EQ(sum.load(), m == 0 ? 0 : m * (m - 1) * (2 * m - 1) / 6) << n;
      for (std::size_t i = 0; i < n; ++i) ASSERT_EQ(seen[i], 1) << "item " << i << " of " << n;
    }
  }
}

// Two chunks that each wait for the other to start: done only when two threads run them at once
// (a team that ran its steps on the caller alone would wait here for ever; the test gives up
// after 20 s).
TEST(ThreadTeam, RunsAStepOnMoreThanOneThread) {
  ThreadTeam team(2);
  ASSERT_EQ(team.threads(), 2);
  for (int step = 0; step < 50; ++step) {
    std::atomic<int> started{0};
    std::atomic<bool> timed_out{false};
    team.chunks(2, 1, [&](std::size_t, std::size_t) {
      ++started;
      const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(20);
      while (started.load() < 2)
        if (std::chrono::steady_clock::now() > give_up) {
          timed_out = true;
          return;
        }
    });
    ASSERT_FALSE(timed_out) << "step " << step;
  }
}

// Two chunks, one a thread, each waiting for the other to start (going on after 20 s), run by
// steps(n, chunk, body): then `fail` says, from the thread's id, whether its chunk throws.
template <typename Steps, typename Fail>
void two_chunks_one_failing(const Steps& steps, const Fail& fail) {
  std::atomic<int> started{0};
  steps(2, 1, [&](std::size_t, std::size_t) {
    ++started;
    const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while (started.load() < 2 && std::chrono::steady_clock::now() < give_up) {
    }
    if (fail(std::this_thread::get_id())) throw std::runtime_error("this chunk failed");
  });
}

// A body's exception reaches the caller whichever thread ran it, the caller's or a helper's, and
// the next step runs whole on the same team.
TEST(ThreadTeam, AFailedStepIsRethrownFromEitherThreadAndTheTeamGoesOn) {
  ThreadTeam team(2);
  ASSERT_EQ(team.threads(), 2);
  const std::thread::id caller = std::this_thread::get_id();
  for (const bool on_caller : {true, false}) {
    EXPECT_THROW(two_chunks_one_failing(
                     [&](std::size_t n, std::size_t chunk, const auto& body) {
                       team.chunks(n, chunk, body);
                     },
                     [&](std::thread::id id) { return (id == caller) == on_caller; }),
                 std::runtime_error)
        << (on_caller ? "the caller's chunk" : "the helper's chunk");
    std::atomic<std::size_t> items{0};
    team.chunks(1000, 10, [&](std::size_t b, std::size_t e) { items += e - b; });
    EXPECT_EQ(items.load(), 1000u);
  }
}

// After a failure the chunks not yet handed out are not run.
TEST(ThreadTeam, AFailedStepStopsTheChunksNotYetHandedOut) {
  ThreadTeam team(2);
  std::atomic<std::size_t> run{0};
  EXPECT_THROW(team.chunks(100000, 10,
                           [&](std::size_t b, std::size_t) {
                             ++run;
                             if (b == 500) throw std::runtime_error("chunk at 500");
                             uneven_pause(b);
                           }),
               std::runtime_error);
  EXPECT_LT(run.load(), 10000u);  // stopped long before all 10,000 chunks
}

// A step asked from within a step of the same team runs whole on the asking thread.
TEST(ThreadTeam, AStepWithinAStepRunsOnItsCaller) {
  ThreadTeam team(2);
  std::atomic<std::size_t> items{0};
  team.chunks(8, 1, [&](std::size_t, std::size_t) {
    const std::thread::id here = std::this_thread::get_id();
    team.chunks(1000, 10, [&](std::size_t b, std::size_t e) {
      EXPECT_EQ(std::this_thread::get_id(), here);
      items += e - b;
    });
  });
  EXPECT_EQ(items.load(), 8000u);
}

// parallel_chunks is a team for one step: a body's failure on any thread reaches the caller
// (threads started by hand ended the process there), and every item runs once otherwise.
TEST(ParallelChunks, AFailedChunkIsRethrownToTheCaller) {
  const std::thread::id caller = std::this_thread::get_id();
  for (const bool on_caller : {true, false})
    EXPECT_THROW(two_chunks_one_failing(
                     [](std::size_t n, std::size_t chunk, const auto& body) {
                       parallel_chunks(n, 2, chunk, body);
                     },
                     [&](std::thread::id id) { return (id == caller) == on_caller; }),
                 std::runtime_error)
        << (on_caller ? "the caller's chunk" : "the helper's chunk");
  std::vector<unsigned char> seen(10000, 0);
  parallel_chunks(seen.size(), 3, 7, [&](std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i) ++seen[i];
  });
  for (std::size_t i = 0; i < seen.size(); ++i) ASSERT_EQ(seen[i], 1) << i;
}

}  // namespace
}  // namespace coreg
