#include "coreg/core/progress.hpp"

#include <cstdio>
#include <mutex>

namespace coreg {
namespace {

std::mutex& sink_mutex() {
  static std::mutex m;
  return m;
}

ProgressSink& current_sink() {
  static ProgressSink sink;
  return sink;
}

}  // namespace

ProgressSink set_progress_sink(ProgressSink sink) {
  const std::lock_guard<std::mutex> lock(sink_mutex());
  std::swap(current_sink(), sink);
  return sink;
}

bool progress_wanted() {
  const std::lock_guard<std::mutex> lock(sink_mutex());
  return static_cast<bool>(current_sink());
}

ProgressSink terminal_progress() {
  return [](const ProgressReport& r) {
    if (r.finished) {
      std::fputs("\r\033[K", stderr);
    } else {
      std::string line = "\r\033[K" + r.step + ": ";
      if (r.total > 0)
        line += std::to_string(100 * r.done / r.total) + " % (" + std::to_string(r.done) + "/" +
                std::to_string(r.total) + ")";
      else
        line += std::to_string(r.done);
      if (!r.detail.empty()) line += " " + r.detail;
      std::fputs(line.c_str(), stderr);
    }
    std::fflush(stderr);
  };
}

ProgressStep::ProgressStep(std::string step, std::size_t total)
    : step_(std::move(step)), total_(total), active_(progress_wanted()) {}

ProgressStep::~ProgressStep() {
  if (!active_ || !shown_) return;
  const std::lock_guard<std::mutex> lock(sink_mutex());
  if (current_sink()) current_sink()(ProgressReport{step_, total_, total_, "", true});
}

void ProgressStep::operator()(std::size_t done, const std::string& detail) {
  if (!active_) return;
  using namespace std::chrono;
  const long long now =
      duration_cast<nanoseconds>(steady_clock::now().time_since_epoch()).count();
  // A tenth of a second between reports: a terminal line cannot be read faster, and a sink
  // called a million times would cost more than the work it reports on. The check before the
  // lock keeps a parallel loop's threads from queueing on it.
  if (done != total_ && now < next_ns_.load(std::memory_order_relaxed)) return;
  const std::lock_guard<std::mutex> lock(sink_mutex());
  if (done != total_ && now < next_ns_.load(std::memory_order_relaxed)) return;
  next_ns_.store(now + 100'000'000, std::memory_order_relaxed);
  shown_ = true;
  if (current_sink()) current_sink()(ProgressReport{step_, done, total_, detail, false});
}

}  // namespace coreg
