// The progress line's ETA (io::EtaEstimator, the stop-rule estimate of the case hooks): exact for a constant
// cost and for a cost growing with a linearly growing particle count; and on a growing filling case (a
// slot filling a small chamber, stopped 20 ms after the chamber is 90 % full) against the true remaining
// time of a deterministic clock that charges every step a fixed cost plus a cost per particle (the wall
// clock's shape without the machine's noise): the stop time estimated from the fill fraction, and the ETA,
// from a quarter to nine tenths of the run.
#include <sandshot/cases/standard_hooks.hpp>
#include <sandshot/engine/run.hpp>
#include <sandshot/engine/simulation.hpp>
#include <sandshot/io/config.hpp>
#include <sandshot/io/thermo.hpp>

#include <gtest/gtest.h>
#include <mpi.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

namespace {

using namespace sandshot;

bool rank0() {
  int r = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &r);
  return r == 0;
}

TEST(Eta, ConstantCostIsTimeLeftOverTheRate) {
  io::EtaEstimator eta;
  EXPECT_TRUE(std::isnan(eta.remaining(1.0)));
  eta.add(0.0, 100.0, 50);  // set-up before: not a cost
  EXPECT_TRUE(std::isnan(eta.remaining(1.0)));
  for (int k = 1; k <= 30; ++k) eta.add(0.01 * k, 100.0 + 2.0 * 0.01 * k, 50);  // 2 wall s per simulated s
  EXPECT_NEAR(eta.remaining(1.0), 2.0 * 0.7, 1e-9);
  EXPECT_EQ(eta.remaining(0.3), 0.0);
}

TEST(Eta, CostFollowsAGrowingParticleCount) {
  // w = a + b N with N = 1000 t: the wall clock is its integral, and the ETA to T its integral over [t, T].
  const double a = 0.5, b = 0.004;
  const auto wall = [&](double t) { return a * t + b * 500 * t * t; };
  io::EtaEstimator eta;
  for (int k = 0; k <= 10; ++k) eta.add(0.02 * k, wall(0.02 * k), 1000 * 0.02 * k);
  EXPECT_NEAR(eta.remaining(1.0) / (wall(1.0) - wall(0.2)), 1.0, 1e-9);
  // A count that stops growing: the fit follows it once the window has seen it flat.
  io::EtaEstimator sat;
  double w = 0;
  for (int k = 1; k <= 40; ++k) {
    const double n = std::min(1000.0, 100.0 * k);
    w += 0.01 * (a + b * n);
    sat.add(0.01 * k, w, n);
  }
  EXPECT_NEAR(sat.remaining(1.0) / (0.6 * (a + b * 1000)), 1.0, 1e-9);
}

// A slot (20 mm, 3 m/s, R = 2 mm) filling a 80 x 90 mm chamber; stop 20 ms after it is 90 % full.
const std::string kChamber = R"(
dimension: 2
domain: {lo: [0, 0], hi: [0.08, 0.11]}
time: {end: 0.6, dt: auto, max_impact_speed: 4}
gravity: [0, -9.81]
materials:
  sand: {youngs_modulus: 1.0e7, poisson_ratio: 0.3, density: 2500}
  steel: {youngs_modulus: 2.0e8, poisson_ratio: 0.3, density: 7800}
interactions:
  - {materials: [sand, sand], restitution: 0.1, friction: 0.5}
  - {materials: [sand, steel], restitution: 0.1, friction: 0.4}
walls:
  - {type: polyline, name: chamber, material: steel, points: [[0.03, 0.09], [0, 0.09], [0, 0], [0.08, 0], [0.08, 0.09], [0.05, 0.09]]}
  - {type: polyline, name: slot_left, material: steel, points: [[0.03, 0.09], [0.03, 0.11]]}
  - {type: polyline, name: slot_right, material: steel, points: [[0.05, 0.09], [0.05, 0.11]]}
sources:
  - {type: slot, name: shot, material: sand, radius: 0.002, from: [0.03, 0.105], to: [0.05, 0.105], direction: [0, -1],
     speed: {times: [0], values: [3.0]}, packing_fraction: 0.5, end: 0.6, seed: 3}
probes:
  regions:
    chamber: {lo: [0, 0], hi: [0.08, 0.09]}
  filling:
    sample_every: 0.005
    packing_reference: 0.7
    events:
      t_full: {region: chamber, fill_fraction: 0.9}
stop:
  after_event: {event: t_full, delay: 0.02}
neighbor: {max_radius: 0.002}
)";

TEST(Eta, GrowingFillingCase) {
  const auto cfg = io::parse_case(kChamber, "chamber.yaml");
  engine::Simulation sim(cfg, MPI_COMM_WORLD);
  cases::StandardCaseHooks hooks(cfg);
  hooks.attach(sim);
  const double step_cost = 2e-4, particle_cost = 2e-6;  // wall s per step, per particle-step
  double clock = 0;
  io::EtaEstimator eta;
  struct Point {
    double t, clock, eta, stop_estimate;
  };
  std::vector<Point> points;
  const long every = 200;
  eta.add(0.0, 0.0, 0.0);
  const double t_end = static_cast<double>(sim.total_steps()) * sim.dt();
  while (true) {
    sim.step();
    clock += step_cost + particle_cost * static_cast<double>(sim.particles().n_local);  // this rank's share
    if (hooks.done(sim)) break;
    if (sim.step_count() % every == 0) {
      double total_clock = clock;
      MPI_Allreduce(MPI_IN_PLACE, &total_clock, 1, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
      eta.add(sim.time(), total_clock, static_cast<double>(sim.global_count()));
      const double stop = hooks.estimated_end_time(sim);
      const double end = std::isfinite(stop) ? std::min(stop, t_end) : t_end;
      points.push_back({sim.time(), total_clock, eta.remaining(end), stop});
    }
    ASSERT_LT(sim.time(), 0.59) << "the chamber did not fill";
  }
  MPI_Allreduce(MPI_IN_PLACE, &clock, 1, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
  const double t_stop = sim.time(), t_full = hooks.filling()->fired_at("t_full");
  ASSERT_TRUE(std::isfinite(t_full));
  EXPECT_NEAR(t_stop, t_full + 0.02, 2 * sim.dt());
  // From a quarter to nine tenths of the run (later, the time left is a few sample intervals): the stop
  // time within 10 % of the time left, the ETA within 15 % of the true remaining clock (the straight-line
  // estimates of the fill and of the count err as the chamber's top fills more slowly).
  double worst_eta = 0, worst_stop = 0;
  int checked = 0;
  for (const auto& p : points) {
    if (p.t < 0.25 * t_stop || p.t > 0.9 * t_stop) continue;
    const double left = clock - p.clock;
    const double eta_error = (p.eta - left) / left, stop_error = (p.stop_estimate - t_stop) / (t_stop - p.t);
    if (rank0() && checked % 10 == 0)
      std::printf("[eta] t = %.4f s: stop estimate %.4f s (true %.4f), ETA %.4f (true %.4f, error %+.1f %%)\n", p.t,
                  p.stop_estimate, t_stop, p.eta, left, 100 * eta_error);
    worst_eta = std::max(worst_eta, std::abs(eta_error));
    worst_stop = std::max(worst_stop, std::abs(stop_error));
    ++checked;
  }
  const std::size_t particles = sim.global_count();  // collective: on every rank
  if (rank0())
    std::printf("[eta] %d points, stop at %.4f s (full at %.4f s), %zu particles: worst ETA error %.1f %%, worst stop error %.1f %% of the time left\n",
                checked, t_stop, t_full, particles, 100 * worst_eta, 100 * worst_stop);
  EXPECT_GT(checked, 20);
  EXPECT_LT(worst_stop, 0.10);
  EXPECT_LT(worst_eta, 0.15);
}

}  // namespace

// The log's phase breakdown covers the steps that the loop time covers (output.timed_from_step), as the
// peers' breakdowns do: the set-up's first list build and the warm-up are not in it.
TEST(PhaseBreakdown, CoversOnlyTheTimedSteps) {
  const std::string text = R"(
dimension: 2
domain: {lo: [0, 0], hi: [0.1, 0.5]}
time: {steps: 200, dt: 1.0e-4, force_dt: true}
materials:
  sand: {youngs_modulus: 1.0e7, poisson_ratio: 0.3, density: 2500}
interactions:
  - {materials: [sand, sand], restitution: 0.5, friction: 0.5}
particles:
  - {type: lattice, material: sand, radius: 0.002, region: {lo: [0.01, 0.01], hi: [0.09, 0.2]}, spacing: 0.0041}
output: {thermo_every: 100000, final_state: false}
)";
  int ranks = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &ranks);
  const auto run = [&](long timed_from) {
    auto cfg = io::parse_case(text, "breakdown.yaml");
    cfg.output.timed_from_step = timed_from;
    engine::RunOptions opt;
    opt.quiet = true;
    opt.overwrite = true;
    opt.out_dir = (std::filesystem::temp_directory_path() / ("sandshot-breakdown-test-" + std::to_string(ranks))).string();
    return engine::run_case(cfg, opt, MPI_COMM_WORLD);
  };
  // No timed step: nothing may be counted, although the set-up built the lists.
  const auto none = run(200);
  EXPECT_EQ(none.timed_steps, 0);
  EXPECT_EQ(none.timed_phases.total(), 0.0);
  EXPECT_EQ(none.timed_phases.neighbor, 0.0);
  // Half the steps timed: the phases are inside the loop time and not empty.
  const auto half = run(100);
  EXPECT_EQ(half.timed_steps, 100);
  EXPECT_GT(half.timed_phases.pairs, 0.0);
  EXPECT_LE(half.timed_phases.total(), half.loop_seconds * 1.0001);
}
