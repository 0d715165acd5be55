// The one way coreg spreads work over threads.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstddef>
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

}  // namespace coreg
