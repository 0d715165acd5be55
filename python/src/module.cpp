// The Python module coreg._coreg: point sets, transforms, and the jobs of coreg::jobs, each one
// call that releases the GIL while it works and returns its report (whose to_json() is the
// command's JSON).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <tuple>

#include <cmath>
#include <filesystem>
#include <limits>
#include <sstream>

#include "convert.hpp"
#include "coreg/core/error.hpp"
#include "coreg/core/warnings.hpp"
#include "coreg/io/output_file.hpp"
#include "coreg/io/point_file.hpp"
#include "coreg/io/transform_file.hpp"
#include "coreg/jobs/analyze.hpp"
#include "coreg/jobs/apply.hpp"
#include "coreg/jobs/calibrate.hpp"
#include "coreg/jobs/compare.hpp"
#include "coreg/jobs/compensate.hpp"
#include "coreg/jobs/cooperative.hpp"
#include "coreg/jobs/kinematics.hpp"
#include "coreg/jobs/maps.hpp"
#include "coreg/jobs/messages.hpp"
#include "coreg/jobs/register.hpp"
#include "coreg/jobs/report.hpp"
#include "coreg/jobs/simulate.hpp"
#include "coreg/registration/result_json.hpp"
#include "coreg/robot/kinematics.hpp"
#include "coreg/viz/figures.hpp"

namespace pyb = pybind11;
using namespace pybind11::literals;

namespace coreg::py {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// The library's default estimator, named once there.
const std::string kMethod = method_name(EstimationSettings{}.method);

pyb::object stats(const DeviationStats& s) {
  return to_python(stats_to_json(s));
}

// A report's output, never written over one of the files it was made from (as the command
// checks its outputs against its inputs).
void write_output(const std::string& path, const std::vector<std::string>& inputs,
                  const std::function<void(std::ostream&)>& write) {
  check_output(path, inputs, "path");
  write_file_atomic(path, write);
}

void write_json_file(const std::string& path, nlohmann::json j,
                     const std::vector<std::string>& inputs) {
  j["command"] = "python: coreg";
  write_output(path, inputs, [&](std::ostream& out) { out << j.dump(2) << '\n'; });
}

// The files among a job's arguments (paths, and PointSets read from a file, which have their
// lines), for its report's writers to refuse.
std::vector<std::string> files_of(std::initializer_list<pyb::handle> arguments) {
  std::vector<std::string> files;
  for (const pyb::handle& a : arguments) {
    if (is_path(a)) files.push_back(path_of(a));
    if (pyb::isinstance<PointSet>(a) && !a.cast<const PointSet&>().lines.empty())
      files.push_back(a.cast<const PointSet&>().source);
  }
  return files;
}

// A report with the files it was made from.
template <class Report>
Report made_from(Report r, std::vector<std::string> files) {
  r.inputs = std::move(files);
  return r;
}

PosednessPolicy posedness(double max_rotation_deg, double max_translation, bool allow) {
  PosednessPolicy p;
  p.max_rotation_deg = max_rotation_deg;
  p.max_translation = max_translation;
  p.allow_ill_conditioned = allow;
  p.validate();
  return p;
}

BaseInputs bases(const pyb::object& tool_base, const pyb::object& workpiece_base,
                 const pyb::object& base, const std::string& frame) {
  BaseInputs b;
  if (frame != "S" && frame != "B_T") throw InputError("frame: '" + frame + "' is not S or B_T");
  b.frame = frame == "B_T" ? MeasuredFrame::B_T : MeasuredFrame::S;
  if (!tool_base.is_none()) b.S_T_B_T = to_transform(tool_base, "tool_base");
  if (!workpiece_base.is_none()) b.S_T_B_W = to_transform(workpiece_base, "workpiece_base");
  if (!base.is_none()) b.B_T_T_B_W = to_transform(base, "base");
  return b;
}

PairBy pair_by(const std::string& s) {
  if (s != "id" && s != "order") throw InputError("pair_by: '" + s + "' is not id or order");
  return s == "order" ? PairBy::Order : PairBy::Id;
}

void bind_point_set(pyb::module_& m) {
  pyb::class_<PointSet>(m, "PointSet", "Points in mm with optional ids, as coreg reads them.")
      .def_readonly("unit", &PointSet::unit,
                    "'mm', or '' for a PCD/PLY file read without a unit (its own, not known)")
      .def_property_readonly(
          "xyz", [](const PointSet& p) { return to_array(p.xyz); },
          "(N, 3) float64 array of the coordinates (mm; a copy)")
      .def_property_readonly(
          "ids",
          [](const PointSet& p) {
            std::vector<std::string> v;
            for (std::size_t i = 0; i < p.ids.size(); ++i) v.emplace_back(p.ids[i]);
            return v;
          },
          "the point ids (empty when the file had none)")
      .def_property_readonly("source", [](const PointSet& p) { return p.source; })
      .def_property_readonly("nonfinite_removed",
                             [](const PointSet& p) { return p.nonfinite_removed; })
      .def("__len__", &PointSet::size)
      .def("__repr__", [](const PointSet& p) {
        return "<coreg.PointSet " + std::to_string(p.size()) + " points" +
               (p.has_ids() ? " with ids" : "") + " from " + p.source + ">";
      });
  m.def(
      "read_points",
      [](const std::string& path, std::optional<std::vector<std::string>> columns,
         const std::string& id_column, const std::string& unit, bool drop_nonfinite) {
        PointReadOptions o;
        if (columns) o.columns = *columns;
        o.id_column = id_column;
        o.unit_to_mm = unit_factor(unit.empty() ? "mm" : unit, "unit");
        o.unit_given = !unit.empty();
        o.drop_nonfinite = drop_nonfinite;
        pyb::gil_scoped_release release;
        return read_points(path, o);
      },
      "path"_a, "columns"_a = pyb::none(), "id_column"_a = "", "unit"_a = "",
      "drop_nonfinite"_a = false,
      docstring("Reads a point file (CSV/TSV/';' with decimal commas/blank-separated text, PCD, "
                "PLY) as the "
                "coreg command does: coordinates in mm (unit='m' converts; a header 'x [m]' names "
                "its own "
                "unit), ids where the file has them.",
                {"path", "columns", "id_column", "unit", "drop_nonfinite"}, {"format"},
                {{"path", "a point file: text (CSV, TSV, semicolons, blanks), PCD or PLY"},
                 {"columns",
                  "the three columns holding x, y, z: header names or 1-based indices as strings "
                  "(default: the columns named x, y, z, or ending in _x, _y, _z; without a header "
                  "3 fields x,y,z or 4 fields id,x,y,z)"},
                 {"unit",
                  "unit of the coordinates in the file: mm or m (converted to mm on reading; "
                  "default: mm, or the unit a header names)"},
                 {"drop_nonfinite",
                  "leave out (and count) points with a NaN coordinate, as organised clouds mark "
                  "missing depth"}}));
  m.def(
      "points",
      [](const pyb::object& xyz, std::optional<std::vector<std::string>> ids) {
        PointSet p = to_points(xyz, "xyz", false);
        if (ids) {
          if (ids->size() != p.size())
            throw InputError("ids: " + std::to_string(ids->size()) + " ids for " +
                             std::to_string(p.size()) + " points");
          for (const auto& id : *ids) p.ids.push_back(id);
        }
        return p;
      },
      "xyz"_a, "ids"_a = pyb::none(),
      docstring("A PointSet from an (N, 3) array (mm) and optional ids.", {"xyz", "ids"}, {},
                {{"xyz", "(N, 3) array of coordinates (mm)"},
                 {"ids", "N point ids (strings), for pairing by id"}}));
}

void bind_transforms(pyb::module_& m) {
  m.def(
      "read_transform", [](const std::string& path) { return to_array(read_transform(path)); },
      "path"_a,
      docstring(
          "A transform file (coreg JSON, 4x4 text, KUKA X Y Z A B C) as a 4x4 array (mm).",
          {"path"}, {},
          {{"path", "a transform file: coreg JSON, a 4x4 text matrix, or KUKA X Y Z A B C"}}));
  m.def(
      "write_transform",
      [](const std::string& path, const pyb::object& T) {
        write_json_file(path, transform_to_json(to_transform(T, "T")), files_of({T}));
      },
      "path"_a, "T"_a,
      docstring("Writes a rigid 4x4 transform as coreg's transform JSON (all forms).",
                {"path", "T"}, {},
                {{"path", "the JSON file to write (atomically)"},
                 {"T", "a rigid 4x4 transform (mm), checked rigid"}}));
}

void bind_compensation(pyb::module_& m) {
  pyb::class_<CompensationReport>(m, "CompensationReport",
                                  "coreg compensate's result: C, T_C, Tables 1 and 2.")
      .def_property_readonly(
          "T_C", [](const CompensationReport& r) { return to_array(r.result.T_C); },
          "the compensation in B_W (4x4, mm)")
      .def_property_readonly(
          "C", [](const CompensationReport& r) { return to_array(r.result.fit.T_target_source); },
          "p_W = C p_T in B_T (4x4, mm)")
      .def_property_readonly(
          "B_T_T_B_W_corrected",
          [](const CompensationReport& r) { return to_array(r.result.B_T_T_B_W_corrected); })
      .def_property_readonly(
          "before", [](const CompensationReport& r) { return stats(r.result.before); },
          "Table 1 over every pair (mm)")
      .def_property_readonly(
          "after", [](const CompensationReport& r) { return stats(r.result.after); },
          "Table 2 over the inliers (mm)")
      .def_property_readonly("reduction",
                             [](const CompensationReport& r) { return r.result.reduction; })
      .def_property_readonly(
          "termination",
          [](const CompensationReport& r) { return termination_name(r.result.fit.termination); })
      .def_property_readonly("text", &CompensationReport::text, "the tables as coreg prints them")
      .def(
          "to_json", [](const CompensationReport& r) { return to_python(r.to_json()); },
          "the JSON of coreg compensate --json, as a dict")
      .def(
          "write_json",
          [](const CompensationReport& r, const std::string& path) {
            write_output(path, r.inputs, [&](std::ostream& out) {
              r.write_json(out, true, {{"command", "python: coreg"}});
            });
          },
          "path"_a)
      .def(
          "write_per_point",
          [](const CompensationReport& r, const std::string& path) {
            write_output(path, r.inputs, [&](std::ostream& f) { r.write_per_point(f); });
          },
          "path"_a);
  m.def(
      "compensate",
      [](const pyb::object& tool, const pyb::object& workpiece, const pyb::object& tool_base,
         const pyb::object& workpiece_base, const pyb::object& base, const std::string& frame,
         const std::string& method, const std::string& reject, const std::string& robust,
         int robust_iterations, const std::string& pairing, bool allow_unpaired,
         double max_scale_difference, int bootstrap, std::uint64_t seed, int folds,
         std::uint64_t fold_seed, int max_iterations, double max_correspondence_distance,
         int ransac_iterations, int max_rounds, double min_kept, double max_rotation_uncertainty,
         double max_translation_uncertainty, bool allow_ill_conditioned,
         const pyb::object& tool_sigma, const pyb::object& workpiece_sigma,
         const std::string& tracker_uncertainty) {
        CompensateJob job;
        if (!tool_sigma.is_none()) job.tool_sigma = to_matrix(tool_sigma, "tool_sigma");
        if (!workpiece_sigma.is_none())
          job.workpiece_sigma = to_matrix(workpiece_sigma, "workpiece_sigma");
        if (!tracker_uncertainty.empty())
          job.tracker = parse_tracker_uncertainty(tracker_uncertainty, "tracker_uncertainty");
        std::tie(job.tool, job.workpiece) =
            to_two_points(tool, "tool", workpiece, "workpiece", false);
        job.bases = bases(tool_base, workpiece_base, base, frame);
        job.pair_by = pair_by(pairing);
        job.allow_unpaired = allow_unpaired;
        job.max_scale_difference = max_scale_difference;
        job.estimation.method = parse_method(method);
        job.estimation.icp.max_iterations = max_iterations;
        job.estimation.icp.max_correspondence_distance_mm = max_correspondence_distance;
        RejectorOptions ro;
        ro.ransac_iterations = ransac_iterations;
        job.estimation.rejection = parse_rejection(reject, ro);
        job.estimation.rejection.max_rounds = max_rounds;
        job.estimation.rejection.min_kept_fraction = min_kept;
        job.estimation.robust = parse_robust(robust);
        job.estimation.robust.max_iterations = robust_iterations;
        job.estimation.posedness =
            posedness(max_rotation_uncertainty, max_translation_uncertainty, allow_ill_conditioned);
        job.bootstrap = bootstrap;
        job.seed = seed;
        job.folds = folds;
        job.fold_seed = fold_seed;
        std::vector<std::string> files = files_of({tool, workpiece, tool_base, workpiece_base, base});
        pyb::gil_scoped_release release;
        return made_from(run_compensate(std::move(job)), std::move(files));
      },
      "tool"_a, "workpiece"_a, pyb::kw_only(), "tool_base"_a = pyb::none(),
      "workpiece_base"_a = pyb::none(), "base"_a = pyb::none(), "frame"_a = "S", "method"_a = kMethod,
      "reject"_a = "none", "robust"_a = "none",
      "robust_iterations"_a = RobustSettings().max_iterations, "pair_by"_a = "id",
      "allow_unpaired"_a = false, "max_scale_difference"_a = 0.02, "bootstrap"_a = 200, "seed"_a = 1, "folds"_a = 5,
      "fold_seed"_a = 1, "max_iterations"_a = 100, "max_correspondence_distance"_a = kInf,
      "ransac_iterations"_a = 5000, "max_rounds"_a = 20, "min_kept"_a = 0.5,
      "max_rotation_uncertainty"_a = 1.0, "max_translation_uncertainty"_a = 0.0,
      "allow_ill_conditioned"_a = false, "tool_sigma"_a = pyb::none(),
      "workpiece_sigma"_a = pyb::none(), "tracker_uncertainty"_a = "",
      docstring(
          "coreg compensate: C fitted in B_T with p_W = C p_T from the paired tool and workpiece "
          "measurements (PointSet, path or (N, 3) array in mm), T_C in B_W, Eq. 5, Tables 1 and 2, "
          "T_C's uncertainty (bootstrap resamples, seed) and held-out figures (folds). Bases: "
          "tool_base S_T_B_T, workpiece_base S_T_B_W (or base B_T_T_B_W): paths or 4x4 arrays.",
          {"tool",
           "workpiece",
           "tool_base",
           "workpiece_base",
           "base",
           "frame",
           "method",
           "reject",
           "robust",
           "robust_iterations",
           "pair_by",
           "allow_unpaired",
           "max_scale_difference",
           "bootstrap",
           "seed",
           "folds",
           "fold_seed",
           "max_iterations",
           "max_correspondence_distance",
           "ransac_iterations",
           "max_rounds",
           "min_kept",
           "max_rotation_uncertainty",
           "max_translation_uncertainty",
           "allow_ill_conditioned",
           "tool_sigma",
           "workpiece_sigma",
           "tracker_uncertainty"},
          {"compensate", "bases", "estimation", "pairing", "rejection", "posedness"},
          {{"tool",
            "the tool robot's measured reflector positions: a PointSet, a path or an (N, 3) array "
            "(mm)"},
           {"workpiece", "the workpiece robot's, likewise"},
           {"tool_base",
            "S_T_B_T, the tool robot's base in the tracker frame: a transform file or a 4x4 array "
            "(mm)"},
           {"workpiece_base",
            "S_T_B_W, the workpiece robot's base in the tracker frame (with tool_base, Eq. 7 gives "
            "B_T_T_B_W), likewise"},
           {"base",
            "B_T_T_B_W, the workpiece robot's base in the tool robot's base frame, likewise"},
           {"tool_sigma",
            "each tool point's standard uncertainty per axis: an (N, 3) array in the points' "
            "order (mm, their frame), for a fit weighted by it; None: none"},
           {"workpiece_sigma", "the workpiece points', likewise"}}));
}

// coreg analyze, two robots: Eq. 3/4 and Table 1.
void bind_analysis(pyb::module_& m) {
  pyb::class_<AnalysisReport>(m, "AnalysisReport", "coreg analyze's result (two robots).")
      .def_property_readonly(
          "e", [](const AnalysisReport& r) { return to_array(r.e); },
          "(N, 3) e = p_T - p_W per pair (mm, frame B_T)")
      .def_property_readonly("ids",
                             [](const AnalysisReport& r) {
                               std::vector<std::string> v;
                               for (std::size_t i = 0; i < r.pairs.ids.size(); ++i)
                                 v.emplace_back(r.pairs.ids[i]);
                               return v;
                             })
      .def_property_readonly("stats", [](const AnalysisReport& r) { return stats(r.stats); })
      .def_property_readonly("text", [](const AnalysisReport& r) { return python_text(r.text()); })
      .def("to_json", [](const AnalysisReport& r) { return to_python(r.to_json()); });
  m.def(
      "analyze",
      [](const pyb::object& tool, const pyb::object& workpiece, const pyb::object& tool_base,
         const pyb::object& workpiece_base, const pyb::object& base, const std::string& frame,
         const std::string& pairing, bool allow_unpaired, double max_scale_difference) {
        AnalyzeJob job;
        job.two_robots = true;
        std::tie(job.first, job.second) =
            to_two_points(tool, "tool", workpiece, "workpiece", false);
        job.first_name = "tool";
        job.second_name = "workpiece";
        job.bases = bases(tool_base, workpiece_base, base, frame);
        job.pair_by = pair_by(pairing);
        job.allow_unpaired = allow_unpaired;
        job.max_scale_difference = max_scale_difference;
        pyb::gil_scoped_release release;
        return run_analyze(std::move(job));
      },
      "tool"_a, "workpiece"_a, pyb::kw_only(), "tool_base"_a = pyb::none(),
      "workpiece_base"_a = pyb::none(), "base"_a = pyb::none(), "frame"_a = "S", "pair_by"_a = "id",
      "allow_unpaired"_a = false, "max_scale_difference"_a = 0.02,
      docstring("coreg analyze (two robots): e = p_T - p_W per pair in B_T (Eq. 3, 4) and Table 1; "
                "bases as for compensate.",
                {"tool", "workpiece", "tool_base", "workpiece_base", "base", "frame", "pair_by",
                 "allow_unpaired", "max_scale_difference"},
                {"bases", "pairing"},
                {{"tool",
                  "the tool robot's measured reflector positions: a PointSet, a path or an (N, 3) "
                  "array (mm)"},
                 {"workpiece", "the workpiece robot's, likewise"},
                 {"tool_base", "S_T_B_T: a transform file or a 4x4 array (mm)"},
                 {"workpiece_base", "S_T_B_W, likewise"},
                 {"base", "B_T_T_B_W, likewise"}}));
}

void bind_registration(pyb::module_& m) {
  pyb::class_<RegistrationReport>(m, "RegistrationReport", "coreg register's result.")
      .def_property_readonly(
          "T_target_source",
          [](const RegistrationReport& r) { return to_array(r.T_target_source); },
          "target = T @ source (4x4, the data's unit)")
      .def_property_readonly(
          "termination",
          [](const RegistrationReport& r) { return termination_name(r.termination); })
      .def_readonly("detail", &RegistrationReport::detail)
      .def_readonly("iterations", &RegistrationReport::iterations)
      .def_readonly("fitness", &RegistrationReport::fitness_mm2,
                    "PCL's getFitnessScore: mean squared distance of the inliers")
      .def_readonly("inlier_rmse", &RegistrationReport::inlier_rmse_mm)
      .def_readonly("inlier_fraction", &RegistrationReport::inlier_fraction)
      .def_readonly("inliers", &RegistrationReport::inliers)
      .def_property_readonly(
          "distance", [](const RegistrationReport& r) { return to_array(r.distance); },
          "per source point, the distance to its nearest target point")
      .def_property_readonly(
          "ill_conditioned",
          [](const RegistrationReport& r) { return r.posedness.ill_conditioned; })
      .def_property_readonly("text",
                             [](const RegistrationReport& r) { return python_text(r.text()); })
      .def("to_json", [](const RegistrationReport& r) { return to_python(r.to_json()); })
      .def(
          "write_json",
          [](const RegistrationReport& r, const std::string& path) {
            write_json_file(path, r.to_json(), r.inputs);
          },
          "path"_a);
  m.def(
      "register",
      [](const pyb::object& source, const pyb::object& target, const std::string& method,
         const pyb::object& initial, const std::string& estimator, const std::string& pairing,
         int max_iterations, double max_correspondence_distance, double translation_epsilon,
         double rotation_epsilon, double fitness_epsilon, bool reciprocal, double voxel,
         const std::string& reject, int threads, double min_kept, double max_rotation_uncertainty,
         double max_translation_uncertainty, bool allow_ill_conditioned, const std::string& refine,
         double feature_voxel, double normal_radius, double feature_radius, double match_ratio,
         bool mutual, int consensus_iterations, double consensus_confidence,
         double inlier_distance, double edge_similarity, int min_consensus, double refine_voxel, std::uint64_t seed,
         double min_surface_constraint, double ambiguity, bool cross_check) {
        RegisterJob job;
        job.refine = refine;
        GlobalSettings& g = job.global;
        g.voxel_mm = feature_voxel;
        g.normal_radius = normal_radius;
        g.feature_radius = feature_radius;
        g.match_ratio = match_ratio;
        g.mutual = mutual;
        g.max_iterations = consensus_iterations;
        g.confidence = consensus_confidence;
        g.inlier_distance = inlier_distance;
        g.edge_similarity = edge_similarity;
        g.min_consensus = min_consensus;
        g.seed = seed;
        g.refine_voxel = refine_voxel;
        g.ambiguity = ambiguity;
        g.cross_check = cross_check;
        std::tie(job.source, job.target) = to_two_points(source, "source", target, "target", true);
        job.method = method;
        if (!initial.is_none()) job.initial = to_transform(initial, "initial");
        job.estimator = parse_method(estimator);
        job.pair_by = pair_by(pairing);
        CloudSettings& s = job.settings;
        s.max_iterations = max_iterations;
        s.max_correspondence_distance_mm = max_correspondence_distance;
        s.translation_epsilon_mm = translation_epsilon;
        s.rotation_epsilon_deg = rotation_epsilon;
        s.fitness_epsilon = fitness_epsilon;
        s.reciprocal = reciprocal;
        s.voxel_mm = voxel;
        s.rejection = parse_rejection(reject);
        s.rejection.min_kept_fraction = min_kept;
        s.threads = threads;
        s.posedness =
            posedness(max_rotation_uncertainty, max_translation_uncertainty, allow_ill_conditioned);
        s.posedness.min_surface_constraint = min_surface_constraint;
        std::vector<std::string> files = files_of({source, target, initial});
        pyb::gil_scoped_release release;
        return made_from(run_register(std::move(job)), std::move(files));
      },
      "source"_a, "target"_a, pyb::kw_only(), "method"_a = "icp", "initial"_a = pyb::none(),
      "estimator"_a = kMethod, "pair_by"_a = "id", "max_iterations"_a = 50,
      "max_correspondence_distance"_a = kInf, "translation_epsilon"_a = 0.0,
      "rotation_epsilon"_a = 0.0, "fitness_epsilon"_a = 0.0, "reciprocal"_a = false,
      "voxel"_a = 0.0, "reject"_a = "none", "threads"_a = 0, "min_kept"_a = 0.5,
      "max_rotation_uncertainty"_a = 1.0, "max_translation_uncertainty"_a = 0.0,
      "allow_ill_conditioned"_a = false, "refine"_a = "point-to-plane",
      "feature_voxel"_a = GlobalSettings{}.voxel_mm, "normal_radius"_a = GlobalSettings{}.normal_radius,
      "feature_radius"_a = GlobalSettings{}.feature_radius,
      "match_ratio"_a = GlobalSettings{}.match_ratio, "mutual"_a = GlobalSettings{}.mutual,
      "consensus_iterations"_a = GlobalSettings{}.max_iterations,
      "consensus_confidence"_a = GlobalSettings{}.confidence,
      "inlier_distance"_a = GlobalSettings{}.inlier_distance,
      "edge_similarity"_a = GlobalSettings{}.edge_similarity,
      "min_consensus"_a = GlobalSettings{}.min_consensus,
      "refine_voxel"_a = GlobalSettings{}.refine_voxel, "seed"_a = GlobalSettings{}.seed,
      "min_surface_constraint"_a = PosednessPolicy{}.min_surface_constraint,
      "ambiguity"_a = GlobalSettings{}.ambiguity, "cross_check"_a = GlobalSettings{}.cross_check,
      docstring(
          "coreg register: source onto target (PointSet, path or (N, 3) array) by icp, icp-nl, "
          "point-to-plane, gicp, ndt (PCL's parameters, lengths in the data's unit, angles in deg: "
          "translation_epsilon and rotation_epsilon as coreg register's flags), global (no "
          "initial guess: features, RANSAC, then refine on every point) or pairs "
          "(known correspondences by id or order, estimator kabsch/svd/dq/lm).",
          {"source", "target", "method", "initial", "estimator", "pair_by", "max_iterations",
           "max_correspondence_distance", "translation_epsilon", "rotation_epsilon",
           "fitness_epsilon", "reciprocal", "voxel", "reject", "threads", "min_kept",
           "max_rotation_uncertainty", "max_translation_uncertainty", "allow_ill_conditioned",
           "refine", "feature_voxel", "normal_radius", "feature_radius", "match_ratio", "mutual",
           "consensus_iterations", "consensus_confidence", "inlier_distance", "edge_similarity",
           "min_consensus", "refine_voxel", "seed", "min_surface_constraint", "ambiguity",
           "cross_check"},
          {"register", "pairing", "cloud", "rejection", "posedness", "global"},
          {{"source",
            "the points to move: a PointSet, a path or an (N, 3) array (the data's unit)"},
           {"target", "the points to move them onto, likewise"},
           {"initial",
            "initial guess of T_target_source: a transform file or a 4x4 array (default: "
            "identity)"},
           {"max_correspondence_distance",
            "source points farther than this (the data's unit) from their nearest target point are "
            "not correspondences (default: no limit)"},
           {"cross_check",
            "global: register the target onto the source as well (from the same features) and "
            "refuse a result the other way does not land on (default True)"}}));
}

KinematicPrior prior(const pyb::object& p) {
  KinematicPrior out;
  if (pyb::isinstance<pyb::str>(p)) return parse_kinematic_prior(p.cast<std::string>());
  const auto v = p.cast<std::vector<double>>();
  if (v.size() != 4)
    throw InputError(
        "prior: expected 'default', 'none' or (length_mm, angle_deg, offset_deg, tool_mm)");
  out.length_mm = v[0], out.angle_deg = v[1], out.joint_offset_deg = v[2], out.tool_mm = v[3];
  out.validate();
  return out;
}

KinematicSamples samples(const pyb::object& joints, const pyb::object& measured,
                         const pyb::object& groups) {
  const auto a = pyb::array_t<double, pyb::array::c_style | pyb::array::forcecast>::ensure(joints);
  if (!a || a.ndim() != 2 || a.shape(1) != 6)
    throw InputError("joints: expected an (N, 6) array of joint values (deg)");
  KinematicSamples s;
  for (pyb::ssize_t i = 0; i < a.shape(0); ++i) {
    Joints q;
    for (int k = 0; k < 6; ++k)
      q[k] = within(a.at(i, k), kMaxJointDeg, "deg", "joint value", "joints", 0,
                    "[" + std::to_string(i) + ", " + std::to_string(k) + "]");
    s.q.push_back(q);
  }
  s.p = to_points(measured, "measured", false).xyz;
  for (std::size_t i = 0; i < s.q.size(); ++i) s.group.push_back(i);
  if (!groups.is_none()) s.group = groups.cast<std::vector<std::size_t>>();
  std::vector<std::size_t> g(s.group);
  std::sort(g.begin(), g.end());
  s.groups = static_cast<std::size_t>(std::unique(g.begin(), g.end()) - g.begin());
  return s;
}

// A compensation or analysis as the maps and the report read it: a report, its JSON dict, or a
// JSON file.
PointResults results_of(const pyb::object& result) {
  if (pyb::isinstance<CompensationReport>(result))
    return point_results(result.cast<const CompensationReport&>().to_json(), "the report");
  if (is_path(result)) return read_point_results(path_of(result));
  return point_results(
      nlohmann::json::parse(pyb::module_::import("json").attr("dumps")(result).cast<std::string>()),
      "the result");
}

FigureStyle figure_style(const std::string& colormap, const std::vector<double>& size, double dpi) {
  if (size.size() != 2 ||
      !(size[0] >= 2 && size[1] >= 2 && size[0] * dpi <= 20000 && size[1] * dpi <= 20000))
    throw InputError("size: (width, height) in inches, at least 2 and at most 20000 pixels");
  FigureStyle style;
  style.width_in = size[0];
  style.height_in = size[1];
  style.dpi = dpi;
  style.colormap = parse_colormap(colormap);
  return style;
}

void bind_maps(pyb::module_& m) {
  m.def(
      "draw_maps",
      [](const pyb::object& result, const std::string& folder, const std::string& views,
         const std::string& components, const std::string& colormap, std::vector<double> size,
         double dpi, std::optional<std::vector<double>> range, double scale,
         const std::string& kind, bool per_layer, double layer_tolerance, double slice) {
        const PointResults r = results_of(result);
        MapOptions o;
        o.views = views;
        o.components = components;
        o.kind = kind;
        o.per_layer = per_layer;
        o.layer_tolerance_mm = layer_tolerance;
        o.slice_mm = slice;
        o.style = figure_style(colormap, size, dpi);
        if (range) {
          if (range->size() != 2 || !((*range)[1] > (*range)[0]))
            throw InputError("range: (lo, hi) in mm with lo < hi");
          o.range = std::make_pair((*range)[0], (*range)[1]);
        }
        o.scale = scale;
        std::vector<std::string> files;
        for (const MapFile& f : draw_maps(r, o, folder, false)) files.push_back(f.file);
        check_folder_outputs(folder, files, {r.source}, "folder");  // no map over its input
        pyb::gil_scoped_release release;
        write_maps(r, o, folder);
        return files;
      },
      "result"_a, "folder"_a, pyb::kw_only(), "views"_a = "all", "components"_a = "all",
      "colormap"_a = "viridis", "size"_a = std::vector<double>{8, 6}, "dpi"_a = 150.0,
      "range"_a = pyb::none(), "scale"_a = 0.0, "kind"_a = MapOptions{}.kind,
      "per_layer"_a = MapOptions{}.per_layer, "layer_tolerance"_a = MapOptions{}.layer_tolerance_mm,
      "slice"_a = MapOptions{}.slice_mm,
      docstring(
          "coreg map: the accuracy maps (Figure 8, or heat maps of the field per z layer) of a "
          "compensation (a report, its JSON dict, or a JSON file of analyze or compensate) as PNG "
          "files in `folder`; returns their names.",
          {"result", "folder", "views", "components", "colormap", "size", "dpi", "range", "scale",
           "kind", "per_layer", "layer_tolerance", "slice"},
          {"style", "maps", "map"},
          {{"result",
            "a compensation or analysis: a report, its JSON dict, or a JSON file of analyze or "
            "compensate"},
           {"folder",
            "the folder for the PNG files, built whole and swapped in (earlier maps in it go, "
            "other files stay)"},
           {"views", "xy, xz, yz (orthographic, frame B_T), 3d (oblique), a comma list, or all"},
           {"components", "x_e, y_e, z_e, eps, a comma list, or all"},
           {"size", "figure size (width, height) in inches"},
           {"range",
            "(lo, hi): the colour scale of every map (mm; default: 0 to the largest value, shared "
            "by the before and after maps)"}}));
  m.def(
      "write_report",
      [](const pyb::object& result, const std::string& folder, const pyb::object& plan,
         const std::string& title, const std::string& colormap, std::vector<double> size,
         double dpi) {
        ReportJob job;
        job.results = results_of(result);
        const std::string plan_file = plan.is_none() ? "" : path_of(plan);
        if (!plan_file.empty()) job.plan = read_plan(plan_file);
        job.title = title;
        job.maps.style = figure_style(colormap, size, dpi);
        job.command = "python: coreg.write_report";
        check_folder_outputs(folder, report_files(job), {job.results.source, plan_file}, "folder");
        pyb::gil_scoped_release release;
        return write_report(job, folder);
      },
      "result"_a, "folder"_a, pyb::kw_only(), "plan"_a = pyb::none(),
      "title"_a = "coreg accuracy report", "colormap"_a = "viridis",
      "size"_a = std::vector<double>{8, 6}, "dpi"_a = 150.0,
      docstring(
          "coreg report: index.html with Tables 1 and 2 beside the paper's, T_C, the rejected "
          "pairs "
          "and every figure, from a compensation (a report, its JSON dict or file), into `folder`; "
          "returns the number of figures.",
          {"result", "folder", "plan", "title", "colormap", "size", "dpi"}, {"report", "style"},
          {{"result", "a compensation: a report, its JSON dict, or a JSON file of compensate"},
           {"folder",
            "the report folder, built whole and swapped in (an earlier report in it goes, other "
            "files stay)"},
           {"plan", "the plan file of coreg grid, for the measurement path figure"},
           {"size", "figure size (width, height) in inches"}}));
}

void bind_kinematics(pyb::module_& m) {
  pyb::class_<KinematicsReport>(m, "KinematicsReport", "coreg calibrate kinematics' result.")
      .def_property_readonly(
          "parameters",
          [](const KinematicsReport& r) { return to_python(r.section["parameters"]); })
      .def_property_readonly(
          "S_T_B", [](const KinematicsReport& r) { return to_array(r.calibration.S_T_B); })
      .def_property_readonly("tool",
                             [](const KinematicsReport& r) {
                               return std::vector<double>{r.calibration.tool.x(),
                                                          r.calibration.tool.y(),
                                                          r.calibration.tool.z()};
                             })
      .def_property_readonly("text", [](const KinematicsReport& r) { return python_text(r.text); })
      .def(
          "to_json", [](const KinematicsReport& r) { return to_python(r.section); },
          "the calibration section (calibrate kinematics --json), as a dict")
      .def(
          "robot_json", [](const KinematicsReport& r) { return to_python(r.robot); },
          "the calibrated robot description with its calibration section (-o)")
      .def(
          "write_robot",
          [](const KinematicsReport& r, const std::string& path) {
            write_json_file(path, r.robot, r.inputs);
          },
          "path"_a);
  m.def(
      "calibrate_kinematics",
      [](const std::string& robot, const pyb::object& joints, const pyb::object& measured,
         std::vector<double> tool_offset, const std::string& model, const pyb::object& prior_spec,
         int folds, const pyb::object& groups, std::uint64_t seed, bool compliance,
         double redundancy_tolerance, int max_iterations, int threads) {
        if (tool_offset.size() != 3) throw InputError("tool_offset: expected (x, y, z) mm");
        CalibrateKinematicsJob job;
        job.nominal = load_robot(robot);
        job.nominal_name = robot;
        job.samples = samples(joints, measured, groups);
        job.automatic = model == "auto";
        job.settings.model = job.automatic ? KinematicModel::Full : parse_kinematic_model(model);
        job.settings.prior = prior(prior_spec);
        job.prior_name =
            pyb::isinstance<pyb::str>(prior_spec) ? prior_spec.cast<std::string>() : "given";
        job.settings.tool_start = Eigen::Vector3d(tool_offset[0], tool_offset[1], tool_offset[2]);
        job.settings.compliance = compliance;
        job.settings.redundancy_tolerance = redundancy_tolerance;
        job.settings.max_iterations = max_iterations;
        job.settings.threads = threads;
        job.folds = folds;
        job.seed = seed;
        std::vector<std::string> files = files_of({pyb::str(robot), joints, measured, prior_spec});
        pyb::gil_scoped_release release;
        return made_from(run_calibrate_kinematics(job), std::move(files));
      },
      "robot"_a, "joints"_a, "measured"_a, pyb::kw_only(),
      "tool_offset"_a = std::vector<double>{0, 0, 0}, "model"_a = "full", "prior"_a = "default",
      "folds"_a = 0, "groups"_a = pyb::none(), "seed"_a = 1, "compliance"_a = false,
      "redundancy_tolerance"_a = 1e-3, "max_iterations"_a = 100, "threads"_a = 0,
      docstring(
          "coreg calibrate kinematics: one robot (a preset or robot file) from joint values (N, 6) "
          "deg and its measured points (N, 3) mm: base, point offset and DH parameters with the "
          "default prior; folds by groups (one per sample, equal values in one fold).",
          {"robot", "joints", "measured", "tool_offset", "model", "prior", "folds", "groups",
           "seed", "compliance", "redundancy_tolerance", "max_iterations", "threads"},
          {"kinematics"},
          {{"joints", "joint values A1..A6 per sample: an (N, 6) array (deg)"},
           {"measured", "the measured points per sample: an (N, 3) array (tracker frame, mm)"},
           {"groups",
            "one group label per sample: samples with equal labels stay in one fold (e.g. the "
            "commanded position); default: each on its own"},
           {"prior",
            "how far the parameters may plausibly deviate from the nominal robot (MAP): "
            "\"default\", \"none\", or (length_mm, angle_deg, offset_deg, tool_mm)"}}));
}

Sweep sweep(const pyb::handle& points, const pyb::object& angles, const std::string& what) {
  Sweep s;
  s.p = to_points(points, what, false).xyz;
  if (angles.is_none()) return s;
  s.angle = angles.cast<std::vector<double>>();
  if (s.angle.size() != static_cast<std::size_t>(s.p.cols()))
    throw InputError(what + "_angles: " + std::to_string(s.angle.size()) + " angles for " +
                     std::to_string(s.p.cols()) + " points");
  return s;
}

// The circle calibrations (paper sections 3.1, 4.2): reports with the command's JSON.
void bind_circles(pyb::module_& m) {
  pyb::class_<CircleReport>(m, "CircleReport", "coreg calibrate circle's result.")
      .def_property_readonly(
          "centre", [](const CircleReport& r) { return to_array(Eigen::VectorXd(r.fit.centre)); })
      .def_property_readonly(
          "normal", [](const CircleReport& r) { return to_array(Eigen::VectorXd(r.fit.normal)); })
      .def_property_readonly("radius", [](const CircleReport& r) { return r.fit.radius; })
      .def_property_readonly("rms", [](const CircleReport& r) { return r.fit.rms_mm; })
      .def_property_readonly("text", [](const CircleReport& r) { return python_text(r.text()); })
      .def("to_json", [](const CircleReport& r) { return to_python(r.to_json()); });
  m.def(
      "fit_circle",
      [](const pyb::object& points) {
        const Sweep s = sweep(points, pyb::none(), "points");
        pyb::gil_scoped_release release;
        return run_fit_circle(s.p, "points");
      },
      "points"_a,
      docstring(
          "coreg calibrate circle: a 3-D circle through the points ((N, 3) mm, a PointSet or a "
          "path): centre, normal, radius and their uncertainties.",
          {"points"}, {}, {{"points", "an (N, 3) array of points on a circle (mm), N >= 3"}}));
  pyb::class_<BaseReport>(m, "BaseReport", "coreg calibrate base's result.")
      .def_property_readonly("S_T_B", [](const BaseReport& r) { return to_array(r.fit.S_T_B); })
      .def_property_readonly("ill_conditioned",
                             [](const BaseReport& r) { return r.posedness.ill_conditioned; })
      .def_property_readonly("text", [](const BaseReport& r) { return python_text(r.text()); })
      .def("to_json", [](const BaseReport& r) { return to_python(r.to_json()); });
  m.def(
      "calibrate_base",
      [](const pyb::object& a1, const pyb::object& a1_angles, const pyb::object& a2,
         const pyb::object& a2_angles, const std::string& robot, double a1_during_a2,
         double max_rotation_uncertainty, double max_translation_uncertainty,
         bool allow_ill_conditioned) {
        const RobotModel model = load_robot(robot);
        const Sweep s1 = sweep(a1, a1_angles, "a1"), s2 = sweep(a2, a2_angles, "a2");
        const PosednessPolicy policy =
            posedness(max_rotation_uncertainty, max_translation_uncertainty, allow_ill_conditioned);
        pyb::gil_scoped_release release;
        return run_calibrate_base(model, s1, s2, a1_during_a2, policy, "a1, a2");
      },
      "a1"_a, "a1_angles"_a, "a2"_a, "a2_angles"_a, pyb::kw_only(), "robot"_a = "kr6-r900-sixx",
      "a1_during_a2"_a = 0.0, "max_rotation_uncertainty"_a = 1.0,
      "max_translation_uncertainty"_a = 0.0, "allow_ill_conditioned"_a = false,
      docstring(
          "coreg calibrate base: S_T_B (4x4, tracker frame, mm) from an A1 sweep (a reflector on "
          "link 1) and an A2 sweep (on link 2), each (N, 3) mm with its joint angles (deg).",
          {"a1", "a1_angles", "a2", "a2_angles", "robot", "a1_during_a2",
           "max_rotation_uncertainty", "max_translation_uncertainty", "allow_ill_conditioned"},
          {"calibrate_base", "posedness"},
          {{"a1", "the A1 sweep: an (N, 3) array of reflector positions (tracker frame, mm)"},
           {"a1_angles", "the A1 angle of each point (deg)"},
           {"a2", "the A2 sweep, likewise"},
           {"a2_angles", "the A2 angle of each point (deg)"}}));
  pyb::class_<ReflectorReport>(m, "ReflectorReport", "coreg calibrate reflector's result.")
      .def_property_readonly("offset", [](const ReflectorReport& r) { return r.fit.offset_mm; })
      .def_property_readonly("text", [](const ReflectorReport& r) { return python_text(r.text()); })
      .def("to_json", [](const ReflectorReport& r) { return to_python(r.to_json()); });
  m.def(
      "calibrate_reflector",
      [](const pyb::object& points, std::vector<double> at, int joint, const std::string& robot) {
        if (at.size() != 6) throw InputError("at: expected 6 joint values A1..A6 (deg)");
        Joints q;
        for (int k = 0; k < 6; ++k) q[k] = at[static_cast<std::size_t>(k)];
        const RobotModel model = load_robot(robot);
        const Sweep s = sweep(points, pyb::none(), "points");
        pyb::gil_scoped_release release;
        return run_calibrate_reflector(model, s, q, joint, "points");
      },
      "points"_a, pyb::kw_only(), "at"_a = std::vector<double>{0, -90, 90, 0, 0, 0}, "joint"_a = 5,
      "robot"_a = "kr6-r900-sixx",
      docstring(
          "coreg calibrate reflector: the flange -> reflector z offset (mm) from a sweep about "
          "`joint` (1-based) at the configuration `at` (deg, the swept joint at 0).",
          {"points", "at", "joint", "robot"}, {"reflector"},
          {{"points",
            "the wrist sweep: an (N, 3) array of reflector positions (tracker frame, mm)"}}));
}

// coreg calibrate validate (one robot): a model predicting another measurement.
void bind_validation(pyb::module_& m) {
  pyb::class_<ValidationReport>(m, "ValidationReport", "coreg calibrate validate's result.")
      .def_property_readonly("text",
                             [](const ValidationReport& r) { return python_text(r.text()); })
      .def("to_json", [](const ValidationReport& r) { return to_python(r.to_json()); });
  m.def(
      "validate",
      [](const std::string& robot, const pyb::object& joints, const pyb::object& measured,
         const std::string& nominal, const std::string& refit, const pyb::object& tool_offset) {
        ValidateJob job;
        job.robot = robot;
        job.nominal = nominal;
        job.refit = parse_refit(refit);
        if (!tool_offset.is_none()) {
          const auto t = tool_offset.cast<std::vector<double>>();
          if (t.size() != 3) throw InputError("tool_offset: expected (x, y, z) mm");
          job.tool = Eigen::Vector3d(t[0], t[1], t[2]);
        }
        job.samples = samples(joints, measured, pyb::none());
        pyb::gil_scoped_release release;
        return run_validate(job);
      },
      "robot"_a, "joints"_a, "measured"_a, pyb::kw_only(), "nominal"_a = "", "refit"_a = "base",
      "tool_offset"_a = pyb::none(),
      docstring(
          "coreg calibrate validate: how well a robot model (a file of calibrate kinematics, "
          "another "
          "robot file or a preset) predicts joint values (N, 6) deg and measured points (N, 3) mm, "
          "beside the nominal model; refit none, base or base+offset.",
          {"robot", "joints", "measured", "nominal", "refit", "tool_offset"}, {"validate"},
          {{"joints", "joint values A1..A6 per sample: an (N, 6) array (deg)"},
           {"measured", "the measured points: an (N, 3) array (tracker frame, mm)"},
           {"tool_offset",
            "the point offset (x, y, z) in mm, flange frame, to use instead of the model's "
            "(default: the model's)"}}));
}

// coreg calibrate cooperative: both robots of a cell from the paired grid.
void bind_cooperative(pyb::module_& m) {
  pyb::class_<CooperativeReport>(m, "CooperativeReport", "coreg calibrate cooperative's result.")
      .def_property_readonly("T_C",
                             [](const CooperativeReport& r) { return to_array(r.calibration.T_C); })
      .def_property_readonly(
          "T_C_rigid", [](const CooperativeReport& r) { return to_array(r.calibration.rigid.T_C); })
      .def_property_readonly(
          "B_T_T_B_W", [](const CooperativeReport& r) { return to_array(r.calibration.B_T_T_B_W); })
      .def_property_readonly("converged", [](const CooperativeReport& r) { return r.converged; })
      .def_property_readonly(
          "text",
          [](const CooperativeReport& r) { return python_text(r.progress_text() + r.text()); })
      .def("to_json", [](const CooperativeReport& r) { return to_python(r.to_json()); })
      .def(
          "write_cell",
          [](const CooperativeReport& r, const std::string& path) {
            write_json_file(path, cell_to_json(r.calibration.calibrated), r.inputs);
          },
          "path"_a, "the calibrated cell (for grid, program and simulate)");
  m.def(
      "calibrate_cooperative",
      [](const std::string& cell, const std::string& plan, const std::string& tool,
         const std::string& workpiece, int folds, std::uint64_t seed, const std::string& method,
         const std::string& reject, bool allow_unpaired, double redundancy_tolerance,
         int max_iterations, int threads) {
        CooperativeJob job = read_cooperative_job(cell, plan, tool, workpiece, allow_unpaired);
        job.settings.folds = folds;
        job.settings.seed = seed;
        job.settings.rigid.method = parse_method(method);
        job.settings.rigid.rejection = parse_rejection(reject);
        job.settings.kinematic.redundancy_tolerance = redundancy_tolerance;
        job.settings.kinematic.max_iterations = max_iterations;
        job.settings.kinematic.threads = threads;
        pyb::gil_scoped_release release;
        return made_from(run_calibrate_cooperative(job), {cell, plan, tool, workpiece});
      },
      "cell"_a, "plan"_a, "tool"_a, "workpiece"_a, pyb::kw_only(), "folds"_a = 5, "seed"_a = 1,
      "method"_a = kMethod, "reject"_a = "none", "allow_unpaired"_a = false,
      "redundancy_tolerance"_a = 1e-3, "max_iterations"_a = 100, "threads"_a = 0,
      docstring(
          "coreg calibrate cooperative: both robots of a cell (a file or preset) calibrated from "
          "the "
          "plan and the two measurement files (id,x,y,z, frame S, mm): the relative error left "
          "beside "
          "the rigid T_C's, on fitting and held-out points.",
          {"cell", "plan", "tool", "workpiece", "folds", "seed", "method", "reject",
           "allow_unpaired", "redundancy_tolerance", "max_iterations", "threads"},
          {"cooperative", "estimation"},
          {{"cell", "the measurement cell: a cell file (JSON) or a preset name (paper)"},
           {"max_iterations", "Levenberg-Marquardt iteration cap of each robot's calibration"}}));
}

// coreg simulate: a laser tracker measuring two simulated robots along a plan.
void bind_simulation(pyb::module_& m) {
  pyb::class_<SimulationReport>(m, "SimulationReport", "coreg simulate's result.")
      .def_property_readonly(
          "files",
          [](const SimulationReport& r) {
            pyb::dict d;
            for (const auto& [name, text] : r.files) d[pyb::str(name)] = text;
            return d;
          },
          "every file by its path under the output folder, with its text")
      .def_property_readonly("text", [](const SimulationReport& r) { return python_text(r.text); })
      .def(
          "write",
          [](const SimulationReport& r, const std::string& folder, bool overwrite) {
            write_simulation(r, folder, overwrite, {});
          },
          "folder"_a, pyb::kw_only(), "overwrite"_a = false,
          "writes the files into `folder`, all or none; a file of an earlier measurement that "
          "differs is an InputError unless overwrite, which also removes an earlier run's files "
          "that this one does not write");
  m.def(
      "simulate",
      [](const std::string& cell, const std::string& plan, std::uint64_t seed, bool sweeps,
         const pyb::object& compensation, bool allow_ill_conditioned, bool perfect_robots,
         std::optional<double> tracker_noise, std::optional<double> repeatability,
         std::optional<double> outliers, const pyb::object& plan_cell) {
        SimulateJob job;
        job.cell = load_cell(cell);
        SimulationOverrides changes;
        changes.perfect_robots = perfect_robots;
        changes.tracker_noise_mm = tracker_noise;
        changes.repeatability_mm = repeatability;
        changes.outlier_fraction = outliers;
        job.spec = simulation_spec(job.cell, changes);
        if (!plan_cell.is_none()) job.plan_cell = load_cell(plan_cell.cast<std::string>());
        job.plan = read_plan(plan);
        job.plan_name = std::filesystem::path(plan).filename().string();
        job.seed = seed;
        job.sweeps = sweeps;
        if (!compensation.is_none())
          job.compensation =
              read_compensation(compensation.cast<std::string>(), allow_ill_conditioned);
        job.command = "python: coreg.simulate";
        pyb::gil_scoped_release release;
        return run_simulate(job);
      },
      "cell"_a, "plan"_a, pyb::kw_only(), "seed"_a = 1, "sweeps"_a = false,
      "compensation"_a = pyb::none(), "allow_ill_conditioned"_a = false, "perfect_robots"_a = false,
      "tracker_noise"_a = pyb::none(), "repeatability"_a = pyb::none(), "outliers"_a = pyb::none(),
      "plan_cell"_a = pyb::none(),
      docstring(
          "coreg simulate: the measurement of a cell (a file or preset) along a plan file, as the "
          "files the command writes (.files, .write(folder)); the same seed gives the same bytes.",
          {"cell", "plan", "seed", "sweeps", "compensation", "allow_ill_conditioned",
           "perfect_robots", "tracker_noise", "repeatability", "outliers", "plan_cell"},
          {"simulate"},
          {{"cell",
            "the measurement cell with its simulation section: a cell file (JSON) or a preset name "
            "(paper)"},
           {"compensation",
            "closed loop: a compensation (a report, its JSON dict or file) whose corrected base "
            "the simulated robots use"}}));
}

// coreg compare: registration methods side by side over seeded perturbations.
void bind_comparison(pyb::module_& m) {
  pyb::class_<ComparisonReport>(m, "ComparisonReport", "coreg compare's result.")
      .def_property_readonly("table", [](const ComparisonReport& r) { return r.table(); })
      .def_property_readonly("methods", [](const ComparisonReport& r) { return r.methods; })
      .def("to_json", [](const ComparisonReport& r) { return to_python(r.to_json()); })
      .def(
          "write_csv",
          [](const ComparisonReport& r, const std::string& path) {
            write_output(path, r.inputs, [&](std::ostream& out) { r.write_csv(out); });
          },
          "path"_a);
  m.def(
      "compare",
      [](const pyb::object& source, const pyb::object& target, const std::string& problem,
         const std::vector<std::string>& methods, const pyb::object& truth, double noise,
         double outliers, int seeds, int folds, const std::string& pairing,
         double max_correspondence_distance, int max_iterations, const pyb::object& into) {
        CompareJob job;
        std::tie(job.source, job.target) = to_two_points(source, "source", target, "target", true);
        job.problem = problem;
        if (!into.is_none()) job.into = to_transform(into, "into");
        job.methods = methods;
        if (!truth.is_none()) job.truth = to_transform(truth, "truth");
        job.noise_mm = noise;
        job.outliers = outliers;
        job.seeds = seeds;
        job.folds = folds;
        job.pair_by = pair_by(pairing);
        job.cloud.max_correspondence_distance_mm = max_correspondence_distance;
        job.cloud.max_iterations = max_iterations;
        job.source_file = job.source.source;
        job.target_file = job.target.source;
        std::vector<std::string> files = files_of({source, target, truth, into});
        pyb::gil_scoped_release release;
        return made_from(run_compare(std::move(job)), std::move(files));
      },
      "source"_a, "target"_a, pyb::kw_only(), "problem"_a = "auto",
      "methods"_a = std::vector<std::string>{}, "truth"_a = pyb::none(), "noise"_a = 0.0,
      "outliers"_a = 0.0, "seeds"_a = 1, "folds"_a = 5, "pair_by"_a = "id",
      "max_correspondence_distance"_a = kInf, "max_iterations"_a = 50, "into"_a = pyb::none(),
      docstring(
          "coreg compare: METHOD[+REJECTION] items side by side on one problem (paired points or "
          "two clouds), over seeds of noise (mm) and outliers (a share), against a known truth "
          "(4x4) where given.",
          {"source", "target", "problem", "methods", "truth", "noise", "outliers", "seeds", "folds",
           "pair_by", "max_correspondence_distance", "max_iterations", "into"},
          {"compare", "pairing", "cloud"},
          {{"into",
            "a transform file or a 4x4 array: both sets are mapped by its inverse first (the "
            "problem posed in that frame)"},
           {"source", "the points to move: a PointSet, a path or an (N, 3) array (mm)"},
           {"target", "the points to move them onto, likewise"},
           {"methods",
            "METHOD[+RULE] items, e.g. [\"svd\", \"svd+median:3\", \"icp\"] (default: the set for "
            "the problem's kind)"},
           {"truth",
            "the known T_target_source: a transform file or a 4x4 array, for the errors against "
            "it"},
           {"max_correspondence_distance",
            "cloud methods: source points farther than this (mm) from their nearest target point "
            "are not correspondences (default: no limit)"}}));
}

// Exceptions carry the library's message with its settings named as this module's keywords.
// Target poses from a pose file, or an (N, 6) array of X, Y, Z (mm), A, B, C (deg) whose ids are
// the row numbers (1, 2, ...).
PoseList pose_list(const pyb::object& poses, const std::string& id_column) {
  if (is_path(poses)) return read_poses(path_of(poses), TextFormat(), id_column);
  if (!id_column.empty()) throw InputError("id_column: poses given as an array have no columns");
  const auto a = pyb::array_t<double, pyb::array::c_style | pyb::array::forcecast>::ensure(poses);
  if (!a || a.ndim() != 2 || a.shape(1) != 6)
    throw InputError("poses: expected a pose file or an (N, 6) array of X, Y, Z, A, B, C");
  PoseList p;
  p.source = "poses";
  const auto v = a.unchecked<2>();
  for (pyb::ssize_t i = 0; i < a.shape(0); ++i) {
    Eigen::Matrix<double, 6, 1> x;
    for (int k = 0; k < 6; ++k) x[k] = v(i, k);
    if (!x.allFinite()) throw InputError("poses: row " + std::to_string(i + 1) + " is not finite");
    p.ids.push_back(std::to_string(i + 1));
    p.xyzabc.push_back(x);
  }
  return p;
}

// coreg apply: Eq. 6 for the tool robot's target poses.
void bind_apply(pyb::module_& m) {
  pyb::class_<ApplyReport>(m, "ApplyReport", "coreg apply's result.")
      .def_property_readonly(
          "poses",
          [](const ApplyReport& r) {
            pyb::array_t<double> a(
                {static_cast<pyb::ssize_t>(r.poses.xyzabc.size()), pyb::ssize_t{6}});
            auto v = a.mutable_unchecked<2>();
            for (std::size_t i = 0; i < r.poses.xyzabc.size(); ++i)
              for (int k = 0; k < 6; ++k) v(static_cast<pyb::ssize_t>(i), k) = r.poses.xyzabc[i][k];
            return a;
          },
          "(N, 6) B_W_T_P per target: X, Y, Z (mm), A, B, C (deg, KUKA)")
      .def_property_readonly("ids",
                             [](const ApplyReport& r) {
                               std::vector<std::string> v;
                               for (std::size_t i = 0; i < r.poses.ids.size(); ++i)
                                 v.emplace_back(r.poses.ids[i]);
                               return v;
                             })
      .def(
          "write_csv",
          [](const ApplyReport& r, const std::string& path) {
            write_output(path, r.inputs, [&](std::ostream& f) { r.write_csv(f); });
          },
          "path"_a, "id,X,Y,Z,A,B,C as coreg apply writes it");
  m.def(
      "apply",
      [](const pyb::object& compensation, const pyb::object& poses, const std::string& id_column,
         bool allow_ill_conditioned) {
        Eigen::Isometry3d corrected;
        if (pyb::isinstance<CompensationReport>(compensation)) {
          const auto& r = compensation.cast<const CompensationReport&>();
          if (r.result.fit.posedness.ill_conditioned && !allow_ill_conditioned)
            throw IllConditionedError(
                "compensation: ill-conditioned (its data did not determine T_C); "
                "allow_ill_conditioned=True uses it anyway");
          corrected = r.result.B_T_T_B_W_corrected;
        } else {
          corrected =
              read_compensation(path_of(compensation), allow_ill_conditioned)
                  .B_T_T_B_W_corrected;
        }
        const PoseList targets = pose_list(poses, id_column);
        std::vector<std::string> files = files_of({compensation, poses});
        pyb::gil_scoped_release release;
        return made_from(run_apply(corrected, targets), std::move(files));
      },
      "compensation"_a, "poses"_a, pyb::kw_only(), "id_column"_a = "",
      "allow_ill_conditioned"_a = false,
      docstring("coreg apply: Eq. 6, the workpiece robot's target poses "
                "B_W_T_P = inverse(B_T_T'_B_W) B_T_T_P for the tool robot's targets, with the "
                "corrected base transform of a compensation.",
                {"compensation", "poses", "id_column", "allow_ill_conditioned"}, {"apply"},
                {{"poses",
                  "the tool robot's target poses B_T_T_P: a pose file (id,X,Y,Z,A,B,C, mm and deg) "
                  "or an (N, 6) array (ids 1, 2, ...)"},
                 {"compensation",
                  "a compensation: a CompensationReport or the JSON file of "
                  "coreg compensate"}}));
}

void bind_errors(pyb::module_& m) {
  static pyb::exception<InputError> input(m, "InputError", PyExc_ValueError);
  static pyb::exception<NoResultError> no_result(m, "NoResultError", PyExc_RuntimeError);
  static pyb::exception<IllConditionedError> ill(m, "IllConditionedError", no_result.ptr());
  pyb::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const IllConditionedError& e) {
      ill(python_text(e.what()).c_str());
    } catch (const NoResultError& e) {
      no_result(python_text(e.what()).c_str());
    } catch (const InputError& e) {
      input(python_text(e.what()).c_str());
    }
  });
  // The libraries' warnings as Python warnings (from any thread: the GIL is taken for them).
  set_warning_sink([](const std::string& message) {
    pyb::gil_scoped_acquire gil;
    // Under a warnings filter that makes it an error, the error cannot travel through C++: the
    // warning is then printed as Python prints one it cannot raise.
    if (PyErr_WarnEx(PyExc_UserWarning, python_text(message).c_str(), 1) != 0)
      PyErr_WriteUnraisable(nullptr);
  });
}

}  // namespace
}  // namespace coreg::py

PYBIND11_MODULE(_coreg, m) {
  m.doc() = "coreg's C++ core; use the package coreg.";
  m.attr("__version__") = coreg::coreg_version();
  coreg::py::bind_errors(m);
  coreg::py::bind_point_set(m);
  coreg::py::bind_transforms(m);
  coreg::py::bind_compensation(m);
  coreg::py::bind_analysis(m);
  coreg::py::bind_registration(m);
  coreg::py::bind_kinematics(m);
  coreg::py::bind_maps(m);
  coreg::py::bind_circles(m);
  coreg::py::bind_validation(m);
  coreg::py::bind_cooperative(m);
  coreg::py::bind_simulation(m);
  coreg::py::bind_comparison(m);
  coreg::py::bind_apply(m);
}
