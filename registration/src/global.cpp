// register_global (global.hpp): features and their matching through PCL (pcl_plugin.hpp), the
// consensus here (consensus.cpp), the refinement by register_clouds.
#include "coreg/registration/global.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <vector>

#include "coreg/core/error.hpp"
#include "coreg/core/parallel.hpp"
#include "coreg/io/text_table.hpp"
#include "consensus.hpp"
#include "nearest.hpp"
#include "pcl_plugin.hpp"
#include "spacing.hpp"

namespace coreg {
namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

constexpr std::size_t kFeatureSize = 33;  // FPFH: 3 x 11 bins
constexpr std::size_t kMinThinned = 20;   // fewer thinned points carry no usable features
// Two hypotheses are distinct when they put the matched points this many inlier distances
// apart (RMS): they then share few supporting matches.
constexpr double kDistinct = 2;
// The overlap is judged at this many times the noise scale of the refined fit's distances.
constexpr double kOverlapSigmas = 3;

void check_cloud(const Eigen::Matrix3Xd& p, const std::string& what) {
  if (p.cols() < 3) throw InputError("global registration: the " + what + " cloud has " +
                                     std::to_string(p.cols()) + " points (at least 3)");
  if (!p.allFinite())
    throw InputError("global registration: the " + what + " cloud has a non-finite coordinate");
}

double diagonal(const Eigen::Matrix3Xd& p) {
  return (p.rowwise().maxCoeff() - p.rowwise().minCoeff()).norm();
}

// The lengths of the settings' multiples, the voxel chosen from the clouds when it is 0.
void resolve_lengths(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                     const GlobalSettings& s, GlobalResult& r) {
  const Eigen::Matrix3Xd& smaller = diagonal(source) <= diagonal(target) ? source : target;
  r.spacing_mm = detail::point_spacing(smaller);
  r.voxel_automatic = s.voxel_mm == 0;
  r.voxel_mm = r.voxel_automatic ? std::max(diagonal(smaller) / 50, 2 * r.spacing_mm) : s.voxel_mm;
  if (!(r.voxel_mm > 0))
    throw InputError("global registration: the clouds span nothing; no voxel fits them");
  r.normal_radius_mm = s.normal_radius * r.voxel_mm;
  r.feature_radius_mm = s.feature_radius * r.voxel_mm;
  r.inlier_distance_mm = s.inlier_distance * r.voxel_mm;
}

// A cloud's voxel-thinned copy, in floats about its own centroid (as PCL sees it) and in mm.
struct Thinned {
  std::vector<float> xyz;
  Eigen::Matrix3Xd points;
};

Thinned thin(const Eigen::Matrix3Xd& p, double voxel, const std::string& what) {
  const Eigen::Vector3d c = p.rowwise().mean();
  std::vector<float> xyz(3 * static_cast<std::size_t>(p.cols()));
  for (Eigen::Index i = 0; i < p.cols(); ++i)
    for (int k = 0; k < 3; ++k)
      xyz[3 * static_cast<std::size_t>(i) + k] = static_cast<float>(p(k, i) - c[k]);
  Thinned t;
  t.xyz.resize(xyz.size());
  const std::size_t m =
      pcl_plugin::voxel_grid(xyz.data(), static_cast<std::size_t>(p.cols()),
                             static_cast<float>(voxel), t.xyz.data());
  if (m < kMinThinned)
    throw InputError("{feature_voxel} " + format_number(voxel) + " mm leaves " +
                     std::to_string(m) + " points of the " + what + " cloud (" +
                     format_number(diagonal(p)) + " mm across); features need at least " +
                     std::to_string(kMinThinned) + ": a smaller voxel");
  t.xyz.resize(3 * m);
  t.points.resize(3, static_cast<Eigen::Index>(m));
  for (std::size_t i = 0; i < m; ++i)
    for (int k = 0; k < 3; ++k)
      t.points(k, static_cast<Eigen::Index>(i)) = static_cast<double>(t.xyz[3 * i + k]) + c[k];
  return t;
}

// The features of the thinned points that have one, and which points those are.
struct Described {
  Thinned thinned;
  std::vector<float> features;  // kFeatureSize per kept point
  std::vector<Eigen::Index> point;
};

Described describe(const Eigen::Matrix3Xd& p, const GlobalResult& r, int threads,
                   const std::string& what, GlobalStage& stage) {
  const auto t0 = Clock::now();
  Described d;
  d.thinned = thin(p, r.voxel_mm, what);
  const std::size_t m = d.thinned.xyz.size() / 3;
  std::vector<float> all(kFeatureSize * m);
  const float inside[3] = {0, 0, 0};  // the centroid: thin() centred the points on it
  pcl_plugin::fpfh(d.thinned.xyz.data(), m, static_cast<float>(r.normal_radius_mm),
                   static_cast<float>(r.feature_radius_mm), inside, threads, all.data());
  for (std::size_t i = 0; i < m; ++i) {
    const float* f = &all[kFeatureSize * i];
    if (!std::all_of(f, f + kFeatureSize, [](float v) { return std::isfinite(v); })) continue;
    d.features.insert(d.features.end(), f, f + kFeatureSize);
    d.point.push_back(static_cast<Eigen::Index>(i));
  }
  stage.candidates = m;
  stage.inliers = d.point.size();
  stage.inlier_fraction = static_cast<double>(stage.inliers) / static_cast<double>(m);
  stage.termination = stage.inliers >= 3 ? Termination::Converged
                                         : Termination::TooFewCorrespondences;
  stage.detail = std::to_string(stage.inliers) + " of " + std::to_string(m) +
                 " thinned points have a feature";
  stage.seconds = since(t0);
  return d;
}

// Nearest features source -> target (and back, for `mutual`), kept by the ratio test.
struct Matches {
  Eigen::Matrix3Xd source, target;
};

Matches match(const Described& s, const Described& t, const GlobalSettings& gs,
              GlobalStage& stage) {
  const auto t0 = Clock::now();
  const std::size_t ns = s.point.size(), nt = t.point.size();
  std::vector<int> st(ns), ts(gs.mutual ? nt : 0);
  std::vector<float> ratio(ns), back(ts.size());
  pcl_plugin::nearest_features(s.features.data(), ns, t.features.data(), nt, st.data(),
                               ratio.data());
  if (gs.mutual)
    pcl_plugin::nearest_features(t.features.data(), nt, s.features.data(), ns, ts.data(),
                                 back.data());
  std::vector<Eigen::Index> from, to;
  for (std::size_t i = 0; i < ns; ++i) {
    const auto j = static_cast<std::size_t>(st[i]);
    if (gs.mutual && ts[j] != static_cast<int>(i)) continue;
    if (gs.match_ratio < 1 && !(ratio[i] < gs.match_ratio)) continue;
    from.push_back(s.point[i]);
    to.push_back(t.point[j]);
  }
  Matches m{s.thinned.points(Eigen::all, from), t.thinned.points(Eigen::all, to)};
  stage.candidates = ns;
  stage.inliers = from.size();
  stage.inlier_fraction = ns ? static_cast<double>(from.size()) / static_cast<double>(ns) : 0;
  stage.termination =
      from.size() >= 3 ? Termination::Converged : Termination::TooFewCorrespondences;
  stage.detail = std::to_string(from.size()) + " of " + std::to_string(ns) +
                 " source features matched" + (gs.mutual ? " mutually" : "") +
                 (gs.match_ratio < 1 ? " with ratio < " + format_number(gs.match_ratio) : "");
  stage.seconds = since(t0);
  return m;
}

void run_consensus(const Matches& m, const GlobalSettings& gs, int threads, GlobalResult& r) {
  const auto t0 = Clock::now();
  detail::ConsensusSettings cs;
  cs.max_iterations = gs.max_iterations;
  cs.confidence = gs.confidence;
  cs.inlier_distance_mm = r.inlier_distance_mm;
  cs.edge_similarity = gs.edge_similarity;
  cs.distinct_mm = kDistinct * r.inlier_distance_mm;
  cs.seed = gs.seed;
  cs.threads = threads;
  const detail::Consensus c = detail::find_consensus(m.source, m.target, cs);
  r.winner_support = c.support;
  r.runner_up_support = c.runner_up_support;
  r.T_runner_up = c.runner_up;
  GlobalStage& st = r.consensus;
  st.iterations = c.iterations;
  st.candidates = static_cast<std::size_t>(m.source.cols());
  st.inliers = c.inliers;
  st.inlier_fraction =
      st.candidates ? static_cast<double>(c.inliers) / static_cast<double>(st.candidates) : 0;
  st.fitness_mm2 = c.fitness_mm2;
  const std::string counts = std::to_string(c.inliers) + " of " + std::to_string(st.candidates) +
                             " matches within " + format_significant(r.inlier_distance_mm, 4) +
                             " mm after " + std::to_string(c.iterations) + " hypotheses";
  if (c.inliers < static_cast<std::size_t>(gs.min_consensus)) {
    st.termination = Termination::Failed;
    st.detail = "no consensus: the best hypothesis had " + counts + " ({min_consensus} " +
                std::to_string(gs.min_consensus) + ")";
  } else if (c.confident) {
    st.termination = Termination::Converged;
    st.detail = counts + ": confidence " + format_number(gs.confidence) + " reached";
  } else {
    st.termination = Termination::MaxIterations;
    st.detail = counts + ": the iteration cap came before confidence " +
                format_number(gs.confidence);
  }
  r.T_coarse = c.T;
  st.seconds = since(t0);
}

// The refinement's settings: thinned to refine_voxel, its distance the inlier distance unless
// given.
CloudSettings refine_settings(const GlobalSettings& gs, const GlobalResult& r) {
  CloudSettings cs = gs.refine;
  if (!std::isfinite(cs.max_correspondence_distance_mm))
    cs.max_correspondence_distance_mm = r.inlier_distance_mm;
  if (cs.threads == 0) cs.threads = gs.threads;
  cs.voxel_mm = gs.refine_voxel * r.voxel_mm;
  return cs;
}

void account(const CloudResult& c, std::size_t candidates, GlobalStage& st) {
  st.termination = c.termination;
  st.detail = c.detail;
  st.iterations = c.iterations;
  st.candidates = candidates;
  st.inliers = c.inliers;
  st.inlier_fraction = c.inlier_fraction;
  st.fitness_mm2 = c.fitness_mm2;
  st.seconds = c.seconds;
}

void refine(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
            const GlobalSettings& gs, GlobalResult& r) {
  static_cast<CloudResult&>(r) = register_clouds(source, Eigen::Matrix3Xd(), target,
                                                 Eigen::Matrix3Xd(), r.T_coarse,
                                                 refine_settings(gs, r));
  account(r, static_cast<std::size_t>(source.cols()), r.refinement);
}

// The stage that ended the run, as the run's outcome.
bool stopped_at(const GlobalStage& st, const std::string& name, GlobalResult& r) {
  if (st.termination == Termination::Converged || st.termination == Termination::MaxIterations)
    return false;
  r.termination = st.termination;
  r.detail = name + ": " + st.detail;
  return true;
}

}  // namespace

void GlobalSettings::validate() const {
  if (!(voxel_mm >= 0) || !std::isfinite(voxel_mm))
    throw InputError("{feature_voxel}: must be finite and not negative (mm; 0: automatic)");
  if (!(normal_radius > 0 && normal_radius < 1e6))
    throw InputError("{normal_radius}: must be positive (x the feature voxel)");
  if (!(feature_radius > normal_radius && feature_radius < 1e6))
    throw InputError("{feature_radius}: must exceed {normal_radius} (x the feature voxel)");
  if (!(match_ratio > 0 && match_ratio <= 1)) throw InputError("{match_ratio}: must lie in (0, 1]");
  if (max_iterations < 1) throw InputError("{consensus_iterations}: must be at least 1");
  if (!(confidence > 0 && confidence < 1))
    throw InputError("{consensus_confidence}: must lie in (0, 1)");
  if (!(inlier_distance > 0 && inlier_distance < 1e6))
    throw InputError("{inlier_distance}: must be positive (x the feature voxel)");
  if (!(edge_similarity >= 0 && edge_similarity < 1))
    throw InputError("{edge_similarity}: must lie in [0, 1)");
  if (min_consensus < 3) throw InputError("{min_consensus}: must be at least 3");
  if (!(ambiguity > 0 && ambiguity <= 1)) throw InputError("{ambiguity}: must lie in (0, 1]");
  if (!(refine_voxel >= 0 && refine_voxel < 1e6))
    throw InputError("{refine_voxel}: must be finite and not negative (x the feature voxel)");
  if (refine.voxel_mm > 0)
    throw InputError("{voxel}: global registration thins its refinement by {refine_voxel}");
  if (threads < 0 || threads > 1024) throw InputError("--threads: must lie in 0 .. 1024");
  if (refine.method != CloudMethod::Icp && refine.method != CloudMethod::PointToPlane)
    throw InputError("{refine}: global registration refines by icp or point-to-plane");
  refine.validate();
}

namespace {

// Matching, consensus and refinement of `source` onto `target` from their features; false (with
// the stage's termination) when a stage found nothing.
bool one_way(const Described& s, const Described& t, const Eigen::Matrix3Xd& source,
             const Eigen::Matrix3Xd& target, const GlobalSettings& gs, int threads,
             GlobalResult& r) {
  const Matches m = match(s, t, gs, r.matching);
  if (stopped_at(r.matching, "matching", r)) return false;
  run_consensus(m, gs, threads, r);
  if (stopped_at(r.consensus, "consensus", r)) return false;
  refine(source, target, gs, r);
  return true;
}

// Marks the result untrustworthy (exit 3 from the command unless allowed), saying why.
void refuse(GlobalResult& r, const std::string& why) {
  Posedness& p = r.posedness;
  p.message = p.ill_conditioned ? p.message + "; " + why : why;
  p.ill_conditioned = true;
}

// The noise scale of the refined distances: 1.4826 x the median of the inliers' (a robust
// sigma; the inliers within the inlier distance hold the overlap and whatever lies near it).
double noise_scale(const CloudResult& c, double within) {
  std::vector<double> d;
  for (Eigen::Index i = 0; i < c.distance_mm.size(); ++i)
    if (c.distance_mm[i] <= within) d.push_back(c.distance_mm[i]);
  if (d.empty()) return 0;
  std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
  return 1.4826 * d[d.size() / 2];
}

double share_within(const Eigen::VectorXd& distance, double d) {
  if (distance.size() == 0) return 0;
  return static_cast<double>((distance.array() <= d).count()) /
         static_cast<double>(distance.size());
}

// The overlap at the noise scale, not at the inlier distance (1.5 voxels let a wrong alignment
// of a room's planes look like half the points overlap): the source points within 3 sigma (at
// least the point spacing).
void judge_overlap(const GlobalSettings& gs, double within, GlobalResult& r) {
  r.overlap_distance_mm = std::max(kOverlapSigmas * noise_scale(r, within), r.spacing_mm);
  r.overlap_fraction = share_within(r.distance_mm, r.overlap_distance_mm);
  if (r.overlap_fraction < gs.refine.min_inlier_fraction)
    refuse(r, "too little overlap: " + format_fixed(100 * r.overlap_fraction, 1) +
                  " % of the source points lie within " +
                  format_significant(r.overlap_distance_mm, 3) +
                  " mm (3 sigma of the refined distances) of the target ({min_inlier_fraction} " +
                  format_number(gs.refine.min_inlier_fraction) + ")");
}

// RMS distance between where two transforms put the points.
double rms_apart(const Eigen::Matrix3Xd& p, const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return p.cols() ? std::sqrt(((a * p) - (b * p)).colwise().squaredNorm().mean()) : 0.0;
}

// The source points of the overlap.
Eigen::Matrix3Xd overlap_points(const Eigen::Matrix3Xd& source, const GlobalResult& r) {
  std::vector<Eigen::Index> in;
  for (Eigen::Index i = 0; i < r.distance_mm.size(); ++i)
    if (r.distance_mm[i] <= r.overlap_distance_mm) in.push_back(i);
  return source(Eigen::all, in);
}

// The best hypothesis distinct from the winner is refined too (its support says little: the
// matches of a room's planes support slides along them, and two copies of a part split their
// matches unevenly): when it lands elsewhere with nearly the winner's overlap, the data hold two
// answers.
void judge_runner_up(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                     const GlobalSettings& gs, double tolerance, GlobalResult& r) {
  if (r.runner_up_support < static_cast<std::size_t>(gs.min_consensus)) return;
  const CloudResult alt = register_clouds(source, Eigen::Matrix3Xd(), target, Eigen::Matrix3Xd(),
                                          r.T_runner_up, refine_settings(gs, r));
  account(alt, static_cast<std::size_t>(source.cols()), r.runner_up);
  if (!alt.usable()) return;
  const double apart = rms_apart(overlap_points(source, r), alt.T_target_source, r.T_target_source);
  const double overlap = share_within(alt.distance_mm, r.overlap_distance_mm);
  r.runner_up.detail += "; lands " + format_significant(apart, 3) + " mm (RMS) from the winner, " +
                        format_fixed(100 * overlap, 1) + " % overlap";
  if (apart > tolerance && overlap >= gs.ambiguity * r.overlap_fraction)
    refuse(r, "ambiguous: a second alignment, " + format_significant(apart, 3) +
                  " mm (RMS) from this one, is supported by " +
                  std::to_string(r.runner_up_support) + " matches against " +
                  std::to_string(r.winner_support) + " and overlaps " +
                  format_fixed(100 * overlap, 1) + " % of the source against " +
                  format_fixed(100 * r.overlap_fraction, 1) + " %");
}

// The target registered onto the source, from the same features: an answer the data hold lands
// there again; a wrong one found by chance does not.
void cross_check(const Described& s, const Described& t, const Eigen::Matrix3Xd& source,
                 const Eigen::Matrix3Xd& target, const GlobalSettings& gs, int threads,
                 double tolerance, GlobalResult& r) {
  GlobalResult back;
  back.voxel_mm = r.voxel_mm;
  back.inlier_distance_mm = r.inlier_distance_mm;
  back.spacing_mm = r.spacing_mm;
  if (!one_way(t, s, target, source, gs, threads, back) || !back.usable()) {
    r.cross_check.termination = back.termination;
    r.cross_check.detail = back.detail;
    refuse(r, "not confirmed: registering the target onto the source gave no transform (" +
                  back.detail + ")");
    return;
  }
  account(back, static_cast<std::size_t>(target.cols()), r.cross_check);
  r.cross_check.seconds += back.matching.seconds + back.consensus.seconds;
  r.T_reverse = back.T_target_source.inverse();
  r.cross_check_mm = rms_apart(overlap_points(source, r), r.T_reverse, r.T_target_source);
  r.cross_check.detail += "; lands " + format_significant(r.cross_check_mm, 3) +
                          " mm (RMS over the overlap) from the forward result";
  if (r.cross_check_mm > tolerance)
    refuse(r, "not confirmed: registering the target onto the source lands " +
                  format_significant(r.cross_check_mm, 3) + " mm (RMS over the overlap) from " +
                  "this result, beyond " + format_significant(tolerance, 3) + " mm");
}

}  // namespace

GlobalResult register_global(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                             const GlobalSettings& gs) {
  gs.validate();
  check_cloud(source, "source");
  check_cloud(target, "target");
  const int threads = gs.threads > 0 ? gs.threads : hardware_threads();
  GlobalResult r;
  resolve_lengths(source, target, gs, r);
  const Described s = describe(source, r, threads, "source", r.features_source);
  const Described t = describe(target, r, threads, "target", r.features_target);
  if (stopped_at(r.features_source, "source features", r) ||
      stopped_at(r.features_target, "target features", r))
    return r;
  if (!one_way(s, t, source, target, gs, threads, r)) return r;
  // A consensus that ran out of draws before its confidence is not hidden behind a refinement
  // that converged: the run says max_iterations (a transform, with a warning) and why.
  if (r.usable() && r.consensus.termination == Termination::MaxIterations) {
    r.termination = Termination::MaxIterations;
    r.detail = "consensus: " + r.consensus.detail + "; refinement: " + r.detail;
  }
  if (r.usable()) {
    const double within = refine_settings(gs, r).max_correspondence_distance_mm;
    judge_overlap(gs, within, r);
    // Two answers are the same when they put the overlap within the refinement's voxel (or the
    // noise scale) of each other.
    const double tolerance = std::max(gs.refine_voxel * r.voxel_mm, r.overlap_distance_mm);
    judge_runner_up(source, target, gs, tolerance, r);
    if (gs.cross_check) cross_check(s, t, source, target, gs, threads, tolerance, r);
  }
  r.seconds = r.features_source.seconds + r.features_target.seconds + r.matching.seconds +
              r.consensus.seconds + r.refinement.seconds + r.runner_up.seconds +
              r.cross_check.seconds;
  return r;
}

}  // namespace coreg
