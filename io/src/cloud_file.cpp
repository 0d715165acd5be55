#include "cloud_file.hpp"

#include <fast_float/fast_float.h>
#include <lzf.h>
#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <optional>
#include <string_view>
#include <vector>

#include "coreg/core/error.hpp"
#include "number.hpp"

namespace coreg::detail {
namespace {

using u64 = std::uint64_t;

std::string str(u64 v) {
  return std::to_string(v);
}
std::string points_text(u64 n) {
  return str(n) + (n == 1 ? " point" : " points");
}

// The whole file. Reading it at once costs one copy and lets every check see the real size.
std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) throw InputError(path, 0, "", "cannot open the file");
  const std::streamoff size = in.tellg();
  if (size < 0) throw InputError(path, 0, "", "cannot read the file");
  std::string data(static_cast<std::size_t>(size), '\0');
  in.seekg(0);
  if (size > 0 && !in.read(data.data(), size))
    throw InputError(path, 0, "",
                     "read error after " + str(static_cast<u64>(in.gcount())) + " of " +
                         str(static_cast<u64>(size)) + " bytes");
  if (data.empty()) throw InputError(path, 0, "", "the file is empty");
  return data;
}

bool blank(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f';
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && blank(s.front())) s.remove_prefix(1);
  while (!s.empty() && blank(s.back())) s.remove_suffix(1);
  return s;
}

std::vector<std::string_view> words(std::string_view s) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && blank(s[i])) ++i;
    std::size_t j = i;
    while (j < s.size() && !blank(s[j])) ++j;
    if (j > i) out.push_back(s.substr(i, j - i));
    i = j;
  }
  return out;
}

// A header, line by line: `pos` is where the data starts once the last header line was taken.
struct HeaderLines {
  const std::string& path;
  std::string_view all;
  std::size_t pos = 0;
  std::size_t line = 0;

  bool next(std::string_view& out) {
    if (pos >= all.size()) return false;
    const std::size_t end = all.find('\n', pos);
    const std::size_t stop = end == std::string_view::npos ? all.size() : end;
    out = all.substr(pos, stop - pos);
    pos = end == std::string_view::npos ? all.size() : end + 1;
    ++line;
    if (!out.empty() && out.back() == '\r') out.remove_suffix(1);
    if (line == 1 && out.substr(0, 3) == "\xEF\xBB\xBF") out.remove_prefix(3);  // UTF-8 BOM
    for (const char c : out)
      if (static_cast<unsigned char>(c) < 0x20 && c != '\t')
        throw InputError(path, line, "",
                         "the header holds a binary byte (" + str(static_cast<unsigned char>(c)) +
                             "): not a text header, or the file is truncated");
    return true;
  }
};

std::string quoted(std::string_view s) {
  std::string q(s.substr(0, 40));
  if (s.size() > 40) q += "...";
  return "'" + q + "'";
}

// A count as a header gives it: digits only, no sign, at most `max`.
u64 parse_count(std::string_view w, u64 max, const std::string& path, std::size_t line,
                const std::string& field) {
  u64 v = 0;
  const auto r = std::from_chars(w.data(), w.data() + w.size(), v);
  if (w.empty() || w.front() == '-' || w.front() == '+' || r.ec != std::errc() ||
      r.ptr != w.data() + w.size() || v > max)
    throw InputError(path, line, field,
                     quoted(w) + " is not a count (a whole number from 0 to " + str(max) + ")");
  return v;
}

enum class Number { Ok, NotNumber, OutOfRange };

// One number token; "nan" and "inf" are numbers here (the caller counts or refuses them), 1e400 is
// not: it is out of range, never silently infinite.
Number parse_number_token(std::string_view s, double& v) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (s.empty()) return Number::NotNumber;
  const auto r = fast_float::from_chars(s.data(), s.data() + s.size(), v);
  if (r.ec != std::errc() || r.ptr != s.data() + s.size()) return Number::NotNumber;
  if (!std::isfinite(v) && !spells_nonfinite(s)) return Number::OutOfRange;
  return Number::Ok;
}

double number_or_throw(std::string_view tok, const std::string& path, std::size_t line,
                       const std::string& field) {
  double v = 0;
  switch (parse_number_token(tok, v)) {
    case Number::Ok:
      return v;
    case Number::NotNumber:
      throw InputError(path, line, field, quoted(tok) + " is not a number");
    case Number::OutOfRange:
      break;
  }
  throw InputError(path, line, field, quoted(tok) + " is out of the range of a double");
}

// Scalar types of both formats: 'I' signed, 'U' unsigned, 'F' floating point, `size` bytes.
struct Scalar {
  char type = 'F';
  std::size_t size = 4;
};

double load(const unsigned char* p, Scalar s, bool swap) {
  std::array<unsigned char, 8> b{};
  std::memcpy(b.data(), p, s.size);
  if (swap) std::reverse(b.begin(), b.begin() + static_cast<std::ptrdiff_t>(s.size));
  switch (s.type) {
    case 'F':
      if (s.size == 4) {
        float f = 0;
        std::memcpy(&f, b.data(), 4);
        return static_cast<double>(f);
      } else {
        double d = 0;
        std::memcpy(&d, b.data(), 8);
        return d;
      }
    case 'I':
      switch (s.size) {
        case 1: {
          std::int8_t v = 0;
          std::memcpy(&v, b.data(), 1);
          return v;
        }
        case 2: {
          std::int16_t v = 0;
          std::memcpy(&v, b.data(), 2);
          return v;
        }
        case 4: {
          std::int32_t v = 0;
          std::memcpy(&v, b.data(), 4);
          return v;
        }
        default: {
          std::int64_t v = 0;
          std::memcpy(&v, b.data(), 8);
          return static_cast<double>(v);
        }
      }
    default: {
      u64 v = 0;
      std::memcpy(&v, b.data(), s.size);  // little-endian host: the low bytes
      return static_cast<double>(v);
    }
  }
}

// Which values of a row are x, y, z and the normal's three components.
struct Wanted {
  std::array<std::optional<std::size_t>, 6> at;  ///< x, y, z, nx, ny, nz
  bool normals() const { return at[3] && at[4] && at[5]; }
};

PointSet make_points(const std::string& path, std::size_t n, bool normals, const char* format) {
  PointSet ps;
  ps.source = path;
  ps.format = format;
  ps.xyz.resize(3, static_cast<Eigen::Index>(n));
  if (normals) ps.normals.resize(3, static_cast<Eigen::Index>(n));
  ps.lines.resize(n);
  if (n > 0) line_number(n, path);  // point numbers 1..n
  return ps;
}

void store(PointSet& ps, std::size_t i, std::size_t k, double v) {
  if (k < 3)
    ps.xyz(static_cast<Eigen::Index>(k), static_cast<Eigen::Index>(i)) = v;
  else if (ps.has_normals())
    ps.normals(static_cast<Eigen::Index>(k - 3), static_cast<Eigen::Index>(i)) = v;
}

// Data rows of ASCII text, as a stream of tokens with their line numbers.
class Tokens {
 public:
  Tokens(const std::string& path, std::string_view data, std::size_t first_line)
      : path_(path), d_(data), line_(first_line) {}
  /// The next token, or false at the end of the data.
  bool next(std::string_view& tok, std::size_t& line) {
    while (i_ < d_.size()) {
      const char c = d_[i_];
      if (c == '\n') {
        ++line_;
        ++i_;
      } else if (c == ' ' || c == '\t' || c == '\r') {
        ++i_;
      } else {
        break;
      }
    }
    if (i_ >= d_.size()) return false;
    const std::size_t j = i_;
    while (i_ < d_.size() && d_[i_] != ' ' && d_[i_] != '\t' && d_[i_] != '\r' && d_[i_] != '\n') {
      if (static_cast<unsigned char>(d_[i_]) < 0x20)
        throw InputError(path_, line_, "",
                         "holds a binary byte (" + str(static_cast<unsigned char>(d_[i_])) +
                             "): not ASCII data");
      ++i_;
    }
    tok = d_.substr(j, i_ - j);
    line = line_;
    return true;
  }
  /// True when the current line has no further token.
  bool at_line_end() {
    while (i_ < d_.size() && (d_[i_] == ' ' || d_[i_] == '\t' || d_[i_] == '\r')) ++i_;
    return i_ >= d_.size() || d_[i_] == '\n';
  }
  std::size_t line() const { return line_; }

 private:
  const std::string& path_;
  std::string_view d_;
  std::size_t i_ = 0;
  std::size_t line_;
};

// ---- PCD ------------------------------------------------------------------------------------

struct PcdField {
  std::string name;
  Scalar scalar;
  u64 count = 1;
  u64 offset = 0;  ///< bytes from the start of a point (binary) or values before it (ascii)
};

constexpr u64 kMaxU32 = std::numeric_limits<std::uint32_t>::max();

const char* const kPcdKeywords =
    "VERSION, FIELDS, SIZE, TYPE, COUNT, WIDTH, HEIGHT, VIEWPOINT, POINTS, DATA";

}  // namespace

namespace {

// What a PCD header says, keyword by keyword, each with the line that gave it.
struct PcdHeader {
  std::map<std::string, std::size_t> seen;  // keyword -> line
  std::vector<std::string_view> names, sizes, types, counts;
  std::optional<u64> width, height, points;
  std::string data_kind;
  std::size_t data_line = 0;
  std::string unit;  // a comment's "unit: m"
  std::size_t unit_line = 0;
};

// The unit a header comment names ("unit: m", as coreg's writer puts it), or empty.
std::string_view comment_unit(std::string_view comment) {
  comment = trim(comment);
  if (comment.rfind("unit:", 0) != 0) return {};
  return trim(comment.substr(5));
}

// The header up to its DATA line, every keyword checked; `h` stops where the data begin.
PcdHeader read_pcd_header(const std::string& path, HeaderLines& h) {
  PcdHeader hd;
  auto& seen = hd.seen;
  auto& names = hd.names;
  auto& sizes = hd.sizes;
  auto& types = hd.types;
  auto& counts = hd.counts;
  auto& width = hd.width;
  auto& height = hd.height;
  auto& points = hd.points;
  auto& data_kind = hd.data_kind;
  auto& data_line = hd.data_line;
  std::string_view l;
  while (data_kind.empty() && h.next(l)) {
    const std::string_view t = trim(l);
    if (!t.empty() && t.front() == '#' && !comment_unit(t.substr(1)).empty()) {
      hd.unit = comment_unit(t.substr(1));
      hd.unit_line = h.line;
    }
    if (t.empty() || t.front() == '#') continue;
    const auto w = words(t);
    std::string key(w.front());
    if (key == "COLUMNS") key = "FIELDS";  // PCD 0.5
    const std::vector<std::string_view> args(w.begin() + 1, w.end());
    const bool known = key == "VERSION" || key == "FIELDS" || key == "SIZE" || key == "TYPE" ||
                       key == "COUNT" || key == "WIDTH" || key == "HEIGHT" || key == "VIEWPOINT" ||
                       key == "POINTS" || key == "DATA";
    if (!known)
      throw InputError(path, h.line, "",
                       h.line == 1 && seen.empty() && t.rfind("ply", 0) == 0
                           ? "a PLY file named .pcd"
                           : quoted(w.front()) + " is not a PCD header keyword (" + kPcdKeywords +
                                 "); the header ends with DATA");
    if (const auto [it, fresh] = seen.emplace(key, h.line); !fresh)
      throw InputError(path, h.line, key,
                       "given twice (first on line " + std::to_string(it->second) + ")");
    auto one = [&]() -> std::string_view {
      if (args.size() != 1)
        throw InputError(path, h.line, key,
                         "expected one value, found " + std::to_string(args.size()));
      return args.front();
    };
    if (key == "FIELDS") {
      names = args;
    } else if (key == "SIZE") {
      sizes = args;
    } else if (key == "TYPE") {
      types = args;
    } else if (key == "COUNT") {
      counts = args;
    } else if (key == "WIDTH") {
      width = parse_count(one(), kMaxU32, path, h.line, key);
    } else if (key == "HEIGHT") {
      height = parse_count(one(), kMaxU32, path, h.line, key);
    } else if (key == "POINTS") {
      points = parse_count(one(), kMaxU32, path, h.line, key);
    } else if (key == "VIEWPOINT") {
      if (args.size() != 7)
        throw InputError(
            path, h.line, key,
            "expected 7 numbers (tx ty tz qw qx qy qz), found " + std::to_string(args.size()));
      for (const auto a : args) number_or_throw(a, path, h.line, key);
    } else if (key == "DATA") {
      data_kind = std::string(one());
      data_line = h.line;
      if (data_kind != "ascii" && data_kind != "binary" && data_kind != "binary_compressed")
        throw InputError(path, h.line, key,
                         quoted(data_kind) + " is not ascii, binary or binary_compressed");
    }
  }
  if (data_kind.empty())
    throw InputError(path, h.line, "",
                     seen.empty() ? "not a PCD file: no header"
                                  : "the header ends without a DATA line (truncated file?)");
  for (const char* k : {"FIELDS", "SIZE", "TYPE", "WIDTH"})
    if (!seen.count(k)) throw InputError(path, 0, k, "missing from the header");
  return hd;
}

// The fields of a point (their types, counts and offsets), the number of points, and where x, y,
// z and the normals are.
struct PcdLayout {
  std::vector<PcdField> fields;
  u64 step = 0;    // bytes a point
  u64 values = 0;  // values a point
  u64 n_points = 0;
  Wanted want;
  std::array<std::optional<std::size_t>, 6> wanted_field;  // x, y, z, nx, ny, nz
};

PcdLayout pcd_layout(const std::string& path, PcdHeader& hd) {
  auto& seen = hd.seen;
  const auto& names = hd.names;
  const auto& sizes = hd.sizes;
  const auto& types = hd.types;
  const auto& counts = hd.counts;
  const auto& width = hd.width;
  const auto& height = hd.height;
  const auto& points = hd.points;
  PcdLayout L;
  const std::size_t n = names.size();
  if (n == 0) throw InputError(path, seen["FIELDS"], "FIELDS", "names no field");
  auto same_length = [&](const std::vector<std::string_view>& v, const char* key) {
    if (v.size() != n)
      throw InputError(path, seen[key], key,
                       std::to_string(v.size()) + " entries for " + std::to_string(n) + " FIELDS");
  };
  same_length(sizes, "SIZE");
  same_length(types, "TYPE");
  if (seen.count("COUNT")) same_length(counts, "COUNT");
  std::vector<PcdField> fields(n);
  u64 step = 0;    // bytes a point
  u64 values = 0;  // values a point
  for (std::size_t i = 0; i < n; ++i) {
    PcdField& f = fields[i];
    f.name = std::string(names[i]);
    const u64 size = parse_count(sizes[i], 8, path, seen["SIZE"], "SIZE");
    if (size != 1 && size != 2 && size != 4 && size != 8)
      throw InputError(path, seen["SIZE"], "SIZE",
                       str(size) + " for field '" + f.name + "': sizes are 1, 2, 4 or 8 bytes");
    if (types[i] != "I" && types[i] != "U" && types[i] != "F")
      throw InputError(path, seen["TYPE"], "TYPE",
                       quoted(types[i]) + " for field '" + f.name + "' is not I, U or F");
    f.scalar = {types[i].front(), static_cast<std::size_t>(size)};
    if (f.scalar.type == 'F' && size != 4 && size != 8)
      throw InputError(path, seen["SIZE"], "SIZE",
                       "TYPE F with SIZE " + str(size) + " for field '" + f.name +
                           "': floating point fields are 4 or 8 bytes");
    f.count = counts.empty() ? 1 : parse_count(counts[i], kMaxU32, path, seen["COUNT"], "COUNT");
    if (f.count == 0)
      throw InputError(path, seen["COUNT"], "COUNT", "0 for field '" + f.name + "'");
    f.offset = step;
    step += size * f.count;
    values += f.count;
    for (std::size_t j = 0; j < i; ++j)
      if (f.name != "_" && fields[j].name == f.name)
        throw InputError(path, seen["FIELDS"], "FIELDS", "field '" + f.name + "' appears twice");
  }
  const u64 h_rows = height.value_or(1);
  const u64 wh = *width * h_rows;  // both below 2^32: no overflow
  if (wh > kMaxU32)
    throw InputError(path, seen.count("HEIGHT") ? seen["HEIGHT"] : seen["WIDTH"], "HEIGHT",
                     "WIDTH x HEIGHT = " + str(wh) + " points, more than a PCD file holds (" +
                         str(kMaxU32) + ")");
  const u64 n_points = points.value_or(wh);
  if (points && *points != wh)
    throw InputError(path, seen["POINTS"], "POINTS",
                     str(*points) + " is not WIDTH x HEIGHT = " + str(*width) + " x " +
                         str(h_rows) + " = " + str(wh));
  if (n_points == 0)
    throw InputError(path, seen.count("POINTS") ? seen["POINTS"] : seen["WIDTH"], "",
                     "the file has no points");
  Wanted want;
  const char* wanted_names[6] = {"x", "y", "z", "normal_x", "normal_y", "normal_z"};
  std::array<const PcdField*, 6> wf{};
  for (std::size_t k = 0; k < 6; ++k)
    for (const PcdField& f : fields)
      if (f.name == wanted_names[k]) {
        if (f.count != 1)
          throw InputError(
              path, seen.count("COUNT") ? seen["COUNT"] : 0, "COUNT",
              "field '" + f.name + "' has COUNT " + str(f.count) + "; a point has one " + f.name);
        wf[k] = &f;
        want.at[k] = static_cast<std::size_t>(f.offset);
      }
  for (std::size_t k = 0; k < 3; ++k)
    if (!wf[k])
      throw InputError(path, seen["FIELDS"], "FIELDS",
                       std::string("the file has no field ") + wanted_names[k]);

  for (std::size_t k = 0; k < 6; ++k)
    if (wf[k]) L.wanted_field[k] = static_cast<std::size_t>(wf[k] - fields.data());
  L.fields = std::move(fields);
  L.step = step;
  L.values = values;
  L.n_points = n_points;
  L.want = want;
  return L;
}

// The fields x, y, z and the normals of the layout, or null where the file has none.
std::array<const PcdField*, 6> wanted_fields(const PcdLayout& L) {
  std::array<const PcdField*, 6> wf{};
  for (std::size_t k = 0; k < 6; ++k)
    if (L.wanted_field[k]) wf[k] = &L.fields[*L.wanted_field[k]];
  return wf;
}

// DATA ascii: one row a point, its values in the order of FIELDS and COUNT.
CloudFile read_pcd_ascii(const std::string& path, std::string_view data, std::size_t first_line,
                         PcdHeader& hd, const PcdLayout& L) {
  auto& seen = hd.seen;
  const std::vector<PcdField>& fields = L.fields;
  const std::size_t n = fields.size();
  const u64 values = L.values, n_points = L.n_points;
  const std::array<const PcdField*, 6> wf = wanted_fields(L);
  const Wanted& want = L.want;
  const u64 avail = data.size();
  const std::size_t n_pts = static_cast<std::size_t>(n_points);
  CloudFile out;
  // Each value takes at least one character and one separator: a header that claims more rows
  // than that never gets to allocate them.
  if (n_points > (avail + 1) / (2 * values))
    throw InputError(path, seen.count("POINTS") ? seen["POINTS"] : seen["WIDTH"], "POINTS",
                     str(n_points) + " rows of " + str(values) + " values cannot fit in the " +
                         str(avail) + " bytes of data (truncated file?)");
  // The value index of x, y, z, normals within a row (offsets count values here).
  std::vector<std::size_t> value_of_field(n);
  std::vector<std::size_t> field_of_value;
  field_of_value.reserve(static_cast<std::size_t>(values));
  for (std::size_t i = 0; i < n; ++i) {
    value_of_field[i] = field_of_value.size();
    for (u64 c = 0; c < fields[i].count; ++c) field_of_value.push_back(i);
  }
  std::array<std::size_t, 6> col{};
  for (std::size_t k = 0; k < 6; ++k)
    if (wf[k]) col[k] = value_of_field[static_cast<std::size_t>(wf[k] - fields.data())];
  out.points = make_points(path, n_pts, want.normals(), "pcd");
  out.lines_are_lines = true;
  Tokens tok(path, data, first_line);
  std::string_view t;
  std::size_t line = 0;
  const std::size_t nv = field_of_value.size();
  std::vector<double> row(nv);
  for (std::size_t p = 0; p < n_pts; ++p) {
    for (std::size_t v = 0; v < nv; ++v) {
      if (!tok.next(t, line)) {
        if (v > 0)
          throw InputError(path, out.points.lines[p], fields[field_of_value[v]].name,
                           "missing: the row has " + std::to_string(v) + " of the " +
                               std::to_string(nv) + " values FIELDS and COUNT give");
        throw InputError(path, 0, "",
                         "the data ends after " + points_text(p) + " of the " +
                             std::to_string(n_pts) + " the header gives (truncated file?)");
      }
      if (v == 0) out.points.lines[p] = line_number(line, path);
      if (line != out.points.lines[p])
        throw InputError(path, out.points.lines[p], fields[field_of_value[v]].name,
                         "missing: the row has " + std::to_string(v) + " of the " +
                             std::to_string(nv) + " values FIELDS and COUNT give");
      row[v] = number_or_throw(t, path, line, fields[field_of_value[v]].name);
    }
    if (!tok.at_line_end())
      throw InputError(
          path, line, "",
          "the row has more than the " + std::to_string(nv) + " values FIELDS and COUNT give");
    for (std::size_t k = 0; k < 6; ++k)
      if (wf[k]) store(out.points, p, k, row[col[k]]);
  }
  if (tok.next(t, line))
    throw InputError(path, line, "",
                     "more rows than the " + points_text(n_pts) +
                         " the header gives (POINTS or WIDTH x HEIGHT is wrong)");
  return out;
}

// DATA binary (point after point) or binary_compressed (LZF, field after field).
CloudFile read_pcd_binary(const std::string& path, std::string_view data, const PcdHeader& hd,
                          const PcdLayout& L) {
  const std::string& data_kind = hd.data_kind;
  const std::size_t data_line = hd.data_line;
  const u64 step = L.step, n_points = L.n_points;
  const std::array<const PcdField*, 6> wf = wanted_fields(L);
  const Wanted& want = L.want;
  const u64 avail = data.size();
  const std::size_t n_pts = static_cast<std::size_t>(n_points);
  CloudFile out;
  const u64 need = n_points > std::numeric_limits<u64>::max() / step
                       ? std::numeric_limits<u64>::max()
                       : n_points * step;
  std::string inflated;
  const unsigned char* bytes = reinterpret_cast<const unsigned char*>(data.data());
  bool soa = false;  // binary_compressed stores field after field, not point after point
  if (data_kind == "binary") {
    if (avail < need)
      throw InputError(
          path, data_line, "DATA",
          "the binary data ends after " + str(avail) + " of the " +
              (need == std::numeric_limits<u64>::max() ? std::string("(overflowing)") : str(need)) +
              " bytes that " + str(n_points) + " points of " + str(step) +
              " bytes need (truncated file?)");
    if (avail > need)
      throw InputError(path, data_line, "DATA",
                       str(avail - need) + " bytes after the last of the " + str(n_points) +
                           " points of " + str(step) +
                           " bytes: the header does not describe the data");
  } else {
    if (avail < 8)
      throw InputError(path, data_line, "DATA",
                       "binary_compressed data needs 8 bytes of sizes; the file ends after " +
                           str(avail) + " (truncated file?)");
    std::uint32_t packed = 0, unpacked = 0;
    std::memcpy(&packed, bytes, 4);
    std::memcpy(&unpacked, bytes + 4, 4);
    if (unpacked != need)
      throw InputError(path, data_line, "DATA",
                       "the compressed block unpacks to " + str(unpacked) + " bytes, but " +
                           str(n_points) + " points of " + str(step) + " bytes need " + str(need));
    if (packed > avail - 8)
      throw InputError(path, data_line, "DATA",
                       "the compressed block of " + str(packed) + " bytes ends after " +
                           str(avail - 8) + " (truncated file?)");
    // LZF turns at most 3 bytes into 264: a header that claims more cannot be true, and must
    // not get to allocate it.
    if (unpacked > 88 * static_cast<u64>(packed))
      throw InputError(path, data_line, "DATA",
                       "a compressed block of " + str(packed) + " bytes cannot unpack to " +
                           str(unpacked) + " (LZF expands at most 88 times)");
    inflated.resize(unpacked);
    const unsigned got = lzf_decompress(bytes + 8, packed, inflated.data(), unpacked);
    if (got != unpacked)
      throw InputError(path, data_line, "DATA",
                       "the compressed data is corrupt (LZF gave " + std::to_string(got) + " of " +
                           str(unpacked) + " bytes)");
    bytes = reinterpret_cast<const unsigned char*>(inflated.data());
    soa = true;
  }
  out.points = make_points(path, n_pts, want.normals(), "pcd");
  for (std::size_t k = 0; k < 6; ++k) {
    if (!wf[k] || (k >= 3 && !want.normals())) continue;
    const PcdField& f = *wf[k];
    const std::size_t fsize = f.scalar.size;
    // Row layout: point p's field at p * step + offset. Column layout (compressed): the field's
    // block starts at n_points * offset, point p at p * size.
    const std::size_t base = static_cast<std::size_t>(soa ? n_points * f.offset : f.offset);
    const std::size_t stride = soa ? fsize : static_cast<std::size_t>(step);
    for (std::size_t p = 0; p < n_pts; ++p)
      store(out.points, p, k, load(bytes + base + p * stride, f.scalar, false));
  }
  for (std::size_t p = 0; p < n_pts; ++p) out.points.lines[p] = static_cast<std::uint32_t>(p + 1);
  return out;
}

}  // namespace

CloudFile read_pcd(const std::string& path) {
  const std::string file = slurp(path);
  HeaderLines h{path, file};
  PcdHeader hd = read_pcd_header(path, h);
  const PcdLayout L = pcd_layout(path, hd);
  const std::string_view data = std::string_view(file).substr(h.pos);
  CloudFile cf = hd.data_kind == "ascii" ? read_pcd_ascii(path, data, h.line + 1, hd, L)
                                         : read_pcd_binary(path, data, hd, L);
  cf.unit = hd.unit;
  cf.unit_line = hd.unit_line;
  return cf;
}

// ---- PLY ------------------------------------------------------------------------------------

namespace {

struct PlyProperty {
  std::string name;
  Scalar scalar;
  std::optional<Scalar> list_count;  ///< set for "property list COUNT_TYPE ITEM_TYPE NAME"
  std::size_t line = 0;
};

struct PlyElement {
  std::string name;
  u64 count = 0;
  std::size_t line = 0;
  std::vector<PlyProperty> props;
  bool has_lists() const {
    return std::any_of(props.begin(), props.end(),
                       [](const PlyProperty& p) { return p.list_count.has_value(); });
  }
  u64 fixed_bytes() const {  // bytes of a row without lists (list counts included)
    u64 b = 0;
    for (const auto& p : props) b += p.list_count ? p.list_count->size : p.scalar.size;
    return b;
  }
};

std::optional<Scalar> ply_scalar(std::string_view t) {
  static const std::map<std::string_view, Scalar> types{
      {"char", {'I', 1}},  {"int8", {'I', 1}},    {"uchar", {'U', 1}},  {"uint8", {'U', 1}},
      {"short", {'I', 2}}, {"int16", {'I', 2}},   {"ushort", {'U', 2}}, {"uint16", {'U', 2}},
      {"int", {'I', 4}},   {"int32", {'I', 4}},   {"uint", {'U', 4}},   {"uint32", {'U', 4}},
      {"float", {'F', 4}}, {"float32", {'F', 4}}, {"double", {'F', 8}}, {"float64", {'F', 8}}};
  const auto it = types.find(t);
  if (it == types.end()) return std::nullopt;
  return it->second;
}

Scalar ply_scalar_or_throw(std::string_view t, const std::string& path, std::size_t line) {
  if (const auto s = ply_scalar(t)) return *s;
  throw InputError(path, line, "property",
                   quoted(t) +
                       " is not a PLY type (char, uchar, short, ushort, int, uint, float, double "
                       "or int8 ... float64)");
}

// A list length read from the data: a whole number, not negative.
u64 list_length(double v, const std::string& path, std::size_t line, const std::string& name) {
  if (!(v >= 0) || v != std::floor(v) || v > 1e18)
    throw InputError(path, line, name, "list length " + std::to_string(v) + " is not a count");
  return static_cast<u64>(v);
}

}  // namespace

// A property line of the element last declared, checked.
void add_ply_property(const std::string& path, std::size_t line,
                      const std::vector<std::string_view>& w, std::vector<PlyElement>& elements) {
  if (elements.empty()) throw InputError(path, line, "property", "comes before any element");
  PlyElement& e = elements.back();
  PlyProperty p;
  p.line = line;
  if (w.size() == 5 && w[1] == "list") {
    p.list_count = ply_scalar_or_throw(w[2], path, line);
    if (p.list_count->type == 'F')
      throw InputError(path, line, "property", "a list's length type must be an integer");
    p.scalar = ply_scalar_or_throw(w[3], path, line);
    p.name = std::string(w[4]);
  } else if (w.size() == 3) {
    p.scalar = ply_scalar_or_throw(w[1], path, line);
    p.name = std::string(w[2]);
  } else {
    throw InputError(path, line, "property",
                     "expected 'property TYPE NAME' or 'property list COUNT_TYPE TYPE NAME'");
  }
  for (const auto& o : e.props)
    if (o.name == p.name)
      throw InputError(path, line, "property",
                       "'" + p.name + "' of element " + e.name + " given twice");
  if (e.name == "vertex" && p.list_count)
    throw InputError(path, line, "property",
                     "list '" + p.name +
                         "' in element vertex: a vertex has fixed-size properties only "
                         "(lists belong to faces)");
  e.props.push_back(std::move(p));
}

struct PlyHeader {
  std::string format;
  std::vector<PlyElement> elements;
  std::string unit;  // a comment's "unit: m"
  std::size_t unit_line = 0;
};

// The header up to end_header, every keyword checked; `h` stops where the data begin.
PlyHeader read_ply_header(const std::string& path, HeaderLines& h) {
  PlyHeader hd;
  std::string& format = hd.format;
  std::vector<PlyElement>& elements = hd.elements;
  std::string_view l;
  if (!h.next(l) || trim(l) != "ply")
    throw InputError(path, 1, "", "not a PLY file: the first line is not 'ply'");
  bool ended = false;
  while (!ended && h.next(l)) {
    const std::string_view t = trim(l);
    if (t.empty()) continue;
    const auto w = words(t);
    const std::string_view key = w.front();
    if (key == "comment" && !comment_unit(t.substr(7)).empty()) {
      hd.unit = comment_unit(t.substr(7));
      hd.unit_line = h.line;
    }
    if (key == "comment" || key == "obj_info") continue;
    if (key == "end_header") {
      ended = true;
    } else if (key == "format") {
      if (!format.empty()) throw InputError(path, h.line, "format", "given twice");
      if (w.size() != 3 ||
          (w[1] != "ascii" && w[1] != "binary_little_endian" && w[1] != "binary_big_endian"))
        throw InputError(path, h.line, "format",
                         "expected 'format ascii|binary_little_endian|binary_big_endian 1.0'");
      if (w[2] != "1.0")
        throw InputError(path, h.line, "format",
                         "version " + quoted(w[2]) + " (coreg reads PLY 1.0)");
      format = std::string(w[1]);
    } else if (key == "element") {
      if (w.size() != 3) throw InputError(path, h.line, "element", "expected 'element NAME COUNT'");
      PlyElement e;
      e.name = std::string(w[1]);
      e.line = h.line;
      e.count = parse_count(w[2], std::numeric_limits<u64>::max() / 2, path, h.line, "element");
      for (const auto& o : elements)
        if (o.name == e.name)
          throw InputError(
              path, h.line, "element",
              "'" + e.name + "' given twice (first on line " + std::to_string(o.line) + ")");
      elements.push_back(std::move(e));
    } else if (key == "property") {
      add_ply_property(path, h.line, w, elements);
    } else {
      throw InputError(path, h.line, "",
                       quoted(key) +
                           " is not a PLY header keyword (format, comment, obj_info, element, "
                           "property, end_header)");
    }
  }
  if (!ended)
    throw InputError(path, h.line, "", "the header ends without end_header (truncated file?)");
  if (format.empty()) throw InputError(path, 0, "format", "missing from the header");
  return hd;
}

// The vertex element and where x, y, z and the normal are among its properties.
const PlyElement& ply_vertex(const std::string& path, const PlyHeader& hd, Wanted& want) {
  const std::vector<PlyElement>& elements = hd.elements;
  const auto vit = std::find_if(elements.begin(), elements.end(),
                                [](const PlyElement& e) { return e.name == "vertex"; });
  if (vit == elements.end()) throw InputError(path, 0, "element", "the file has no element vertex");
  const PlyElement& vertex = *vit;
  if (vertex.count == 0) throw InputError(path, vertex.line, "element", "the file has no points");
  // x, y, z and the normal, by property index.
  const std::array<std::array<const char*, 2>, 6> wanted{{{"x", "x"},
                                                          {"y", "y"},
                                                          {"z", "z"},
                                                          {"nx", "normal_x"},
                                                          {"ny", "normal_y"},
                                                          {"nz", "normal_z"}}};
  for (std::size_t k = 0; k < 6; ++k)
    for (std::size_t i = 0; i < vertex.props.size(); ++i)
      if (vertex.props[i].name == wanted[k][0] || vertex.props[i].name == wanted[k][1])
        want.at[k] = i;
  for (std::size_t k = 0; k < 3; ++k)
    if (!want.at[k])
      throw InputError(path, vertex.line, "element",
                       std::string("element vertex has no property ") + wanted[k][0]);

  return vertex;
}

// The vertex rows of a parsed header's data into `out`, through `keep_row`.
struct PlyRows {
  CloudFile& out;
  std::vector<double>& row;
  const std::function<void(std::size_t)>& keep_row;
};

void read_ply_ascii(const std::string& path, std::string_view data, std::size_t first_line,
                    const PlyHeader& hd, const PlyElement& vertex, PlyRows rows) {
  const std::vector<PlyElement>& elements = hd.elements;
  CloudFile& out = rows.out;
  std::vector<double>& row = rows.row;
  const auto& keep_row = rows.keep_row;
  Tokens tok(path, data, first_line);
  std::string_view t;
  std::size_t line = 0;
  for (const PlyElement& e : elements) {
    const bool is_vertex = &e == &vertex;
    if (e.props.empty()) continue;  // rows without values take no text
    for (u64 i = 0; i < e.count; ++i) {
      // One row a line, as for PCD: a row split over lines, or two on one, is refused.
      std::size_t row_line = 0;
      std::size_t taken = 0;
      auto value = [&](const std::string& name) {
        if (!tok.next(t, line)) {
          if (taken > 0)
            throw InputError(path, row_line, name,
                             "missing: the row of element " + e.name + " ends after " +
                                 std::to_string(taken) + " values");
          throw InputError(path, 0, "",
                           "the data ends in row " + str(i + 1) + " of the " + str(e.count) +
                               " of element " + e.name + " (truncated file?)");
        }
        if (taken == 0) row_line = line;
        if (line != row_line)
          throw InputError(path, row_line, name,
                           "missing: the row of element " + e.name + " ends after " +
                               std::to_string(taken) + " values");
        ++taken;
        return number_or_throw(t, path, line, name);
      };
      for (std::size_t k = 0; k < e.props.size(); ++k) {
        const PlyProperty& p = e.props[k];
        if (p.list_count) {
          const u64 len = list_length(value(p.name), path, line, p.name);
          for (u64 j = 0; j < len; ++j) value(p.name);
        } else {
          const double v = value(p.name);
          if (is_vertex) row[k] = v;
        }
      }
      if (!tok.at_line_end())
        throw InputError(path, row_line, "",
                         "the row of element " + e.name + " has more values than its " +
                             std::to_string(e.props.size()) + " properties give");
      if (is_vertex) {
        out.points.lines[static_cast<std::size_t>(i)] = line_number(row_line, path);
        keep_row(static_cast<std::size_t>(i));
      }
    }
  }
  if (tok.next(t, line))
    throw InputError(path, line, "",
                     "data after the last element (the header's element counts are too small?)");
}

void read_ply_binary(const std::string& path, std::string_view data, const PlyHeader& hd,
                     const PlyElement& vertex, PlyRows rows) {
  const std::string& format = hd.format;
  const std::vector<PlyElement>& elements = hd.elements;
  CloudFile& out = rows.out;
  std::vector<double>& row = rows.row;
  const auto& keep_row = rows.keep_row;
  const u64 avail = data.size();
  const std::size_t nprops = vertex.props.size();
  const bool swap = format == "binary_big_endian";
  const auto* bytes = reinterpret_cast<const unsigned char*>(data.data());
  u64 pos = 0;
  auto truncated = [&](const PlyElement& e, u64 i) {
    return InputError(path, 0, "",
                      "the binary data ends in row " + str(i + 1) + " of the " + str(e.count) +
                          " of element " + e.name + " (truncated file?)");
  };
  for (const PlyElement& e : elements) {
    const bool is_vertex = &e == &vertex;
    const u64 fixed = e.fixed_bytes();
    if (fixed > 0 && e.count > (avail - pos) / fixed) {
      const u64 fit = (avail - pos) / fixed;
      throw truncated(e, fit);
    }
    if (!e.has_lists()) {
      if (is_vertex) {
        for (std::size_t i = 0; i < static_cast<std::size_t>(e.count); ++i) {
          const unsigned char* r = bytes + pos + i * fixed;
          std::size_t off = 0;
          for (std::size_t k = 0; k < nprops; ++k) {
            row[k] = load(r + off, e.props[k].scalar, swap);
            off += e.props[k].scalar.size;
          }
          keep_row(i);
          out.points.lines[i] = static_cast<std::uint32_t>(i + 1);
        }
      }
      pos += e.count * fixed;
      continue;
    }
    for (u64 i = 0; i < e.count; ++i)
      for (const PlyProperty& p : e.props) {
        const std::size_t csize = p.list_count ? p.list_count->size : p.scalar.size;
        if (avail - pos < csize) throw truncated(e, i);
        if (!p.list_count) {
          pos += csize;
          continue;
        }
        const u64 len = list_length(load(bytes + pos, *p.list_count, swap), path, 0, p.name);
        pos += csize;
        if (len > (avail - pos) / p.scalar.size) throw truncated(e, i);
        pos += len * p.scalar.size;
      }
  }
  if (pos != avail)
    throw InputError(
        path, 0, "",
        str(avail - pos) + " bytes after the last element: the header does not describe the data");
}

CloudFile read_ply(const std::string& path) {
  const std::string file = slurp(path);
  HeaderLines h{path, file};
  const PlyHeader hd = read_ply_header(path, h);
  Wanted want;
  const PlyElement& vertex = ply_vertex(path, hd, want);
  const std::string_view data = std::string_view(file).substr(h.pos);
  const u64 avail = data.size();
  const std::size_t nprops = vertex.props.size();
  const bool ascii = hd.format == "ascii";
  // What a vertex row takes at least: one character and a separator a value, or its bytes.
  const u64 row_min = ascii ? 2 * nprops : vertex.fixed_bytes();
  if (row_min > 0 && vertex.count > (avail + 1) / row_min)
    throw InputError(path, vertex.line, "element",
                     "vertex " + str(vertex.count) + " rows of " +
                         (ascii ? str(nprops) + " values" : str(row_min) + " bytes") +
                         " cannot fit in the " + str(avail) + " bytes of data (truncated file?)");
  CloudFile out;
  out.points = make_points(path, static_cast<std::size_t>(vertex.count), want.normals(), "ply");
  out.lines_are_lines = ascii;
  out.unit = hd.unit;
  out.unit_line = hd.unit_line;
  std::vector<double> row(nprops);
  const std::function<void(std::size_t)> keep_row = [&](std::size_t i) {
    for (std::size_t k = 0; k < 6; ++k)
      if (want.at[k]) store(out.points, i, k, row[*want.at[k]]);
  };

  if (ascii)
    read_ply_ascii(path, data, h.line + 1, hd, vertex, {out, row, keep_row});
  else
    read_ply_binary(path, data, hd, vertex, {out, row, keep_row});
  return out;
}

}  // namespace coreg::detail
