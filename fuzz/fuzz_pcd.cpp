// read_points on a .pcd file. Input: byte 0 the point options (fuzz_support.hpp), the rest the
// file.
#include <cstdint>

#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace coreg;
  static const fuzz::ScratchFile file("points.pcd");
  if (size < 1) return 0;
  const PointReadOptions o = fuzz::point_options(data[0]);
  const std::string& path = file.write(data + 1, size - 1);
  PointSet ps;
  if (!fuzz::read_or_input_error([&] { ps = read_points(path, o); })) return 0;
  fuzz::check_points(ps, o);
  fuzz::check(ps.format == "pcd", "read_points: a .pcd file read as " + ps.format);
  fuzz::check(ps.ids.empty(), "read_points: ids from a PCD file");
  return 0;
}
