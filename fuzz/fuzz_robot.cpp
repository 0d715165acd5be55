// load_robot on a robot description file (JSON). Input: the file.
#include <cstdint>

#include "coreg/io/transform_file.hpp"
#include "coreg/robot/kinematics.hpp"
#include "fuzz_support.hpp"

namespace {

void check_model(const coreg::RobotModel& m, const std::string& what) {
  using namespace coreg;
  fuzz::check(fuzz::read_or_input_error([&] { m.validate(what); }),
              what + ": read, but validate() rejects it");
  fuzz::check_rigid(m.flange, what + ": flange");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace coreg;
  static const fuzz::ScratchFile file("robot.json");
  const std::string& path = file.write(data, size);
  RobotModel m;
  if (!fuzz::read_or_input_error([&] { m = load_robot(path); })) return 0;
  check_model(m, "load_robot");
  // A model that was read is written (robot_to_json, as cell files hold it) and reads back.
  RobotModel back;
  const bool ok = fuzz::read_or_input_error(
      [&] { back = robot_from_json(parse_json(robot_to_json(m).dump(), path), path); });
  fuzz::check(ok, "load_robot: the model written as JSON does not read back");
  fuzz::check(back.opw.has_value() == m.opw.has_value() && back.convention == m.convention,
              "load_robot: the model written as JSON reads back as another model");
  return 0;
}
