// coreg program: the robot programs that walk a measurement plan.
#include <filesystem>
#include <iostream>
#include <memory>

#include "commands.hpp"
#include "common.hpp"
#include "coreg/grid/program.hpp"
#include "coreg/io/output_file.hpp"

namespace coreg::cli {
namespace {

struct ProgramOptions {
  std::string plan, robot, format = "krl", output, cell, name;
  double wait_s = 2.0, velocity_pct = 20;
};

int run(const ProgramOptions& o) {
  refuse_stdout(o.output, "-o", "a folder (the program files)");
  ProgramSettings s;
  s.robot = parse_role(o.robot, "--robot");
  s.name = o.name.empty() ? "coreg_" + role_name(s.robot) : o.name;
  s.wait_s = o.wait_s;
  s.velocity_pct = o.velocity_pct;
  s.plan_file = std::filesystem::path(o.plan).filename().string();
  check_krl_name(s.name);
  const Plan plan = read_plan(o.plan);
  if (!o.cell.empty()) check_plan_against_cell(plan, load_cell(o.cell), 0.01);
  make_output_folder(o.output);
  const std::filesystem::path dir(o.output);
  std::vector<std::pair<std::string, std::string>> files;
  if (o.format == "krl") {
    const KrlProgram p = make_krl(plan, s);
    files = {{(dir / (p.name + ".dat")).string(), p.dat},
             {(dir / (p.name + ".src")).string(), p.src}};
  } else {
    files = {{(dir / (s.name + ".csv")).string(), make_joint_csv(plan, s.robot)}};
  }
  for (const auto& f : files) check_output(f.first, {o.plan, o.cell}, "-o");
  for (const auto& f : files) {
    write_file_atomic(f.first, [&](std::ostream& out) { out << f.second; });
    std::cerr << "wrote " << f.first << "\n";
  }
  std::cerr << plan.points.size() << " points for the " << role_name(s.robot) << " robot\n";
  return kOk;
}

}  // namespace

Runner add_program(CLI::App& app) {
  auto o = std::make_shared<ProgramOptions>();
  CLI::App* cmd = app.add_subcommand("program", job_text("program"));
  add_input(*cmd, "program.plan", o->plan)->required();
  add_parameter(*cmd, "program.robot", o->robot)
      ->check(CLI::IsMember({"tool", "workpiece"}))
      ->required();
  add_parameter(*cmd, "program.format", o->format)->check(CLI::IsMember({"krl", "csv"}));
  add_parameter(*cmd, "program.output", o->output)->required();
  add_parameter(*cmd, "program.name", o->name);
  add_parameter(*cmd, "program.wait", o->wait_s)->check(CLI::Range(0.0, 3600.0));
  add_parameter(*cmd, "program.velocity", o->velocity_pct)->check(CLI::Range(0.1, 100.0));
  add_parameter(*cmd, "program.cell", o->cell);
  return [o]() { return run(*o); };
}

}  // namespace coreg::cli
