#pragma once
// coreg compare as one call: several registration methods on one problem (paired points or two
// clouds), over seeded perturbations, with errors against a known transform and held-out
// residuals; the table, CSV, JSON and chart the command writes.
#include <Eigen/Geometry>
#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "coreg/core/point_set.hpp"
#include "coreg/registration/cloud.hpp"
#include "coreg/registration/global.hpp"
#include "coreg/registration/pairs.hpp"
#include "coreg/viz/figures.hpp"

namespace coreg {

struct CompareJob {
  PointSet source, target;
  std::string source_file, target_file;  ///< for the JSON
  /// pairs (known pairs, by id or order), clouds, or auto: pairs when both sets have ids.
  std::string problem = "auto";
  bool paired = true;  ///< the problem's kind, as run_compare resolved it
  /// Both sets mapped by inverse(into) first: the problem posed in another frame (e.g. the
  /// base-to-base transform, so that the truth is T_C).
  std::optional<Eigen::Isometry3d> into;
  PairBy pair_by = PairBy::Id;
  bool allow_unpaired = false;
  /// METHOD[+RULE] items ("svd+median:3"); empty: the default set of the problem's kind.
  std::vector<std::string> methods;
  std::optional<Eigen::Isometry3d> truth;
  Eigen::Isometry3d start = Eigen::Isometry3d::Identity();  ///< clouds: the initial guess
  double noise_mm = 0;  ///< Gaussian, per axis, on the target points
  double outliers = 0;  ///< share of target points moved by outlier_mm
  std::optional<std::pair<double, double>> outlier_mm;  ///< default 2 % to 10 % of the diagonal
  double initial_error_deg = 0, initial_error_mm = 0;   ///< clouds: the start turned and shifted
  int seeds = 1, folds = 5;
  CloudSettings cloud;  ///< the cloud methods' settings; its rejection floor and posedness apply
                        ///< to every method
  RejectorOptions rejector;
  /// The method global's coarse stages; its refinement is `cloud` by the method `refine`. It
  /// takes no guess: the seed's start (perturbed by the initial error) moves its source instead.
  GlobalSettings global;
  std::string refine = "point-to-plane";
};

struct CompareRow {
  std::string method;
  int seed = 0;
  std::string termination, detail;
  int iterations = 0;
  double rot_err, trans_err;                      ///< against the truth (NaN: none)
  double res_mean, res_rms, res_max, inlier_rms;  ///< mm
  double held_mean, held_rms, held_max, held_median;
  int held_failed = 0;
  std::size_t inliers = 0, n = 0;
  bool low_overlap = false, ill_conditioned = false;
  std::string posedness;  ///< the message when ill-conditioned
  double seconds = 0;
  /// Held-out (pairs) or inlier distances (clouds) of this run; moved into its method's
  /// ResidualSample by run_compare, so empty in a report.
  std::vector<double> residuals;
  CompareRow();
};

/// A method's residuals over every seed for the chart, in memory that does not grow with the
/// seeds: all of them up to kCapacity, beyond that a uniform sample of kCapacity (reservoir
/// sampling, Vitter's algorithm R, seeded: the same runs give the same sample).
class ResidualSample {
 public:
  static constexpr std::size_t kCapacity = std::size_t{1} << 16;
  void add(const std::vector<double>& values);
  const std::vector<double>& values() const { return kept_; }
  std::size_t seen() const { return seen_; }

 private:
  std::vector<double> kept_;
  std::size_t seen_ = 0;
  std::uint64_t state_ = 0x9E3779B97F4A7C15ull;  // SplitMix64's stream, for the replacements
};

struct ComparisonReport {
  std::vector<std::string> inputs;  ///< the files it was made from, never written over
  CompareJob settings;  ///< the job without its points
  std::size_t problem_size = 0, target_size = 0;
  std::vector<std::string> methods;  ///< the labels, in order
  std::pair<double, double> outlier_mm{0, 0};
  std::vector<CompareRow> rows;            ///< method x seed
  std::vector<ResidualSample> residuals;   ///< per method, in the order of `methods`
  bool counts(const CompareRow& r) const;  ///< usable and well posed (or allowed)
  /// Counts and converged: not stopped at max_iterations (the table's "ok").
  bool converged(const CompareRow& r) const;
  std::string method_table() const;  ///< the methods side by side (part of table())
  std::string table() const;         ///< per method, medians over the seeds
  void write_csv(std::ostream& out) const;
  nlohmann::json to_json() const;
  /// The box plots of the chart; `style` is grown with the number of methods when it is 8x6.
  void draw_chart(FigureStyle style, const std::string& path) const;
};

/// The job. Throws InputError for bad methods or settings, NoResultError when no method gave a
/// well-posed transform (nothing is worth writing then).
ComparisonReport run_compare(CompareJob job);

}  // namespace coreg
