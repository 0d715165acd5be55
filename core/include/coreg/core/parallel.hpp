// The one way coreg spreads work over threads.
#pragma once

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <exception>
#include <limits>
#include <mutex>
#include <thread>
#include <vector>

namespace coreg {

/// The machine's cores (at least 1): what "every core" means to parallel_chunks' callers.
inline int hardware_threads() {
  return static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

// Runs body(begin, end) over [0, n) in chunks of `chunk` items handed to `threads` threads as
// each finishes its last (work that varies from item to item stays balanced); one call over
// all of it when one thread is asked for or n fits one chunk. Which thread runs which chunk
// varies from run to run: a body must make its result independent of that.
template <typename Body>
void parallel_chunks(std::size_t n, int threads, std::size_t chunk, const Body& body) {
  const auto t = static_cast<std::size_t>(std::max(1, threads));
  if (t == 1 || n <= chunk) {
    body(std::size_t{0}, n);
    return;
  }
  std::atomic<std::size_t> next{0};
  const auto work = [&] {
    for (std::size_t b; (b = next.fetch_add(chunk)) < n;) body(b, std::min(n, b + chunk));
  };
  std::vector<std::thread> pool;
  for (std::size_t k = 1; k < t; ++k) pool.emplace_back(work);
  work();
  for (auto& th : pool) th.join();
}

// Runs make(c, slot) for chunks c = 0 .. chunks - 1 on `threads` threads and use(slot) for each
// chunk in order on the calling thread, at most `slots` chunks ahead of the last one used: a
// pipeline (formatting on every core, writing in order). The threads live as long as the work:
// threads started afresh for every few milliseconds of it ran one at a time on this 2-core
// machine, each waiting for the scheduler to move it to the idle core. The first exception of a
// make or a use stops the rest and is rethrown here.
template <typename Make, typename Use>
void parallel_in_order(std::size_t chunks, int threads, std::size_t slots, const Make& make,
                       const Use& use) {
  constexpr std::size_t kNone = std::numeric_limits<std::size_t>::max();
  std::mutex m;
  std::condition_variable changed;
  std::vector<std::size_t> made(slots, kNone);  // the chunk each slot holds, once made
  std::size_t used = 0;
  bool stop = false;
  std::exception_ptr error;
  const auto fail = [&] {
    const std::lock_guard<std::mutex> lock(m);
    if (!error) error = std::current_exception();
    stop = true;
    changed.notify_all();
  };
  std::atomic<std::size_t> next{0};
  const auto work = [&] {
    try {
      for (std::size_t c; (c = next.fetch_add(1)) < chunks;) {
        {
          std::unique_lock<std::mutex> lock(m);
          changed.wait(lock, [&] { return stop || c < used + slots; });
          if (stop) return;
        }
        make(c, c % slots);
        const std::lock_guard<std::mutex> lock(m);
        made[c % slots] = c;
        changed.notify_all();
      }
    } catch (...) {
      fail();
    }
  };
  std::vector<std::thread> pool;
  for (int k = 0; k < std::max(1, threads); ++k) pool.emplace_back(work);
  try {
    for (std::size_t c = 0; c < chunks; ++c) {
      {
        std::unique_lock<std::mutex> lock(m);
        changed.wait(lock, [&] { return stop || made[c % slots] == c; });
        if (stop) break;
      }
      use(c % slots);
      const std::lock_guard<std::mutex> lock(m);
      ++used;
      changed.notify_all();
    }
  } catch (...) {
    fail();
  }
  for (auto& th : pool) th.join();
  if (error) std::rethrow_exception(error);
}

}  // namespace coreg
