#include "figures.hpp"

#include <algorithm>
#include <filesystem>
#include <iostream>

#include "common.hpp"
#include "coreg/core/error.hpp"
#include "coreg/io/bounds.hpp"
#include "coreg/io/json_fields.hpp"
#include "coreg/io/transform_file.hpp"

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

FigureStyle StyleOptions::style() const {
  FigureStyle s;
  const auto x = size.find('x');
  try {
    if (x == std::string::npos) throw std::invalid_argument("no x");
    std::size_t used = 0;
    s.width_in = std::stod(size.substr(0, x), &used);
    s.height_in = std::stod(size.substr(x + 1));
  } catch (const std::exception&) {
    throw InputError("--size '" + size + "': expected WxH in inches, e.g. 8x6");
  }
  if (!(s.width_in >= 2 && s.height_in >= 2 && s.width_in * dpi <= 20000 &&
        s.height_in * dpi <= 20000))
    throw InputError("--size '" + size + "': at least 2x2 inches and at most 20000 pixels a side");
  s.dpi = dpi;
  s.colormap = parse_colormap(colormap);
  return s;
}

std::optional<std::pair<double, double>> StyleOptions::colour_range() const {
  if (range.empty()) return std::nullopt;
  const auto c = range.find(':');
  try {
    if (c == std::string::npos) throw std::invalid_argument("no colon");
    const double lo = std::stod(range.substr(0, c)), hi = std::stod(range.substr(c + 1));
    if (!(hi > lo)) throw std::invalid_argument("empty");
    return std::make_pair(lo, hi);
  } catch (const std::exception&) {
    throw InputError("--range '" + range + "': expected LO:HI in mm with LO < HI, e.g. 0:8");
  }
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
