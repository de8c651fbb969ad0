// The sandshot executable: subcommands per the command-line contract (shared DESIGN.md).
#include <sandshot/diagnose/diagnose.hpp>
#include <sandshot/engine/run.hpp>
#include <sandshot/io/config.hpp>
#include <sandshot/parallel/errors.hpp>

#include <hdf5.h>
#include <mpi.h>
#include <CLI/CLI.hpp>
#include <pthread.h>

#include <csignal>
#include <cstdio>
#include <exception>
#include <iostream>

namespace {

// Every rank reads and validates the same case: an error in it is every rank's error.
sandshot::io::CaseConfig load_case_everywhere(const std::string& file, const std::vector<std::string>& sets) {
  try {
    return sandshot::io::load_case(file, sandshot::io::parse_overrides(sets));
  } catch (const sandshot::io::ConfigError& e) {
    throw sandshot::parallel::CollectiveError(e.what());
  }
}

}  // namespace

// Under AddressSanitizer (the debug preset) Open MPI's own allocations in MPI_Init/MPI_Finalize are
// reported as leaks by LeakSanitizer; they are not ours, so leak detection is off for MPI programs.
extern "C" const char* __asan_default_options();
extern "C" const char* __asan_default_options() { return "detect_leaks=0"; }

namespace {

// The options of every subcommand, filled by CLI11.
struct Commands {
  std::string case_file, out_dir = "out", restart;
  std::vector<std::string> sets;
  bool quiet = false, overwrite = false;
  sandshot::diagnose::ObserveOptions observe;
  sandshot::diagnose::DiagnoseOptions diagnose;
  CLI::App* run = nullptr;
  CLI::App* check = nullptr;
  CLI::App* observe_cmd = nullptr;
  CLI::App* diagnose_cmd = nullptr;
};

void add_run_and_check(CLI::App& app, Commands& c) {
  c.run = app.add_subcommand("run", "run a case");
  c.run->add_option("case", c.case_file, "case file (YAML)")->required()->check(CLI::ExistingFile);
  c.run->add_option("--set", c.sets, "override a case key: key.path=value (repeatable)");
  c.run->add_option("--out", c.out_dir, "output folder (default: out)");
  c.run->add_option("--restart", c.restart, "continue from a checkpoint file, or 'latest': the newest valid one in OUT/checkpoints");
  c.run->add_flag("--quiet", c.quiet, "no thermo lines on stdout (log.txt is still written)");
  c.run->add_flag("--overwrite", c.overwrite, "start afresh in an --out that holds another run (deletes that run's files)");

  c.check = app.add_subcommand("check", "validate a case, print the resolved case and the time-step limits");
  c.check->add_option("case", c.case_file, "case file (YAML)")->required()->check(CLI::ExistingFile);
  c.check->add_option("--set", c.sets, "override a case key: key.path=value (repeatable)");
}

void add_observe(CLI::App& app, Commands& c) {
  auto& o = c.observe;
  auto* cmd = c.observe_cmd = app.add_subcommand("observe", "run a case as an ensemble and write its observables, with measurement noise, as an observations file");
  cmd->add_option("case", o.case_file, "case file (YAML)")->required()->check(CLI::ExistingFile);
  cmd->add_option("--set", o.sets, "override a case key (e.g. switch an effect on): key.path=value (repeatable)");
  cmd->add_option("--seeds", o.seeds, "ensemble members averaged into the observed values (default 3)");
  cmd->add_option("--seed-base", o.seed_base, "first seed of the ensemble (default 500000)");
  cmd->add_option("--noise", o.noise, "measurement noise sd per unit, e.g. s=0.005,m=0.002,1=0.02 or rel=0.02");
  cmd->add_option("--noise-seed", o.noise_seed, "seed of the measurement noise (default 1)");
  cmd->add_option("--observables", o.observables, "names to write (default: times, lengths, profiles and series)")->delimiter(',');
  cmd->add_option("--ranks-per-run", o.ranks_per_run, "MPI ranks per simulation (default 1: one run per rank)");
  cmd->add_option("--out", o.out_file, "observations file to write (YAML)")->required();
}

void add_diagnose(CLI::App& app, Commands& c) {
  auto& dia = c.diagnose;
  auto* diag = c.diagnose_cmd = app.add_subcommand("diagnose", "where the sim-to-real gap lies, which effect explains it, how far it shrinks");
  diag->add_option("--case", dia.case_files, "case file (YAML); repeat it for a diagnosis over several cases (observations name their case)")
      ->required()->check(CLI::ExistingFile);
  diag->add_option("--observed", dia.observed_files, "observations file (YAML; repeatable)")->required()->check(CLI::ExistingFile);
  diag->add_option("--catalogue", dia.catalogue_file, "effects catalogue (default: effects.yaml beside the case)");
  diag->add_option("--effects", dia.effects, "effects of the catalogue to try (default: all)")->delimiter(',');
  diag->add_option("--calibration", dia.calibration, "observations that calibrate (default: every other one)")->delimiter(',');
  diag->add_option("--calibration-case", dia.calibration_case, "a --case whose observations calibrate; the other cases' are held out");
  diag->add_option("--set", dia.sets, "override a case key in every run: key.path=value (repeatable)");
  diag->add_option("--ensemble", dia.ensemble, "base-model seeds (default 4)");
  diag->add_option("--design", dia.design, "parameter values per effect besides off (default 3)");
  diag->add_option("--repeats", dia.repeats, "seeds per parameter value (default 2)");
  diag->add_option("--seed-base", dia.seed_base, "first seed (default 1000)");
  diag->add_option("--alpha", dia.alpha, "significance level (default 0.01)");
  diag->add_option("--refine", dia.refine, "rounds of the sequential design: seeds and values where a fit is uncertain (default 2)");
  diag->add_option("--pairs", dia.pairs, "joint 2-D designs for the pairs of this many best effects (default 3; 0: no pairs)");
  diag->add_flag_callback("--no-pairs", [&dia] { dia.pairs = 0; }, "no pairs (as --pairs 0)");
  diag->add_option("--seed-bases", dia.seed_bases, "repeats of the diagnosis with independent seed bases (default 2)");
  diag->add_option("--max-seed-bases", dia.max_seed_bases, "more repeats while they disagree, up to this many (default 3)");
  diag->add_option("--ranks-per-run", dia.ranks_per_run, "MPI ranks per simulation (default 1: one run per rank)");
  diag->add_option("--runs", dia.runs_dir, "folder of the run folders (default OUT/runs; diagnoses of other observations may share it)");
  diag->add_option("--out", dia.out_dir, "output folder (diagnosis.json, report.md, plots, runs/)")->required();
}

// The chosen subcommand; errors propagate to main's handlers.
void dispatch(const Commands& c, int rank) {
  if (*c.observe_cmd) {
    sandshot::diagnose::observe(c.observe, MPI_COMM_WORLD);
  } else if (*c.diagnose_cmd) {
    const std::string kind = sandshot::diagnose::diagnose(c.diagnose, MPI_COMM_WORLD);
    if (rank == 0)
      std::printf("verdict: %s (%s/diagnosis.json, %s/report.md)\n", kind.c_str(), c.diagnose.out_dir.c_str(), c.diagnose.out_dir.c_str());
  } else if (*c.run) {
    const auto config = load_case_everywhere(c.case_file, c.sets);
    sandshot::engine::RunOptions opt;
    opt.out_dir = c.out_dir;
    opt.quiet = c.quiet;
    opt.restart = c.restart;
    opt.overwrite = c.overwrite;
    const auto summary = sandshot::engine::run_case(config, opt, MPI_COMM_WORLD);
    if (summary.interrupted && rank == 0)
      std::fprintf(stderr,
                   "sandshot: stopped by signal after writing checkpoint %s (observables so far: %s/observables_partial.json); "
                   "continue with --restart latest\n",
                   summary.last_checkpoint.c_str(), c.out_dir.c_str());
  } else if (*c.check) {
    const auto config = load_case_everywhere(c.case_file, c.sets);
    const std::string text = sandshot::engine::describe_case(config, MPI_COMM_WORLD);
    if (rank == 0) std::cout << text;
  }
}

}  // namespace

int main(int argc, char** argv) {
  // SIGUSR1 and SIGTERM wait (blocked) until a run's handlers stand: a stop signal that arrives during
  // MPI_Init or the parsing is then answered as one during the set-up instead of killing the rank. MPI's
  // threads inherit the mask, so the signals reach this thread once it unblocks them.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGUSR1);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);
  MPI_Init(&argc, &argv);
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  int status = 0;
  CLI::App app{"Sandshot: discrete element simulation of cohesive granular flow (the DISAMATIC sand shot)"};
  app.set_version_flag("--version", "sandshot " SANDSHOT_VERSION);
  app.require_subcommand(1);
  app.footer(R"(Examples (as in README.md; `sandshot SUBCOMMAND --help` lists a subcommand's options):
  sandshot check cases/default.yaml                         validate, print the resolved case and dt limits
  mpirun -np 2 sandshot run cases/default.yaml --out out/default
  sandshot run cases/examples/pile_2d.yaml --set time.end=0.1 --set output.snapshot_every=2000 --out out/pile
  mpirun -np 2 sandshot run CASE.yaml --out DIR --restart latest   continue from DIR/checkpoints
  mpirun -np 2 sandshot observe cases/disamatic/chamber_2d_mini.yaml --seeds 2 --out obs.yaml
  mpirun -np 2 sandshot diagnose --case cases/disamatic/chamber_2d_mini.yaml --observed obs.yaml --out diagnosis
      --catalogue cases/disamatic/effects_mini.yaml --effects air_drag,bridge_range        (one command line)
Outputs (run): DIR/log.txt, observables.json, final.h5, checkpoints/, snapshots/ + snapshots.xdmf (ParaView).
Every case key: cases/README.md.)");
  Commands commands;
  add_run_and_check(app, commands);
  add_observe(app, commands);
  add_diagnose(app, commands);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    pthread_sigmask(SIG_UNBLOCK, &stop_signals, nullptr);
    status = rank == 0 ? app.exit(e) : (e.get_exit_code());
    MPI_Finalize();
    return status;
  }
  // Only `run` answers a stop signal with a checkpoint (its handlers unblock them); the other commands
  // keep the default action.
  if (!*commands.run) pthread_sigmask(SIG_UNBLOCK, &stop_signals, nullptr);
  // Errors: one every rank has (a bad case, a refused checkpoint) ends the job normally with the message
  // on rank 0; one only some ranks have ends the whole job through MPI_Abort (the others may be waiting in
  // a collective), so that no error leaves a job hanging.
  int nranks = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &nranks);
  const auto fail_alone = [&](const std::string& what) {
    // A write that failed (a full disk) can leave an HDF5 file that HDF5 cannot close: its clean-up in
    // MPI_Finalize would crash. Such a job ends through MPI_Abort, which skips that clean-up.
    const bool hdf5_broken = H5Fget_obj_count(H5F_OBJ_ALL, H5F_OBJ_FILE) > 0;
    if (nranks > 1 || hdf5_broken) sandshot::parallel::abort_job(what, 1);
    std::fprintf(stderr, "sandshot: error: %s\n", what.c_str());
    status = 1;
  };
  try {
    dispatch(commands, rank);
  } catch (const sandshot::parallel::CollectiveError& e) {
    if (rank == 0) std::fprintf(stderr, "sandshot: error: %s\n", e.what());
    status = 1;
  } catch (const std::exception& e) {
    fail_alone(e.what());
  } catch (...) {
    fail_alone("unknown error");
  }
  // HDF5 objects an error left open (a failed write) are closed while MPI still runs: closing them in
  // HDF5's own exit handler, after MPI_Finalize, crashes.
  H5close();
  MPI_Finalize();
  return status;
}
