// read_transform: JSON, 4x4 / 3x4 matrices, X Y Z A B C and the KRL frame. Input: the file.
#include <algorithm>
#include <cstdint>

#include "coreg/io/transform_file.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace coreg;
  static const fuzz::ScratchFile file("transform.txt");
  const std::string& path = file.write(data, size);
  Eigen::Isometry3d T;
  if (!fuzz::read_or_input_error([&] { T = read_transform(path); })) return 0;
  fuzz::check_rigid(T, "read_transform");
  // What transform_to_json writes reads back as the same transform.
  Eigen::Isometry3d back;
  const bool ok = fuzz::read_or_input_error(
      [&] { back = transform_from_json(parse_json(transform_to_json(T).dump(), path), path); });
  fuzz::check(ok, "read_transform: its result written as JSON does not read back");
  fuzz::check((back.matrix() - T.matrix()).cwiseAbs().maxCoeff() <=
                  1e-6 * std::max(1.0, T.translation().cwiseAbs().maxCoeff()),
              "read_transform: its result written as JSON reads back as another transform");
  return 0;
}
