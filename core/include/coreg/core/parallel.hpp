// The one way coreg spreads work over threads.
#pragma once

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <exception>
#include <functional>
#include <limits>
#include <mutex>
#include <system_error>
#include <thread>
#include <utility>
#include <vector>

namespace coreg {

/// The machine's cores (at least 1): what "every core" means to parallel_chunks' callers.
inline int hardware_threads() {
  return static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

// Threads that stay for a run of many short parallel steps (an ICP's iterations, a few
// milliseconds each), the caller one of them. With threads started afresh for each step, ICP's
// late iterations took 21 ms on 2 threads against 19 ms on 1, and the whole Kinect run 14 %
// more CPU time for the same work (the new threads began within 0.2 ms, and page faults and
// migrations were the same: the loss lies in running on a new thread, not in starting it); on
// a team they take 10 ms. A step asked of a team already running one (from another thread, or
// from within a step) runs on its caller's thread alone.
class ThreadTeam {
 public:
  // `threads` in all, the caller's included; fewer when the system gives no more.
  explicit ThreadTeam(int threads) {
    // Room first: a vector that grew (and threw) with helpers running would end them unjoined.
    helpers_.reserve(static_cast<std::size_t>(std::max(0, threads - 1)));
    for (int k = 1; k < threads; ++k) {
      try {
        helpers_.emplace_back([this] { serve(); });
      } catch (const std::system_error&) {
        break;  // the steps run on the threads there are: their results do not depend on it
      }
    }
  }
  ~ThreadTeam() {
    {
      const std::lock_guard<std::mutex> lock(m_);
      stop_ = true;
    }
    wake_.notify_all();
    for (auto& th : helpers_) th.join();
  }
  ThreadTeam(const ThreadTeam&) = delete;
  ThreadTeam& operator=(const ThreadTeam&) = delete;

  int threads() const { return static_cast<int>(helpers_.size()) + 1; }

  // body(begin, end) over [0, n) in chunks of `chunk`, handed out as threads finish their last
  // (parallel_chunks). The first exception of a body is rethrown here once every thread has
  // stopped (the chunks not yet handed out are not run).
  template <typename Body>
  void chunks(std::size_t n, std::size_t chunk, const Body& body) {
    if (helpers_.empty() || n <= chunk || busy_.exchange(true)) {
      body(std::size_t{0}, n);
      return;
    }
    struct Free {
      std::atomic<bool>& busy;
      ~Free() { busy = false; }
    } free{busy_};
    std::atomic<std::size_t> next{0};
    const std::function<void()> work = [&] {
      for (std::size_t b; (b = next.fetch_add(chunk)) < n;) body(b, std::min(n, b + chunk));
    };
    run(work, next, n);
  }

 private:
  // `work` on every thread, the caller's too; returns when all have finished it.
  void run(const std::function<void()>& work, std::atomic<std::size_t>& next, std::size_t n) {
    {
      const std::lock_guard<std::mutex> lock(m_);
      job_ = &work;
      next_ = &next;
      end_ = n;
      running_ = helpers_.size();
      error_ = nullptr;
      ++generation_;
    }
    wake_.notify_all();
    attempt(work);
    std::unique_lock<std::mutex> lock(m_);
    done_.wait(lock, [&] { return running_ == 0; });
    job_ = nullptr;
    if (error_) std::rethrow_exception(std::exchange(error_, nullptr));
  }
  // Runs work; a failure is kept (the first) and hands out the rest of the chunks, so that the
  // other threads stop at their next one.
  void attempt(const std::function<void()>& work) {
    try {
      work();
    } catch (...) {
      const std::lock_guard<std::mutex> lock(m_);
      if (!error_) error_ = std::current_exception();
      next_->store(end_);
    }
  }
  void serve() {
    std::size_t seen = 0;
    for (;;) {
      const std::function<void()>* job = nullptr;
      {
        std::unique_lock<std::mutex> lock(m_);
        wake_.wait(lock, [&] { return stop_ || generation_ != seen; });
        if (stop_) return;
        seen = generation_;
        job = job_;
      }
      attempt(*job);
      const std::lock_guard<std::mutex> lock(m_);
      if (--running_ == 0) done_.notify_one();
    }
  }

  std::mutex m_;
  std::condition_variable wake_, done_;
  const std::function<void()>* job_ = nullptr;
  std::atomic<std::size_t>* next_ = nullptr;
  std::size_t end_ = 0, generation_ = 0, running_ = 0;
  bool stop_ = false;
  std::atomic<bool> busy_{false};  // a step is running
  std::exception_ptr error_;
  std::vector<std::thread> helpers_;  // last: started once the rest is in place
};

// Runs body(begin, end) over [0, n) in chunks of `chunk` items handed to `threads` threads as
// each finishes its last (work that varies from item to item stays balanced); one call over
// all of it when one thread is asked for or n fits one chunk. Which thread runs which chunk
// varies from run to run: a body must make its result independent of that. A team of threads
// for this one step (ThreadTeam::chunks: a body's exception reaches the caller); a run of many
// short steps keeps one ThreadTeam instead.
template <typename Body>
void parallel_chunks(std::size_t n, int threads, std::size_t chunk, const Body& body) {
  if (threads <= 1 || n <= chunk) {
    body(std::size_t{0}, n);
    return;
  }
  ThreadTeam(threads).chunks(n, chunk, body);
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
