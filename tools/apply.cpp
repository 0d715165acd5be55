// coreg apply: Eq. 6, the workpiece robot's target poses for the tool robot's targets.
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>

#include "commands.hpp"
#include "common.hpp"
#include "coreg/core/pose.hpp"
#include "coreg/io/output_file.hpp"
#include "coreg/io/text_table.hpp"
#include "coreg/jobs/simulate.hpp"

namespace coreg::cli {
namespace {

struct ApplyOptions {
  std::string compensation, poses, output;
  FormatFlags format;
  bool allow_ill_conditioned = false;
};

int run(const ApplyOptions& o) {
  check_outputs({{o.output, "-o"}}, {o.compensation, o.poses});
  // Eq. 6: B_W_T_P = inverse(B_T_T'_B_W) * B_T_T_P.
  const Eigen::Isometry3d B_corr =
      read_compensation(o.compensation, o.allow_ill_conditioned).B_T_T_B_W_corrected;
  const PoseList poses = read_poses(o.poses, text_format(o.format), o.format.id_column);
  const Eigen::Isometry3d B_inv = B_corr.inverse();
  std::ostringstream csv;
  csv << "id,X,Y,Z,A,B,C\n";
  for (std::size_t i = 0; i < poses.ids.size(); ++i) {
    const auto p = pose_to_kuka(B_inv * pose_from_kuka(poses.xyzabc[i]));
    csv << poses.ids[i];
    for (int k = 0; k < 6; ++k) csv << ',' << format_number(p[k]);
    csv << '\n';
  }
  if (o.output.empty() || o.output == "-") {
    std::cout << csv.str();
  } else {
    write_file_atomic(o.output, [&](std::ostream& f) { f << csv.str(); });
    std::cerr << "wrote " << poses.ids.size() << " workpiece robot target poses to " << o.output
              << "\n";
  }
  return kOk;
}

}  // namespace

Runner add_apply(CLI::App& app) {
  auto o = std::make_shared<ApplyOptions>();
  CLI::App* cmd = app.add_subcommand("apply", job_text("apply"));
  add_input(*cmd, "apply.compensation", o->compensation)->required();
  add_input(*cmd, "apply.poses", o->poses)->required();
  add_parameter(*cmd, "apply.output", o->output);
  add_parameter(*cmd, "apply.allow_ill_conditioned", o->allow_ill_conditioned);
  add_parameter(*cmd, "apply.id_column", o->format.id_column);
  add_parameter(*cmd, "apply.delimiter", o->format.delimiter)
      ->check(CLI::IsMember({"auto", "comma", "semicolon", "tab", "space"}));
  add_parameter(*cmd, "apply.decimal", o->format.decimal)
      ->check(CLI::IsMember({"auto", "point", "comma"}));
  return [o]() { return run(*o); };
}

}  // namespace coreg::cli
