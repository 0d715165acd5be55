// read_poses (X, Y, Z, A, B, C target poses). Input: byte 0 the text format (fuzz_support.hpp),
// byte 1 the id column (bits 0-1), the rest the file.
#include <Eigen/Core>
#include <cstdint>

#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace coreg;
  static const fuzz::ScratchFile file("poses.csv");
  if (size < 2) return 0;
  const TextFormat format = fuzz::text_format(data[0]);
  static const char* const id_columns[4] = {"", "id", "1", "name"};
  const std::string id_column = id_columns[data[1] & 3];
  const std::string& path = file.write(data + 2, size - 2);
  PoseList poses;
  if (!fuzz::read_or_input_error([&] { poses = read_poses(path, format, id_column); })) return 0;
  fuzz::check_rows(poses.lines, poses.ids, poses.xyzabc.size(), "read_poses");
  fuzz::check(poses.ids.size() == poses.xyzabc.size(), "read_poses: not one id per pose");
  for (std::size_t i = 0; i < poses.xyzabc.size(); ++i)
    fuzz::check(poses.xyzabc[i].allFinite(),
                "read_poses: pose " + std::to_string(i + 1) + " is not finite");
  return 0;
}
