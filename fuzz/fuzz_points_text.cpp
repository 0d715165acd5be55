// read_points on text (CSV, TSV, ';', blanks). Input: byte 0 the point options (fuzz_support.hpp)
// and, in bits 2-5, the id column and the columns; byte 1 the text format; the rest the file.
// Each input is read on one thread and in parts of 1 to 29 bytes (by the input's size) on three.
#include <cstdint>
#include <cstring>
#include <string>

#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace coreg;
  static const fuzz::ScratchFile file("points.csv");
  if (size < 2) return 0;
  PointReadOptions o = fuzz::point_options(data[0]);
  static const char* const id_columns[4] = {"", "none", "id", "1"};
  o.id_column = id_columns[(data[0] >> 2) & 3];
  switch ((data[0] >> 4) & 3) {
    case 1:
      o.columns = {"x", "y", "z"};
      break;
    case 2:
      o.columns = {"2", "3", "4"};
      break;
    default:
      break;
  }
  o.text = fuzz::text_format(data[1]);
  const std::string& path = file.write(data + 2, size - 2);
  // Read once on one thread and once in parts of a few bytes on three: the same points, ids
  // and lines, or the same error.
  o.threads = 1;
  PointReadOptions parts = o;
  parts.threads = 3;
  parts.part_bytes = 1 + size % 29;
  std::string parts_error;
  PointSet in_parts;
  try {
    in_parts = read_points(path, parts);
  } catch (const InputError& e) {
    parts_error = e.what();
  }
  PointSet ps;
  std::string error;
  const bool read = fuzz::read_or_input_error([&] {
    try {
      ps = read_points(path, o);
    } catch (const InputError& e) {
      error = e.what();
      throw;
    }
  });
  fuzz::check(error == parts_error,
              "read_points in parts: error '" + parts_error + "', on one thread '" + error + "'");
  if (!read) return 0;
  fuzz::check(ps.xyz.cols() == in_parts.xyz.cols() &&
                  std::memcmp(ps.xyz.data(), in_parts.xyz.data(),
                              sizeof(double) * static_cast<std::size_t>(ps.xyz.size())) == 0 &&
                  ps.ids == in_parts.ids && ps.lines == in_parts.lines &&
                  ps.nonfinite_removed == in_parts.nonfinite_removed,
              "read_points in parts: other points than on one thread");
  fuzz::check_points(ps, o);
  fuzz::check(ps.format == "text", "read_points: a .csv file read as " + ps.format);
  fuzz::check(!ps.has_normals(), "read_points: normals from a text file");
  return 0;
}
