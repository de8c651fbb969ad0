#pragma once
// The main loop. One step (velocity Verlet, second order in translation and rotation):
//   predict + drift -> [rebuild when due: export history, migrate, sort, ghosts, lists]
//   -> ghost update -> forces (gravity, body forces such as air drag, pairs, walls) -> correct
//   -> hooks (sources, probes)
// The drift uses v(n+1/2) = v(n) + dt/2 a(n), exactly as velocity Verlet does. Forces are evaluated with
// the predicted velocities v(n) + dt a(n) (ghosts receive them), an estimate of v(n+1) with an error of
// O(dt^2) rather than the O(dt) of v(n+1/2): velocity-dependent forces (dashpots, drag) then damp what
// they are asked to (the produced restitution is the requested one at the cases' time steps). The
// correction v(n+1) = v(n+1/2) + dt/2 a(n+1) removes the prediction again.
// Between steps v, omega are full-step values and force, torque those of the current positions,
// so a checkpoint of the particle fields and contact histories continues exactly.
#include <sandshot/contact/contact_batch.hpp>
#include <sandshot/contact/hertz_mindlin.hpp>
#include <sandshot/core/particles.hpp>
#include <sandshot/engine/generators.hpp>
#include <sandshot/engine/timestep.hpp>
#include <sandshot/geometry/walls.hpp>
#include <sandshot/io/config.hpp>
#include <sandshot/io/contact_network.hpp>
#include <sandshot/io/simulation_state.hpp>
#include <sandshot/neighbor/neighbor_list.hpp>
#include <sandshot/parallel/comm.hpp>
#include <sandshot/parallel/decomposition.hpp>

#include <mpi.h>

#include <array>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace sandshot::effects {
class DarcyGas;
}

namespace sandshot::engine {

// Wall-clock seconds per phase of the loop (this rank).
struct PhaseTimes {
  double pairs = 0, walls = 0, neighbor = 0, comm = 0, integrate = 0, other = 0;
  double total() const { return pairs + walls + neighbor + comm + integrate + other; }
  // The time spent between two readings of the accumulated times (a later minus an earlier one).
  PhaseTimes operator-(const PhaseTimes& earlier) const {
    return {pairs - earlier.pairs, walls - earlier.walls, neighbor - earlier.neighbor,
            comm - earlier.comm,   integrate - earlier.integrate, other - earlier.other};
  }
};

struct ParticleState {  // one particle, for tests and probes (gathered by id)
  GlobalId id = -1;
  // Zeroed: Eigen leaves a default-constructed vector unset, and a probe reads v even where a test sets only x.
  Vec3 x = Vec3::Zero(), v = Vec3::Zero(), omega = Vec3::Zero(), force = Vec3::Zero(), torque = Vec3::Zero();
  double radius = 0, mass = 0;
  int material = 0;
};

// The state a checkpoint holds (declared with the checkpoint format, io/simulation_state.hpp).
using io::ContinuationState;
using io::SimulationState;

class Simulation {
 public:
  Simulation(io::CaseConfig config, MPI_Comm comm);
  // Continue from a saved state (the particles may come from any rank count; they are
  // redistributed). Forces and torques are taken from the state, not recomputed.
  Simulation(io::CaseConfig config, MPI_Comm comm, SimulationState state);

  // This rank's part of the state, exact at any step (see ContinuationState).
  SimulationState export_state() const;
  // After a restart: true when the saved decomposition was restored (same rank count and block grid),
  // so that the default mode continues bit for bit; false when the particles were redistributed.
  bool decomposition_restored() const { return decomposition_restored_; }
  bool rebuilt_this_step() const { return last_rebuild_step_ == step_; }
  // Named state of hooks, saved in checkpoints (the same on every rank).
  std::map<std::string, std::vector<double>>& extra_state() { return extra_; }

  // Advance one step / n steps / until time.end (or time.steps).
  void step();
  void run_steps(long n);
  long total_steps() const;  // from time.end or time.steps

  // Hooks run after every step on every rank (sources, probes, output).
  using Hook = std::function<void(Simulation&)>;
  void add_hook(Hook hook) { hooks_.push_back(std::move(hook)); }

  // Body forces (effects): called in the force phase right after gravity, on the local particles
  // (p.force[i] for i < n_local), with the time of the new positions; they must add to p.force, not
  // overwrite it. Effects the case configures (effects.air_drag) are installed by the constructor.
  // One added later is also added to the current forces at once, so the next step's first half kick
  // includes it (add it before the first step; on a restart, the saved forces hold only the case's).
  using BodyForce = std::function<void(ParticleStore& p, std::size_t n_local, double time)>;
  void add_body_force(BodyForce force);

  // Add particles (all ranks call it with the same list; each keeps those in its blocks), at the
  // next rebuild, which this forces. Ids continue from the largest id so far. Returns the id the
  // first seed will get (the seeds get consecutive ids, in order).
  GlobalId add_particles(const std::vector<ParticleSeed>& seeds);
  GlobalId add_particles(std::vector<ParticleSeed>&& seeds);  // the same, taking the buffer over
  // Remove local particles for which remove(i) is true (at the next rebuild, which this forces);
  // counted as removed, not lost. Returns the local count.
  std::size_t remove_particles(const std::function<bool(std::size_t)>& remove);

  // State
  const io::CaseConfig& config() const { return config_; }
  MPI_Comm comm() const { return comm_; }
  // The two-way gas of effects.air_drag (field kind darcy), or null.
  const effects::DarcyGas* darcy_gas() const { return darcy_gas_.get(); }
  int rank() const { return rank_; }
  int ranks() const { return nranks_; }
  double time() const { return time_; }
  long step_count() const { return step_; }
  double dt() const { return limits_.chosen; }
  const TimestepLimits& limits() const { return limits_; }
  ParticleStore& particles() { return p_; }
  const ParticleStore& particles() const { return p_; }
  const geometry::WallSet& walls() const { return walls_; }
  const neighbor::PairList& pair_list() const { return pairs_; }
  const neighbor::WallList& wall_list() const { return wall_list_; }
  const parallel::Decomposition& decomposition() const { return *dec_; }
  const PhaseTimes& phase_times() const { return times_; }
  const contact::PairLaw& law(int a, int b) const { return laws_[static_cast<std::size_t>(a * nmat_ + b)]; }
  // dt/2 a(n) of each local in the last step (the prediction that correct() removed); for invariant checks.
  // Valid once this object has run a step: before that (a new or restarted run) the ghosts hold full-step values.
  const std::vector<Vec3>& half_kick_velocity() const { return half_kick_v_; }
  const std::vector<Vec3>& half_kick_spin() const { return half_kick_omega_; }
  bool has_stepped() const { return has_stepped_; }
  double skin() const { return skin_; }
  double interaction_range() const { return range_; }  // reach beyond contact (liquid bridges), m
  long rebuilds() const { return rebuilds_; }
  long rebalances() const { return rebalances_; }
  double last_imbalance() const { return last_imbalance_; }  // max/mean rank work at the last balance check
  const parallel::CommTraffic& traffic() const { return comm_layer_->traffic(); }  // what this rank sent

  // Global reductions (collective).
  std::size_t global_count() const;
  double kinetic_energy() const;      // translational + rotational, J
  double translational_kinetic_energy() const;  // sum of m v^2 / 2, J
  double max_overlap_ratio() const;   // max over contacts of overlap / min radius
  std::size_t lost() const { return lost_total_; }        // left the domain (global, counted at rebuilds)
  std::size_t removed() const { return removed_total_; }  // removed by sinks (global)
  std::size_t contacts() const;        // global count of touching pairs (local-local once)

  // All particles sorted by id, on every rank (collective; for tests and small outputs).
  std::vector<ParticleState> gather() const;

  // Contact-force network (io/contact_network.hpp): recorded by the force evaluation of every step
  // that is a multiple of `every` (0 = never; the constructor sets output.snapshot_every when
  // output.contacts is on), this rank's share (the pairs whose smaller id it owns), or null when the
  // current step was not recorded. Recording reads the forces the law gave; it changes no state.
  void set_contact_recording(long every) { contacts_every_ = every; }
  const std::vector<io::ContactPair>* contact_network() const {
    return contacts_step_ == step_ ? &contact_pairs_ : nullptr;
  }
  // Force a neighbour rebuild at the next step.
  void request_rebuild() { rebuild_requested_ = true; }

  // Collective. Throws parallel::CollectiveError naming the step and the particle when a particle's
  // position, velocity or spin is not finite, or an overlap exceeds stop.max_overlap x the smaller
  // radius. Each step checks the state it starts from; run_case checks again before a checkpoint and
  // before the final output.
  void check_state() const;

 private:
  void setup_laws();
  void check_seeds(const std::vector<ParticleSeed>& seeds) const;
  void setup_common(const std::vector<ParticleSeed>& seeds);
  void rebuild(const neighbor::HistoryRecords* restored = nullptr);
  void maybe_rebalance();
  void compute_forces();
  template <bool Deterministic, contact::Features F>
  void pair_forces();
  template <bool Deterministic, contact::Features F>
  void pair_forces_batched();
  void sum_pair_contributions();  // deterministic mode: per-pair results summed per particle in partner-id order
  // The scalar law for the pair (a, b), a the smaller id, d = their centre vector, r2 = |d|^2.
  template <contact::Features F>
  contact::ContactForce pair_contact(std::size_t a, std::size_t b, const Vec3& d, double r2,
                                     contact::ContactHistory& hist) const;
  template <contact::Features F>
  void wall_forces();
  template <contact::Features F>
  void forces_with();
  void set_kick_factors();  // half_dt_inv_mass_, half_dt_inv_inertia_ of the current locals
  void predict_and_drift(double dt);
  void correct();  // v(n+1) = v(n+1/2) + dt/2 a(n+1): removes the prediction
  bool rebuild_due();
  [[noreturn]] void fail_non_finite() const;
  [[noreturn]] void fail_overlap() const;
  void note_overlap(GlobalId a, GlobalId b, double ratio) const;  // b: a particle id, or -1 - wall index
  void watch_overlap(std::size_t a, std::size_t b, double r2) const;  // notes a pair beyond stop.max_overlap
  void record_contact(std::size_t a, std::size_t b, const Vec3& d, double r2, const Vec3& force_i);

  io::CaseConfig config_;
  MPI_Comm comm_;
  int rank_ = 0, nranks_ = 1;
  int dimension_ = 3;
  int nmat_ = 0;
  std::vector<contact::PairLaw> laws_;  // nmat x nmat, particle-particle and particle-wall alike
  contact::LawTable law_table_;         // the same, as coefficient arrays for the batched kernel
  std::unique_ptr<contact::ContactBatch> batch_;                  // staged contacts of the batched pair loop
  // Which pair each staged lane is: list entry k, a and b (a the smaller id: the law's "i").
  struct BatchLane {
    Index k, a, b;
  };
  std::array<BatchLane, contact::ContactBatch::capacity> batch_lanes_{};
  geometry::WallSet walls_;
  TimestepLimits limits_;
  std::unique_ptr<parallel::Decomposition> dec_;
  std::unique_ptr<parallel::Comm> comm_layer_;
  ParticleStore p_;
  neighbor::PairList pairs_;
  neighbor::WallList wall_list_;
  std::vector<Vec3> x_at_rebuild_;
  double max_moved2_ = 0;  // largest |x - x_at_rebuild|^2 of a local after the last drift
  bool drift_non_finite_ = false;  // a local's position was not finite after the last drift
  std::vector<double> inv_mass_, inv_contact_inertia_;  // 1/m and 1/(I + m R^2), locals and ghosts
  std::vector<Index> pair_owner_;                         // the local particle of each pair-list entry
  std::vector<Vec3> half_kick_v_, half_kick_omega_;     // dt/2 a(n) of each local, removed again by correct()
  // dt/2 / m and dt/2 / I of each local, set at every rebuild (masses change only there): the kicks multiply
  // instead of dividing, bitwise the same (dt / I is exactly 2 x dt/2 / I).
  std::vector<double> half_dt_inv_mass_, half_dt_inv_inertia_;
  bool has_stepped_ = false;                             // this object ran a step (ghosts hold predictions)
  double time_at_rebuild_ = 0;
  double skin_ = 0, range_ = 0;
  double time_ = 0;
  long step_ = 0;
  long rebuilds_ = 0;
  long last_rebuild_step_ = -1;
  long rebalances_ = 0;
  double last_imbalance_ = 1.0;
  std::map<std::string, std::vector<double>> extra_;
  bool rebuild_requested_ = true;
  GlobalId next_id_ = 0;
  std::size_t lost_total_ = 0, removed_total_ = 0;
  std::vector<Hook> hooks_;
  std::vector<BodyForce> body_forces_;
  std::shared_ptr<effects::DarcyGas> darcy_gas_;
  bool bridging_ = false;  // some law attracts beyond contact
  bool rolling_ = false;   // some law has rolling resistance
  std::vector<ParticleSeed> pending_add_;  // inserted at the next rebuild
  std::vector<char> pending_remove_;              // per local particle, applied at the next rebuild
  double r_max_ = 0;                              // largest radius the neighbour cutoff allows
  PhaseTimes times_;
  long contacts_every_ = 0, contacts_step_ = -1;
  bool recording_contacts_ = false;  // in the force evaluation under way
  std::vector<io::ContactPair> contact_pairs_;
  // Deterministic mode: per-pair contributions summed per particle in partner-id order.
  std::vector<Vec3> pair_force_, pair_torque_i_, pair_torque_j_;
  std::vector<Index> gather_offset_;         // per local particle, into gather_entry_
  std::vector<std::int64_t> gather_entry_;  // 2 pair + (1 if the particle is the pair's "j"), partner-id order
  // Sizing at set-up (saved in checkpoints, so that a restart gets the same time step and blocks).
  std::vector<double> sizing_min_radius_;
  bool decomposition_restored_ = false;
  // Health of the state: the largest overlap / smaller radius of the last force evaluation beyond
  // stop.max_overlap, with its pair's ids (wall: b_id = -1).
  double overlap_limit_ = 0.5;
  mutable double worst_overlap_ = 0;
  mutable GlobalId worst_a_ = -1, worst_b_ = -1;
  mutable long worst_step_ = 0;
};

}  // namespace sandshot::engine
