#pragma once
// Delimited text as tracker software and scripts write it: CSV, TSV, ';' with decimal commas,
// whitespace-separated columns; an optional header row; '#' comment lines; CRLF line ends.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace coreg {

enum class Decimal { Auto, Point, Comma };
enum class HeaderMode { Auto, Yes, No };

struct TextFormat {
  /// ',', ';', '\t' or ' ' (runs of blanks); 0 detects it from the first data line:
  /// ';' if present, else a tab, else ',', else blanks.
  char delimiter = 0;
  /// Auto: a field with a ',' and no '.' is read with a decimal comma unless ',' is the delimiter.
  Decimal decimal = Decimal::Auto;
  /// Auto: the first non-comment line is a header when none of its fields is a number.
  HeaderMode header = HeaderMode::Auto;
};

struct TextRow {
  std::size_t line = 0;  ///< 1-based line number in the file
  std::vector<std::string> fields;
};

struct TextTable {
  std::string source;
  char delimiter = ',';
  std::vector<std::string> header;  ///< empty when the file has no header row
  std::vector<TextRow> rows;
};

/// Reads a whole table. Throws InputError for an unreadable or empty file.
TextTable read_text_table(const std::string& path, const TextFormat& format);

/// What scan_text_table has found before the first data row: the file, its delimiter and its
/// header (empty when it has none); `rows` counts the rows passed on so far.
struct TextScan {
  std::string source;
  char delimiter = ',';
  std::vector<std::string> header;
  std::size_t rows = 0;
};
/// One data row: its 1-based line and its fields, trimmed and unquoted (a doubled quote within
/// quotes read as one, RFC 4180), as views that are valid only during the call (no allocation
/// a row).
using TextRowVisitor =
    std::function<void(const TextScan&, std::size_t line, const std::vector<std::string_view>&)>;

/// A reader's shortcut for the rows after the first: the line (1-based number, text without
/// its line end) before it is checked or split. Returning true takes the line as a data row
/// the hook has read itself; false leaves it to the checks, the split and `visit`. A hook may
/// only take lines that those would pass on unchanged as a row, and must read them as `visit`
/// would.
using TextLineHook = std::function<bool(std::size_t line, std::string_view text)>;

/// read_text_table without the table: the same rows, checks and messages, each row handed to
/// `visit` as it is read (or taken by `fast`), the file read in blocks (memory does not grow
/// with its size).
TextScan scan_text_table(const std::string& path, const TextFormat& format,
                         const TextRowVisitor& visit, const TextLineHook& fast = nullptr);

/// scan_text_table by parts, for a reader that reads a file's parts on several threads: scan()
/// goes through the lines that start in a byte range, with the same checks, messages and state
/// (header, delimiter, rows) from one call to the next. A range must start at the start of a
/// line, and the first must start at byte 0.
class TextScanner {
 public:
  TextScanner(const std::string& path, const TextFormat& format, TextRowVisitor visit,
              TextLineHook fast = nullptr);
  ~TextScanner();
  TextScanner(const TextScanner&) = delete;
  TextScanner& operator=(const TextScanner&) = delete;

  /// Scans the lines that start at `begin` or later and before `end` (or before the file's end);
  /// `lines_before` is the number of lines before `begin`.
  void scan(std::uint64_t begin, std::uint64_t end, std::size_t lines_before);
  /// Counts rows another reader took (a part read on another thread).
  void count_rows(std::size_t rows);
  /// The scan's result; throws InputError for a file that is empty or has no data rows.
  TextScan finish() const;

 private:
  struct State;
  std::unique_ptr<State> s_;
};

/// Parses one field as a finite number. Throws InputError naming file, line and field for text
/// that is not a number, for NaN and for infinities.
double parse_number(std::string_view text, const TextFormat& format, const std::string& file,
                    std::size_t line, const std::string& field);

/// True when the text is a number (finite or not) in the given format.
bool looks_numeric(std::string_view text, const TextFormat& format);

/// A column given by the user: a header name (case-insensitive) or a 1-based index.
/// Returns the 0-based index or throws InputError listing the header.
std::size_t resolve_column(const TextTable& table, const std::string& spec,
                           const std::string& option_name);

/// 'TEXT' for a message, at most `max` characters of it ("'abc...' (10485760 characters)"): a
/// message never echoes a whole runaway field.
std::string quote_text(std::string_view text, std::size_t max = 80);

/// A text field (an id, a name) for a delimited output, as coreg's readers read it back: in
/// quotes, each quote doubled (RFC 4180), when it holds a delimiter (',', ';', a tab) or a quote,
/// is empty, has blanks at an end or starts with '#' (a comment line); as it is otherwise.
/// Throws InputError for a line break or another control character, which no text file holds.
std::string csv_field(std::string_view text);

/// Shortest text that reads back as the same double ("0.1", "-1319.28", "1e-12").
std::string format_number(double value);

/// "a,b,c" -> {"a", "b", "c"} (empty items kept, so that "x,,z" is an error where read).
std::vector<std::string> split_list(const std::string& s);

/// `value` with exactly `decimals` decimals ("%.*f"), without a sign on a zero ("0.0000").
std::string format_fixed(double value, int decimals);

/// `value` with `digits` significant digits ("%.*g": "42.5", "1.405e-11"), for messages.
std::string format_significant(double value, int digits);

}  // namespace coreg
