#include "coreg/jobs/apply.hpp"

#include "coreg/core/pose.hpp"
#include "coreg/io/text_table.hpp"

namespace coreg {

ApplyReport run_apply(const Eigen::Isometry3d& B_T_T_B_W_corrected, const PoseList& targets) {
  ApplyReport r;
  r.poses = targets;
  const Eigen::Isometry3d B_inv = B_T_T_B_W_corrected.inverse();
  for (auto& p : r.poses.xyzabc) p = pose_to_kuka(B_inv * pose_from_kuka(p));
  return r;
}

void ApplyReport::write_csv(std::ostream& out) const {
  out << "id,X,Y,Z,A,B,C\n";
  for (std::size_t i = 0; i < poses.ids.size(); ++i) {
    out << csv_field(poses.ids[i]);
    for (int k = 0; k < 6; ++k) out << ',' << format_number(poses.xyzabc[i][k]);
    out << '\n';
  }
}

}  // namespace coreg
