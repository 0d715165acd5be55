// coreg compensate in one call from C++: the shipped paper cell's two measurements, T_C and the
// paper's Table 2, and the JSON the command writes. Usage: example_compensate DATASETS_DIR
#include <cstdio>
#include <iostream>
#include <string>

#include "coreg/io/point_file.hpp"
#include "coreg/core/pose.hpp"
#include "coreg/io/transform_file.hpp"
#include "coreg/jobs/compensate.hpp"

int main(int argc, char** argv) try {
  const std::string d = std::string(argc > 1 ? argv[1] : "datasets") + "/paper-cell/";
  coreg::CompensateJob job;
  job.tool = coreg::read_points(d + "tool.csv", {});
  job.workpiece = coreg::read_points(d + "workpiece.csv", {});
  job.bases.S_T_B_T = coreg::read_transform(d + "tool_base.json");
  job.bases.S_T_B_W = coreg::read_transform(d + "workpiece_base.json");
  const coreg::CompensationReport r = coreg::run_compensate(std::move(job));
  const Eigen::Vector3d t = r.result.T_C.translation();
  const Eigen::Vector3d a = coreg::rotation_to_deg(r.result.T_C.linear());
  std::printf("T_C t = (%.4f, %.4f, %.4f) mm, r = (%.4f, %.4f, %.4f) deg\n", t.x(), t.y(), t.z(),
              a.x(), a.y(), a.z());
  std::printf("mean eps %.4f -> %.4f mm\n", r.result.before.eps.mean, r.result.after.eps.mean);
  std::cout << r.to_json()["B_T_T_B_W_corrected"]["kuka_xyzabc"] << "\n";
  return 0;
} catch (const std::exception& e) {  // coreg's errors name the file, line and field
  std::cerr << "example_compensate: " << e.what() << "\n";
  return 1;
}
