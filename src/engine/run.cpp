#include <sandshot/cases/case_hooks.hpp>
#include <sandshot/cases/probes.hpp>
#include <sandshot/engine/run.hpp>
#include <sandshot/io/checkpoint.hpp>
#include <sandshot/io/json.hpp>
#include <sandshot/io/particle_io.hpp>
#include <sandshot/io/run_folder.hpp>
#include <sandshot/io/snapshot.hpp>
#include <sandshot/io/thermo.hpp>
#include <sandshot/parallel/collectives.hpp>
#include <sandshot/parallel/errors.hpp>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <csignal>
#include <pthread.h>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>

namespace sandshot::engine {
namespace {

// Set by SIGUSR1/SIGTERM; the loop checks it collectively every step.
volatile std::sig_atomic_t g_stop_signal = 0;
extern "C" void on_stop_signal(int sig) {
  // The SIGTERM of an MPI_Abort under way ends the rank: no checkpoint, which would wait for the
  // aborted ranks.
  if (parallel::abort_in_progress()) {
    std::signal(sig, SIG_DFL);
    std::raise(sig);
    return;
  }
  g_stop_signal = sig;
}

// Installs the stop handlers for the lifetime of a run (set-up included: a signal then is answered
// once the set-up is done) and restores the previous ones.
struct StopSignals {
  struct sigaction old_usr1 {}, old_term {};
  StopSignals() {
    g_stop_signal = 0;
    struct sigaction sa {};
    sa.sa_handler = on_stop_signal;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = SA_RESTART;
    sigaction(SIGUSR1, &sa, &old_usr1);
    sigaction(SIGTERM, &sa, &old_term);
    // main() blocks both until now: one that came during MPI_Init is delivered here, to the handler.
    sigset_t stops;
    sigemptyset(&stops);
    sigaddset(&stops, SIGUSR1);
    sigaddset(&stops, SIGTERM);
    pthread_sigmask(SIG_UNBLOCK, &stops, nullptr);
  }
  ~StopSignals() {
    sigaction(SIGUSR1, &old_usr1, nullptr);
    sigaction(SIGTERM, &old_term, nullptr);
  }
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;
};

double now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

std::string limits_text(const TimestepLimits& l) {
  std::ostringstream s;
  s << "time step limits: Rayleigh " << l.rayleigh << " s, Hertz collision " << l.collision << " s, travel "
    << l.travel << " s, dashpot " << l.damping << " s -> limit " << l.limit << " s; dt = " << l.chosen << " s" << (l.forced ? " (forced above the limit)" : "");
  return s.str();
}

// Seconds Open MPI's mpirun leaves between the SIGTERM it passes to the ranks and its SIGKILL
// (odls_base_sigkill_timeout, 1 s by default in Open MPI 4.1); 0 when not under Open MPI.
double sigterm_grace_seconds() {
  if (!std::getenv("OMPI_COMM_WORLD_SIZE")) return 0;
  const char* v = std::getenv("OMPI_MCA_odls_base_sigkill_timeout");
  if (!v) return 1;
  char* end = nullptr;
  const double s = std::strtod(v, &end);
  return end != v && s > 0 ? s : 1;
}

// The thermo lines' view of the Simulation.
class SimulationThermoSource final : public io::ThermoSource {
 public:
  explicit SimulationThermoSource(const Simulation& sim) : sim_(sim) {}
  MPI_Comm comm() const override { return sim_.comm(); }
  int rank() const override { return sim_.rank(); }
  int ranks() const override { return sim_.ranks(); }
  long step_count() const override { return sim_.step_count(); }
  double time() const override { return sim_.time(); }
  double dt() const override { return sim_.dt(); }
  std::size_t global_count() const override { return sim_.global_count(); }
  double kinetic_energy() const override { return sim_.kinetic_energy(); }
  double max_overlap_ratio() const override { return sim_.max_overlap_ratio(); }
  double compute_seconds() const override {
    const auto& t = sim_.phase_times();
    return t.pairs + t.walls + t.neighbor + t.integrate;
  }
  double loop_seconds() const override { return sim_.phase_times().total(); }

 private:
  const Simulation& sim_;
};

// The Simulation a run starts from: a fresh one, or one continued from a checkpoint.
struct Start {
  std::unique_ptr<Simulation> sim;
  std::string restart_file;           // empty: a fresh run
  std::vector<std::string> skipped;   // invalid checkpoints passed over by --restart latest
  double read_seconds = 0, setup_seconds = 0;
  bool fresh() const { return restart_file.empty(); }
};

Start start_simulation(const io::CaseConfig& config, const RunOptions& options, MPI_Comm comm) {
  Start s;
  if (options.restart.empty()) {
    try {
      s.sim = std::make_unique<Simulation>(config, comm);
    } catch (const io::ConfigError& e) {
      throw parallel::CollectiveError(e.what());  // the set-up is the same on every rank: so is its error
    }
  } else {
    const std::string ckpt_dir = options.out_dir + "/checkpoints";
    s.restart_file = options.restart == "latest" ? io::latest_checkpoint(ckpt_dir, config, comm, &s.skipped) : options.restart;
    const double t_read0 = now();
    auto state = io::read_checkpoint(s.restart_file, config, comm);  // open, read, verify checksums
    parallel::barrier(comm);
    if (state.step > 0 && config.time.steps && state.step > *config.time.steps)
      throw parallel::CollectiveError(s.restart_file + ": the checkpoint is at step " + std::to_string(state.step) +
                                      ", past the end of this run (time.steps = " + std::to_string(*config.time.steps) +
                                      "): raise time.steps to continue it");
    s.read_seconds = now() - t_read0;
    s.sim = std::make_unique<Simulation>(config, comm, std::move(state));
    s.setup_seconds = now() - t_read0 - s.read_seconds;
  }
  const Simulation& sim = *s.sim;
  if (sim.step_count() > sim.total_steps())
    throw parallel::CollectiveError(
        s.restart_file + ": the checkpoint is at step " + std::to_string(sim.step_count()) + " (t = " + std::to_string(sim.time()) +
        " s), past the end of this run (" + std::to_string(sim.total_steps()) + " steps, time.end = " + std::to_string(config.time.end) +
        " s): raise time.end to continue it");
  return s;
}

// The log's first lines: what runs where, the time step, the folder's notes and where a restart continues.
void log_start(io::ThermoLog& thermo, const io::CaseConfig& config, const Simulation& sim, const io::RunFolder& folder,
               const Start& start) {
  thermo.message("sandshot " SANDSHOT_VERSION ": " + config.file + " on " + std::to_string(sim.ranks()) + " rank(s), " +
                 std::to_string(sim.global_count()) + " particles, dimension " + std::to_string(config.dimension));
  thermo.message(limits_text(sim.limits()));
  for (const auto& note : folder.notes()) thermo.message(note);
  for (const auto& w : start.skipped) thermo.message("warning: skipping invalid checkpoint " + w);
  if (start.fresh()) return;
  thermo.message("restarted from " + start.restart_file + " at step " + std::to_string(sim.step_count()) + ", time " +
                 std::to_string(sim.time()) + " s");
  thermo.message(sim.decomposition_restored()
                     ? "restart: the saved decomposition restored (same rank count): continues bit for bit"
                     : std::string("restart: particles redistributed over ") + std::to_string(sim.ranks()) +
                           " rank(s) (the checkpoint's decomposition is for another rank count): continues bit for "
                           "bit only with deterministic: true");
  // Machine-readable timing line for bench/checkpoint_bandwidth.sh.
  std::error_code ec;
  const auto bytes = std::filesystem::file_size(start.restart_file, ec);
  char msg[1024];
  std::snprintf(msg, sizeof msg, "restart: read %s (%lld bytes) in %.6f s; simulation set up from it in %.6f s",
                start.restart_file.c_str(), ec ? -1LL : static_cast<long long>(bytes), start.read_seconds, start.setup_seconds);
  thermo.message(msg);
}

std::unique_ptr<io::SnapshotSeries> make_snapshots(const io::CaseConfig& config, const RunOptions& options, const Start& start,
                                                   MPI_Comm comm) {
  if (config.output.snapshot_every <= 0) return nullptr;
  auto snapshots = std::make_unique<io::SnapshotSeries>(options.out_dir, comm, start.fresh() ? -1 : start.sim->step_count());
  io::WallGeometry wg;
  for (const auto& w : config.walls) wg.walls.push_back(w.wall);
  wg.lo = config.domain.lo;
  wg.hi = config.domain.hi;
  wg.dimension = config.dimension;
  snapshots->set_walls(std::move(wg));
  snapshots->set_case_text(config.text);
  return snapshots;
}

// The run's checkpoints: when one is due, and writing it with its log lines.
class Checkpoints {
 public:
  Checkpoints(const io::CaseConfig& config, const RunOptions& options, io::ThermoLog& thermo, MPI_Comm comm)
      : config_(config), out_(config.output), dir_(options.out_dir + "/checkpoints"), thermo_(thermo), comm_(comm),
        rank_(parallel::rank_of(comm)), grace_(sigterm_grace_seconds()), last_wall_(now()) {}

  // Collective: why a checkpoint is due after the coming step (nullptr: none), decided on every rank alike
  // (signals anywhere, rank 0's clock); `stop_signal` gets the stop signal any rank has seen (0: none).
  const char* due_after_next_step(const Simulation& sim, int& stop_signal) const {
    const long next = sim.step_count() + 1;
    int flags[2] = {g_stop_signal, 0};
    if (rank_ == 0 && out_.checkpoint_wall_minutes > 0 && now() - last_wall_ >= 60.0 * out_.checkpoint_wall_minutes) flags[1] = 1;
    parallel::all_reduce(flags, 2, parallel::Op::max, comm_);
    stop_signal = flags[0];
    if (stop_signal != 0) return "signal";
    if (out_.checkpoint_every > 0 && next % out_.checkpoint_every == 0) return "step interval";
    if (out_.checkpoint_every_seconds > 0 &&
        std::floor(static_cast<double>(next) * sim.dt() / out_.checkpoint_every_seconds) >
            std::floor(static_cast<double>(next - 1) * sim.dt() / out_.checkpoint_every_seconds))
      return "simulated-time interval";
    if (flags[1]) return "wall-clock interval";
    return nullptr;
  }

  // Collective; returns the checkpoint's path.
  std::string write(Simulation& sim, const char* why) {
    sim.check_state();  // a checkpoint never holds a broken state
    const double t0 = now();
    const std::string path = io::save_checkpoint(dir_, sim.export_state(), config_, comm_, out_.keep_checkpoints);
    last_wall_ = now();
    const double took = last_wall_ - t0;
    char msg[512];
    std::snprintf(msg, sizeof msg, "checkpoint (%s) at step %ld: %s (%.3g s)", why, sim.step_count(), path.c_str(), took);
    thermo_.message(msg);
    // Machine-readable timing line for bench/checkpoint_bandwidth.sh (the time includes the re-read check).
    std::error_code ec;
    const auto bytes = std::filesystem::file_size(path, ec);
    char line[1024];
    std::snprintf(line, sizeof line, "checkpoint: wrote %s (%lld bytes) in %.6f s", path.c_str(), ec ? -1LL : static_cast<long long>(bytes), took);
    thermo_.message(line);
    if (grace_ > 0 && took > 0.5 * grace_ && !grace_warned_) {
      grace_warned_ = true;
      std::snprintf(line, sizeof line,
                    "warning: this checkpoint took %.3g s; after a SIGTERM to mpirun, Open MPI leaves the ranks %g s "
                    "(odls_base_sigkill_timeout) before SIGKILL, so one may not be finished: stop the run with SIGUSR1, "
                    "or raise the limit (mpirun --mca odls_base_sigkill_timeout N; README.md, \"Stopping a run\")",
                    took, grace_);
      thermo_.message(line);
    }
    return path;
  }

 private:
  const io::CaseConfig& config_;
  const io::OutputConfig& out_;
  std::string dir_;
  io::ThermoLog& thermo_;
  MPI_Comm comm_;
  int rank_;
  double grace_;
  double last_wall_;
  bool grace_warned_ = false;
};

// Tracked particles (output.track_ids): one row per particle per track step in track.csv, written by rank 0.
class Track {
 public:
  Track(const io::OutputConfig& out, const std::string& out_dir, bool restart, int rank) : out_(out), rank_(rank) {
    if (out.track_ids.empty() || rank != 0) return;
    // A restart appends to the file of the interrupted run (rows after the checkpoint repeat).
    const std::string path = out_dir + "/track.csv";
    const bool append = restart && std::filesystem::exists(path);
    file_.open(path, append ? std::ios::app : std::ios::trunc);
    if (!append) file_ << "step,time,id,x,y,z,vx,vy,vz,wx,wy,wz\n";
    file_.precision(17);
  }

  void write(const Simulation& s) {  // collective on a track step
    if (out_.track_ids.empty() || s.step_count() % out_.track_every != 0) return;
    const auto all = s.gather();
    if (rank_ != 0) return;
    for (long id : out_.track_ids) {
      auto it = std::lower_bound(all.begin(), all.end(), id, [](const ParticleState& a, long v) { return a.id < v; });
      if (it == all.end() || it->id != id) continue;
      file_ << s.step_count() << ',' << s.time() << ',' << id;
      for (const Vec3* v : {&it->x, &it->v, &it->omega})
        for (int d = 0; d < 3; ++d) file_ << ',' << (*v)[d];
      file_ << '\n';
    }
  }

 private:
  const io::OutputConfig& out_;
  int rank_;
  std::ofstream file_;
};

// A signal during the set-up (collective): a fresh run saves its step-0 state (so that --restart latest
// goes on from it); a restart has its checkpoint already. Returns whether the run stops here.
bool stopped_during_setup(Simulation& sim, const Start& start, Checkpoints& checkpoints, io::ThermoLog& thermo, RunSummary& summary,
                          MPI_Comm comm) {
  int early = g_stop_signal;
  parallel::all_reduce(&early, 1, parallel::Op::max, comm);
  if (early == 0) return false;
  summary.last_checkpoint = start.fresh() ? checkpoints.write(sim, "signal during set-up") : start.restart_file;
  thermo.message("stopped by signal " + std::to_string(early) + " during set-up, at step " + std::to_string(sim.step_count()) + " (" +
                 summary.last_checkpoint + "); continue with --restart latest");
  summary.interrupted = true;
  return true;
}

// The steps from where the run starts to its end, the case's stop rule or a stop signal, with the
// thermo lines, tracked particles, snapshots and checkpoints they are due. Fills the summary's step
// counts, loop time, last checkpoint and `interrupted`.
void step_loop(const io::CaseConfig& config, const RunOptions& options, Simulation& sim, const Start& start,
               cases::CaseHooks& case_hooks, io::ThermoLog& thermo, RunSummary& summary, MPI_Comm comm) {
  const auto& out = config.output;
  const long total = sim.total_steps(), start_step = sim.step_count();
  const auto snapshots = make_snapshots(config, options, start, comm);
  Checkpoints checkpoints(config, options, thermo, comm);
  Track track(out, options.out_dir, !start.fresh(), parallel::rank_of(comm));
  const auto snapshot = [&] { snapshots->write(sim.particles(), sim.time(), sim.step_count(), sim.contact_network()); };
  if (start.fresh()) track.write(sim);
  if (snapshots && start.fresh()) snapshot();
  thermo.header();
  thermo.line(total);
  double t_timed = now();
  const long timed_from = std::max(std::min(out.timed_from_step, total), start_step);
  const double t_start = now();
  stopped_during_setup(sim, start, checkpoints, thermo, summary, comm);
  PhaseTimes before_timed = sim.phase_times();
  for (long k = sim.step_count(); k < total && !summary.interrupted; ++k) {
    if (sim.step_count() == timed_from) {
      parallel::barrier(comm);
      t_timed = now();
      before_timed = sim.phase_times();
    }
    int stop_signal = 0;
    const char* why = checkpoints.due_after_next_step(sim, stop_signal);
    // No forced rebuild: a checkpoint holds what a restart needs to rebuild the very lists of this step
    // (engine::ContinuationState), so a run with checkpoints is the run without them, bit for bit.
    sim.step();
    track.write(sim);
    if (out.thermo_every > 0 && (sim.step_count() % out.thermo_every == 0 || sim.step_count() == total)) thermo.line(total);
    if (snapshots && sim.step_count() % out.snapshot_every == 0) snapshot();
    if (why) summary.last_checkpoint = checkpoints.write(sim, why);
    if (stop_signal != 0) {
      if (out.thermo_every > 0 && sim.step_count() % out.thermo_every != 0) thermo.line(total);
      thermo.message("stopped by signal " + std::to_string(stop_signal) + " at step " + std::to_string(sim.step_count()) +
                     " after writing " + summary.last_checkpoint + "; continue with --restart latest");
      summary.interrupted = true;
      break;
    }
    if (case_hooks.done(sim)) {
      thermo.line(total);
      thermo.message("case reports done at step " + std::to_string(sim.step_count()));
      break;
    }
  }
  sim.check_state();
  parallel::barrier(comm);
  const double t_end = now();
  summary.steps = sim.step_count();
  summary.timed_steps = std::max(0L, sim.step_count() - timed_from);
  summary.loop_seconds = t_end - (timed_from > start_step ? t_timed : t_start);
  if (summary.timed_steps == 0) before_timed = sim.phase_times();  // the run ended before its timed window began
  summary.timed_phases = sim.phase_times() - before_timed;
}

// Phase breakdown (max over ranks) in LAMMPS's "Section | min | avg | max | %varavg | %total" form, over the
// timed steps as the loop time: the set-up's list build and a rebalance in the warm-up are not in it.
void log_phase_times(io::ThermoLog& thermo, const Simulation& sim, const RunSummary& summary, MPI_Comm comm) {
  const auto& pt = summary.timed_phases;
  // Walls and integration count as "Modify", as LAMMPS counts its wall and integrator fixes.
  constexpr int kPhases = 5;
  const double phases[kPhases] = {pt.pairs, pt.neighbor, pt.comm, pt.walls + pt.integrate, pt.other};
  const char* names[kPhases] = {"Pair", "Neigh", "Comm", "Modify", "Other"};
  double mn[kPhases], mx[kPhases], sum[kPhases];
  parallel::all_reduce(phases, mn, kPhases, parallel::Op::min, comm);
  parallel::all_reduce(phases, mx, kPhases, parallel::Op::max, comm);
  parallel::all_reduce(phases, sum, kPhases, parallel::Op::sum, comm);
  char buf[256];
  std::snprintf(buf, sizeof buf, "Loop time of %.6g on %d procs for %ld steps with %zu atoms", summary.loop_seconds, sim.ranks(),
                summary.timed_steps, summary.particles);
  thermo.message(buf);
  double all = 0;
  for (double v : sum) all += v;
  thermo.message("Section |  min time  |  avg time  |  max time  |%varavg| %total");
  for (int k = 0; k < kPhases; ++k) {
    std::snprintf(buf, sizeof buf, "%-7s | %10.4g | %10.4g | %10.4g | %5.1f | %6.2f", names[k], mn[k], sum[k] / sim.ranks(), mx[k], 0.0,
                  all > 0 ? 100.0 * sum[k] / all : 0.0);
    thermo.message(buf);
  }
}

// This process's peak resident memory (kB): VmHWM of /proc/self/status, 0 where there is none.
long peak_resident_kb() {
  long peak_kb = 0;
  std::ifstream status("/proc/self/status");
  for (std::string line; std::getline(status, line);)
    if (line.rfind("VmHWM:", 0) == 0) peak_kb = std::stol(line.substr(6));
  return peak_kb;
}

// Peak resident memory of all ranks over the particle count: every byte the run needed (collective).
void log_memory(io::ThermoLog& thermo, const Simulation& sim, const RunSummary& summary, MPI_Comm comm) {
  const long total_kb = parallel::all_reduced(peak_resident_kb(), parallel::Op::sum, comm);
  const double particles = std::max<double>(1.0, static_cast<double>(summary.particles));
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "memory: peak resident %.1f MiB over all ranks = %.0f bytes/particle; contacts/particle %.3f (coordination, touching "
                "pairs x 2 / N)",
                static_cast<double>(total_kb) / 1024.0, 1024.0 * static_cast<double>(total_kb) / particles,
                2.0 * static_cast<double>(sim.contacts()) / particles);
  thermo.message(buf);
}

// observables.json of a finished run, observables_partial.json of an unfinished one (the same schema;
// "time" says when), so that observables.json always means a finished run. Collective; rank 0 writes,
// and a failure (a full disk) is every rank's error.
void write_observables(Simulation& sim, cases::CaseHooks& case_hooks, const RunSummary& summary, const RunOptions& options, MPI_Comm comm) {
  io::Json obs;
  obs["particles"] = cases::count_observable(summary.particles);
  obs["lost"] = cases::count_observable(summary.lost);
  obs["kinetic_energy"] = cases::scalar_observable(sim.kinetic_energy(), "J");  // collective
  obs["time"] = cases::scalar_observable(sim.time(), "s");
  obs.update(case_hooks.observables_json(sim));  // collective
  const std::string partial_path = options.out_dir + "/observables_partial.json";
  parallel::on_root(comm, [&] {
    const std::string path = summary.interrupted ? partial_path : options.out_dir + "/observables.json";
    std::ofstream file(path);
    file << io::json_text(obs);
    file.close();
    if (!file) throw std::runtime_error(path + ": cannot write (" + std::strerror(errno) + ")");
    if (!summary.interrupted) std::remove(partial_path.c_str());  // superseded by the finished run's
  });
}

}  // namespace

std::string describe_case(const io::CaseConfig& config, MPI_Comm comm) {
  Simulation sim(config, comm);
  std::ostringstream s;
  s << "# resolved case " << config.file << "\n" << config.text << "\n";
  s << "# particles: " << sim.global_count() << ", walls: " << sim.walls().size() << ", dimension " << config.dimension << "\n";
  s << "# contact model: {" << contact::describe(config.model) << "}"
    << (config.dimension == 2 ? std::string(", two_d_body: ") + (config.two_d_body == TwoDBody::cylinder ? "cylinder" : "sphere") : "")
    << "\n";
  s << "# " << limits_text(sim.limits()) << "\n";
  s << "# steps to the end: " << sim.total_steps() << "\n";
  return s.str();
}

RunSummary run_case(const io::CaseConfig& config, const RunOptions& options, MPI_Comm comm) {
  StopSignals stop_signals;
  if (options.overwrite && !options.restart.empty())
    throw parallel::CollectiveError("--overwrite starts a run afresh: it cannot be combined with --restart");
  io::RunFolder folder(options.out_dir, options.restart.empty(), options.overwrite, comm);
  const Start start = start_simulation(config, options, comm);
  Simulation& sim = *start.sim;
  sim.check_state();  // the set-up (a data file, a checkpoint) starts from a sound state
  auto case_hooks = cases::make_case_hooks(config);
  case_hooks->attach(sim);
  const SimulationThermoSource thermo_source(sim);
  io::ThermoLog thermo(thermo_source, options.out_dir + "/log.txt", !options.quiet, !start.fresh());
  thermo.set_end_estimate([&] { return case_hooks->estimated_end_time(sim); });
  log_start(thermo, config, sim, folder, start);

  RunSummary summary;
  step_loop(config, options, sim, start, *case_hooks, thermo, summary, comm);
  summary.particles = sim.global_count();
  summary.lost = sim.lost();
  summary.removed = sim.removed();
  log_phase_times(thermo, sim, summary, comm);
  log_memory(thermo, sim, summary, comm);
  thermo.message("particles: " + std::to_string(summary.particles) + " at the end, lost (left the domain) " +
                 std::to_string(summary.lost) + ", removed by sinks " + std::to_string(summary.removed) + "; neighbour rebuilds " +
                 std::to_string(sim.rebuilds()) + ", load rebalances " + std::to_string(sim.rebalances()));
  // An unfinished run leaves no final.h5.
  if (!summary.interrupted && config.output.final_state)
    io::write_particles_h5(options.out_dir + "/final.h5", sim.particles(), sim.time(), sim.step_count(), config.text, comm);
  write_observables(sim, *case_hooks, summary, options, comm);
  return summary;
}

}  // namespace sandshot::engine
