#pragma once
// Probes of the sand-pile case (seed paper Sections 2.5, 4.5): the pile height h_p above the box rim,
// the pile profile h(x), the mass in the box and outside it, and the "at rest" stop criterion.
// Definitions (cases/README.md, `probes:` and `stop:`):
//   in the box:  centre x within the box interior's x-range and centre y in [floor, count_top]
//   resting:     speed |v| < rest_speed
//   h_p:         max over resting particles in the box of (y + R) - rim        (the paper's "maximum
//                height of the sand pile above the box")
//   profile:     per bin of x (bin_width) the highest resting top (y + R) - rim of particles with
//                centre y in [floor, count_top]; null where a bin holds none
#include <sandshot/engine/simulation.hpp>
#include <sandshot/io/config.hpp>
#include <sandshot/io/json.hpp>

#include <limits>
#include <string>
#include <vector>

namespace sandshot::cases {

struct PileMeasure {
  double h_p = 0;                    // m, NaN when no resting particle is in the box
  double rim = 0;                    // m, rim height (box.hi.y)
  std::vector<double> profile_x;     // m, bin centres
  std::vector<double> profile;       // m above the rim, NaN for empty bins
  double mass_in_box = 0, mass_outside = 0;          // kg (2-D: per disc of thickness 2R, as the engine)
  std::size_t particles_in_box = 0, particles_outside = 0;
  std::size_t resting_in_box = 0;
  double mass_above_box = 0;         // kg, above the counting region (still in the hopper, or falling)
  // The discharge stopped before the box was full (an arch over the orifice): the pile's top is below
  // the rim (or there is none) while sand is still above the box. Its h_p is no calibration point.
  bool arched = false;
  // Sand left above the box (stuck in the hopper or on its sides, or an arch) beyond
  // PileProbeConfig::hang_up_fraction of the mass: a pile of a different outcome, flagged for the diagnosis.
  bool hung_up = false;
};

// From all particles (e.g. Simulation::gather()); pure, for tests.
PileMeasure measure_pile(const std::vector<engine::ParticleState>& all, const io::PileProbeConfig& c);

class PileProbe {
 public:
  explicit PileProbe(io::PileProbeConfig c) : c_(std::move(c)) {}
  void attach(engine::Simulation& sim);  // samples the largest overlap every overlap_every steps
  PileMeasure measure(const engine::Simulation& sim) const { return measure_pile(sim.gather(), c_); }  // collective
  double max_overlap_ratio() const { return max_overlap_; }
  double max_overlap_time() const { return max_overlap_time_; }  // s, when that maximum was sampled (NaN before)
  // Its members of observables.json; collective.
  io::Json json(const engine::Simulation& sim) const;
  const io::PileProbeConfig& config() const { return c_; }

 private:
  io::PileProbeConfig c_;
  double max_overlap_ = 0;
  double max_overlap_time_ = std::numeric_limits<double>::quiet_NaN();
};

// Kinetic energy per particle (total, or translational only: AtRestConfig::translational_only) below a
// threshold for `hold` seconds after `after` (checked every `every` steps). State in extra_state()["stop.at_rest"].
class AtRest {
 public:
  explicit AtRest(io::AtRestConfig c) : c_(c) {}
  void attach(engine::Simulation& sim);
  bool check(const engine::Simulation& sim);  // collective; the same answer on all ranks
  bool reached() const { return reached_; }
  double reached_at() const { return reached_at_; }  // s, NaN before
  double below_since() const { return below_since_; }
  double last_energy_per_particle() const { return last_e_; }
  const io::AtRestConfig& config() const { return c_; }

 private:
  io::AtRestConfig c_;
  engine::Simulation* sim_ = nullptr;
  double below_since_ = -1;
  bool reached_ = false;
  double reached_at_;
  double last_e_ = -1;
};

// The values of observables.json members (DESIGN.md): scalars {"value", "unit", "std": null}, profiles
// {"x", "value", ...}, time series {"t", "value", ...}; NaN is written as null.
io::Json scalar_observable(double value, const std::string& unit);
io::Json count_observable(std::size_t n);  // a count: an integer value, unit "1"
io::Json profile_observable(const std::vector<double>& x, const std::vector<double>& value, const std::string& unit);
io::Json series_observable(const std::vector<double>& t, const std::vector<double>& value, const std::string& unit);

}  // namespace sandshot::cases
