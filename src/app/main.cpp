// The sandshot executable: subcommands per the command-line contract (shared DESIGN.md).
#include <sandshot/engine/run.hpp>
#include <sandshot/io/config.hpp>

#include <CLI/CLI.hpp>
#include <mpi.h>

#include <cstdio>
#include <exception>
#include <iostream>

namespace {

std::vector<sandshot::io::Override> parse_overrides(const std::vector<std::string>& sets) {
  std::vector<sandshot::io::Override> out;
  for (const auto& s : sets) out.push_back(sandshot::io::parse_override(s));
  return out;
}

}  // namespace

// Under AddressSanitizer (the debug preset) Open MPI's own allocations in MPI_Init/MPI_Finalize are
// reported as leaks by LeakSanitizer; they are not ours, so leak detection is off for MPI programs.
extern "C" const char* __asan_default_options();
extern "C" const char* __asan_default_options() { return "detect_leaks=0"; }

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  int status = 0;
  CLI::App app{"Sandshot: discrete element simulation of cohesive granular flow (the DISAMATIC sand shot)"};
  app.set_version_flag("--version", "sandshot " SANDSHOT_VERSION);
  app.require_subcommand(1);

  std::string case_file, out_dir = "out", restart;
  std::vector<std::string> sets;
  bool quiet = false;
  auto* run = app.add_subcommand("run", "run a case");
  run->add_option("case", case_file, "case file (YAML)")->required()->check(CLI::ExistingFile);
  run->add_option("--set", sets, "override a case key: key.path=value (repeatable)");
  run->add_option("--out", out_dir, "output folder (default: out)");
  run->add_option("--restart", restart, "continue from a checkpoint file, or 'latest': the newest valid one in OUT/checkpoints");
  run->add_flag("--quiet", quiet, "no thermo lines on stdout (log.txt is still written)");

  auto* check = app.add_subcommand("check", "validate a case, print the resolved case and the time-step limits");
  check->add_option("case", case_file, "case file (YAML)")->required()->check(CLI::ExistingFile);
  check->add_option("--set", sets, "override a case key: key.path=value (repeatable)");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    status = rank == 0 ? app.exit(e) : (e.get_exit_code());
    MPI_Finalize();
    return status;
  }
  try {
    const auto config = sandshot::io::load_case(case_file, parse_overrides(sets));
    if (*run) {
      sandshot::engine::RunOptions opt;
      opt.out_dir = out_dir;
      opt.quiet = quiet;
      opt.restart = restart;
      const auto summary = sandshot::engine::run_case(config, opt, MPI_COMM_WORLD);
      if (summary.interrupted && rank == 0)
        std::fprintf(stderr, "sandshot: stopped by signal after writing checkpoint %s; continue with --restart latest\n",
                     summary.last_checkpoint.c_str());
    } else if (*check) {
      const std::string text = sandshot::engine::describe_case(config, MPI_COMM_WORLD);
      if (rank == 0) std::cout << text;
    }
  } catch (const std::exception& e) {
    if (rank == 0) std::fprintf(stderr, "sandshot: error: %s\n", e.what());
    status = 1;
  }
  MPI_Finalize();
  return status;
}
