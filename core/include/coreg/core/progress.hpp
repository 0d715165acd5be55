#pragma once
// Progress of long work (reading, pairing, bootstrap, folds, iterations, seeds, rendering), sent
// to one sink as warnings are (warnings.hpp): the libraries say how far a step is, the host
// decides whether and how to show it. The command line draws one updating line on stderr when
// it is a terminal; Python and other hosts get nothing unless they install a sink.
#include <atomic>
#include <cstddef>
#include <functional>
#include <string>

namespace coreg {

struct ProgressReport {
  std::string step;        ///< what is being done ("bootstrap", "icp")
  std::size_t done = 0;    ///< units of `total` done
  std::size_t total = 0;   ///< 0: unknown
  std::string detail;      ///< e.g. the current RMSE; may be empty
  bool finished = false;   ///< the step ended (the line may be erased)
};

using ProgressSink = std::function<void(const ProgressReport&)>;

/// Replaces the sink (null: none, the default); returns the previous one. Not for use while
/// a step runs on another thread.
ProgressSink set_progress_sink(ProgressSink sink);

/// Whether a sink is installed: work may skip preparing details nobody reads.
bool progress_wanted();

/// A sink that draws "STEP: 42 % (420/1000) DETAIL" as one line on stderr, rewritten in place
/// and erased when the step finishes: for a terminal.
ProgressSink terminal_progress();

/// One step's progress: at most ten reports a second reach the sink (and the last one always),
/// so a hot loop may call it every round. Thread-safe: a parallel loop's threads may all call it.
class ProgressStep {
 public:
  ProgressStep(std::string step, std::size_t total);
  ~ProgressStep();  ///< reports the step finished
  ProgressStep(const ProgressStep&) = delete;
  ProgressStep& operator=(const ProgressStep&) = delete;
  void operator()(std::size_t done, const std::string& detail = "");

 private:
  std::string step_;
  std::size_t total_;
  bool active_;
  std::atomic<long long> next_ns_{0};  ///< no report before this time (steady clock, ns)
  std::atomic<bool> shown_{false};
};

}  // namespace coreg
