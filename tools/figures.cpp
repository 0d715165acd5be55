#include "figures.hpp"

#include <filesystem>

#include "common.hpp"
#include "coreg/core/error.hpp"

namespace coreg::cli {
void StyleOptions::add_to(CLI::App& cmd, Flags which) {
  add_parameter(cmd, "style.size", size);
  add_parameter(cmd, "style.dpi", dpi)->check(CLI::Range(30.0, 1200.0));
  if (which == Flags::Size) return;
  add_parameter(cmd, "style.colormap", colormap)
      ->check(CLI::IsMember({"viridis", "turbo", "plasma", "jet"}));
  if (which == Flags::Colour) {
    add_parameter(cmd, "style.range", range);
    return;
  }
  add_parameter(cmd, "maps.range", range);
  add_parameter(cmd, "maps.scale", scale)->check(positive_number());
}

namespace {
const char* const kRangeNote = " in mm with LO < HI, e.g. 0:8";
}  // namespace

FigureStyle StyleOptions::style() const {
  FigureStyle s;
  std::tie(s.width_in, s.height_in) =
      two_numbers(size, 'x', "--size", {"W", "H"}, " in inches, e.g. 8x6");
  if (!(s.width_in >= 2 && s.height_in >= 2 && s.width_in * dpi <= 20000 &&
        s.height_in * dpi <= 20000))
    throw InputError("--size '" + size + "': at least 2x2 inches and at most 20000 pixels a side");
  s.dpi = dpi;
  s.colormap = parse_colormap(colormap);
  return s;
}

std::optional<std::pair<double, double>> StyleOptions::colour_range() const {
  if (range.empty()) return std::nullopt;
  const auto r = two_numbers(range, ':', "--range", {"LO", "HI"}, kRangeNote);
  if (!(r.second > r.first))
    throw InputError("--range '" + range + "': expected LO:HI" + kRangeNote);
  return r;
}

MapOptions StyleOptions::map_options(const std::string& views,
                                     const std::string& components) const {
  MapOptions m;
  m.views = views;
  m.components = components;
  m.style = style();
  m.range = colour_range();
  m.scale = scale;
  return m;
}

}  // namespace coreg::cli
