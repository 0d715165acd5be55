#include "coreg/io/point_file.hpp"

#include <fast_float/fast_float.h>
#include <algorithm>
#include <atomic>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <future>
#include <limits>
#include <memory>
#include <optional>
#include <system_error>
#include <thread>

#include "cloud_file.hpp"
#include "coreg/core/error.hpp"
#include "coreg/core/id_index.hpp"
#include "coreg/core/memory.hpp"
#include "coreg/io/output_file.hpp"
#include "pcd_header.hpp"
#include "read_block.hpp"

namespace coreg {
namespace {

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// A header name and the length unit it carries, as "X [mm]", "x (mm)" or "Y/m" write it: the
// name without the unit, and the unit's factor to mm (none when the name carries no unit).
struct HeaderName {
  std::string name;
  std::optional<double> unit_to_mm;
  std::string unit;
};

std::optional<double> length_unit(const std::string& u) {
  const std::string l = lower(u);
  if (l == "mm") return 1.0;
  if (l == "cm") return 10.0;
  if (l == "m") return 1000.0;
  if (l == "um" || l == "\u00b5m") return 1e-3;
  return std::nullopt;
}

std::string unit_name(double unit_to_mm) {
  for (const char* u : {"mm", "cm", "m", "um"})
    if (length_unit(u) == unit_to_mm) return u;
  return format_number(unit_to_mm) + " mm";
}

HeaderName split_unit(const std::string& header) {
  std::string h = header;
  while (!h.empty() && std::isspace(static_cast<unsigned char>(h.back()))) h.pop_back();
  const auto with = [&](std::size_t cut, std::size_t begin, std::size_t end) -> HeaderName {
    std::string name = h.substr(0, cut), unit = h.substr(begin, end - begin);
    while (!name.empty() && std::isspace(static_cast<unsigned char>(name.back()))) name.pop_back();
    const auto f = length_unit(unit);
    if (!f || name.empty()) return {h, std::nullopt, ""};
    return {name, f, unit};
  };
  if (!h.empty() && (h.back() == ']' || h.back() == ')')) {
    const std::size_t open = h.rfind(h.back() == ']' ? '[' : '(');
    if (open != std::string::npos) return with(open, open + 1, h.size() - 1);
  }
  const std::size_t slash = h.rfind('/');
  if (slash != std::string::npos) return with(slash, slash + 1, h.size());
  return {h, std::nullopt, ""};
}

// A header column for axis `axis` ("x"): named exactly so, or ending in "_x", " x", ".x", "-x"
// (a unit it carries, "x [mm]", aside).
std::optional<std::size_t> find_axis_column(const TextTable& table, const std::string& axis) {
  std::vector<std::size_t> exact;
  std::vector<std::size_t> suffix;
  for (std::size_t i = 0; i < table.header.size(); ++i) {
    const std::string h = lower(split_unit(table.header[i]).name);
    if (h == axis) exact.push_back(i);
    for (const char sep : {'_', ' ', '.', '-'})
      if (ends_with(h, std::string(1, sep) + axis)) suffix.push_back(i);
  }
  if (exact.size() == 1) return exact.front();
  if (exact.empty() && suffix.size() == 1) return suffix.front();
  const auto& cands = exact.empty() ? suffix : exact;
  if (cands.empty()) return std::nullopt;
  std::string names;
  for (const auto c : cands)
    names += (names.empty() ? "'" : ", '") + table.header[c] + "' (" + std::to_string(c + 1) + ")";
  throw InputError(table.source, 0, "",
                   "columns " + names + " all look like " + axis + "; choose with --columns");
}

std::string ext_of(const std::string& path) {
  return lower(std::filesystem::path(path).extension().string());
}

struct Layout {
  std::array<std::size_t, 3> xyz{};
  std::optional<std::size_t> id;
  std::array<std::string, 3> names{"x", "y", "z"};
  std::string id_name = "id";
  double unit_to_mm = 1;  ///< the caller's, or the unit the header names
};

// The unit of the coordinates: the one the x, y, z header names carry ("x [m]"), which must be
// one for all three and agree with a unit the caller gave, or else the caller's (mm by default).
double coordinate_unit(const TextTable& table, const Layout& L, const PointReadOptions& o) {
  std::optional<double> unit;
  std::size_t with_unit = 0;
  for (std::size_t k = 0; k < 3; ++k) {
    const HeaderName h = split_unit(L.names[k]);
    if (!h.unit_to_mm) continue;
    ++with_unit;
    if (unit && *unit != *h.unit_to_mm)
      throw InputError(table.source, 0, L.names[k],
                       "the header gives the axes different units; coreg reads one unit a file");
    unit = h.unit_to_mm;
  }
  if (!unit) return o.unit_to_mm;
  if (with_unit != 3)
    throw InputError(table.source, 0, "",
                     "the header gives a unit for some of " + L.names[0] + ", " + L.names[1] +
                         ", " + L.names[2] + " only; give it for all three or for none");
  if (o.unit_given && *unit != o.unit_to_mm)
    throw InputError(table.source, 0, L.names[0],
                     "the header says " + split_unit(L.names[0]).unit + " but {unit} says " +
                         unit_name(o.unit_to_mm) + "; give the file's unit once");
  return *unit;
}

Layout choose_layout(const TextTable& table, const PointReadOptions& options, std::size_t n_first,
                     std::size_t first_line, const std::array<std::string, 3>& axes,
                     std::size_t no_header_fields) {
  const std::vector<std::string>& columns = options.columns;
  const std::string& id_spec = options.id_column;
  Layout L;
  L.names = axes;
  const bool header = !table.header.empty();
  if (!columns.empty()) {
    if (columns.size() != 3)
      throw InputError(
          table.source, 0, "",
          "--columns needs three columns (x,y,z), got " + std::to_string(columns.size()));
    for (std::size_t k = 0; k < 3; ++k) L.xyz[k] = resolve_column(table, columns[k], "--columns");
  } else if (header) {
    for (std::size_t k = 0; k < 3; ++k) {
      const auto c = find_axis_column(table, lower(axes[k]));
      if (!c)
        throw InputError(table.source, 0, "",
                         "no column named " + axes[k] + " in the header; choose with --columns");
      L.xyz[k] = *c;
    }
  } else if (n_first == no_header_fields - 1) {
    L.xyz = {0, 1, 2};
  } else if (n_first == no_header_fields) {
    L.xyz = {1, 2, 3};
    if (id_spec.empty()) L.id = 0;
  } else {
    throw InputError(table.source, first_line, "",
                     "cannot tell which columns hold " + axes[0] + ", " + axes[1] + ", " + axes[2] +
                         " in a row of " + std::to_string(n_first) +
                         " fields without a header; give --columns");
  }
  if (header)
    for (std::size_t k = 0; k < 3; ++k)
      if (L.xyz[k] < table.header.size()) L.names[k] = table.header[L.xyz[k]];
  if (lower(id_spec) == "none") {
    L.id.reset();
  } else if (!id_spec.empty()) {
    L.id = resolve_column(table, id_spec, "--id-column");
  } else if (header) {
    for (std::size_t i = 0; i < table.header.size(); ++i) {
      const std::string h = lower(split_unit(table.header[i]).name);
      if (h == "id" || h == "point" || h == "name" || h == "point_id" || h == "pointid") {
        L.id = i;
        break;
      }
    }
  }
  if (L.id && header && *L.id < table.header.size()) L.id_name = table.header[*L.id];
  L.unit_to_mm = header ? coordinate_unit(table, L, options) : options.unit_to_mm;
  return L;
}

// The error names the duplicate whose second copy comes first in the file.
template <typename Line>
void check_unique_ids(const IdList& ids, const std::vector<Line>& lines, const std::string& source,
                      const std::string& id_name) {
  const auto [first, second] = first_duplicate(ids);
  if (second != IdIndex::npos)
    throw InputError(source, lines[second], id_name,
                     "id " + quote_text(ids[second]) + " appears twice (first on line " +
                         std::to_string(lines[first]) + ")");
}

// A finite coordinate in the file's unit, in mm; 1e306 m is no finite number of mm.
double to_mm(double v, double unit_to_mm, const std::string& path, std::size_t line,
             const std::string& field) {
  const double mm = v * unit_to_mm;
  if (std::isfinite(v) && !std::isfinite(mm))
    throw InputError(path, line, field,
                     format_number(v) + " times " + format_number(unit_to_mm) +
                         " is out of the range of a double in mm");
  return within(mm, kMaxCoordinateMm, "mm", "coordinate", path, line, field);
}

// "nan", "+nan" or "-nan" in any case, blanks anywhere: the text's mark of a missing point.
bool marks_missing(std::string_view f) {
  char c[5];
  std::size_t n = 0;
  for (const char ch : f) {
    if (std::isspace(static_cast<unsigned char>(ch))) continue;
    if (n == sizeof c) return false;
    c[n++] = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  }
  std::string_view v(c, n);
  if (!v.empty() && (v.front() == '+' || v.front() == '-')) v.remove_prefix(1);
  return v == "nan";
}

std::string_view field_at(const std::string& source, std::size_t line,
                          const std::vector<std::string_view>& fields, std::size_t index,
                          const std::string& name) {
  if (index >= fields.size())
    throw InputError(source, line, name,
                     "missing: the row has " + std::to_string(fields.size()) +
                         (fields.size() == 1 ? " field" : " fields") + ", column " +
                         std::to_string(index + 1) + " is needed");
  return fields[index];
}

const std::string& field_at(const TextTable& table, const TextRow& row, std::size_t index,
                            const std::string& name) {
  if (index >= row.fields.size())
    throw InputError(table.source, row.line, name,
                     "missing: the row has " + std::to_string(row.fields.size()) +
                         (row.fields.size() == 1 ? " field" : " fields") + ", column " +
                         std::to_string(index + 1) + " is needed");
  return row.fields[index];
}

// The file's lines, counted (at least as many as it has rows, so that the points can be
// allocated once; a pass over a file in the page cache costs a few ms), and where it splits into
// `parts` parts of about equal size for as many threads: part k is [begin[k], begin[k + 1]),
// every begin the start of a line, lines_before[k] the lines before it. begin.back() is the
// file's size.
struct Split {
  std::size_t lines = 1;  // newlines + 1
  std::vector<std::uint64_t> begin{0};
  std::vector<std::size_t> lines_before{0};
  std::size_t parts() const { return begin.size() - 1; }
};

Split count_lines(const std::string& path, std::size_t parts, std::uint64_t size) {
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> in(std::fopen(path.c_str(), "rb"), &std::fclose);
  if (!in) throw InputError(path, 0, "", "cannot open the file");
  std::vector<char> buf(detail::read_block(in.get()));
  Split sp;
  std::size_t k = 1;     // the part whose start is looked for: after a newline at size * k / parts
  std::uint64_t at = 0;  // the buffer's offset in the file
  const auto target = [&] { return size / parts * k + size % parts * k / parts; };
  for (;;) {
    const std::size_t got = std::fread(buf.data(), 1, buf.size(), in.get());
    for (const char* p = buf.data();
         (p = static_cast<const char*>(
              std::memchr(p, '\n', static_cast<std::size_t>(buf.data() + got - p))));
         ++p) {
      ++sp.lines;
      if (k < parts) {
        const std::uint64_t off = at + static_cast<std::uint64_t>(p - buf.data());
        if (off >= target()) {
          if (off + 1 < size) {
            sp.begin.push_back(off + 1);
            sp.lines_before.push_back(sp.lines - 1);
          }
          while (k < parts && off >= target()) ++k;
        }
      }
    }
    at += got;
    if (got < buf.size()) break;
  }
  sp.begin.push_back(std::max(at, sp.begin.back()));
  return sp;
}

// The common data row read in one pass, without splitting it: fields separated by one ',', ';'
// or tab (or by runs of blanks and tabs), no quotes, no control bytes, no blanks around a
// field, plain finite numbers. Such a row reads exactly as the general path reads it; for any
// other (a comment, a decimal comma, "nan", a '+', a missing field, ...) parse() returns false
// and changes nothing, and the general path reads it with its checks and messages.
class FastRows {
 public:
  static constexpr signed char kSkip = -1, kId = 3;

  // Columns: role[c] is 0..2 (x, y, z), kId or kSkip; columns past role.size() are only
  // counted: a row must have `width` fields (the header's), as the general path checks.
  FastRows(char delimiter, std::vector<signed char> role, double unit_to_mm, std::size_t width)
      : delimiter_(delimiter), role_(std::move(role)), unit_to_mm_(unit_to_mm), width_(width) {}

  bool parse(std::string_view line, double xyz[3], std::string_view& id) const {
    unsigned bad = 0;
    for (const char c : line) {
      const auto u = static_cast<unsigned char>(c);
      bad |= (static_cast<unsigned>(u < 0x20) & static_cast<unsigned>(u != '\t')) |
             static_cast<unsigned>(u == '"');
    }
    if (bad) return false;
    const char* p = line.data();
    const char* const end = p + line.size();
    const bool blanks = delimiter_ == ' ';
    const auto is_blank = [](char c) { return c == ' ' || c == '\t'; };
    if (blanks)
      while (p < end && is_blank(*p)) ++p;
    // Not a blank line, a comment or a field with a blank before it.
    if (p == end || *p == '#' || is_blank(*p)) return false;
    for (std::size_t c = 0; c < role_.size(); ++c) {
      if (c > 0) {
        // The previous field ended at a delimiter (or at a blank).
        if (p == end) return false;
        if (blanks) {
          while (p < end && is_blank(*p)) ++p;
          if (p == end) return false;
        } else {
          ++p;
        }
      }
      const signed char r = role_[c];
      if (r >= 0 && r < 3) {
        double v = 0;
        const auto res = fast_float::from_chars(p, end, v);
        if (res.ec != std::errc() || !std::isfinite(v)) return false;
        const double mm = v * unit_to_mm_;
        if (!(std::fabs(mm) <= kMaxCoordinateMm)) return false;  // the general path says why
        xyz[r] = mm;
        p = res.ptr;
      } else {
        const char* q = p;
        if (blanks) {
          while (p < end && !is_blank(*p)) ++p;
        } else {
          while (p < end && *p != delimiter_) ++p;
        }
        if (r == kId) {
          // Not empty, no blank around it (the general path trims).
          if (p == q || is_blank(*q) || is_blank(p[-1])) return false;
          id = std::string_view(q, static_cast<std::size_t>(p - q));
        }
      }
      // A field ends at the line's end or at a delimiter (a blank).
      if (p != end && !(blanks ? is_blank(*p) : *p == delimiter_)) return false;
    }
    return fields_from(p, end) + role_.size() == width_;
  }

 private:
  // The fields after the ones read, from `p` (the line's end, or the delimiter after the last
  // field read).
  std::size_t fields_from(const char* p, const char* end) const {
    if (delimiter_ != ' ') return static_cast<std::size_t>(std::count(p, end, delimiter_));
    std::size_t n = 0;
    const auto is_blank = [](char c) { return c == ' ' || c == '\t'; };
    while (p < end) {
      while (p < end && is_blank(*p)) ++p;
      if (p == end) break;
      ++n;
      while (p < end && !is_blank(*p)) ++p;
    }
    return n;
  }

  char delimiter_;
  std::vector<signed char> role_;
  double unit_to_mm_;
  std::size_t width_;
};

// Part k > 0 of a file read on a thread of its own, by FastRows alone: its rows go to the
// columns (and line numbers) from `base` on, its ids to `ids`. It stops at the first line it
// cannot take (a comment, a "nan", an error to report, ...): the scanner reads the rest of
// the part after it, with its checks and messages, so that the points and errors are those of
// one pass through the file.
struct Part {
  std::uint64_t begin = 0, end = 0;
  std::size_t base = 0;   // lines before `begin`: the first column this part may write
  std::size_t limit = 0;  // the most rows it may write (its lines)
  IdList ids;
  std::size_t rows = 0;
  // Where the rows that FastRows did not take start (the byte, and the lines before it);
  // `begin` until a thread has read the part.
  std::uint64_t rest = 0;
  std::size_t rest_lines = 0;
  std::exception_ptr error;
};
constexpr std::uint64_t kDone = ~std::uint64_t{0};

void read_part(const std::string& path, const FastRows& fast, bool with_ids, Part& part,
               double* xyz, std::uint32_t* lines, const std::atomic<bool>& cancel) {
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> in(std::fopen(path.c_str(), "rb"), &std::fclose);
  if (!in || part.begin > static_cast<std::uint64_t>(std::numeric_limits<long>::max()) ||
      std::fseek(in.get(), static_cast<long>(part.begin), SEEK_SET) != 0)
    return;  // the scanner reads the part, and reports what is wrong
  std::uint64_t offset = part.begin;
  std::size_t line = part.base;
  const auto take = [&](std::string_view text) {
    if (!text.empty() && text.back() == '\r') text.remove_suffix(1);
    double p[3];
    std::string_view id;
    if (part.rows == part.limit || line + 1 > 0xffffffffu || !fast.parse(text, p, id) ||
        (with_ids && !part.ids.fits(id.size())))
      return false;
    const std::size_t c = part.base + part.rows++;
    for (std::size_t k = 0; k < 3; ++k) xyz[3 * c + k] = p[k];
    lines[c] = static_cast<std::uint32_t>(++line);
    if (with_ids) part.ids.push_back(id);
    return true;
  };
  const std::size_t block = std::size_t{1} << 16;
  std::string buf;
  std::size_t at = 0;
  bool eof = false;
  while (!eof && offset < part.end && !cancel.load(std::memory_order_relaxed)) {
    buf.erase(0, at);
    at = 0;
    const std::size_t have = buf.size();
    buf.resize(have + block);
    const std::size_t got = std::fread(buf.data() + have, 1, block, in.get());
    buf.resize(have + got);
    eof = got < block;
    std::size_t search = have;
    for (;;) {
      if (offset >= part.end) break;
      const void* nl = std::memchr(buf.data() + search, '\n', buf.size() - search);
      if (!nl && !(eof && at < buf.size())) break;
      const std::size_t stop =
          nl ? static_cast<std::size_t>(static_cast<const char*>(nl) - buf.data()) : buf.size();
      if (!take(std::string_view(buf.data() + at, stop - at))) {
        part.rest = offset;
        part.rest_lines = line;
        return;
      }
      offset += stop + (nl ? 1 : 0) - at;
      at = search = nl ? stop + 1 : stop;
    }
  }
  // Past its end or at the file's: nothing left for the scanner (cancelled: it is not asked).
  part.rest = offset < part.end && !eof ? offset : kDone;
  part.rest_lines = line;
}

// The rows as the scanner hands them over: no table, no allocation a row. A large file is read
// in parts on several threads (Part); the result does not depend on how many. The steps: the
// parts planned from a count of the lines (plan), part 0 scanned, its first row fixing the
// layout (on_first_row) and starting the other parts' threads, then each part's rows moved down
// behind the ones before (merge_part) and the scanner through what its thread left.
class TextPointReader {
 public:
  TextPointReader(const std::string& path, const PointReadOptions& o)
      : path_(path), o_(o), fmt_(o.text), plain_(o.text.decimal != Decimal::Comma) {}

  ~TextPointReader() { stop_threads(); }

  PointSet read() {
    plan();
    TextScanner scanner(
        path_, o_.text,
        [&](const TextScan& sc, std::size_t line, const std::vector<std::string_view>& fields) {
          if (!L_) on_first_row(sc, line, fields);
          read_row(line, fields);
        },
        [&](std::size_t line, std::string_view text) {
          double xyz[3];
          std::string_view id;
          if (!fast_ || !fast_->parse(text, xyz, id)) return false;
          add(xyz, id, line);
          return true;
        });
    scanner.scan(0, parts_.empty() ? kDone : split_.begin[1], 0);
    in_part0_ = false;
    stop_threads(false);
    for (Part& p : parts_) merge_part(p, scanner);
    return finish(scanner.finish());
  }

 private:
  // The parts, each from its first line, and the columns the points may take.
  void plan() {
    std::error_code size_error;
    file_size_ = std::filesystem::file_size(path_, size_error);
    if (size_error) file_size_ = 0;
    std::size_t threads =
        o_.threads ? o_.threads : std::max(1u, std::thread::hardware_concurrency());
    const std::size_t part_bytes = std::max<std::size_t>(o_.part_bytes, 1);
    threads = static_cast<std::size_t>(
        std::max<std::uintmax_t>(1, std::min<std::uintmax_t>(threads, file_size_ / part_bytes)));
    split_ = count_lines(path_, threads, file_size_);
    capacity_ = split_.lines;
    ps_.source = path_;
    ps_.xyz.resize(3, static_cast<Eigen::Index>(capacity_));
    prefer_huge_pages(ps_.xyz.data(), sizeof(double) * static_cast<std::size_t>(ps_.xyz.size()));
    reserve_huge(ps_.lines, capacity_);
    ps_.lines.resize(capacity_);
    parts_.resize(split_.parts() - 1);
    for (std::size_t k = 0; k < parts_.size(); ++k) {
      Part& p = parts_[k];
      p.begin = p.rest = split_.begin[k + 1];
      // The last part ends where the file does (not where it ended when its lines were counted).
      p.end = k + 1 < parts_.size() ? split_.begin[k + 2] : kDone;
      p.base = p.rest_lines = split_.lines_before[k + 1];
      p.limit =
          (k + 2 < split_.lines_before.size() ? split_.lines_before[k + 2] : capacity_) - p.base;
    }
    limit_ = split_.parts() > 1 ? split_.lines_before[1] : capacity_;
    workers_.reserve(parts_.size());
  }

  // The layout from the first row, and the fast reader of its rows where one fits: with it, the
  // other parts' threads start (the first data row is in part 0).
  void on_first_row(const TextScan& sc, std::size_t line,
                    const std::vector<std::string_view>& fields) {
    TextTable head;
    head.source = sc.source;
    head.delimiter = sc.delimiter;
    head.header = sc.header;
    L_ = choose_layout(head, o_, fields.size(), line, {"x", "y", "z"}, 4);
    fmt_.delimiter = sc.delimiter;
    // The ids' characters: at most the file's size (address space only: pages that are not
    // written take no memory).
    if (L_->id) ps_.ids.reserve(capacity_, std::min<std::uintmax_t>(file_size_, 1u << 30));
    if (!plain_ || !o_.fast_rows) return;
    const std::size_t last = std::max({L_->xyz[0], L_->xyz[1], L_->xyz[2], L_->id.value_or(0)});
    // One role a column: a column that is x and the id as well (or x and y) goes the general way.
    std::vector<std::size_t> used = {L_->xyz[0], L_->xyz[1], L_->xyz[2]};
    if (L_->id) used.push_back(*L_->id);
    std::sort(used.begin(), used.end());
    if (last >= 256 || std::adjacent_find(used.begin(), used.end()) != used.end()) return;
    std::vector<signed char> role(last + 1, FastRows::kSkip);
    for (std::size_t k = 0; k < 3; ++k) role[L_->xyz[k]] = static_cast<signed char>(k);
    if (L_->id) role[*L_->id] = FastRows::kId;
    fast_.emplace(sc.delimiter, std::move(role), L_->unit_to_mm, fields.size());
    start_parts();
  }

  void start_parts() {
    if (!in_part0_) return;  // the scanner has read the parts before this one itself
    for (Part& p : parts_) {
      try {
        workers_.emplace_back([this, part = &p] {
          try {
            read_part(path_, *fast_, L_->id.has_value(), *part, ps_.xyz.data(), ps_.lines.data(),
                      cancel_);
          } catch (...) {
            part->error = std::current_exception();
          }
        });
      } catch (const std::system_error&) {
        break;  // no thread: the scanner reads the part
      }
    }
  }

  void stop_threads(bool cancel = true) {
    if (cancel) cancel_ = true;
    for (std::thread& t : workers_) t.join();
    workers_.clear();
  }

  // A row the fast reader did not take, with every check and message.
  void read_row(std::size_t line, const std::vector<std::string_view>& fields) {
    if (o_.drop_nonfinite) {
      // "nan" marks a missing point (as organised clouds do): left out and counted. An infinity
      // or an overflow such as 1e400 stays an error.
      bool missing = false;
      for (std::size_t k = 0; k < 3; ++k)
        missing |= marks_missing(field_at(path_, line, fields, L_->xyz[k], L_->names[k]));
      if (missing) {
        ++ps_.nonfinite_removed;
        return;
      }
    }
    double xyz[3];
    for (std::size_t k = 0; k < 3; ++k) {
      const std::string_view f = field_at(path_, line, fields, L_->xyz[k], L_->names[k]);
      // A plain finite number in the C locale is read at once; anything else (a decimal comma,
      // a '+', an error to report) goes the long way round.
      double v = 0;
      const auto r = fast_float::from_chars(f.data(), f.data() + f.size(), v);
      if (!(plain_ && r.ec == std::errc() && r.ptr == f.data() + f.size() && std::isfinite(v)))
        v = parse_number(f, fmt_, path_, line, L_->names[k]);
      xyz[k] = to_mm(v, L_->unit_to_mm, path_, line, L_->names[k]);
    }
    std::string_view id;
    if (L_->id) {
      id = field_at(path_, line, fields, *L_->id, L_->id_name);
      if (id.empty()) throw InputError(path_, line, L_->id_name, "empty id");
    }
    add(xyz, id, line);
  }

  void add(const double xyz[3], std::string_view id, std::size_t line) {
    if (static_cast<std::size_t>(n_) == limit_)
      throw InputError(path_, line, "", "the file changed while it was read (it has more lines)");
    for (Eigen::Index k = 0; k < 3; ++k) ps_.xyz(k, n_) = xyz[k];
    if (L_->id) {
      if (!ps_.ids.fits(id.size()))
        throw InputError(path_, line, L_->id_name, "the ids of this file exceed 4 GiB");
      ps_.ids.push_back(id);
    }
    ps_.lines[static_cast<std::size_t>(n_)] = detail::line_number(line, path_);
    ++n_;
  }

  // A part's rows moved down behind the ones before (the columns they were given start at their
  // first line, and lines that are no rows leave gaps), then the scanner through the rest.
  void merge_part(Part& p, TextScanner& scanner) {
    if (p.error) std::rethrow_exception(p.error);
    if (p.rows) {
      const auto c = static_cast<std::size_t>(n_);
      if (c != p.base) {
        std::memmove(ps_.xyz.data() + 3 * c, ps_.xyz.data() + 3 * p.base,
                     3 * sizeof(double) * p.rows);
        std::memmove(ps_.lines.data() + c, ps_.lines.data() + p.base,
                     sizeof(std::uint32_t) * p.rows);
      }
      if (L_->id) merge_ids(p, c);
      n_ += static_cast<Eigen::Index>(p.rows);
      scanner.count_rows(p.rows);
    }
    limit_ = p.base + p.limit;
    if (p.rest != kDone) scanner.scan(p.rest, p.end, p.rest_lines);
  }

  void merge_ids(Part& p, std::size_t c) {
    if (!ps_.ids.fits(p.ids.chars())) {
      std::size_t j = 0;
      while (ps_.ids.fits(p.ids[j].size())) ps_.ids.push_back(p.ids[j++]);
      throw InputError(path_, ps_.lines[c + j], L_->id_name, "the ids of this file exceed 4 GiB");
    }
    ps_.ids.append(p.ids);
    p.ids = IdList();
  }

  PointSet finish(const TextScan& scan) {
    if (n_ == 0)
      throw InputError(path_, 0, "",
                       "none of the " + std::to_string(scan.rows) + " points is finite");
    ps_.xyz.conservativeResize(3, n_);
    ps_.lines.resize(static_cast<std::size_t>(n_));
    if (L_->id) check_unique_ids(ps_.ids, ps_.lines, path_, L_->id_name);
    ps_.unit_to_mm = L_->unit_to_mm;
    return std::move(ps_);
  }

  const std::string& path_;
  const PointReadOptions& o_;
  TextFormat fmt_;
  const bool plain_;  // with a forced decimal comma every number goes to parse_number
  std::uintmax_t file_size_ = 0;
  Split split_;
  std::size_t capacity_ = 0, limit_ = 0;  // limit_: the columns the scanner may write
  PointSet ps_;
  Eigen::Index n_ = 0;
  std::optional<Layout> L_;
  std::optional<FastRows> fast_;
  std::vector<Part> parts_;
  std::atomic<bool> cancel_{false};
  std::vector<std::thread> workers_;
  bool in_part0_ = true;
};

PointSet read_text_points(const std::string& path, const PointReadOptions& o) {
  return TextPointReader(path, o).read();
}

}  // namespace

double unit_factor(const std::string& unit, const std::string& option_name) {
  if (unit == "mm") return 1.0;
  if (unit == "m") return 1000.0;
  throw InputError(option_name + ": unit '" + unit + "' is not one of mm, m");
}

Eigen::Matrix3Xd read_point_columns(const std::string& path, const PointSet& points,
                                    PointReadOptions options,
                                    const std::vector<std::string>& columns,
                                    const std::string& flag) {
  if (points.format != "text")
    throw InputError(flag + ": " + path + " is a point cloud file; these columns are read from " +
                     "text files");
  options.columns = columns;
  options.unit_to_mm = points.unit_to_mm;
  options.unit_given = true;
  Eigen::Matrix3Xd out = read_points(path, options).xyz;
  if (out.cols() != points.xyz.cols())
    throw InputError(flag + ": " + path + " gave " + std::to_string(out.cols()) + " rows of " +
                     "them for " + std::to_string(points.xyz.cols()) + " points");
  return out;
}

namespace {

// The unit of a PCD or PLY file's coordinates: the one its header comment names ("unit: m", as
// write_points writes it), which must agree with one the caller gave, or else the caller's.
double cloud_unit(const std::string& path, const detail::CloudFile& cf,
                  const PointReadOptions& o) {
  if (cf.unit.empty()) return o.unit_to_mm;
  const auto unit = length_unit(cf.unit);
  if (!unit)
    throw InputError(path, cf.unit_line, "unit",
                     quote_text(cf.unit) + " is not a length unit (mm, cm, m, um)");
  if (o.unit_given && *unit != o.unit_to_mm)
    throw InputError(path, cf.unit_line, "unit",
                     "the header says " + cf.unit + " but {unit} says " + unit_name(o.unit_to_mm) +
                         "; give the file's unit once");
  return *unit;
}

}  // namespace

PointSet read_points(const std::string& path, const PointReadOptions& options) {
  const std::string ext = ext_of(path);
  if (ext == ".pcd" || ext == ".ply") {
    detail::CloudFile cf = ext == ".pcd" ? detail::read_pcd(path) : detail::read_ply(path);
    PointSet& ps = cf.points;
    const std::size_t n = ps.size();
    std::vector<Eigen::Index> keep;
    keep.reserve(n);
    for (std::size_t i = 0; i < n; ++i) {
      const auto c = static_cast<Eigen::Index>(i);
      bool finite = true;
      for (Eigen::Index k = 0; k < 3; ++k) {
        const double v = ps.xyz(k, c);
        if (std::isfinite(v)) continue;
        finite = false;
        if (!options.drop_nonfinite)
          throw InputError(
              path, cf.lines_are_lines ? ps.lines[i] : 0,
              std::string(1, static_cast<char>('x' + k)),
              (cf.lines_are_lines ? std::string("the value") : "point " + std::to_string(i + 1)) +
                  " is not finite (" + format_number(v) + ")");
      }
      if (finite) keep.push_back(c);
    }
    if (keep.empty())
      throw InputError(path, 0, "", "none of the " + std::to_string(n) + " points is finite");
    if (keep.size() < n) {
      ps.nonfinite_removed = n - keep.size();
      ps.xyz = Eigen::Matrix3Xd(ps.xyz(Eigen::all, keep));
      if (ps.has_normals()) ps.normals = Eigen::Matrix3Xd(ps.normals(Eigen::all, keep));
      std::vector<std::uint32_t> lines;
      for (Eigen::Index c : keep) lines.push_back(ps.lines[static_cast<std::size_t>(c)]);
      ps.lines = std::move(lines);
    }
    // Normals with a NaN (PCL marks points where it could not estimate one) are no normals.
    if (ps.has_normals() && !ps.normals.allFinite()) ps.normals.resize(3, 0);
    const double unit_to_mm = cloud_unit(path, cf, options);
    ps.unit_to_mm = unit_to_mm;
    for (std::size_t i = 0; i < ps.size(); ++i)
      for (Eigen::Index k = 0; k < 3; ++k) {
        double& v = ps.xyz(k, static_cast<Eigen::Index>(i));
        v = to_mm(v, unit_to_mm, path, cf.lines_are_lines ? ps.lines[i] : 0,
                  std::string(1, static_cast<char>('x' + k)));
      }
    // PCD and PLY carry no unit (PCL's clouds are in metres by custom, a scanner's in mm): one
    // that neither the caller nor a header comment gave is not known.
    if (!options.unit_given && cf.unit.empty()) ps.unit.clear();
    return std::move(ps);
  }
  return read_text_points(path, options);
}

PointFileFormat parse_point_format(const std::string& name, const std::string& option_name) {
  if (name == "pcd") return PointFileFormat::Pcd;
  if (name == "ply") return PointFileFormat::Ply;
  if (name == "csv") return PointFileFormat::Csv;
  throw InputError(option_name + ": '" + name + "' is not one of pcd, ply, csv");
}

PointFileFormat point_format_of(const std::string& path) {
  const std::string ext = ext_of(path);
  if (ext == ".pcd") return PointFileFormat::Pcd;
  if (ext == ".ply") return PointFileFormat::Ply;
  return PointFileFormat::Csv;
}

namespace {

// The header of a point CSV: x, y, z named with their unit unless it is mm ("x [m]", as
// coordinate_unit reads it), a unit not known said in a comment.
std::string csv_point_header(bool normals, const std::string& unit) {
  std::string h = unit.empty() ? "# unit: not known (the source's own, which it did not name)\n"
                               : "";
  const std::string u = unit.empty() || unit == "mm" ? "" : " [" + unit + "]";
  h += "id,x" + u + ",y" + u + ",z" + u;
  return h + (normals ? ",normal_x,normal_y,normal_z\n" : "\n");
}

}  // namespace

void write_points(const std::string& path, const PointSet& ps, PointFileFormat format,
                  double mm_per_unit, const std::string& comment) {
  const std::size_t n = ps.size();
  const bool normals = ps.has_normals();
  auto value = [&](std::size_t i, int k) {
    const auto c = static_cast<Eigen::Index>(i);
    return k < 3 ? ps.xyz(k, c) / mm_per_unit : ps.normals(k - 3, c);
  };
  const int nf = normals ? 6 : 3;
  const std::string unit = ps.unit.empty() ? "" : unit_name(mm_per_unit);
  write_file_atomic(path, [&](std::ostream& out) {
    if (format == PointFileFormat::Csv) {
      if (!comment.empty()) out << "# " << comment << '\n';
      out << csv_point_header(normals, unit);
      for (std::size_t i = 0; i < n; ++i) {
        if (ps.has_ids())
          out << csv_field(ps.ids[i]);
        else
          out << i + 1;
        for (int k = 0; k < nf; ++k) out << ',' << format_number(value(i, k));
        out << '\n';
      }
      return;
    }
    if (format == PointFileFormat::Pcd) {
      std::string header = detail::pcd_header_double(n, normals);
      if (!unit.empty()) header = "# unit: " + unit + "\n" + header;
      if (!comment.empty()) header = "# " + comment + "\n" + header;
      out << header;
    } else {
      out << "ply\nformat binary_little_endian 1.0\n";
      if (!comment.empty()) out << "comment " << comment << '\n';
      if (!unit.empty()) out << "comment unit: " << unit << '\n';
      out << "element vertex " << n << '\n';
      for (const char* f : {"x", "y", "z", "nx", "ny", "nz"}) {
        if (f[0] == 'n' && !normals) break;
        out << "property double " << f << '\n';
      }
      out << "end_header\n";
    }
    std::vector<double> row(static_cast<std::size_t>(nf));
    for (std::size_t i = 0; i < n; ++i) {
      for (int k = 0; k < nf; ++k) row[static_cast<std::size_t>(k)] = value(i, k);
      out.write(reinterpret_cast<const char*>(row.data()),
                static_cast<std::streamsize>(row.size() * sizeof(double)));
    }
  });
}

PoseList read_poses(const std::string& path, const TextFormat& format,
                    const std::string& id_column) {
  const TextTable table = read_text_table(path, format);
  TextFormat fmt = format;
  fmt.delimiter = table.delimiter;
  const std::size_t n_first = table.rows.front().fields.size();
  const bool header = !table.header.empty();
  std::array<std::size_t, 6> cols{};
  std::optional<std::size_t> id;
  const std::array<std::string, 6> names{"X", "Y", "Z", "A", "B", "C"};
  if (header) {
    for (std::size_t k = 0; k < 6; ++k) cols[k] = resolve_column(table, names[k], "pose columns");
    id = resolve_column(table, id_column.empty() ? "id" : id_column, "--id-column");
  } else if (n_first == 7) {
    cols = {1, 2, 3, 4, 5, 6};
    id = id_column.empty() ? 0 : resolve_column(table, id_column, "--id-column");
  } else {
    throw InputError(path, table.rows.front().line, "",
                     "a pose file without header needs 7 fields id,X,Y,Z,A,B,C; this row has " +
                         std::to_string(n_first));
  }
  PoseList out;
  out.source = path;
  const std::string id_name = header ? table.header[*id] : "id";
  for (const TextRow& row : table.rows) {
    Eigen::Matrix<double, 6, 1> p;
    for (std::size_t k = 0; k < 6; ++k)
      p[static_cast<Eigen::Index>(k)] = within(
          parse_number(field_at(table, row, cols[k], names[k]), fmt, path, row.line, names[k]),
          k < 3 ? kMaxCoordinateMm : kMaxAngleDeg, k < 3 ? "mm" : "deg",
          k < 3 ? "coordinate" : "angle", path, row.line, names[k]);
    out.xyzabc.push_back(p);
    out.ids.push_back(field_at(table, row, *id, id_name));
    out.lines.push_back(row.line);
  }
  check_unique_ids(out.ids, out.lines, path, id_name);
  return out;
}

std::pair<PointSet, PointSet> read_two_point_files(const std::string& first,
                                                   PointReadOptions first_options,
                                                   const std::string& second,
                                                   PointReadOptions second_options) {
  const std::size_t half = std::max(1u, std::thread::hardware_concurrency() / 2);
  first_options.threads = second_options.threads = half;
  auto later = std::async(std::launch::async, [&] { return read_points(second, second_options); });
  std::pair<PointSet, PointSet> both;
  try {
    both.first = read_points(first, first_options);
  } catch (...) {
    later.wait();
    throw;
  }
  both.second = later.get();
  return both;
}

}  // namespace coreg
