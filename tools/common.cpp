#include "common.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "coreg/core/error.hpp"
#include "coreg/io/json_fields.hpp"
#include "coreg/io/output_file.hpp"
#include "coreg/io/text_table.hpp"
#include "coreg/io/transform_file.hpp"
#include "coreg/jobs/messages.hpp"
#include "coreg/jobs/parameters.hpp"

#ifndef COREG_VERSION
#define COREG_VERSION "unknown"
#endif

namespace coreg::cli {
namespace {

// The format flags of every file (`prefix` empty) or of one (prefix "tool-", which "--tool").
void add_format(CLI::App& cmd, FormatFlags& f, const std::string& prefix, const std::string& group,
                const std::string& which) {
  const FlagGroup in_group(cmd, group);
  auto add = [&](const std::string& name, std::string& value, const std::string& default_) {
    std::string help = parameter_text("format." + name);
    help += which.empty() ? default_ : "; for " + which + " only";
    std::string flag = prefix + name;
    std::replace(flag.begin(), flag.end(), '_', '-');
    return cmd.add_option("--" + flag, value, help);
  };
  add("columns", f.columns, "");
  add("id_column", f.id_column, "");
  add("unit", f.unit, " (default: mm)")->check(CLI::IsMember({"mm", "m"}));
  add("delimiter", f.delimiter, " (default: auto)")
      ->check(CLI::IsMember({"auto", "comma", "semicolon", "tab", "space"}));
  add("decimal", f.decimal, "")->check(CLI::IsMember({"auto", "point", "comma"}));
  add("header", f.header, "")->check(CLI::IsMember({"auto", "yes", "no"}));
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
  add_parameter(cmd, "pairing.pair_by", pair_by)->check(CLI::IsMember({"id", "order"}));
  add_parameter(cmd, "pairing.allow_unpaired", allow_unpaired);
  add_parameter(cmd, "pairing.max_scale_difference", max_scale_difference)
      ->check(CLI::Range(0.0, 1.0));
}

PairBy PairOptions::by() const {
  return pair_by == "order" ? PairBy::Order : PairBy::Id;
}

void BaseOptions::add_to(CLI::App& cmd) {
  const FlagGroup in_group(cmd,
                           "Frames (transform files: coreg JSON, 4x4 text, or KUKA X Y Z A B C)");
  add_parameter(cmd, "bases.frame", frame)->check(CLI::IsMember({"S", "B_T"}));
  add_input(cmd, "bases.tool_base", tool_base);
  add_input(cmd, "bases.workpiece_base", workpiece_base);
  add_input(cmd, "bases.base", base);
}

BaseInputs BaseOptions::read() const {
  BaseInputs b;
  b.frame = frame == "B_T" ? MeasuredFrame::B_T : MeasuredFrame::S;
  if (!tool_base.empty()) b.S_T_B_T = read_transform(tool_base);
  if (!workpiece_base.empty()) b.S_T_B_W = read_transform(workpiece_base);
  if (!base.empty()) b.B_T_T_B_W = read_transform(base);
  return b;
}

void MethodOptions::add_to(CLI::App& cmd, const std::string& g) {
  const FlagGroup in_group(cmd, g);
  add_parameter(cmd, "estimation.method", method)
      ->check(CLI::IsMember({"kabsch", "svd", "dq", "lm", "icp"}));
  add_parameter(cmd, "estimation.reject", reject);
  add_parameter(cmd, "estimation.robust", robust);
  add_parameter(cmd, "estimation.robust_iterations", settings.robust.max_iterations);
  auto& icp = settings.icp;
  add_parameter(cmd, "estimation.max_iterations", icp.max_iterations);
  add_parameter(cmd, "estimation.max_correspondence_distance", icp.max_correspondence_distance_mm);
  add_parameter(cmd, "estimation.translation_epsilon", icp.translation_epsilon_mm);
  add_parameter(cmd, "estimation.rotation_epsilon", icp.rotation_epsilon_deg);
  add_parameter(cmd, "estimation.ransac_iterations", rejector.ransac_iterations);
  add_parameter(cmd, "estimation.max_rounds", settings.rejection.max_rounds);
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

std::pair<double, double> two_numbers(const std::string& spec, char sep, const std::string& flag,
                                      const std::pair<std::string, std::string>& names,
                                      const std::string& note) {
  const auto at = spec.find(sep);
  if (at == std::string::npos || spec.find(sep, at + 1) != std::string::npos)
    throw InputError(flag + " '" + spec + "': expected " + names.first + sep + names.second + note);
  const TextFormat f;
  return {parse_number(spec.substr(0, at), f, flag, 0, names.first),
          parse_number(spec.substr(at + 1), f, flag, 0, names.second)};
}

void add_min_kept(CLI::App& cmd, RejectionSettings& r, const std::string& group) {
  const FlagGroup in_group(cmd, group);
  add_parameter(cmd, "rejection.min_kept", r.min_kept_fraction)->check(CLI::Range(0.0, 1.0));
}

void PosednessOptions::add_to(CLI::App& cmd) {
  const FlagGroup in_group(cmd, "Posedness (when the data determine the fit; docs/cli.md)");
  add_parameter(cmd, "posedness.max_rotation_uncertainty", policy.max_rotation_deg)
      ->check(positive_number());
  add_parameter(cmd, "posedness.max_translation_uncertainty", policy.max_translation)
      ->check(positive_number());
  add_parameter(cmd, "posedness.allow_ill_conditioned", policy.allow_ill_conditioned);
}

std::string cli_text(const std::string& message) {
  return name_parameters(message, [](const std::string& name) { return flag_name(name); });
}

std::string flag_name(const std::string& name) {
  if (name == "output") return "-o";
  std::string flag = "--" + name;
  std::replace(flag.begin(), flag.end(), '_', '-');
  return flag;
}

std::string parameter_flags(const std::string& key) {
  const std::string name = parameter_name(key);
  return name == "output" ? "-o,--output" : flag_name(name);
}

std::string parameter_text(const std::string& key) {
  return cli_text(parameter_help(key));
}

std::string job_text(const std::string& job) {
  return cli_text(job_help(job));
}

CLI::Option* add_input(CLI::App& cmd, const std::string& key, std::string& file) {
  return add_input(cmd, parameter_flags(key), file, parameter_text(key));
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
  if (!rule && !es.robust.active())
    refuse_unused(cmd, {"--min-kept"}, "without --reject or --robust");
  if (!es.robust.active()) refuse_unused(cmd, {"--robust-iterations"}, "without --robust");
}

EstimationSettings MethodOptions::read() const {
  EstimationSettings s = settings;
  s.method = parse_method(method);
  s.rejection.rule = parse_rejection(reject, rejector).rule;
  const int iterations = s.robust.max_iterations;
  s.robust = parse_robust(robust);
  s.robust.max_iterations = iterations;
  s.validate();
  return s;
}

std::string& command_line() {
  static std::string s;
  return s;
}

void write_output(const std::string& path, const std::function<void(std::ostream&)>& write) {
  if (path == "-") return write_stdout(write);
  write_file_atomic(path, write);
}

std::ostream& table_stream(const std::vector<std::string>& outputs) {
  for (const auto& o : outputs)
    if (is_stdout(o)) return std::cerr;
  return std::cout;
}

void refuse_stdout(const std::string& path, const std::string& flag, const std::string& what) {
  if (is_stdout(path))
    throw InputError(flag + " " + path + ": writes " + what + ", not to standard output");
}

void write_json(const std::string& path, nlohmann::json j) {
  j["coreg_version"] = COREG_VERSION;
  j["command"] = command_line();
  require_finite(j, path == "-" ? "the JSON result" : path);
  write_output(path, [&](std::ostream& out) { out << j.dump(2) << '\n'; });
}

}  // namespace coreg::cli
