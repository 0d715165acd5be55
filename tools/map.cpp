// coreg map: the accuracy maps of the paper's Figure 8 from an analysis or a compensation.
#include <filesystem>
#include <iostream>
#include <memory>

#include "commands.hpp"
#include "common.hpp"
#include "coreg/core/error.hpp"
#include "coreg/io/output_file.hpp"
#include "figures.hpp"

namespace coreg::cli {
namespace {

struct MapOptions {
  std::string compensation, analysis, output, view = "all", component = "all";
  coreg::MapOptions kind;  // kind, per_layer, layer_tolerance_mm, slice_mm: the library's defaults
  StyleOptions style;
  coreg::MapOptions maps() const {
    coreg::MapOptions m = style.map_options(view, component);
    m.kind = kind.kind;
    m.per_layer = kind.per_layer;
    m.layer_tolerance_mm = kind.layer_tolerance_mm;
    m.slice_mm = kind.slice_mm;
    return m;
  }
};

int run(const MapOptions& o) {
  refuse_stdout(o.output, "-o", "a folder of PNG images");
  if (o.compensation.empty() == o.analysis.empty())
    throw InputError("give one of --compensation (before and after) or --analysis (before)");
  const PointResults r = read_point_results(o.compensation.empty() ? o.analysis : o.compensation);
  if (!o.compensation.empty() && !r.has_after)
    throw InputError(o.compensation, 0, "points",
                     "no e_after_mm: this is an analysis; pass it with --analysis");
  o.style.style();  // bad flags fail before anything is made
  o.style.colour_range();
  // No map may replace an input (a map given as --compensation, say).
  std::vector<std::string> names;
  for (const auto& m : draw_maps(r, o.maps(), o.output, false)) names.push_back(m.file);
  check_folder_outputs(o.output, names, {o.compensation, o.analysis}, "-o");
  check_output_folder(o.output, "-o");
  const auto maps = write_maps(r, o.maps(), o.output, "-o");
  for (const auto& m : maps)
    std::cerr << "wrote " << (std::filesystem::path(o.output) / m.file).string() << "\n";
  return kOk;
}

}  // namespace

Runner add_map(CLI::App& app) {
  auto o = std::make_shared<MapOptions>();
  CLI::App* cmd = app.add_subcommand("map", job_text("map"));
  add_input(*cmd, "map.compensation", o->compensation);
  add_input(*cmd, "map.analysis", o->analysis);
  add_parameter(*cmd, "map.view", o->view);
  add_parameter(*cmd, "map.component", o->component);
  add_parameter(*cmd, "map.kind", o->kind.kind)->check(CLI::IsMember({"lines", "field"}));
  add_parameter(*cmd, "map.per_layer", o->kind.per_layer);
  add_parameter(*cmd, "map.layer_tolerance", o->kind.layer_tolerance_mm)->check(positive_number());
  add_parameter(*cmd, "map.slice", o->kind.slice_mm)->check(CLI::NonNegativeNumber);
  add_parameter(*cmd, "map.output", o->output)->required();
  o->style.add_to(*cmd);
  return [o]() { return run(*o); };
}

}  // namespace coreg::cli
