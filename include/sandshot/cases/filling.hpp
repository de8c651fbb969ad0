#pragma once
// Filling-time probes of the DISAMATIC chamber (seed paper Sections 5.1, 5.5, 6): the fill fraction of
// named regions as a time series, the filling-time events t1..t8 (first particle in a region, or a fill
// fraction threshold) with a robust variant each, and the flow-front height per column at events or
// times. Definitions (cases/README.md, `probes.regions`, `probes.filling`, `probes.flow_front`):
//   inside a region:  centre x in [lo.x, hi.x) and centre y in [lo.y, hi.y) (any z)
//   solid fraction:   sum over particles with the centre inside of pi R^2 (2-D) or 4/3 pi R^3 (3-D),
//                     divided by the region's area (2-D) or its area times the domain's z extent (3-D)
//   fill fraction:    solid fraction / packing_reference
// Counting by centre keeps the probe cheap (one pass over the local particles, no geometry clipping)
// and independent of the rank count: each particle is owned by exactly one rank, and the sums are
// made in 2^-52 fixed point (integers), so the reduction gives the same bits for any rank count.
#include <sandshot/engine/simulation.hpp>
#include <sandshot/io/config.hpp>
#include <sandshot/io/json.hpp>

#include <string>
#include <vector>

namespace sandshot::cases {

// Volume (3-D: 4/3 pi R^3) or area (2-D: pi R^2) of one particle.
double particle_measure(double radius, int dimension);
// Area (2-D) or volume (3-D: area times the z extent) of a region.
double region_measure(const io::RegionConfig& r, int dimension, double z_extent);
bool inside(const io::RegionConfig& r, const Vec3& x);

// Pure versions over a list of particles (e.g. Simulation::gather()), for tests.
double solid_fraction(const std::vector<engine::ParticleState>& all, const io::RegionConfig& r, int dimension,
                      double z_extent);
struct FrontProfile {
  std::vector<double> x;       // m, column centres
  std::vector<double> height;  // m, front height (absolute y) per column
};
FrontProfile flow_front(const std::vector<engine::ParticleState>& all, const io::FlowFrontConfig& c, int dimension,
                        double z_extent);

class FillingProbe {
 public:
  explicit FillingProbe(const io::CaseConfig& config);
  // Registers the per-step hook; at step 0 also evaluates the initial state (time 0). State lives in
  // sim.extra_state()["probe.filling"], ["probe.filling.series"] and ["probe.front.<label>"].
  void attach(engine::Simulation& sim);

  // s; NaN while not fired. `name` is an event name or <name>_robust.
  double fired_at(const std::string& name) const;
  // When the event will fire (s): its time once fired; for a fill-fraction threshold not yet reached, the
  // straight line through the region's last samples (least squares over up to 4 samples spanning at least
  // 2 sample intervals) extended to the threshold; NaN when it cannot be told (first-particle events,
  // too few samples, a fill fraction that does not grow). For <name>_robust the time the stop rule
  // sees it: the detection, robust_hold after the start of the stretch (`detected` returns that).
  double estimated_fire_time(const std::string& name, double* detected = nullptr) const;
  // Time series: sample times and, per region (config order), fill fractions.
  const std::vector<double>& sample_times() const { return times_; }
  const std::vector<double>& fill_series(std::size_t region) const { return fill_[region]; }
  // The two-way gas's inlet pressure at the sample times (Pa; empty without a darcy field).
  const std::vector<double>& gas_pressure_series() const { return gas_pressure_; }
  // Front profiles per flow_front.at entry (config order): captured time (NaN if not yet) and heights.
  double front_time(std::size_t k) const;
  const FrontProfile& front(std::size_t k) const { return fronts_[k]; }
  // Its members of observables.json; not collective.
  io::Json json() const;

 private:
  void evaluate(engine::Simulation& sim);  // collective
  void save(engine::Simulation& sim) const;
  void save_front(engine::Simulation& sim, std::size_t k) const;
  FrontProfile measure_front(const engine::Simulation& sim) const;  // collective

  io::ProbesConfig c_;
  int dimension_ = 3;
  double z_extent_ = 1;
  std::vector<double> measure_;         // per region: area or volume
  // Per event: primary and robust fire times, start of the current stretch at/above a threshold (-1 = none).
  std::vector<double> primary_, robust_, above_since_;
  std::vector<double> gas_pressure_;    // per sample, with a darcy field (extra_state "probe.filling.gas")
  double next_sample_ = 0;              // index of the next sample (n * sample_every)
  std::vector<double> times_;
  std::vector<std::vector<double>> fill_;
  std::vector<double> front_time_;      // -1 = not yet
  std::vector<FrontProfile> fronts_;
};

}  // namespace sandshot::cases
