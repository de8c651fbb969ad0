#pragma once
// `sandshot run`: a case from start to end with thermo output, tracked particles, timing and the
// files of the output contract (log.txt, observables.json, final.h5, track.csv), plus checkpoints
// (<out>/checkpoints/ckpt-<step>.h5: output.checkpoint_every steps, checkpoint_every_seconds of
// simulated time, checkpoint_wall_minutes of wall time, and on SIGUSR1/SIGTERM, after which the run
// stops cleanly) and snapshots (<out>/snapshots/, <out>/snapshots.xdmf).
#include <sandshot/engine/simulation.hpp>

#include <string>

namespace sandshot::engine {

struct RunOptions {
  std::string out_dir = "out";
  bool quiet = false;  // no thermo on stdout (log.txt still written)
  // Continue from a checkpoint: a file, or "latest" (the newest valid one in <out_dir>/checkpoints).
  std::string restart;
  // A fresh run into a folder that holds another run's files deletes them (else it is refused).
  bool overwrite = false;
};

struct RunSummary {
  long steps = 0;
  double loop_seconds = 0;     // wall time of the timed steps (after output.timed_from_step)
  long timed_steps = 0;
  PhaseTimes timed_phases;     // phase times of the timed steps only, as loop_seconds (set-up and warm-up left out)
  std::size_t particles = 0;
  std::size_t lost = 0;
  std::size_t removed = 0;
  bool interrupted = false;          // stopped by SIGUSR1/SIGTERM after writing a checkpoint
  std::string last_checkpoint;       // path of the last checkpoint written (empty if none)
};

RunSummary run_case(const io::CaseConfig& config, const RunOptions& options, MPI_Comm comm);

// Human-readable resolved case and time-step limits (`sandshot check`); collective.
std::string describe_case(const io::CaseConfig& config, MPI_Comm comm);

}  // namespace sandshot::engine
