#include "coreg/jobs/kinematics.hpp"

#include <fstream>
#include <iomanip>
#include <map>
#include <sstream>

#include "coreg/core/error.hpp"
#include "coreg/core/warnings.hpp"
#include "coreg/io/bounds.hpp"
#include "coreg/io/json_fields.hpp"
#include "coreg/io/point_file.hpp"
#include "coreg/io/text_table.hpp"
#include "coreg/io/transform_file.hpp"
#include "coreg/jobs/messages.hpp"

namespace coreg {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

struct Columns {
  std::vector<std::size_t> joints, fold;
  std::size_t id = 0, temperature = 0;
};

Columns resolve_columns(const TextTable& t, const SampleFiles& f) {
  Columns c;
  if (f.joint_columns.size() != 6)
    throw InputError("{joint_columns}: expected 6 columns A1..A6, got " +
                     std::to_string(f.joint_columns.size()));
  for (const auto& name : f.joint_columns)
    c.joints.push_back(resolve_column(t, name, "{joint_columns}"));
  for (const auto& name : f.fold_by) c.fold.push_back(resolve_column(t, name, "{fold_by}"));
  if (!f.id_column.empty()) c.id = resolve_column(t, f.id_column, "{id_column}");
  if (!f.temperature_column.empty())
    c.temperature = resolve_column(t, f.temperature_column, "{temperature_column}");
  return c;
}

const std::string& field(const SampleFiles& f, const TextRow& r, std::size_t c,
                         const std::string& name) {
  if (c >= r.fields.size()) throw InputError(f.joints, r.line, name, "missing");
  return r.fields[c];
}

}  // namespace

KinematicSamples read_kinematic_samples(const SampleFiles& f) {
  TextFormat fmt;
  const TextTable t = read_text_table(f.joints, fmt);
  fmt.delimiter = t.delimiter;
  if (f.joint_unit != "rad" && f.joint_unit != "deg")
    throw InputError("{joint_unit}: '" + f.joint_unit + "' is neither deg nor rad");
  const double to_deg = f.joint_unit == "rad" ? 1 / kDeg : 1.0;
  const Columns col = resolve_columns(t, f);
  PointReadOptions po;
  po.columns = f.measured_columns;
  po.id_column = f.id_column.empty() ? "none" : f.id_column;
  po.unit_to_mm = unit_factor(f.measured_unit, "{measured_unit}");
  const PointSet m = read_points(f.measured, po);
  std::map<std::string, Eigen::Index, std::less<>> by_id;
  if (!f.id_column.empty())
    for (Eigen::Index i = 0; i < m.xyz.cols(); ++i)
      by_id.emplace(std::string(m.ids[static_cast<std::size_t>(i)]), i);
  else if (static_cast<std::size_t>(m.xyz.cols()) != t.rows.size())
    throw InputError(f.joints + " holds " + std::to_string(t.rows.size()) + " rows and " +
                     f.measured + " " + std::to_string(m.xyz.cols()) +
                     " points: without {id_column} they are paired by order");
  KinematicSamples s;
  s.p.resize(3, static_cast<Eigen::Index>(t.rows.size()));
  std::map<std::string, std::size_t> groups;
  for (std::size_t i = 0; i < t.rows.size(); ++i) {
    const TextRow& r = t.rows[i];
    // The measured point of this row (by id, or the row's own by order).
    Eigen::Index at = static_cast<Eigen::Index>(i);
    if (!f.id_column.empty()) {
      const std::string& id = field(f, r, col.id, f.id_column);
      const auto it = by_id.find(id);
      if (it == by_id.end()) {
        if (!f.allow_unpaired)
          throw InputError(f.joints, r.line, f.id_column,
                           "id " + quote_text(id) + " is not in " + f.measured +
                               "; {allow_unpaired} leaves such rows out");
        s.skipped.push_back(id);
        continue;
      }
      at = it->second;
      by_id.erase(it);
    }
    Joints q;
    for (int k = 0; k < 6; ++k) {
      const std::string& name = f.joint_columns[static_cast<std::size_t>(k)];
      q[k] = within(parse_number(field(f, r, col.joints[static_cast<std::size_t>(k)], name), fmt,
                                 f.joints, r.line, name) *
                        to_deg,
                    kMaxJointDeg, "deg", "joint value", f.joints, r.line, name);
    }
    if (!f.temperature_column.empty())
      s.temperature.push_back(parse_number(field(f, r, col.temperature, f.temperature_column), fmt,
                                           f.joints, r.line, f.temperature_column));
    s.p.col(static_cast<Eigen::Index>(s.q.size())) = m.xyz.col(at);
    s.q.push_back(q);
    std::string key;
    for (const std::size_t c : col.fold) key += field(f, r, c, "{fold_by} column") + '\x1f';
    if (col.fold.empty()) key = std::to_string(i);
    s.group.push_back(groups.emplace(key, groups.size()).first->second);
  }
  s.groups = groups.size();
  s.p.conservativeResize(3, static_cast<Eigen::Index>(s.q.size()));
  for (const auto& id : s.skipped) warn("skipped: " + id + " (not in " + f.measured + ")");
  if (!f.id_column.empty() && !by_id.empty())
    warn(f.measured + ": " + std::to_string(by_id.size()) + " points have no row in " + f.joints +
         " and are not used");
  return s;
}

nlohmann::json residuals_to_json(const ResidualSummary& s) {
  return {{"n", s.n}, {"mean", s.mean}, {"rms", s.rms}, {"max", s.max}};
}

std::string residuals_line(const std::string& what, const ResidualSummary& s) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(4) << what << ": mean " << s.mean << " mm, rms " << s.rms
    << " mm, max " << s.max << " mm (" << s.n << " points)\n";
  return o.str();
}

nlohmann::json calibration_to_json(const KinematicCalibration& c) {
  nlohmann::json cal;
  cal["S_T_B"] = transform_to_json(c.S_T_B);
  cal["tool_mm"] = {c.tool.x(), c.tool.y(), c.tool.z()};
  cal["n_free"] = c.n_free;
  cal["condition_number"] = c.condition_number;
  if (c.condition_number_with_prior > 0)
    cal["condition_number_with_prior"] = c.condition_number_with_prior;
  cal["sigma_mm"] = c.sigma_mm;
  cal["iterations"] = c.iterations;
  cal["converged"] = c.converged;
  cal["termination"] = c.termination;
  cal["fit"] = {{"points", "fitting"},
                {"nominal", residuals_to_json(c.start)},
                {"calibrated", residuals_to_json(c.fit)}};
  nlohmann::json params = nlohmann::json::array();
  for (const auto& p : c.parameters) {
    nlohmann::json pj = {
        {"name", p.name}, {"unit", p.unit}, {"value", p.value}, {"status", status_name(p.status)}};
    if (p.status == ParameterStatus::Free) {
      pj["uncertainty"] = p.uncertainty;
      if (p.prior_sigma > 0) {
        pj["prior_sigma"] = p.prior_sigma;
        pj["determined_by"] = p.by_data ? "data" : "prior";
      }
    }
    if (!p.why.empty()) pj["why"] = p.why;
    params.push_back(pj);
  }
  cal["parameters"] = params;
  return cal;
}

namespace {

// The held-out figures on the job's folds: base + offset, geometry alone (beside compliance or
// temperature), and the calibration as fitted.
nlohmann::json held_out_json(const CalibrateKinematicsJob& job, const KinematicSettings& ks,
                             std::ostringstream& text) {
  const KinematicSamples& s = job.samples;
  const std::vector<double>* temps = ks.thermal ? &s.temperature : nullptr;
  KinematicSettings base = ks;
  base.model = KinematicModel::Base;
  base.compliance = base.thermal = false;
  const KinematicCrossValidation rigid =
      cross_validate_kinematics(job.nominal, s.q, s.p, s.group, job.folds, job.seed, base);
  text << residuals_line("held-out points, base + offset", rigid.held_out);
  nlohmann::json h = {{"points", "held-out"},
                      {"folds", job.folds},
                      {"seed", job.seed},
                      {"groups", s.groups},
                      {"base_only", residuals_to_json(rigid.held_out)}};
  bool converged = rigid.all_converged;
  const bool geometric = ks.model != KinematicModel::Base;
  if (geometric && (ks.compliance || ks.thermal)) {
    KinematicSettings geo = ks;
    geo.compliance = geo.thermal = false;
    const KinematicCrossValidation g =
        cross_validate_kinematics(job.nominal, s.q, s.p, s.group, job.folds, job.seed, geo);
    text << residuals_line("held-out points, geometric parameters only", g.held_out);
    h["geometric"] = residuals_to_json(g.held_out);
    converged = converged && g.all_converged;
  }
  if (geometric) {
    const KinematicCrossValidation full =
        cross_validate_kinematics(job.nominal, s.q, s.p, s.group, job.folds, job.seed, ks, temps);
    text << residuals_line("held-out points, calibrated", full.held_out);
    h["full"] = residuals_to_json(full.held_out);
    converged = converged && full.all_converged;
  }
  h["all_converged"] = converged;
  if (!converged) text << "warning: a fold's solver stopped before converging\n";
  return h;
}

// --model auto: each nested model on the job's folds, the lowest held-out mean kept.
nlohmann::json select_model(const CalibrateKinematicsJob& job, KinematicSettings& ks,
                            std::ostringstream& text) {
  const KinematicSamples& s = job.samples;
  const KinematicModelChoice ch =
      select_kinematic_model(job.nominal, s.q, s.p, s.group, job.folds, job.seed, ks,
                             ks.thermal ? &s.temperature : nullptr);
  nlohmann::json selection = nlohmann::json::array();
  for (std::size_t k = 0; k < ch.models.size(); ++k) {
    text << residuals_line("held-out points, model " + kinematic_model_name(ch.models[k]) +
                               (k == ch.chosen ? " (chosen)" : ""),
                           ch.held_out[k].held_out);
    selection.push_back({{"model", kinematic_model_name(ch.models[k])},
                         {"held_out", residuals_to_json(ch.held_out[k].held_out)},
                         {"chosen", k == ch.chosen}});
  }
  ks.model = ch.models[ch.chosen];
  if (ks.model == KinematicModel::Base) ks.compliance = ks.thermal = false;
  return selection;
}

void summarize(const CalibrateKinematicsJob& job, const KinematicSettings& ks,
               const KinematicCalibration& c, std::ostringstream& text) {
  text << "calibrate kinematics: " << job.samples.q.size() << " samples, " << c.n_free
       << " free parameters (model " << kinematic_model_name(ks.model) << ", prior "
       << (ks.prior.enabled ? job.prior_name : "none") << "), condition number " << std::fixed
       << std::setprecision(1) << c.condition_number << ", " << c.iterations << " iterations\n";
  if (!c.converged)
    text << "warning: the solver stopped before converging: " << c.termination << "\n";
  for (const std::string& w : calibration_warnings(c)) text << "warning: " << w << "\n";
  text << residuals_line("fitting points, nominal model (base and offset fitted)", c.start);
  text << residuals_line("fitting points, calibrated", c.fit);
  std::string names;
  for (const KinematicParameter& p : c.parameters)
    if (p.status == ParameterStatus::Free && !p.by_data)
      names += (names.empty() ? "" : ", ") + p.name;
  if (!names.empty())
    text << "determined by the prior (the data do not fix them; they stay near nominal): " << names
         << "\n";
}

}  // namespace

KinematicsReport run_calibrate_kinematics(const CalibrateKinematicsJob& job) {
  if (job.automatic && job.folds < 2)
    throw InputError("{model} auto: chooses by held-out error, so it needs {folds} (2 or more)");
  KinematicSettings ks = job.settings;
  if (ks.model == KinematicModel::Base && (ks.compliance || ks.thermal))
    throw InputError("{model} base: compliance and temperature terms need a larger model");
  const KinematicSamples& s = job.samples;
  std::ostringstream text;
  nlohmann::json selection;
  if (job.automatic) selection = select_model(job, ks, text);
  KinematicsReport rep;
  rep.calibration =
      calibrate_kinematics(job.nominal, s.q, s.p, ks, ks.thermal ? &s.temperature : nullptr);
  const KinematicCalibration& c = rep.calibration;
  summarize(job, ks, c, text);
  const std::string model = kinematic_model_name(ks.model);
  nlohmann::json cal = calibration_to_json(c);
  cal["what"] =
      "kinematic calibration by coreg calibrate kinematics (" + model + " model); residuals in mm";
  cal["model"] = model;
  if (job.automatic) cal["model_selection"] = selection;
  cal["prior"] = ks.prior.enabled ? nlohmann::json{{"length_mm", ks.prior.length_mm},
                                                   {"angle_deg", ks.prior.angle_deg},
                                                   {"joint_offset_deg", ks.prior.joint_offset_deg},
                                                   {"tool_mm", ks.prior.tool_mm}}
                                  : nlohmann::json("none");
  cal["nominal_robot"] = job.nominal_name;
  cal["nominal_model"] = robot_to_json(job.nominal);
  cal["samples"] = s.q.size();
  cal["redundancy_tolerance"] = ks.redundancy_tolerance;
  cal["terms"] = {{"geometric", ks.model != KinematicModel::Base},
                  {"compliance", ks.compliance},
                  {"thermal", ks.thermal}};
  if (ks.thermal) {
    cal["temperature_column"] = job.temperature_column;
    cal["reference_temperature"] = c.reference_temperature;
  }
  if (job.folds > 0) cal["held_out"] = held_out_json(job, ks, text);
  cal["coreg_version"] = coreg_version();
  rep.section = cal;
  rep.robot = robot_to_json(c.robot);
  rep.robot["name"] = job.nominal.name + "-calibrated";
  rep.robot["calibration"] = cal;
  rep.robot["coreg_version"] = coreg_version();
  rep.text = text.str();
  require_finite(rep.robot, "the calibration");
  return rep;
}

namespace {

// The model's own base and point offset (the calibration section a calibrated robot file
// carries), and the nominal model it was calibrated from; none for a preset or a plain file.
struct ModelFile {
  RobotModel model, nominal;
  std::optional<Eigen::Isometry3d> S_T_B;
  std::optional<Eigen::Vector3d> tool;
};

ModelFile read_model_file(const std::string& robot, const std::string& nominal) {
  ModelFile f;
  f.model = load_robot(robot);
  f.nominal = f.model;
  if (std::ifstream(robot)) {
    const nlohmann::json j = read_json_file(robot);
    if (j.contains("calibration") && j["calibration"].is_object()) {
      const nlohmann::json& c = j["calibration"];
      if (c.contains("S_T_B"))
        f.S_T_B = transform_from_json(c["S_T_B"], robot + ": calibration.S_T_B");
      if (c.contains("tool_mm")) f.tool = json_vec3(c["tool_mm"], robot + ": calibration.tool_mm");
      if (c.contains("nominal_model"))
        f.nominal = robot_from_json(c["nominal_model"], robot + ": calibration.nominal_model");
    }
  }
  if (!nominal.empty()) f.nominal = load_robot(nominal);
  return f;
}

}  // namespace

ValidationReport run_validate(const ValidateJob& job) {
  ValidationReport rep;
  rep.refit = job.refit;
  rep.robot = job.robot;
  const ModelFile f = read_model_file(job.robot, job.nominal);
  rep.nominal_name = f.nominal.name;
  const Eigen::Vector3d tool = job.tool ? *job.tool : f.tool.value_or(Eigen::Vector3d::Zero());
  if (rep.refit == Refit::None && !f.S_T_B)
    throw InputError("{refit} none: " + job.robot +
                     " has no base of its own (no calibration section): refit it with {refit} "
                     "base or base+offset");
  if (rep.refit == Refit::Base && !f.tool && !job.tool) {
    // A model without a point offset of its own cannot hold one: it is fitted with the base.
    rep.refit = Refit::BaseAndOffset;
    rep.note = " (the model has no point offset of its own: base and offset refit)";
  }
  const KinematicSamples& s = job.samples;
  rep.validation = validate_kinematics(f.model, f.S_T_B.value_or(Eigen::Isometry3d::Identity()),
                                       tool, f.nominal, s.q, s.p, rep.refit);
  rep.samples = s.q.size();
  rep.measured = s.p;
  return rep;
}

std::string ValidationReport::text() const {
  return "calibrate validate: " + robot + " on " + std::to_string(samples) + " samples, refit " +
         refit_name(refit) + note + "\n" + residuals_line("the model", validation.error) +
         residuals_line("the nominal model (base and offset fitted)", validation.nominal);
}

nlohmann::json ValidationReport::to_json() const {
  const KinematicValidation& v = validation;
  return {{"what", "how well a robot model predicts a measurement series; mm"},
          {"model_file", robot},
          {"nominal_model", nominal_name},
          {"refit", refit_name(refit)},
          {"samples", samples},
          {"error", residuals_to_json(v.error)},
          {"S_T_B", transform_to_json(v.S_T_B)},
          {"tool_mm", {v.tool.x(), v.tool.y(), v.tool.z()}},
          {"nominal",
           {{"what", "the nominal geometry, base and offset fitted to these points"},
            {"error", residuals_to_json(v.nominal)}}},
          {"coreg_version", coreg_version()}};
}

void ValidationReport::write_per_point(std::ostream& out) const {
  out << "sample,error_mm,nominal_error_mm\n";
  for (Eigen::Index i = 0; i < measured.cols(); ++i)
    out << i + 1 << ',' << format_number((measured.col(i) - validation.predicted.col(i)).norm())
        << ',' << format_number((measured.col(i) - validation.predicted_nominal.col(i)).norm())
        << '\n';
}

}  // namespace coreg
