#pragma once
// Outlier rejection as small types: each rule carries its name, its parsing, its checks, its work
// and its description, and is known to coreg by one registration line (register_rejector), so
// that a new rule is one file and that line: a user's own, in the user's program, works wherever
// coreg's do (compensate, analyze, register, compare, the cloud ICP family).
#include <Eigen/Core>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace coreg {

/// How PCL's own rejector does the same work, where one does: the cloud ICP family runs it inside
/// PCL's loop. A rule without one (a user's) runs there through an adapter that calls keep().
struct PclRejection {
  enum Kind { None, Distance, Median, Trimmed, Ransac } kind = None;
  double value = 0;
  int iterations = 0;  ///< Ransac
};

class Rejector {
 public:
  virtual ~Rejector() = default;
  /// The spec that makes it again ("median:3").
  virtual std::string name() const = 0;
  /// true: it judges the raw pairs once, before any fit (a consensus: keep_pairs); false: it
  /// runs in fit-reject rounds on the residuals of the current fit (keep).
  virtual bool one_shot() const { return false; }
  /// Rounds: which pairs take part, given every pair's residual |T s_i - t_i| (mm, at least
  /// 1e-9: round-off never decides) under the current fit.
  virtual std::vector<bool> keep(const Eigen::VectorXd& residual_mm) const;
  /// One shot: which pairs take part; `found` false when there is no consensus.
  virtual std::vector<bool> keep_pairs(const Eigen::Matrix3Xd& source,
                                       const Eigen::Matrix3Xd& target, bool& found) const;
  /// Why a pair with this residual (mm) under the final fit was left out; `all` holds every
  /// pair's residual.
  virtual std::string reason(double residual_mm, const Eigen::VectorXd& all) const = 0;
  /// Settings worth recording in a result ({"ransac_iterations": 5000}, ...).
  virtual nlohmann::json settings() const { return nlohmann::json::object(); }
  virtual PclRejection pcl() const { return {}; }
};

/// What a rule's spec KIND:VALUE may take beyond its value.
struct RejectorOptions {
  int ransac_iterations = 5000;  ///< random 3-pair samples of a consensus
};

/// Makes the rule KIND with its VALUE; throws InputError naming the spec when the value does not
/// fit (a negative threshold, a share above 1).
using RejectorFactory = std::function<std::shared_ptr<const Rejector>(
    double value, const std::string& spec, const RejectorOptions& options)>;

struct RejectorKind {
  std::string kind;     ///< "median"
  std::string value;    ///< "<factor>": what VALUE is, for help texts
  std::string example;  ///< "median:3"
  std::string what;     ///< one line for --help
  RejectorFactory make;
};

/// Registers a rule under its kind (the registration line); a kind given twice is a
/// std::logic_error. Thread-safe.
void register_rejector(RejectorKind kind);

/// The rules known, coreg's first (distance, median, ransac, trimmed), in registration order.
std::vector<RejectorKind> rejector_kinds();

/// "none" (null) or KIND:VALUE; throws InputError listing the kinds for an unknown one.
std::shared_ptr<const Rejector> make_rejector(const std::string& spec,
                                              const RejectorOptions& options = {});

}  // namespace coreg
