#include "coreg/io/text_table.hpp"

#include <fast_float/fast_float.h>
#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>

#include "coreg/core/error.hpp"
#include "coreg/core/warnings.hpp"
#include "number.hpp"
#include "read_block.hpp"

namespace coreg {
namespace {

// std::isspace in the C locale, inlined: blank, \t, \n, \v, \f, \r.
inline bool is_space(char c) {
  return c == ' ' || (c >= '\t' && c <= '\r');
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && is_space(s.front())) s.remove_prefix(1);
  while (!s.empty() && is_space(s.back())) s.remove_suffix(1);
  return s;
}

std::string_view unquote(std::string_view s) {
  s = trim(s);
  if (s.size() >= 2 && s.front() == '"' && s.back() == '"') s = s.substr(1, s.size() - 2);
  return s;
}

// The fields of a line, trimmed and unquoted, as views into it; `out` keeps its capacity.
// `quotes`: whether the line holds a '"' (without, a delimiter always ends a field).
void split_into(std::string_view line, char delimiter, std::vector<std::string_view>& out,
                bool quotes = true) {
  out.clear();
  if (delimiter == ' ') {
    std::size_t i = 0;
    while (i < line.size()) {
      while (i < line.size() && is_space(line[i])) ++i;
      if (i >= line.size()) break;
      std::size_t j = i;
      while (j < line.size() && !is_space(line[j])) ++j;
      out.push_back(unquote(line.substr(i, j - i)));
      i = j;
    }
    return;
  }
  if (!quotes) {
    for (;;) {
      const std::size_t end = line.find(delimiter);
      out.push_back(trim(line.substr(0, end)));
      if (end == std::string_view::npos) return;
      line.remove_prefix(end + 1);
    }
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
}

// RFC 4180: within a field in quotes a quote is written twice ("say ""hi"""). Each such field of
// `line` (its opening quote just before it) is unescaped into `own`, which keeps the text while
// the row's views are used.
void unescape_quotes(std::string_view line, std::vector<std::string_view>& fields,
                     std::vector<std::string>& own) {
  own.resize(fields.size());
  for (std::size_t i = 0; i < fields.size(); ++i) {
    const std::string_view f = fields[i];
    if (f.find("\"\"") == std::string_view::npos || f.data() == line.data() || f.data()[-1] != '"')
      continue;
    std::string& o = own[i];
    o.clear();
    for (std::size_t k = 0; k < f.size(); ++k) {
      o += f[k];
      if (f[k] == '"' && k + 1 < f.size() && f[k + 1] == '"') ++k;
    }
    fields[i] = o;
  }
}

std::vector<std::string_view> split(std::string_view line, char delimiter) {
  std::vector<std::string_view> out;
  split_into(line, delimiter, out);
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
                                     [](std::string_view f) { return looks_numeric_text(f); });
    const auto tab_fields = split(line, '\t');
    const bool inner_blank =
        std::any_of(tab_fields.begin(), tab_fields.end(),
                    [](std::string_view f) { return f.find(' ') != std::string_view::npos; });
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
  std::array<char, 64> buf;  // only for a decimal comma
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

bool looks_numeric(std::string_view text, const TextFormat& format) {
  double v = 0;
  return read_double(text, uses_comma(text, format), v);
}

double parse_number(std::string_view text, const TextFormat& format, const std::string& file,
                    std::size_t line, const std::string& field) {
  double v = 0;
  if (trim(text).empty()) throw InputError(file, line, field, "empty, expected a number");
  if (!read_double(text, uses_comma(text, format), v))
    throw InputError(file, line, field, quote_text(text) + " is not a number");
  if (!std::isfinite(v)) {
    if (!detail::spells_nonfinite(std::string(text)))
      throw InputError(file, line, field,
                       quote_text(text) + " is out of the range of a double");
    throw InputError(file, line, field, quote_text(text) + " is not a finite number");
  }
  return v;
}

struct TextScanner::State {
  std::string path;
  TextFormat format;
  TextRowVisitor visit;
  TextLineHook fast;
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> in{nullptr, &std::fclose};
  TextScan scan;
  std::size_t line_no = 0;   // lines scanned so far (the last one's number)
  bool first = true;         // no data row or header seen yet
  std::size_t padded = 0;    // lines that ended in NUL bytes (padding some exporters write)
  std::size_t width = 0;     // fields a row must have: the header's, else the first row's
  std::uint64_t offset = 0;  // where the line being scanned starts
  std::vector<std::string_view> fields;
  std::vector<std::string> unescaped;  // fields with doubled quotes, as the views hold them
  std::string buf;

  void one_line(std::string_view line);
};

void TextScanner::State::one_line(std::string_view line) {
  ++line_no;
  if (line_no == 1 && line.substr(0, 3) == "\xEF\xBB\xBF") line.remove_prefix(3);  // UTF-8 BOM
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  if (!line.empty() && line.back() == '\0') {
    // NUL padding at a line's end (fixed-width exports) is no data: read without it, counted.
    while (!line.empty() && line.back() == '\0') line.remove_suffix(1);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    ++padded;
  }
  if (!first && fast && fast(line_no, line)) {
    ++scan.rows;
    return;
  }
  // One branch-free pass (the compiler vectorises it); the byte is looked for only if any.
  unsigned control = 0, quotes = 0;
  for (const char c : line) {
    const auto u = static_cast<unsigned char>(c);
    control |= static_cast<unsigned>(u < 0x20) & static_cast<unsigned>(u != '\t');
    quotes += static_cast<unsigned>(u == '"');
  }
  if (control)
    for (const char c : line)
      if (static_cast<unsigned char>(c) < 0x20 && c != '\t')
        throw InputError(path, line_no, "",
                         "holds a binary byte (" +
                             std::to_string(static_cast<unsigned>(static_cast<unsigned char>(c))) +
                             "): not a text file");
  const std::string_view t = trim(line);
  if (t.empty() || t.front() == '#') return;
  if (quotes % 2 != 0)
    throw InputError(path, line_no, "",
                     "a quote (\") is not closed; fields in quotes end with a quote");
  if (first) {
    if (format.delimiter == 0) format.delimiter = detect_delimiter(t);
    scan.delimiter = format.delimiter;
  }
  split_into(t, format.delimiter, fields, quotes > 0);
  if (quotes > 0) unescape_quotes(t, fields, unescaped);
  if (first) {
    first = false;
    bool header = format.header == HeaderMode::Yes;
    if (format.header == HeaderMode::Auto)
      header = std::none_of(fields.begin(), fields.end(),
                            [&](std::string_view f) { return looks_numeric(f, format); });
    width = fields.size();
    if (header) {
      scan.header.assign(fields.begin(), fields.end());
      return;
    }
  } else if (fields.size() != width) {
    // A field too many or too few shifts every column after it: never read such a row.
    throw InputError(path, line_no, "",
                     "the row has " + std::to_string(fields.size()) + " fields, " +
                         (scan.header.empty() ? "the first row " : "the header ") +
                         std::to_string(width) +
                         ": a delimiter too many or too few (or one inside a field without "
                         "quotes)");
  }
  visit(scan, line_no, fields);
  ++scan.rows;
}

TextScanner::TextScanner(const std::string& path, const TextFormat& format, TextRowVisitor visit,
                         TextLineHook fast)
    : s_(std::make_unique<State>()) {
  s_->path = path;
  s_->format = format;
  s_->visit = std::move(visit);
  s_->fast = std::move(fast);
  s_->in.reset(std::fopen(path.c_str(), "rb"));
  if (!s_->in) throw InputError(path, 0, "", "cannot open the file");
  s_->scan.source = path;
}

TextScanner::~TextScanner() = default;

void TextScanner::scan(std::uint64_t begin, std::uint64_t end, std::size_t lines_before) {
  State& st = *s_;
  std::FILE* in = st.in.get();
  st.line_no = lines_before;
  st.offset = begin;
  if (begin >= end) return;
  if (begin > static_cast<std::uint64_t>(std::numeric_limits<long>::max()) ||
      std::fseek(in, static_cast<long>(begin), SEEK_SET) != 0)
    throw InputError(st.path, lines_before + 1, "", "cannot seek in the file");
  // Blocks of 64 KiB, or one block of the file's size when it is smaller (a small file, as a
  // fuzzer makes a million of, costs no big buffer); a line that runs over a block's end is
  // carried into the next.
  const std::size_t block = detail::read_block(in);
  std::string& buf = st.buf;
  buf.clear();
  std::size_t at = 0;      // the unread part of buf starts here (at file offset st.offset)
  std::size_t search = 0;  // and holds no newline before here
  bool eof = false;
  while (!eof) {
    buf.erase(0, at);
    search -= at;
    at = 0;
    const std::size_t have = buf.size();
    buf.resize(have + block);
    const std::size_t got = std::fread(buf.data() + have, 1, block, in);
    buf.resize(have + got);
    if (got < block) {
      if (std::ferror(in)) throw InputError(st.path, st.line_no, "", "read error");
      eof = true;
    }
    for (;;) {
      if (st.offset >= end) return;
      const void* nl = std::memchr(buf.data() + search, '\n', buf.size() - search);
      if (!nl) {
        search = buf.size();
        break;
      }
      const auto stop = static_cast<std::size_t>(static_cast<const char*>(nl) - buf.data());
      st.one_line(std::string_view(buf.data() + at, stop - at));
      st.offset += stop + 1 - at;
      at = search = stop + 1;
    }
  }
  if (at < buf.size() && st.offset < end) {
    st.one_line(std::string_view(buf.data() + at, buf.size() - at));
    st.offset += buf.size() - at;
  }
}

TextScan TextScanner::finish() const {
  if (s_->scan.rows == 0)
    throw InputError(s_->path, 0, "",
                     s_->line_no == 0 ? "the file is empty" : "the file has no data rows");
  if (s_->padded > 0)
    warn(s_->path + ": " + std::to_string(s_->padded) + " line" + (s_->padded == 1 ? "" : "s") +
         " ended in NUL bytes (padding); read without them");
  return s_->scan;
}

void TextScanner::count_rows(std::size_t rows) {
  s_->scan.rows += rows;
}

TextScan scan_text_table(const std::string& path, const TextFormat& format,
                         const TextRowVisitor& visit, const TextLineHook& fast) {
  TextScanner scanner(path, format, visit, fast);
  scanner.scan(0, std::numeric_limits<std::uint64_t>::max(), 0);
  return scanner.finish();
}

TextTable read_text_table(const std::string& path, const TextFormat& format) {
  TextTable table;
  const TextScan scan = scan_text_table(
      path, format,
      [&](const TextScan&, std::size_t line, const std::vector<std::string_view>& fields) {
        table.rows.push_back({line, std::vector<std::string>(fields.begin(), fields.end())});
      });
  table.source = scan.source;
  table.delimiter = scan.delimiter;
  table.header = scan.header;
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
  for (const auto& h : table.header) names += (names.empty() ? "" : ", ") + quote_text(h, 40);
  if (names.size() > 2000) names = names.substr(0, 2000) + ", ...";
  throw InputError(table.source, 0, "",
                   option_name + ": no column named " + quote_text(s) +
                       (table.header.empty() ? " (the file has no header row; give 1-based indices)"
                                             : "; the header has " + names));
}

std::string quote_text(std::string_view text, std::size_t max) {
  if (text.size() <= max) return "'" + std::string(text) + "'";
  return "'" + std::string(text.substr(0, max)) + "...' (" + std::to_string(text.size()) +
         " characters)";
}

std::string csv_field(std::string_view text) {
  bool quote = text.empty() || text.front() == '#' || is_space(text.front()) ||
               is_space(text.back());
  for (const char c : text) {
    if (static_cast<unsigned char>(c) < 0x20 && c != '\t')
      throw InputError(quote_text(text) +
                       ": holds a line break or a control character, which no text file coreg "
                       "reads can hold");
    quote |= c == ',' || c == ';' || c == '\t' || c == '"';
  }
  if (!quote) return std::string(text);
  std::string out = "\"";
  for (const char c : text) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + '"';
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

std::string format_significant(double value, int digits) {
  std::array<char, 64> buf{};
  std::snprintf(buf.data(), buf.size(), "%.*g", digits, value);
  return buf.data();
}

std::vector<std::string> split_list(const std::string& s) {
  std::vector<std::string> out;
  std::string cur;
  for (const char c : s) {
    if (c == ',') {
      out.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  out.push_back(cur);
  return out;
}

}  // namespace coreg
