#include "common.hpp"

#include <unistd.h>

#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <map>
#include <sstream>

#include "coreg/core/error.hpp"
#include "coreg/io/json_fields.hpp"
#include "coreg/io/output_file.hpp"
#include "coreg/core/pose.hpp"
#include "coreg/io/text_table.hpp"
#include "coreg/io/transform_file.hpp"
#include "coreg/jobs/messages.hpp"
#include "coreg/registration/geometry.hpp"

#ifndef COREG_VERSION
#define COREG_VERSION "unknown"
#endif

namespace coreg::cli {
namespace {

const char* kColumnsHelp =
    "three columns holding x,y,z: header names or 1-based indices, e.g. 'x,y,z' or '2,3,4' "
    "(default: the columns named x, y, z, or ending in _x, _y, _z; without a header 3 fields "
    "x,y,z or 4 fields id,x,y,z)";
const char* kIdHelp =
    "the column holding point ids: header name or 1-based index; 'none' reads no ids (default: a "
    "column named id, point, name or point_id; column 1 of a 4-field file without header)";
const char* kUnitHelp = "unit of the coordinates in the file: mm or m (converted to mm on reading)";
const char* kDelimHelp = "field delimiter: auto, comma, semicolon, tab or space (runs of blanks)";
const char* kDecimalHelp =
    "decimal separator: auto (a field with ',' and no '.' reads as decimal comma unless ',' "
    "delimits), point or comma";
const char* kHeaderHelp =
    "whether the first non-comment line is a header: auto (when none of its fields is a number), "
    "yes or no";

void add_format(CLI::App& cmd, FormatFlags& f, const std::string& prefix, const std::string& group,
                const std::string& which) {
  const FlagGroup in_group(cmd, group);
  auto help = [&](const char* h) {
    return which.empty() ? std::string(h) : std::string(h) + "; for " + which + " only";
  };
  cmd.add_option("--" + prefix + "columns", f.columns, help(kColumnsHelp));
  cmd.add_option("--" + prefix + "id-column", f.id_column, help(kIdHelp));
  cmd.add_option("--" + prefix + "unit", f.unit,
                 help(kUnitHelp) + (which.empty() ? " (default: mm)" : ""))
      ->check(CLI::IsMember({"mm", "m"}));
  cmd.add_option("--" + prefix + "delimiter", f.delimiter,
                 help(kDelimHelp) + (which.empty() ? " (default: auto)" : ""))
      ->check(CLI::IsMember({"auto", "comma", "semicolon", "tab", "space"}));
  cmd.add_option("--" + prefix + "decimal", f.decimal, help(kDecimalHelp))
      ->check(CLI::IsMember({"auto", "point", "comma"}));
  cmd.add_option("--" + prefix + "header", f.header, help(kHeaderHelp))
      ->check(CLI::IsMember({"auto", "yes", "no"}));
}

}  // namespace

TextFormat text_format(const FormatFlags& f) {
  TextFormat t;
  const std::string& d = f.delimiter;
  t.delimiter = d == "comma"       ? ','
                : d == "semicolon" ? ';'
                : d == "tab"       ? '\t'
                : d == "space"     ? ' '
                                   : 0;
  t.decimal = f.decimal == "point"   ? Decimal::Point
              : f.decimal == "comma" ? Decimal::Comma
                                     : Decimal::Auto;
  t.header = f.header == "yes"  ? HeaderMode::Yes
             : f.header == "no" ? HeaderMode::No
                                : HeaderMode::Auto;
  return t;
}

void FormatOptions::add_to(CLI::App& cmd, const std::vector<std::string>& file_flags,
                           bool positional) {
  add_format(cmd, all, "", "File format (every input file)", "");
  for (const auto& f : file_flags) {
    std::string name = "--" + f;
    if (positional) {
      name = f;
      for (char& ch : name) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
    }
    add_format(cmd, per_file[f], f + "-", "File format of " + name, name);
  }
}

PointReadOptions FormatOptions::for_file(const std::string& file_flag) const {
  const FormatFlags* own = per_file.count(file_flag) ? &per_file.at(file_flag) : nullptr;
  auto pick = [&](std::string FormatFlags::*m) -> std::string {
    if (own && !(own->*m).empty()) return own->*m;
    return all.*m;
  };
  PointReadOptions o;
  const std::string cols = pick(&FormatFlags::columns);
  if (!cols.empty()) o.columns = split_list(cols);
  o.id_column = pick(&FormatFlags::id_column);
  const std::string unit = pick(&FormatFlags::unit);
  o.unit_to_mm = unit_factor(unit.empty() ? "mm" : unit, "--unit");
  o.unit_given = !unit.empty();
  FormatFlags text;
  text.delimiter = pick(&FormatFlags::delimiter);
  text.decimal = pick(&FormatFlags::decimal);
  text.header = pick(&FormatFlags::header);
  o.text = text_format(text);
  return o;
}

void PairOptions::add_to(CLI::App& cmd) {
  const FlagGroup in_group(cmd, "Pairing");
  cmd.add_option("--pair-by", pair_by,
                 "how points of the two files are paired: id (the same point id in both files) or "
                 "order (row i with row i; only when the files have no ids)")
      ->check(CLI::IsMember({"id", "order"}));
  cmd.add_flag("--allow-unpaired", allow_unpaired,
               "skip ids that are in one file only (they are listed in the result) instead of "
               "stopping with an error");
  cmd.add_option("--max-scale-difference", max_scale_difference,
                 "the paired sets must have one scale: a similarity fit's scale beyond 1 +- this "
                 "share stops with exit 2 (the files' units differ, or the points are paired "
                 "wrongly)")
      ->check(CLI::Range(0.0, 1.0));
}

PairBy PairOptions::by() const {
  return pair_by == "order" ? PairBy::Order : PairBy::Id;
}

void BaseOptions::add_to(CLI::App& cmd) {
  const FlagGroup in_group(cmd,
                           "Frames (transform files: coreg JSON, 4x4 text, or KUKA X Y Z A B C)");
  cmd.add_option("--frame", frame,
                 "frame of the measured positions: S (laser tracker) or B_T (already in the tool "
                 "robot's base frame)")
      ->check(CLI::IsMember({"S", "B_T"}));
  add_input(cmd, "--tool-base", tool_base, "S_T_B_T: the tool robot's base in the tracker frame");
  add_input(cmd, "--workpiece-base", workpiece_base,
            "S_T_B_W: the workpiece robot's base in the tracker frame (with --tool-base, "
            "Eq. 7 gives B_T_T_B_W)");
  add_input(cmd, "--base", base,
            "B_T_T_B_W: the workpiece robot's base in the tool robot's base frame");
}

BaseInputs BaseOptions::read() const {
  BaseInputs b;
  b.frame = frame == "B_T" ? MeasuredFrame::B_T : MeasuredFrame::S;
  if (!tool_base.empty()) b.S_T_B_T = read_transform(tool_base);
  if (!workpiece_base.empty()) b.S_T_B_W = read_transform(workpiece_base);
  if (!base.empty()) b.B_T_T_B_W = read_transform(base);
  return b;
}

void MethodOptions::add_to(CLI::App& cmd, const std::string& default_method, const std::string& g) {
  const FlagGroup in_group(cmd, g);
  method = default_method;
  cmd.add_option(
         "--method", method,
         "how the rigid transform is estimated from the pairs: kabsch (coreg's closed form: one "
         "pass in double precision, 3x3 SVD; the fastest), or through PCL: svd "
         "(TransformationEstimationSVD, closed form), dq (TransformationEstimationDualQuaternion, "
         "closed form), lm (TransformationEstimationLM, Levenberg-Marquardt, local, >= 6 pairs), "
         "icp "
         "(IterativeClosestPoint: nearest-neighbour correspondences, ids not used, as in the "
         "paper)")
      ->check(CLI::IsMember({"kabsch", "svd", "dq", "lm", "icp"}));
  cmd.add_option(
      "--reject", reject,
      "outlier rejection through PCL's rejectors: none; distance:<mm> (residual above the "
      "threshold, CorrespondenceRejectorDistance); median:<factor> (residual above factor x "
      "the median residual, CorrespondenceRejectorMedianDistance); ransac:<mm> (outside the "
      "RANSAC consensus with this inlier threshold, CorrespondenceRejectorSampleConsensus); "
      "trimmed:<ratio> (keep the best ratio of pairs, CorrespondenceRejectorTrimmed). "
      "distance, median and trimmed fit, reject and refit until the rejected set is stable");
  auto& icp = settings.icp;
  cmd.add_option("--max-iterations", icp.max_iterations, "icp: iteration cap");
  cmd.add_option("--max-correspondence-distance", icp.max_correspondence_distance_mm,
                 "icp: nearest neighbours farther than this (mm) are not correspondences (default: "
                 "no limit)");
  cmd.add_option("--translation-epsilon", icp.translation_epsilon_mm,
                 "icp: converged when an iteration moves the points by less than this (mm) ...");
  cmd.add_option("--rotation-epsilon", icp.rotation_epsilon_deg,
                 "icp: ... and turns them by less than this (deg)");
  cmd.add_option("--ransac-iterations", rejector.ransac_iterations,
                 "ransac: number of random 3-pair samples");
  cmd.add_option("--max-rounds", settings.rejection.max_rounds,
                 "distance, median, trimmed: cap on fit-reject rounds");
  add_min_kept(cmd, settings.rejection, g);
}

FlagGroup::FlagGroup(CLI::App& cmd, const std::string& group)
    : cmd_(cmd), previous_(cmd.option_defaults()->get_group()) {
  cmd.option_defaults()->group(group);
}

FlagGroup::~FlagGroup() {
  cmd_.option_defaults()->group(previous_);
}

CLI::Option* add_input(CLI::App& cmd, const std::string& name, std::string& file,
                       const std::string& help) {
  return cmd.add_option(name, file, help)->check(CLI::ExistingFile);
}

CLI::Validator positive_number() {
  return CLI::Validator(
      [](std::string& v) -> std::string {
        try {
          std::size_t used = 0;
          const double x = std::stod(v, &used);
          if (used == v.size() && std::isfinite(x) && x > 0) return "";
        } catch (const std::exception&) {
        }
        return "must be a finite number > 0, got '" + v.substr(0, 80) + "'";
      },
      "POSITIVE");
}

void add_min_kept(CLI::App& cmd, RejectionSettings& r, const std::string& group) {
  const FlagGroup in_group(cmd, group);
  cmd.add_option("--min-kept", r.min_kept_fraction,
                 "the floor under rejection: a rejector that keeps fewer than this share of the "
                 "pairs (or fewer than the estimator needs: 3, lm 6) gives no result (exit 3)")
      ->check(CLI::Range(0.0, 1.0));
}

void PosednessOptions::add_to(CLI::App& cmd) {
  const FlagGroup in_group(cmd, "Posedness (when the data determine the fit; docs/cli.md)");
  cmd.add_option("--max-rotation-uncertainty", policy.max_rotation_deg,
                 "the largest standard uncertainty (1 sigma, deg) of the fitted rotation about "
                 "its worst-determined axis, from the fit's covariance; beyond it the fit is "
                 "ill-conditioned: no result (exit 3)")
      ->check(positive_number());
  cmd.add_option("--max-translation-uncertainty", policy.max_translation,
                 "the largest standard uncertainty (1 sigma, mm) of the fitted translation at the "
                 "points' centroid (default: 1 % of the points' RMS extent along their principal "
                 "axis)")
      ->check(positive_number());
  cmd.add_flag("--allow-ill-conditioned", policy.allow_ill_conditioned,
               "give an ill-conditioned fit anyway: a warning on stderr and \"ill_conditioned\": "
               "true in the JSON; apply and simulate refuse such a compensation unless given "
               "this flag too");
}

std::string cli_text(const std::string& message) {
  static const std::map<std::string, std::string> flags = {
      {"allow_ill_conditioned", "--allow-ill-conditioned"},
      {"allow_unpaired", "--allow-unpaired"},
      {"angle_column", "--angle-column"},
      {"fold_by", "--fold-by"},
      {"folds", "--folds"},
      {"id_column", "--id-column"},
      {"initial", "--initial"},
      {"joint_columns", "--joint-columns"},
      {"joint_unit", "--joint-unit"},
      {"max_correspondence_distance", "--max-correspondence-distance"},
      {"max_scale_difference", "--max-scale-difference"},
      {"measured_unit", "--measured-unit"},
      {"min_inlier_fraction", "--min-inlier-fraction"},
      {"min_kept", "--min-kept"},
      {"model", "--model"},
      {"pair_by", "--pair-by"},
      {"prior", "--prior"},
      {"refit", "--refit"},
      {"rotation_epsilon", "--rotation-epsilon"},
      {"translation_epsilon", "--translation-epsilon"},
      {"unit", "--unit"},
      {"robot", "--robot"},
      {"joint", "--joint"},
      {"temperature_column", "--temperature-column"},
      {"voxel", "--voxel"},
      {"view", "--view"},
      {"methods", "--methods"},
      {"seeds", "--seeds"},
      {"noise", "--noise"},
      {"outliers", "--outliers"},
      {"outlier_distance", "--outlier-distance"},
      {"initial_error", "--initial-error"},
      {"component", "--component"},
  };
  return name_settings(message, flags);
}

void refuse_unused(const CLI::App& cmd, const std::vector<std::string>& flags,
                   const std::string& why) {
  for (const auto& f : flags) {
    const CLI::Option* opt = cmd.get_option_no_throw(f);
    if (!opt) throw std::logic_error("refuse_unused: " + cmd.get_name() + " has no flag " + f);
    if (opt->count() > 0) throw InputError(f + ": has no effect " + why);
  }
}

void refuse_unused_estimation(const CLI::App& cmd, const EstimationSettings& es) {
  if (es.method != Method::Icp)
    refuse_unused(cmd,
                  {"--max-iterations", "--max-correspondence-distance", "--translation-epsilon",
                   "--rotation-epsilon"},
                  "with --method " + method_name(es.method) + ": it sets --method icp");
  const Rejector* rule = es.rejection.rule.get();
  if (!rule || rule->pcl().kind != PclRejection::Ransac)
    refuse_unused(cmd, {"--ransac-iterations"}, "without --reject ransac:<mm>");
  if (!rule || rule->one_shot())
    refuse_unused(cmd, {"--max-rounds"},
                  "without a --reject that runs in fit-reject rounds (distance, median, trimmed)");
  if (!rule) refuse_unused(cmd, {"--min-kept"}, "without --reject");
}

EstimationSettings MethodOptions::read() const {
  EstimationSettings s = settings;
  s.method = parse_method(method);
  s.rejection.rule = parse_rejection(reject, rejector).rule;
  s.icp.validate();
  s.rejection.validate();
  return s;
}

std::string& command_line() {
  static std::string s;
  return s;
}

void write_output(const std::string& path, const std::function<void(std::ostream&)>& write) {
  if (path != "-") return write_file_atomic(path, write);
  write(std::cout);
  std::cout.flush();
  if (!std::cout) throw InputError("-: cannot write to standard output");
}

std::ostream& table_stream(const std::vector<std::string>& outputs) {
  for (const auto& o : outputs)
    if (o == "-") return std::cerr;
  return std::cout;
}

void refuse_stdout(const std::string& path, const std::string& flag, const std::string& what) {
  if (path == "-") throw InputError(flag + " -: writes " + what + ", not to standard output");
}

void write_json(const std::string& path, nlohmann::json j) {
  j["coreg_version"] = COREG_VERSION;
  j["command"] = command_line();
  require_finite(j, path == "-" ? "the JSON result" : path);
  if (path == "-") {
    std::cout << j.dump(2) << '\n';
    return;
  }
  write_file_atomic(path, [&](std::ostream& out) { out << j.dump(2) << '\n'; });
}

}  // namespace coreg::cli

namespace coreg::cli {

const char* const kCellHelp =
    "the measurement cell: a cell file (JSON, see docs/cli.md) or a preset name (paper)";

Progress::Progress(std::string what) : what_(std::move(what)), tty_(isatty(fileno(stderr)) != 0) {}

Progress::~Progress() {
  if (tty_ && shown_ >= 0) std::cerr << "\r\033[K" << std::flush;
}

void Progress::operator()(std::size_t done, std::size_t total) {
  if (!tty_ || total == 0) return;
  const int pct = static_cast<int>(100 * done / total);
  if (pct == shown_) return;
  shown_ = pct;
  std::cerr << "\r" << what_ << ": " << pct << " % (" << done << "/" << total << ")" << std::flush;
}

}  // namespace coreg::cli
