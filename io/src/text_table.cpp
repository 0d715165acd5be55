#include "coreg/io/text_table.hpp"

#include <fast_float/fast_float.h>
#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "coreg/io/error.hpp"
#include "number.hpp"

namespace coreg {
namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return s;
}

std::string unquote(std::string_view s) {
  s = trim(s);
  if (s.size() >= 2 && s.front() == '"' && s.back() == '"') s = s.substr(1, s.size() - 2);
  return std::string(s);
}

std::vector<std::string> split(std::string_view line, char delimiter) {
  std::vector<std::string> out;
  if (delimiter == ' ') {
    std::size_t i = 0;
    while (i < line.size()) {
      while (i < line.size() && std::isspace(static_cast<unsigned char>(line[i]))) ++i;
      if (i >= line.size()) break;
      std::size_t j = i;
      while (j < line.size() && !std::isspace(static_cast<unsigned char>(line[j]))) ++j;
      out.push_back(unquote(line.substr(i, j - i)));
      i = j;
    }
    return out;
  }
  std::size_t start = 0;
  bool quoted = false;
  for (std::size_t i = 0; i <= line.size(); ++i) {
    if (i < line.size() && line[i] == '"') quoted = !quoted;
    if (i == line.size() || (line[i] == delimiter && !quoted)) {
      out.push_back(unquote(line.substr(start, i - start)));
      start = i + 1;
    }
  }
  return out;
}

bool looks_numeric_text(std::string_view s);

char detect_delimiter(std::string_view line) {
  if (line.find(';') != std::string_view::npos) return ';';
  if (line.find('\t') != std::string_view::npos) {
    // Tabs and blanks mixed between numbers ("1.5\t2.5   3.5") are whitespace columns; a tab
    // file keeps its tabs ("Point name\tX\tY").
    const auto fields = split(line, ' ');
    const bool numbers = std::all_of(fields.begin(), fields.end(),
                                     [](const std::string& f) { return looks_numeric_text(f); });
    const auto tab_fields = split(line, '\t');
    const bool inner_blank =
        std::any_of(tab_fields.begin(), tab_fields.end(),
                    [](const std::string& f) { return f.find(' ') != std::string::npos; });
    return numbers && inner_blank ? ' ' : '\t';
  }
  if (line.find(',') != std::string_view::npos) return ',';
  return ' ';
}

// Reads a number with fast_float; the text may use a decimal comma when `comma` is set.
// Returns false when the text is not exactly one number.
bool read_double(std::string_view s, bool comma, double& value) {
  s = trim(s);
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (s.empty()) return false;
  std::array<char, 64> buf{};
  if (comma) {
    if (s.size() >= buf.size() || s.find('.') != std::string_view::npos) return false;
    std::copy(s.begin(), s.end(), buf.begin());
    std::replace(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(s.size()), ',', '.');
    s = std::string_view(buf.data(), s.size());
  }
  const auto r = fast_float::from_chars(s.data(), s.data() + s.size(), value);
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

bool looks_numeric_text(std::string_view s) {
  double v = 0;
  return read_double(s, false, v) || read_double(s, true, v);
}

bool uses_comma(std::string_view s, const TextFormat& format) {
  switch (format.decimal) {
    case Decimal::Comma:
      return true;
    case Decimal::Point:
      return false;
    case Decimal::Auto:
      break;
  }
  return format.delimiter != ',' && s.find(',') != std::string_view::npos &&
         s.find('.') == std::string_view::npos;
}

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

}  // namespace

bool looks_numeric(const std::string& text, const TextFormat& format) {
  double v = 0;
  return read_double(text, uses_comma(text, format), v);
}

double parse_number(const std::string& text, const TextFormat& format, const std::string& file,
                    std::size_t line, const std::string& field) {
  double v = 0;
  if (trim(text).empty()) throw InputError(file, line, field, "empty, expected a number");
  if (!read_double(text, uses_comma(text, format), v))
    throw InputError(file, line, field, "'" + text + "' is not a number");
  if (!std::isfinite(v)) {
    if (!detail::spells_nonfinite(text))
      throw InputError(file, line, field, "'" + text + "' is out of the range of a double");
    throw InputError(file, line, field, "'" + text + "' is not a finite number");
  }
  return v;
}

TextTable read_text_table(const std::string& path, const TextFormat& format_in) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, "", "cannot open the file");
  TextTable table;
  table.source = path;
  TextFormat format = format_in;
  std::string raw;
  std::size_t line_no = 0;
  bool first = true;
  while (std::getline(in, raw)) {
    ++line_no;
    std::string_view line(raw);
    if (line_no == 1 && line.substr(0, 3) == "\xEF\xBB\xBF") line.remove_prefix(3);  // UTF-8 BOM
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    for (const char c : line)
      if (static_cast<unsigned char>(c) < 0x20 && c != '\t')
        throw InputError(path, line_no, "",
                         "holds a binary byte (" +
                             std::to_string(static_cast<unsigned>(static_cast<unsigned char>(c))) +
                             "): not a text file");
    const std::string_view t = trim(line);
    if (t.empty() || t.front() == '#') continue;
    if (std::count(t.begin(), t.end(), '"') % 2 != 0)
      throw InputError(path, line_no, "",
                       "a quote (\") is not closed; fields in quotes end with a quote");
    if (first) {
      if (format.delimiter == 0) format.delimiter = detect_delimiter(t);
      table.delimiter = format.delimiter;
    }
    std::vector<std::string> fields = split(t, format.delimiter);
    if (first) {
      first = false;
      bool header = format.header == HeaderMode::Yes;
      if (format.header == HeaderMode::Auto)
        header = std::none_of(fields.begin(), fields.end(),
                              [&](const std::string& f) { return looks_numeric(f, format); });
      if (header) {
        table.header = std::move(fields);
        continue;
      }
    }
    table.rows.push_back({line_no, std::move(fields)});
  }
  if (in.bad()) throw InputError(path, line_no, "", "read error");
  if (table.rows.empty())
    throw InputError(path, 0, "", line_no == 0 ? "the file is empty" : "the file has no data rows");
  return table;
}

std::size_t resolve_column(const TextTable& table, const std::string& spec,
                           const std::string& option_name) {
  const std::string s = std::string(trim(spec));
  if (!s.empty() &&
      std::all_of(s.begin(), s.end(), [](unsigned char c) { return std::isdigit(c); })) {
    const unsigned long index = std::stoul(s);
    if (index == 0)
      throw InputError(table.source, 0, "", option_name + ": column indices start at 1, got 0");
    return index - 1;
  }
  for (std::size_t i = 0; i < table.header.size(); ++i)
    if (lower(table.header[i]) == lower(s)) return i;
  std::string names;
  for (const auto& h : table.header) names += (names.empty() ? "" : ", ") + ("'" + h + "'");
  throw InputError(table.source, 0, "",
                   option_name + ": no column named '" + s + "'" +
                       (table.header.empty() ? " (the file has no header row; give 1-based indices)"
                                             : "; the header has " + names));
}

std::string format_number(double value) {
  std::array<char, 32> buf{};
  const auto r = std::to_chars(buf.data(), buf.data() + buf.size(), value);
  return std::string(buf.data(), r.ptr);
}

std::string format_fixed(double value, int decimals) {
  std::array<char, 352> buf{};
  std::snprintf(buf.data(), buf.size(), "%.*f", decimals, value);
  std::string s = buf.data();
  if (s[0] == '-' && s.find_first_not_of("-0.") == std::string::npos) s.erase(0, 1);
  return s;
}

}  // namespace coreg
