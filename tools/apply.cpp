// coreg apply: Eq. 6, the workpiece robot's target poses for the tool robot's targets.
#include <iostream>
#include <memory>

#include "commands.hpp"
#include "common.hpp"
#include "coreg/io/output_file.hpp"
#include "coreg/jobs/apply.hpp"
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
  const ApplyReport r =
      run_apply(B_corr, read_poses(o.poses, text_format(o.format), o.format.id_column));
  write_output(o.output.empty() ? "-" : o.output, [&](std::ostream& f) { r.write_csv(f); });
  if (!o.output.empty() && o.output != "-")
    std::cerr << "wrote " << r.poses.ids.size() << " workpiece robot target poses to " << o.output
              << "\n";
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
