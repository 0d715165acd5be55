#include "coreg/jobs/compensate.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cstring>
#include <memory>
#include <string_view>

#include <cmath>
#include <iomanip>
#include <sstream>

#include "coreg/core/error.hpp"
#include "coreg/core/memory.hpp"
#include "coreg/core/parallel.hpp"
#include "coreg/core/pose.hpp"
#include "coreg/core/warnings.hpp"
#include "coreg/io/json_fields.hpp"
#include "coreg/io/text_table.hpp"
#include "coreg/io/transform_file.hpp"
#include "coreg/jobs/messages.hpp"
#include "coreg/jobs/text.hpp"
#include "coreg/registration/geometry.hpp"
#include "coreg/registration/result_json.hpp"
#include "coreg/registration/validation.hpp"

namespace coreg {
namespace {

constexpr double kDeg = 180.0 / 3.14159265358979323846;

// How to read a set in metres: the flag of a command-line name ("--tool" -> --tool-unit m), the
// keyword elsewhere.
std::string unit_hint(const std::string& name) {
  if (name.rfind("--", 0) == 0) return "Read it so with " + name + "-unit m";
  return "Read it so (unit 'm')";
}

// T_C's uncertainty: the parameters (w, v) of a small motion E with T_C' = E T_C, frame B_W.
nlohmann::json uncertainty_json(const RigidUncertainty& u) {
  auto six = [&](const Eigen::Matrix<double, 6, 1>& x) {
    return nlohmann::json{x[0] * kDeg, x[1] * kDeg, x[2] * kDeg, x[3], x[4], x[5]};
  };
  nlohmann::json cov = nlohmann::json::array();
  for (int r = 0; r < 6; ++r) {
    nlohmann::json row = nlohmann::json::array();
    for (int c = 0; c < 6; ++c) row.push_back(u.covariance(r, c));
    cov.push_back(row);
  }
  nlohmann::json j = {
      {"what",
       "T_C' = E * T_C (frame B_W), E x = exp(w) x + v; parameters (w_x, w_y, w_z, v_x, v_y, v_z)"},
      {"pairs", u.n},
      {"sigma_mm", u.sigma_mm},
      {"covariance_rad_mm", cov},
      {"std_deg_mm", six(u.std_dev)}};
  if (u.bootstrap > 0)
    j["bootstrap"] = {{"resamples", u.bootstrap},
                      {"seed", u.seed},
                      {"level", u.level},
                      {"what",
                       "percentile intervals of least-squares refits of Poisson-bootstrap "
                       "resamples of the inliers"},
                      {"lower_deg_mm", six(u.lower)},
                      {"upper_deg_mm", six(u.upper)},
                      {"rotation_deg", u.rotation_deg},
                      {"translation_mm", u.translation_mm}};
  return j;
}

// Held-out: every pair predicted by a C fitted (with the same method and rejection) on the
// folds without it; more folds than pairs is leave-one-out (a fold a pair).
HeldOutFigures held_out_figures(const Pairs& pairs, const EstimationSettings& es, int folds,
                                std::uint64_t seed, const PairCovariances* cov) {
  HeldOutFigures h;
  h.seed = seed;
  h.folds = static_cast<int>(std::min<std::size_t>(static_cast<std::size_t>(folds), pairs.size()));
  if (h.folds < 2) return h;
  const CrossValidation cv = cross_validate(pairs.source, pairs.target, es, h.folds, seed, cov);
  h.failed = cv.failed;
  if (cv.failed == 0) {
    h.stats = deviation_stats(cv.source_residual);
  } else {
    std::vector<Eigen::Index> ok;
    for (Eigen::Index i = 0; i < cv.source_residual.cols(); ++i)
      if (cv.source_residual.col(i).allFinite()) ok.push_back(i);
    if (!ok.empty()) h.stats = deviation_stats(cv.source_residual(Eigen::all, ok));
  }
  if (cv.failed > 0)
    warn(std::to_string(cv.failed) + " of " + std::to_string(h.folds) +
         " folds gave no usable fit (" + cv.detail + "); their pairs are left out");
  return h;
}

// Which tool and which workpiece point each pair holds: the job's pairing of the points' places.
std::vector<std::array<std::size_t, 2>> paired_places(const CompensateJob& job) {
  PointSet places[2] = {{}, {}};
  const PointSet* sets[2] = {&job.tool, &job.workpiece};
  for (int k = 0; k < 2; ++k) {
    places[k].ids = sets[k]->ids;
    places[k].xyz = Eigen::Matrix3Xd::Zero(3, sets[k]->xyz.cols());
    for (Eigen::Index i = 0; i < sets[k]->xyz.cols(); ++i)
      places[k].xyz(0, i) = static_cast<double>(i);
  }
  const Pairs p = pair_points(places[0], places[1], job.pair_by, job.allow_unpaired,
                              job.tool_name, job.workpiece_name);
  std::vector<std::array<std::size_t, 2>> out(p.size());
  for (std::size_t k = 0; k < p.size(); ++k)
    out[k] = {static_cast<std::size_t>(p.source(0, static_cast<Eigen::Index>(k))),
              static_cast<std::size_t>(p.target(0, static_cast<Eigen::Index>(k)))};
  return out;
}

// A point's covariance in the measured frame: its sigmas' (diagonal), or the tracker's model at
// its position (`origin`: the tracker there).
Eigen::Matrix3d point_covariance(const CompensateJob& job, const PointSet& set,
                                 const Eigen::Matrix3Xd& sigma, std::size_t i,
                                 const Eigen::Vector3d& origin) {
  const auto c = static_cast<Eigen::Index>(i);
  if (job.tracker) {
    TrackerUncertainty t = *job.tracker;
    t.origin = origin;
    return tracker_covariance(set.xyz.col(c), t);
  }
  if (sigma.cols() == 0) return Eigen::Matrix3d::Zero();
  return sigma.col(c).cwiseAbs2().asDiagonal();
}

// Each sigma column holds a finite sigma >= 0 for every point of its file.
void check_sigmas(const Eigen::Matrix3Xd& sigma, const PointSet& set, const std::string& name) {
  if (sigma.cols() == 0) return;
  if (sigma.cols() != set.xyz.cols())
    throw InputError(name + ": " + std::to_string(sigma.cols()) + " sigmas for " +
                     std::to_string(set.xyz.cols()) + " points");
  for (Eigen::Index i = 0; i < sigma.cols(); ++i)
    if (!sigma.col(i).allFinite() || (sigma.col(i).array() < 0).any())
      throw InputError(name + ": point " + std::to_string(i + 1) +
                       (set.has_ids() ? " (" + std::string(set.ids[static_cast<std::size_t>(i)]) + ")" : "") +
                       ": a sigma is negative or not finite");
}

// The pairs' measurement covariances in B_T (empty without sigmas or a tracker model), before
// the pairing moves the points away.
PairCovariances measurement_covariances(const CompensateJob& job, const Frames& frames,
                                        std::string& what) {
  const bool sigmas = job.tool_sigma.cols() > 0 || job.workpiece_sigma.cols() > 0;
  if (!sigmas && !job.tracker) return {};
  if (sigmas && job.tracker)
    throw InputError("{sigma_columns} and {tracker_uncertainty} both give the measurements' "
                     "uncertainty: give one of them");
  check_sigmas(job.tool_sigma, job.tool, job.tool_name);
  check_sigmas(job.workpiece_sigma, job.workpiece, job.workpiece_name);
  // The tracker sits at the origin of S: in B_T (points measured there) from the tool base.
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  if (job.tracker && job.bases.frame == MeasuredFrame::B_T) {
    if (!job.bases.S_T_B_T)
      throw InputError("{tracker_uncertainty} with points in B_T needs the tracker's place: "
                       "give {tool_base}");
    origin = job.bases.S_T_B_T->inverse().translation();
  }
  const Eigen::Matrix3d R = frames.B_T_T_S.linear();
  PairCovariances cov;
  for (const auto& [t, w] : paired_places(job)) {
    cov.source.push_back(R * point_covariance(job, job.tool, job.tool_sigma, t, origin) *
                         R.transpose());
    cov.target.push_back(R * point_covariance(job, job.workpiece, job.workpiece_sigma, w, origin) *
                         R.transpose());
  }
  what = job.tracker ? "the tracker model (range " + format_number(job.tracker->range_sigma_mm) +
                           " mm, angle " + format_number(job.tracker->angle_sigma_urad) + " urad)"
                     : "each point's sigmas";
  return cov;
}

// The pairs in B_T: paired by id or order, their scales checked, moved into B_T when measured
// in S.
Pairs pairs_in_b_t(CompensateJob& job, const Frames& frames, PairingReport& unpaired) {
  Pairs pairs = pair_points(std::move(job.tool), std::move(job.workpiece), job.pair_by,
                            job.allow_unpaired, job.tool_name, job.workpiece_name, &unpaired);
  check_paired_scale(pairs, job.max_scale_difference, job.tool_name, job.workpiece_name);
  if (frames.B_T_T_S.matrix() != Eigen::Matrix4d::Identity()) {  // --frame B_T: no copy
    pairs.source = frames.B_T_T_S * pairs.source;
    pairs.target = frames.B_T_T_S * pairs.target;
  }
  return pairs;
}

}  // namespace

void check_paired_scale(const Pairs& p, double bound, const std::string& source,
                        const std::string& target) {
  const double s = similarity_scale(p.source, p.target);
  if (!std::isfinite(s) || std::fabs(s - 1) <= bound) return;
  const bool target_larger = s > 1;
  const double ratio = target_larger ? s : 1 / s;
  const std::string& small = target_larger ? source : target;
  const std::string& large = target_larger ? target : source;
  std::string why = "a unit mismatch or points paired wrongly";
  if (std::fabs(ratio / 1000 - 1) < 0.05)
    why = "is " + small + " in metres? " + unit_hint(small);
  else if (std::fabs(ratio / 25.4 - 1) < 0.05)
    why = "is " + small + " in inches? Convert it to mm";
  throw InputError(large + " is " + format_fixed(ratio, ratio < 10 ? 4 : 1) +
                   " times the scale of " + small + " (a similarity fit of the " +
                   std::to_string(p.size()) + " pairs gives scale " + format_number(s) +
                   ", beyond 1 +- " + format_number(bound) + ", {max_scale_difference}): " + why);
}

void judge_posedness(const Posedness& p, const PosednessPolicy& policy, const std::string& what) {
  if (!p.ill_conditioned) return;
  if (!policy.allow_ill_conditioned)
    throw IllConditionedError(what + ": " + p.message +
                              "; {allow_ill_conditioned} gives the result anyway");
  warn(what + ": " + p.message + " (given anyway: {allow_ill_conditioned})");
}

void require_usable(const RegistrationResult& r, const std::string& what) {
  if (r.usable()) return;
  const std::string hint =
      r.termination == Termination::TooManyRejected ? "; {min_kept} lowers the floor" : "";
  throw NoResultError(what + ": " + termination_name(r.termination) + ": " + r.detail + hint);
}

CompensationReport run_compensate(CompensateJob job) {
  if (job.folds < 0 || job.folds == 1)
    throw InputError("{folds} " + std::to_string(job.folds) +
                     ": 1 fold holds out nothing: give 0 (none) or at least 2");
  if (job.bootstrap < 0)
    throw InputError("{bootstrap} " + std::to_string(job.bootstrap) + ": give 0 (none) or more");
  CompensationReport rep;
  rep.tool_file = job.tool.source;
  rep.workpiece_file = job.workpiece.source;
  rep.settings = job.estimation;
  const Frames frames = resolve_frames(job.bases, true);
  rep.covariances = measurement_covariances(job, frames, rep.weighted_by);
  const PairCovariances* cov = rep.covariances.empty() ? nullptr : &rep.covariances;
  rep.pairs = pairs_in_b_t(job, frames, rep.unpaired);
  for (const auto& id : rep.unpaired.only_in_source)
    warn("skipped: " + id + " only in " + job.tool_name);
  for (const auto& id : rep.unpaired.only_in_target)
    warn("skipped: " + id + " only in " + job.workpiece_name);
  rep.result =
      compensate(rep.pairs, *frames.B_T_T_B_W, rep.settings, job.keep_deviations, cov);
  require_usable(rep.result.fit, "no compensation");
  judge_posedness(rep.result.fit.posedness, rep.settings.posedness, "compensate");
  const Eigen::VectorXd& weight = rep.result.fit.weight;
  const RegistrationResult& fit = rep.result.fit;
  rep.uncertainty =
      cov ? rigid_uncertainty(rep.pairs.source, rep.pairs.target, &fit.inlier, *cov,
                              fit.T_target_source, rep.result.B_T_T_B_W, job.bootstrap, job.seed)
          : rigid_uncertainty(rep.pairs.source, rep.pairs.target, &fit.inlier,
                              fit.T_target_source, rep.result.B_T_T_B_W, job.bootstrap, job.seed,
                              0.95, weight.size() ? &weight : nullptr);
  rep.held_out = held_out_figures(rep.pairs, rep.settings, job.folds, job.fold_seed, cov);
  require_finite(rep.to_json(false), "compensate's result");
  if (job.keep_deviations && (!rep.result.e_before.allFinite() || !rep.result.e_after.allFinite()))
    throw NonFiniteResult("a per-pair deviation is not finite although every input was");
  if (rep.result.fit.termination == Termination::MaxIterations) warn(rep.result.fit.detail);
  if (rep.result.fit.geometry.nearly_collinear)
    warn("the points are nearly collinear; the rotation about their line is poorly determined");
  return rep;
}

nlohmann::json CompensationReport::to_json(bool with_points) const {
  nlohmann::json j = compensation_to_json(result, pairs, settings);
  j["T_C_uncertainty"] = uncertainty_json(uncertainty);
  if (!weighted_by.empty())
    j["weighted_by"] = {{"what", weighted_by},
                        {"fit", "Mahalanobis: sum r^T (R S_T R^T + S_W)^-1 r, r = C p_T - p_W"},
                        {"unit_weight_sd", uncertainty.unit_weight_sd}};
  j["after_points"] = "fitting";
  if (held_out.stats)
    j["held_out"] = {{"points", "held-out"},
                     {"what", "e' of each pair with C fitted without its fold, every pair"},
                     {"folds", held_out.folds},
                     {"seed", held_out.seed},
                     {"failed_folds", held_out.failed},
                     {"stats", stats_to_json(*held_out.stats)}};
  if (with_points && result.e_before.cols() == static_cast<Eigen::Index>(pairs.size()))
    j["points"] = points_to_json(pairs, result.e_before, &result.e_after, &result.fit.inlier,
                                 result.fit.weight.size() ? &result.fit.weight : nullptr);
  j["tool_file"] = tool_file;
  j["workpiece_file"] = workpiece_file;
  j["unpaired"] = {{"only_in_tool", unpaired.only_in_source},
                   {"only_in_workpiece", unpaired.only_in_target}};
  j["coreg_version"] = coreg_version();
  return j;
}

namespace {

// The per-pair lines are written straight into a buffer sized for the longest they can be, a
// pointer moving on, with no check or call per character: at a million pairs the text is 200 MB.
// A number as nlohmann::json writes it: the shortest text that reads back to the same double,
// with ".0" on an integral value so that it reads back as a floating-point number. At most 24
// characters and the ".0".
char* put_number(char* p, double v) {
  char* const end = std::to_chars(p, p + 24, v).ptr;
  if (std::find_if(p, end, [](char ch) { return ch == '.' || ch == 'e'; }) != end) return end;
  end[0] = '.';
  end[1] = '0';
  return end + 2;
}

char* put(char* p, std::string_view s) {
  std::memcpy(p, s.data(), s.size());
  return p + s.size();
}

// A literal's length is known where it is put: a few moves, not a call of memcpy.
template <std::size_t N>
char* put(char* p, const char (&s)[N]) {
  std::memcpy(p, s, N - 1);
  return p + N - 1;
}

// A JSON string: plain text as it is, anything to escape through nlohmann::json (at most 6
// characters for each of the text's and two quotes).
char* put_string(char* p, std::string_view s) {
  const bool plain = std::all_of(s.begin(), s.end(), [](char ch) {
    return ch != '"' && ch != '\\' && static_cast<unsigned char>(ch) >= 0x20 &&
           static_cast<unsigned char>(ch) < 0x80;
  });
  if (!plain) return put(p, nlohmann::json(std::string(s)).dump());
  *p++ = '"';
  p = put(p, s);
  *p++ = '"';
  return p;
}

// "key":[x,y,z]
template <std::size_t N>
char* put_vector(char* p, const char (&key)[N], const Eigen::Vector3d& v) {
  p = put(p, key);
  for (int k = 0; k < 3; ++k) {
    p = put_number(p, v[k]);
    *p++ = k < 2 ? ',' : ']';
  }
  return p;
}

// The lines of pairs [i0, i1) of the per-pair array, one object a pair (keys sorted).
class PointLines {
 public:
  void format(const CompensationReport& rep, std::size_t i0, std::size_t i1) {
    std::size_t bound = 0;
    for (std::size_t i = i0; i < i1; ++i) bound += kLineBound + 6 * rep.pairs.ids[i].size();
    if (bound > capacity_) {
      buffer_.reset(new char[capacity_ = bound]);  // not zeroed: every byte is written first
      prefer_huge_pages(buffer_.get(), capacity_);
    }
    char* p = buffer_.get();
    const CompensationResult& r = rep.result;
    for (std::size_t i = i0; i < i1; ++i) {
      const auto c = static_cast<Eigen::Index>(i);
      p = i ? put(p, ",\n    {") : put(p, "    {");
      p = put_vector(p, "\"e_after_mm\":[", r.e_after.col(c));
      p = put_vector(p, ",\"e_mm\":[", r.e_before.col(c));
      p = put(p, ",\"id\":");
      p = put_string(p, rep.pairs.ids[i]);
      p = put(p, r.fit.inlier[i] ? ",\"inlier\":true," : ",\"inlier\":false,");
      p = put_vector(p, "\"p_T_mm\":[", rep.pairs.source.col(c));
      if (r.fit.weight.size()) {
        p = put(p, ",\"weight\":");
        p = put_number(p, r.fit.weight[c]);
      }
      *p++ = '}';
    }
    size_ = static_cast<std::size_t>(p - buffer_.get());
  }
  std::string_view text() const { return {buffer_.get(), size_}; }

 private:
  // 7 + 3 x 14 of keys and brackets, 9 numbers of 26, 30 for the rest, a weight's 36: 357.
  static constexpr std::size_t kLineBound = 372;
  std::unique_ptr<char[]> buffer_;
  std::size_t capacity_ = 0, size_ = 0;
};

// The per-pair lines in order, formatted a chunk at a time on every core (the shortest
// round-trip numbers are most of the work) while this thread writes the chunks made.
void write_point_lines(std::ostream& out, const CompensationReport& rep) {
  constexpr std::size_t kChunk = 8192;
  const std::size_t n = rep.pairs.size();
  const int threads = hardware_threads();
  std::vector<PointLines> slots(2 * static_cast<std::size_t>(threads));
  parallel_in_order((n + kChunk - 1) / kChunk, threads, slots.size(),
                    [&](std::size_t c, std::size_t slot) {
                      slots[slot].format(rep, c * kChunk, std::min(n, (c + 1) * kChunk));
                    },
                    [&](std::size_t slot) { out << slots[slot].text(); });
}

}  // namespace

void CompensationReport::write_json(std::ostream& out, bool with_points,
                                    const nlohmann::json& extra) const {
  nlohmann::json j = to_json(false);
  for (const auto& [key, value] : extra.items()) j[key] = value;
  const bool points =
      with_points && result.e_before.cols() == static_cast<Eigen::Index>(pairs.size());
  std::string text = j.dump(2);
  if (!points) {
    out << text << '\n';
    return;
  }
  text.resize(text.size() - 2);  // "\n}": the points go last, one line a pair
  out << text << ",\n  \"points\": [\n";
  write_point_lines(out, *this);
  out << "\n  ]\n}\n";
}

std::string CompensationReport::text() const {
  const CompensationResult& r = result;
  std::ostringstream out;
  out << stats_table("Before compensation: e = p_T - p_W, frame B_T", r.before, false) << '\n';
  out << stats_table("After compensation: e' = p_T - inverse(C) p_W, inliers", r.after, true)
      << '\n';
  out << "method " << method_name(settings.method);
  if (settings.robust.active())
    out << ", robust " << robust_name(settings.robust) << " (K "
        << format_fixed(r.fit.robust_scale_mm, 4) << " mm)";
  else
    out << ", reject " << rejection_name(settings.rejection);
  out << ": " << termination_name(r.fit.termination) << " (" << r.fit.detail << ")\n";
  out << "pairs " << pairs.size() << ", inliers " << r.fit.n_inliers() << ", rejected "
      << r.fit.rejected.size() << '\n';
  for (const auto& rp : r.fit.rejected)
    out << "  rejected " << pairs.ids[rp.index] << ": " << rp.reason << '\n';
  out << "T_C (frame B_W):            " << pose_line(r.T_C) << '\n';
  out << "B_T_T_B_W (given):          " << pose_line(r.B_T_T_B_W) << '\n';
  out << "B_T_T'_B_W (Eq. 5):         " << pose_line(r.B_T_T_B_W_corrected) << '\n';
  out << std::fixed << std::setprecision(1) << "reduction of the mean eps:  ";
  if (std::isfinite(r.reduction))
    out << 100.0 * r.reduction << " %\n";
  else
    out << "none to make (no deviation before)\n";
  const RigidUncertainty& u = uncertainty;
  out << std::setprecision(4) << "T_C standard uncertainty:   rx " << u.std_dev[0] * kDeg << " ry "
      << u.std_dev[1] * kDeg << " rz " << u.std_dev[2] * kDeg << " deg, x " << u.std_dev[3] << " y "
      << u.std_dev[4] << " z " << u.std_dev[5] << " mm (from the fit, " << u.n << " inliers)\n";
  if (!weighted_by.empty())
    out << "weighted by " << weighted_by << ": residuals " << u.unit_weight_sd
        << " x what the measurements' covariances say (1: they explain them)\n";
  if (u.bootstrap > 0)
    out << "T_C bootstrap 95 %:         rotation within " << u.rotation_deg
        << " deg, translation within " << u.translation_mm << " mm (" << u.bootstrap
        << " resamples, seed " << u.seed << ")\n";
  if (held_out.stats)
    out << '\n'
        << stats_table("Held-out: e' of each pair with C fitted without its fold (" +
                           std::to_string(held_out.folds) + " folds, seed " +
                           std::to_string(held_out.seed) + "), every pair",
                       *held_out.stats, true);
  return out.str();
}

void CompensationReport::write_per_point(std::ostream& f) const {
  const CompensationResult& r = result;
  if (r.e_before.cols() != static_cast<Eigen::Index>(pairs.size()))
    throw std::logic_error("write_per_point: the job kept no per-pair deviations");
  f << "id,e_x,e_y,e_z,eps,e_x_after,e_y_after,e_z_after,eps_after,inlier\n";
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    const Eigen::Vector3d a = r.e_before.col(static_cast<Eigen::Index>(i));
    const Eigen::Vector3d b = r.e_after.col(static_cast<Eigen::Index>(i));
    f << csv_field(pairs.ids[i]) << ',' << format_number(a.x()) << ',' << format_number(a.y()) << ','
      << format_number(a.z()) << ',' << format_number(a.norm()) << ',' << format_number(b.x())
      << ',' << format_number(b.y()) << ',' << format_number(b.z()) << ','
      << format_number(b.norm()) << ',' << (r.fit.inlier[i] ? 1 : 0) << '\n';
  }
}

}  // namespace coreg
