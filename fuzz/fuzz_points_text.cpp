// read_points on text (CSV, TSV, ';', blanks). Input: byte 0 the point options (fuzz_support.hpp)
// and, in bits 2-5, the id column and the columns; byte 1 the text format; the rest the file.
#include <cstdint>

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
  PointSet ps;
  if (!fuzz::read_or_input_error([&] { ps = read_points(path, o); })) return 0;
  fuzz::check_points(ps, o);
  fuzz::check(ps.format == "text", "read_points: a .csv file read as " + ps.format);
  fuzz::check(!ps.has_normals(), "read_points: normals from a text file");
  return 0;
}
