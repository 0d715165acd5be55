// coreg apply: Eq. 6, the workpiece robot's target poses for the tool robot's targets.
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>

#include "commands.hpp"
#include "common.hpp"
#include "coreg/core/error.hpp"
#include "coreg/io/output_file.hpp"
#include "coreg/core/pose.hpp"
#include "coreg/io/text_table.hpp"
#include "coreg/io/transform_file.hpp"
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
  CLI::App* cmd = app.add_subcommand(
      "apply",
      "Eq. 6: the workpiece robot's target poses B_W_T_P = inverse(B_T_T'_B_W) * B_T_T_P for the\n"
      "tool robot's target poses, with the corrected base transform of a compensation. Output: "
      "CSV\n"
      "id,X,Y,Z,A,B,C (mm, deg; KUKA: R = Rz(A) Ry(B) Rx(C)), ids kept.");
  add_input(*cmd, "--compensation", o->compensation, "the JSON written by coreg compensate --json")
      ->required();
  add_input(*cmd, "--poses", o->poses,
            "the tool robot's target poses B_T_T_P: text with a header id,X,Y,Z,A,B,C (mm, deg) "
            "or 7 fields per row without header")
      ->required();
  cmd->add_option("-o,--output", o->output, "write the CSV to this file (default: stdout)");
  cmd->add_flag("--allow-ill-conditioned", o->allow_ill_conditioned,
                "use a compensation that compensate marked ill-conditioned (its data did not "
                "determine T_C)");
  cmd->add_option("--id-column", o->format.id_column,
                  "the id column of --poses: header name or 1-based index (default: id)");
  cmd->add_option("--delimiter", o->format.delimiter,
                  "field delimiter of --poses: auto, comma, semicolon, tab or space")
      ->check(CLI::IsMember({"auto", "comma", "semicolon", "tab", "space"}));
  cmd->add_option("--decimal", o->format.decimal,
                  "decimal separator of --poses: auto, point or comma")
      ->check(CLI::IsMember({"auto", "point", "comma"}));
  return [o]() { return run(*o); };
}

}  // namespace coreg::cli
