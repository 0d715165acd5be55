// The report page and its figures as a library call (jobs/report.hpp).
#include "coreg/jobs/report.hpp"

#include <cmath>
#include <filesystem>
#include <iomanip>
#include <sstream>

#include "coreg/core/error.hpp"
#include "coreg/io/output_file.hpp"
#include "coreg/jobs/messages.hpp"

namespace coreg {
namespace {

using nlohmann::json;

std::string esc(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '&':
        o += "&amp;";
        break;
      case '<':
        o += "&lt;";
        break;
      case '>':
        o += "&gt;";
        break;
      case '"':
        o += "&quot;";
        break;
      default:
        o += c;
    }
  }
  return o;
}

std::string num(const nlohmann::json& v, int decimals = 4) {
  if (!v.is_number()) return "&ndash;";
  std::ostringstream o;
  o << std::fixed << std::setprecision(decimals) << v.get<double>();
  std::string s = o.str();
  if (s[0] == '-' && s.find_first_not_of("-0.") == std::string::npos) s.erase(0, 1);
  return s;
}

// The paper's Tables 1 and 2 (docs/frames.md).
const double kPaper[2][4][4] = {{{-0.0262, -1.0007, 0.9037, 0.4044},
                                 {-5.8465, -8.1463, -3.6525, 0.9559},
                                 {0.0087, -1.2508, 1.1629, 0.6119},
                                 {5.8925, 3.6713, 8.1544, 0.9547}},
                                {{-0.0001, -0.3687, 0.6136, 0.1889},
                                 {0.0001, -0.5031, 0.4041, 0.2088},
                                 {0.0000, -0.7086, 0.6213, 0.3077},
                                 {0.3905, 0.0223, 0.7938, 0.1456}}};

// The four values of one row of a statistics table.
void stats_cells(std::ostream& o, const nlohmann::json& c, const char* cls) {
  for (const char* k : {"mean", "min", "max", "std"})
    o << "<td" << cls << ">" << num(c.value(k, nlohmann::json())) << "</td>";
}

// A statistics table (Table 1 or 2's layout), and beside it in grey what it compares with: the
// paper's table `paper` (0: Table 1, 1: Table 2), or, when `beside` is given, those statistics
// under the heading `beside_label`.
std::string html_stats_table(const nlohmann::json& s, bool primed, int paper,
                             const nlohmann::json* beside = nullptr,
                             const std::string& beside_label = "") {
  std::ostringstream o;
  const char* comps[4] = {"x", "y", "z", "eps"};
  const std::string p = primed ? "'" : "";
  const std::string names[4] = {"x" + p + "<sub>e</sub>", "y" + p + "<sub>e</sub>",
                                "z" + p + "<sub>e</sub>", "&epsilon;" + p};
  const std::string right =
      beside ? beside_label : "paper (Wagner et al., Table " + std::to_string(paper + 1) + ")";
  o << "<div class=scroll><table><tr><th></th><th colspan=4>coreg</th><th class=gap></th>"
    << "<th colspan=4 class=paper>" << right << "</th></tr>\n"
    << "<tr><th></th><th>mean</th><th>min</th><th>max</th><th>&sigma;</th><th class=gap></th>"
    << "<th>mean</th><th>min</th><th>max</th><th>&sigma;</th></tr>\n";
  for (int k = 0; k < 4; ++k) {
    o << "<tr><th>" << names[k] << "</th>";
    stats_cells(o, s.value(comps[k], nlohmann::json::object()), "");
    o << "<td class=gap></td>";
    if (beside) {
      stats_cells(o, beside->value(comps[k], nlohmann::json::object()), " class=paper");
    } else {
      for (int m = 0; m < 4; ++m)
        o << "<td class=paper>" << std::fixed << std::setprecision(4) << kPaper[paper][k][m]
          << "</td>";
    }
    o << "</tr>\n";
  }
  o << "</table></div>\n";
  return o.str();
}

std::string transform_block(const std::string& name, const nlohmann::json& t,
                            const std::string& frame) {
  std::ostringstream o;
  o << "<h3>" << name << " <span class=note>" << esc(frame)
    << "</span></h3>\n<div class=scroll><table class=tf>";
  auto row3 = [&](const char* label, const char* key, const char* unit) {
    if (!t.contains(key)) return;
    o << "<tr><th>" << label << "</th><td class=note style='text-align:left'>" << unit << "</td>";
    for (const auto& v : t[key]) o << "<td>" << num(v, 6) << "</td>";
    o << "</tr>";
  };
  row3("translation", "translation_mm", "mm");
  row3("rotation &alpha;, &beta;, &gamma;", "rotation_deg",
       "deg, R = Rz(&gamma;) Ry(&beta;) Rx(&alpha;)");
  row3("KUKA X, Y, Z, A, B, C", "kuka_xyzabc", "mm, deg");
  o << "</table></div>\n<div class=scroll><table class=tf><tr><th>matrix</th></tr>";
  if (t.contains("matrix"))
    for (const auto& r : t["matrix"]) {
      o << "<tr>";
      for (const auto& v : r) o << "<td>" << num(v, 9) << "</td>";
      o << "</tr>";
    }
  o << "</table></div>\n";
  return o.str();
}

const char* const kStyle =
    "*{box-sizing:border-box}"
    "body{font-family:DejaVu Sans,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;"
    "color:#222}"
    "table{border-collapse:collapse;margin:.5em 0}td,th{padding:2px 10px;text-align:right;"
    "font-variant-numeric:tabular-nums}th{background:#f0f0f0}td.paper{color:#777}"
    ".gap{background:none;width:1.5em}.note{color:#777;font-size:90%;font-weight:normal}"
    "img{max-width:100%;height:auto;border:1px solid #ddd}figure{margin:.3em 0}"
    "figcaption{color:#555;font-size:90%}.pair{display:flex;gap:8px}"
    ".pair figure{flex:1;min-width:0}.scroll{overflow-x:auto}"
    "nav{margin:1em 0;padding:.4em .6em;background:#f6f6f6}"
    "code{background:#f6f6f6;padding:1px 4px;overflow-wrap:anywhere}"
    "details{margin:.3em 0 1em}summary{cursor:pointer;color:#444}"
    "@media(max-width:900px){.pair{flex-direction:column}}";

std::string str(const json& j, const char* key, const std::string& fallback) {
  return j.value(key, fallback);
}

void write_head(std::ostream& h, const ReportJob& job) {
  const json& j = job.results.json;
  h << "<!DOCTYPE html>\n<html lang=en><head><meta charset=utf-8><title>" << esc(job.title)
    << "</title>\n<style>" << kStyle << "</style></head><body>\n";
  h << "<h1>" << esc(job.title) << "</h1>\n<p>Compensation <code>" << esc(job.results.source)
    << "</code>: " << j.value("n_pairs", 0) << " pairs, " << j.value("n_inliers", 0)
    << " inliers, method <b>" << esc(str(j, "method", "?")) << "</b>, termination <b>"
    << esc(str(j, "termination", "?")) << "</b> (" << esc(str(j, "termination_detail", ""))
    << "). Frame " << esc(str(j, "frame", "B_T")) << "; lengths in mm; &sigma; is the sample "
    << "standard deviation (N &minus; 1). The paper's values (Wagner et al., Tables 1 and 2) in "
       "grey.</p>\n";
  h << "<nav><a href='#tables'>Tables 1 and 2</a> &middot; <a href='#held-out'>held-out</a> "
       "&middot; <a href='#transforms'>transforms</a> &middot; <a href='#rejected'>rejected "
       "pairs</a> &middot; <a href='#figures'>figures</a> &middot; <a href='#field'>field "
       "maps</a> &middot; "
       "<a href='#provenance'>provenance</a></nav>\n";
}

void write_tables(std::ostream& h, const json& j) {
  h << "<h2 id=tables>Before compensation (Table 1): e = p<sub>T</sub> &minus; p<sub>W</sub></h2>\n"
    << html_stats_table(j.value("before", json::object()), false, 0);
  h << "<h2>After compensation (Table 2): e' = p<sub>T</sub> &minus; C<sup>&minus;1</sup> "
       "p<sub>W</sub>, inliers</h2>\n"
    << html_stats_table(j.value("after", json::object()), true, 1);
  const json reduction = j.value("reduction", json());
  h << "<p>Reduction of the mean &epsilon;: <b>"
    << (reduction.is_number() ? num(json(100.0 * reduction.get<double>()), 1) + " %"
                              : std::string("none to make (no deviation before)"))
    << "</b> (the paper: 93.4 %). These are figures on the fitting points.</p>\n";
  const auto ho = j.value("held_out", json::object());
  const json after = j.value("after", json::object());
  if (ho.contains("stats"))
    h << "<h2 id=held-out>Held-out points: e' of each pair with C fitted without its fold ("
      << ho.value("folds", 0) << " folds, seed " << ho.value("seed", 0) << ")</h2>\n"
      << "<p class=note>Beside it, coreg's own figures on the fitting points (Table 2 above): "
         "the paper gives no held-out figures.</p>\n"
      << html_stats_table(ho["stats"], true, 1, &after, "fitting points (Table 2)");
}

void write_transforms(std::ostream& h, const json& j) {
  h << "<h2 id=transforms>Transforms</h2>\n"
    << transform_block("T<sub>C</sub>", j.value("T_C", json::object()), "frame B_W")
    << transform_block("B_T T'<sub>B_W</sub> (Eq. 5, corrected)",
                       j.value("B_T_T_B_W_corrected", json::object()), "")
    << transform_block("B_T T<sub>B_W</sub> (given)", j.value("B_T_T_B_W", json::object()), "");
  const auto unc = j.value("T_C_uncertainty", json::object());
  const auto sd = unc.value("std_deg_mm", json::array());
  if (!sd.is_array() || sd.size() != 6) return;
  h << "<p>T<sub>C</sub> standard uncertainty (from the fit over the inliers, "
    << unc.value("pairs", 0) << " pairs; a motion applied on the left, frame B_W): rotation ("
    << num(sd[0], 4) << ", " << num(sd[1], 4) << ", " << num(sd[2], 4) << ") deg, translation ("
    << num(sd[3], 4) << ", " << num(sd[4], 4) << ", " << num(sd[5], 4) << ") mm.";
  const auto bs = unc.value("bootstrap", json::object());
  if (!bs.empty())
    h << " Bootstrap (" << bs.value("resamples", 0) << " resamples, seed " << bs.value("seed", 0)
      << "): with " << num(json(100 * bs.value("level", 0.0)), 0)
      << " % confidence the rotation is within " << num(bs.value("rotation_deg", json()), 4)
      << " deg and the translation within " << num(bs.value("translation_mm", json()), 4)
      << " mm of the estimate.";
  h << " These are figures on the fitting points.</p>\n";
}

void write_rejected(std::ostream& h, const json& j) {
  h << "<h2 id=rejected>Rejected pairs</h2>\n";
  const auto rej = j.value("rejected_detail", json::array());
  if (rej.empty()) {
    h << "<p>None (rejection: "
      << esc(j.value("settings", json::object()).value("reject", std::string("none")))
      << ").</p>\n";
    return;
  }
  h << "<table><tr><th>id</th><th>residual (mm)</th><th>reason</th></tr>\n";
  for (const auto& x : rej)
    h << "<tr><td>" << esc(x.value("id", std::string())) << "</td><td>"
      << num(x.value("residual_mm", json())) << "</td><td style='text-align:left'>"
      << esc(x.value("reason", std::string())) << "</td></tr>\n";
  h << "</table>\n";
}

// An image with its caption, as wide as the page allows.
std::string figure(const std::string& file, const std::string& caption) {
  return "<figure><img src='" + file + "' alt='" + esc(caption) + "'><figcaption>" + esc(caption) +
         "</figcaption></figure>";
}

bool is_field(const MapFile& m) {
  return m.file.rfind("field_", 0) == 0;
}

// Each component's field maps (draw_maps's order: the overview before and after, then each
// layer's before, after and after on its own range): the overviews side by side, the layers
// folded under them, three to a row.
void write_field_figures(std::ostream& h, const std::vector<MapFile>& maps) {
  h << "<h3 id=field>Heat maps of the field on every z layer</h3>\n"
       "<p class=note>Each component interpolated linearly between the measured points of "
       "each layer (Delaunay triangles, nothing outside their hull), with contours: every layer "
       "on one page before | after on one colour range, then each layer on its own, where the "
       "after map also has its own range to show what is left.</p>\n";
  for (const Component c : {Component::Eps, Component::X, Component::Y, Component::Z}) {
    const std::string prefix = "field_" + component_name(c) + "_";
    std::vector<const MapFile*> own;
    for (const MapFile& m : maps)
      if (m.file.rfind(prefix, 0) == 0) own.push_back(&m);
    if (own.size() < 2) continue;
    h << "<h4>" << esc(component_name(c)) << "</h4>\n<div class=pair>"
      << figure(own[0]->file, own[0]->title) << figure(own[1]->file, own[1]->title) << "</div>\n";
    const std::size_t layers = (own.size() - 2) / 3;
    if (layers == 0) continue;
    h << "<details><summary>" << esc(component_name(c)) << " on each of the " << layers
      << " layers of 3 points or more: before | after on the shared range | after on its own "
         "range</summary>\n";
    for (std::size_t k = 2; k + 2 < own.size(); k += 3)
      h << "<div class=pair>" << figure(own[k]->file, own[k]->title)
        << figure(own[k + 1]->file, own[k + 1]->title)
        << figure(own[k + 2]->file, own[k + 2]->title) << "</div>\n";
    h << "</details>\n";
  }
}

void write_figures(std::ostream& h, bool path, const std::vector<MapFile>& maps) {
  h << "<h2 id=figures>Figures</h2>\n";
  if (path)
    h << "<h3>Measurement path (Figure 7)</h3>"
      << figure("path.png", "Measurement path in plan order (Figure 7)") << "\n";
  h << "<h3>Accuracy maps (Figure 8), before | after, one colour range and line scale per "
       "pair</h3>\n";
  for (std::size_t i = 0; i + 1 < maps.size(); i += 2)
    if (!is_field(maps[i]))
      h << "<div class=pair>" << figure(maps[i].file, maps[i].title)
        << figure(maps[i + 1].file, maps[i + 1].title) << "</div>\n";
  write_field_figures(h, maps);
  h << "<h3>Deviations per point (Figure 9)</h3>"
    << figure("per_point.png", "x_e, y_e, z_e and eps per point, before and after (Figure 9)")
    << "\n<h3>Box-and-whisker diagram (Figure 10)</h3>"
    << figure("boxplot.png", "Distribution before and after compensation (Figure 10)") << "\n";
}

// The report's maps: the lines maps (Figure 8) of `job.maps`, then the field of every component
// on every layer (map --kind field).
std::vector<MapFile> report_maps(const ReportJob& job, const std::string& dir, bool draw) {
  std::vector<MapFile> maps = draw_maps(job.results, job.maps, dir, draw);
  MapOptions field = job.maps;
  field.kind = "field";
  field.views = "all";
  field.components = "eps,x,y,z";
  field.field_layers = true;
  field.per_layer = false;
  for (MapFile& f : draw_maps(job.results, field, dir, draw)) maps.push_back(std::move(f));
  return maps;
}

void require_compensation(const PointResults& r) {
  if (!r.has_after)
    throw InputError(r.source, 0, "points",
                     "no e_after_mm: a report needs the JSON of coreg compensate --json");
}

}  // namespace

std::vector<std::string> report_files(const ReportJob& job) {
  require_compensation(job.results);
  std::vector<std::string> names = {"index.html", "per_point.png", "boxplot.png"};
  if (job.plan) names.push_back("path.png");
  for (const auto& m : report_maps(job, ".", false)) names.push_back(m.file);
  return names;
}

std::string report_html(const ReportJob& job, const std::vector<MapFile>& maps) {
  const json& j = job.results.json;
  std::ostringstream h;
  write_head(h, job);
  write_tables(h, j);
  write_transforms(h, j);
  write_rejected(h, j);
  write_figures(h, job.plan.has_value(), maps);
  h << "<h2 id=provenance>Provenance</h2>\n<p>Compensation made by coreg "
    << esc(j.value("coreg_version", std::string("?"))) << ": <code>"
    << esc(j.value("command", std::string("?"))) << "</code><br>This report made by coreg "
    << coreg_version() << ": <code>" << esc(job.command) << "</code></p>\n</body></html>\n";
  return h.str();
}

std::vector<std::string> report_outputs() {
  std::vector<std::string> names = map_outputs();
  for (const char* n : {"index.html", "per_point.png", "boxplot.png", "path.png"})
    names.emplace_back(n);
  return names;
}

std::size_t write_report(const ReportJob& job, const std::string& dir,
                         const std::string& flag) {
  require_compensation(job.results);
  const PointResults& r = job.results;
  OutputTransaction outputs;  // the caller's, or the report's own
  // The page first (a bad value fails before any file is made), then the figures, in a folder
  // of their own that replaces `dir` whole.
  const std::string page = report_html(job, report_maps(job, dir, false));
  const std::filesystem::path d(stage_folder(dir, report_outputs(), flag));
  const auto maps = report_maps(job, d.string(), true);
  const FigureStyle& style = job.maps.style;
  render_per_point(r.e, &r.e_after, "Deviations per point (Figure 9)", style,
                   (d / "per_point.png").string());
  render_boxplot(r.e, &r.e_after, "Distribution before and after compensation (Figure 10)", style,
                 (d / "boxplot.png").string());
  if (job.plan) {
    Eigen::Matrix3Xd P(3, static_cast<Eigen::Index>(job.plan->points.size()));
    for (std::size_t i = 0; i < job.plan->points.size(); ++i)
      P.col(static_cast<Eigen::Index>(i)) = job.plan->points[i].p_b_t;
    render_path(P, "Measurement path (Figure 7)", style, (d / "path.png").string());
  }
  write_file_atomic((d / "index.html").string(), [&](std::ostream& f) { f << page; });
  outputs.commit();
  return maps.size() + 2 + (job.plan ? 1 : 0);
}

}  // namespace coreg
