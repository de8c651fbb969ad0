// The slot source (`type: slot`, the DISAMATIC sand slot of the seed paper, Sections 5.3-5.4) and the
// radius distributions: the speed table, the injected count against the analytic integral of n_dot at
// high speed, the velocity noise and the inflow profile, the PSD moments, seeds, config errors, and the
// exact continuation from a saved state. One rank (or several: every rank runs the same checks).
#include <sandshot/cases/sources.hpp>
#include <sandshot/cases/standard_hooks.hpp>
#include <sandshot/engine/simulation.hpp>
#include <sandshot/io/config.hpp>

#include <gtest/gtest.h>
#include <mpi.h>

#include <cmath>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "sim_helpers.hpp"

namespace {

using namespace sandshot;

// A 2-D slot 40 mm wide (16 R), R = 2.5 mm, inflow downwards at 7.9-8.1 m/s; no noise, and the inflow
// accelerates (5 m/s^2) less than gravity pulls the stream ahead away: the stream never closes up, so
// every row it cannot take is the scheme's fault.
const char* kSlot2d = R"(
dimension: 2
domain: {lo: [-0.05, 0.0], hi: [0.05, 0.52]}
time: {end: 0.05, dt: auto, collision_steps: 10}
gravity: [0, -9.81]
materials:
  sand: {youngs_modulus: 1.0e7, poisson_ratio: 0.3, density: 1720}
interactions:
  - {materials: [sand, sand], restitution: 0.3, friction: 0.5}
sources:
  - type: slot
    name: shot
    material: sand
    radius: 0.0025
    from: [-0.02, 0.50]
    to: [0.02, 0.50]
    direction: [0, -1]
    speed: {times: [0.0, 0.02, 0.04], values: [7.9, 8.0, 8.1]}
    packing_fraction: 0.8
    end: 0.74
    seed: 7
)";

std::string replaced(std::string y, const std::string& find, const std::string& repl) {
  const auto at = y.find(find);
  if (at == std::string::npos) throw std::runtime_error("test yaml lacks '" + find + "'");
  y.replace(at, find.size(), repl);
  return y;
}

bool sim_rank0() {
  int r = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &r);
  return r == 0;
}

io::SourceConfig slot_config(const std::string& yaml) { return io::parse_case(yaml, "slot.yaml").sources.at(0); }

// Hand-written integral of the speed table of kSlot2d: 7.9 m/s + 5 m/s^2 t until 0.04 s, then 8.1 m/s.
double speed_integral_by_hand(double t) {
  if (t <= 0.04) return 7.9 * t + 2.5 * t * t;
  return 7.9 * 0.04 + 2.5 * 0.04 * 0.04 + 8.1 * (t - 0.04);
}

TEST(SlotSource, SpeedTableAtAndBetweenKnots) {
  const auto c = slot_config(kSlot2d);
  EXPECT_DOUBLE_EQ(cases::speed_at(c.speed, -1.0), 7.9);  // before the first knot: the first value
  EXPECT_DOUBLE_EQ(cases::speed_at(c.speed, 0.0), 7.9);
  EXPECT_NEAR(cases::speed_at(c.speed, 0.01), 7.95, 1e-14);
  EXPECT_DOUBLE_EQ(cases::speed_at(c.speed, 0.02), 8.0);
  EXPECT_NEAR(cases::speed_at(c.speed, 0.035), 8.075, 1e-14);
  EXPECT_DOUBLE_EQ(cases::speed_at(c.speed, 0.04), 8.1);
  EXPECT_DOUBLE_EQ(cases::speed_at(c.speed, 5.0), 8.1);  // after the last: constant
  for (double t : {0.0, 0.003, 0.02, 0.027, 0.04, 0.05, 0.7})
    EXPECT_NEAR(cases::speed_integral(c.speed, 0.0, t), speed_integral_by_hand(t), 1e-14) << t;
  EXPECT_NEAR(cases::speed_integral(c.speed, -0.5, 0.0), 0.5 * 7.9, 1e-14);  // before the first knot
  EXPECT_NEAR(cases::speed_integral(c.speed, 0.005, 0.03), speed_integral_by_hand(0.03) - speed_integral_by_hand(0.005),
              1e-14);
  // The paper's 2-bar table from the brief: 7.5, 8.2, 8.6, 8.9 m/s at 0, 0.25, 0.5, 0.7 s.
  io::SpeedTable paper{{0.0, 0.25, 0.5, 0.7}, {7.5, 8.2, 8.6, 8.9}};
  EXPECT_DOUBLE_EQ(cases::speed_at(paper, 0.6), 8.75);
  EXPECT_NEAR(cases::speed_integral(paper, 0.0, 0.74), 0.25 * 7.85 + 0.25 * 8.4 + 0.2 * 8.75 + 0.04 * 8.9, 1e-13);
}

TEST(SlotSource, RateFormula) {
  const auto cfg = io::parse_case(kSlot2d, "slot.yaml");
  cases::SlotSource src(cfg.sources[0], cfg);
  const double R = 0.0025, W = 0.04;
  EXPECT_NEAR(src.slot_measure(), W, 1e-15);
  EXPECT_NEAR(src.mean_particle_measure(), M_PI * R * R, 1e-18);
  EXPECT_NEAR(src.rate_at(0.02), 0.8 * 8.0 * W / (M_PI * R * R), 1e-6);
  EXPECT_EQ(src.rate_at(0.8), 0.0);  // after `end`
  EXPECT_NEAR(src.expected(0.05), 0.8 * W / (M_PI * R * R) * speed_integral_by_hand(0.05), 1e-9);
  // The paper's case: phi = 0.9069 (hexagonal), 8 m/s, R = 2.5 mm, W_s = 40 mm: ~14.8k particles/s.
  const auto hex = io::parse_case(replaced(kSlot2d, "packing_fraction: 0.8", "packing_fraction: 0.9069"), "slot.yaml");
  cases::SlotSource h(hex.sources[0], hex);
  EXPECT_NEAR(h.rate_at(0.02), 14780, 5);
  EXPECT_NEAR(h.row_spacing(), std::sqrt(3.0) * R, 1e-15);
  EXPECT_EQ(h.row_points(0).size(), 8u);  // s = R, 3R, ..., 15R
  EXPECT_EQ(h.row_points(1).size(), 7u);  // s = 2R, ..., 14R (staggered)
}

// (2) The count injected by time t follows round(integral of n_dot) within one row (8 particles) at
// 7.9-8.1 m/s (13.2k particles/s at 8.1 m/s). The line source could not: its rounds are 2.2 R / |v|
// apart, at most 8 points per round over 16 R, i.e. <= 11.8k particles/s at 8.1 m/s.
TEST(SlotSource, InjectedFollowsIntegralOfRateAtHighSpeed) {
  const auto cfg = io::parse_case(kSlot2d, "slot.yaml");
  engine::Simulation sim(cfg, MPI_COMM_WORLD);
  cases::StandardCaseHooks hooks(cfg);
  hooks.attach(sim);
  ASSERT_EQ(hooks.slots().size(), 1u);
  const auto& src = *hooks.slots()[0];
  const double per_metre = 0.8 * 0.04 / (M_PI * 0.0025 * 0.0025);
  double worst_behind = 0, worst_ahead = -1e9, worst_overlap = 0;
  long k = 0;
  while (sim.time() < 0.05) {
    sim.step();
    const double analytic = per_metre * speed_integral_by_hand(sim.time());
    const double diff = static_cast<double>(src.injected()) - analytic;
    worst_behind = std::max(worst_behind, -diff);
    worst_ahead = std::max(worst_ahead, diff);
    if (++k % 50 == 0) worst_overlap = std::max(worst_overlap, sim.max_overlap_ratio());
  }
  const double analytic = per_metre * speed_integral_by_hand(sim.time());
  if (sim.rank() == 0)
    std::printf(
        "[slot 2-D, phi 0.8, 7.9-8.1 m/s] t = %.5f s: injected %zu, analytic %.2f, deficit %zu, rows %ld, short rows "
        "%ld, "
        "worst behind %.2f, worst ahead %.2f, max overlap/R %.2e\n",
        sim.time(), src.injected(), analytic, src.deficit(), src.rows(), src.short_rows(), worst_behind, worst_ahead,
        worst_overlap);
  EXPECT_GT(analytic, 500);
  EXPECT_LE(worst_ahead, 0.5 + 1e-6);  // never ahead of round(integral)
  EXPECT_LE(worst_behind, 8.0 + 0.5);  // at most one row behind
  EXPECT_LE(src.deficit(), 8u);
  EXPECT_LT(worst_overlap, 1e-3);  // placed into free points only
  EXPECT_EQ(sim.global_count() + sim.lost(), src.injected());
  const io::Json obs = hooks.observables_json(sim);
  EXPECT_EQ(obs.at("inlet_deficit_shot").at("value"), src.deficit()) << obs;
  EXPECT_EQ(obs.at("injected_shot").at("value"), src.injected()) << obs;
}

// At the paper's hexagonal packing fraction the stream is at the lattice's capacity: rows of 16 R
// alternate 8 and 7 discs, so at most 7.5 / 8 of the rate passes; the rest shows as the deficit.
TEST(SlotSource, HexagonalPackingReportsTheEdgeDeficit) {
  std::string y = replaced(kSlot2d, "packing_fraction: 0.8", "packing_fraction: 0.9069");
  y = replaced(y, "values: [7.9, 8.0, 8.1]", "values: [8.0, 8.0, 8.0]");
  const auto cfg = io::parse_case(y, "slot.yaml");
  engine::Simulation sim(cfg, MPI_COMM_WORLD);
  cases::StandardCaseHooks hooks(cfg);
  hooks.attach(sim);
  const auto& src = *hooks.slots()[0];
  while (sim.time() < 0.03) sim.step();
  const double analytic = src.expected(sim.time());
  const double ratio = static_cast<double>(src.injected()) / analytic;
  if (sim.rank() == 0)
    std::printf(
        "[slot 2-D, phi 0.9069, 8 m/s] t = %.5f s: injected %zu, analytic %.2f (rate %.0f/s), ratio %.4f, deficit "
        "%zu\n",
        sim.time(), src.injected(), analytic, src.rate_at(0.02), ratio, src.deficit());
  EXPECT_NEAR(ratio, 7.5 / 8.0, 0.02);
  EXPECT_EQ(src.deficit(), src.target() - src.injected());
  EXPECT_GT(src.deficit(), 0u);  // reported, not lost silently
}

// The paper's 2-D inlet (Sections 5.3-5.4): phi = 0.9069, R = 2.5 mm (here), W_s = 40 mm, the 2-bar
// speed table, gravity, and the velocity noise: how much of n_dot the slot really delivers. Noise
// makes neighbouring rows close up (0.2 m/s along over a 0.54 ms row period is 4 % of R), so rows
// find occupied points; the deficit counter reports what the stream could not take.
TEST(SlotSource, PaperInletDeliveredFraction) {
  std::string y = replaced(kSlot2d, "packing_fraction: 0.8", "packing_fraction: 0.9069");
  y = replaced(y, "speed: {times: [0.0, 0.02, 0.04], values: [7.9, 8.0, 8.1]}",
               "speed: {times: [0.0, 0.25, 0.5, 0.7], values: [7.5, 8.2, 8.6, 8.9]}");
  y = replaced(y, "    seed: 7", "    seed: 7\n    noise: {along_sd: 0.1, along_truncate: 0.2, across_max: 1.0}");
  const auto cfg = io::parse_case(y, "slot.yaml");
  engine::Simulation sim(cfg, MPI_COMM_WORLD);
  cases::StandardCaseHooks hooks(cfg);
  hooks.attach(sim);
  const auto& src = *hooks.slots()[0];
  while (sim.time() < 0.03) sim.step();
  const double analytic = src.expected(sim.time());
  const double ratio = static_cast<double>(src.injected()) / analytic;
  if (sim_rank0())
    std::printf(
        "[slot 2-D paper inlet, phi 0.9069, 7.5 m/s + noise] t = %.5f s: injected %zu, analytic %.2f, ratio %.4f, "
        "deficit %zu, rows %ld, short rows %ld\n",
        sim.time(), src.injected(), analytic, ratio, src.deficit(), src.rows(), src.short_rows());
  EXPECT_EQ(src.deficit(), src.target() - src.injected());
  EXPECT_GT(ratio, 0.5);
  EXPECT_LE(ratio, 1.0);
}

// A small 3-D slot (square layers on each other's hollows).
TEST(SlotSource, ThreeDimensionalSlotFollowsRate) {
  const char* y = R"(
dimension: 3
domain: {lo: [-0.03, 0.0, -0.02], hi: [0.03, 0.25, 0.02]}
time: {end: 0.02, dt: auto, collision_steps: 10}
gravity: [0, 0, 0]
materials:
  sand: {youngs_modulus: 1.0e7, poisson_ratio: 0.3, density: 1720}
interactions:
  - {materials: [sand, sand], restitution: 0.3, friction: 0.5}
sources:
  - {type: slot, name: shot, material: sand, radius: 0.0025, from: [-0.01, 0.24], to: [0.01, 0.24], depth: [-0.01, 0.01],
     direction: [0, -1, 0], speed: {times: [0], values: [5.0]}, packing_fraction: 0.4, count: 100000, seed: 3}
)";
  const auto cfg = io::parse_case(y, "slot3.yaml");
  engine::Simulation sim(cfg, MPI_COMM_WORLD);
  cases::StandardCaseHooks hooks(cfg);
  hooks.attach(sim);
  const auto& src = *hooks.slots()[0];
  EXPECT_NEAR(src.slot_measure(), 0.02 * 0.02, 1e-15);
  // Square layers kept R from the slot's edges (20 x 20 mm, R = 2.5 mm, not periodic): 4 x 4 sites, and
  // 3 x 3 on their hollows; spaced so that 12.5 spheres a layer carry phi = 0.4 over 400 mm^2.
  const std::size_t layer = src.row_points(0).size();
  EXPECT_EQ(layer, 16u);
  EXPECT_EQ(src.row_points(1).size(), 9u);
  const double v_p = 4.0 / 3.0 * M_PI * std::pow(0.0025, 3);
  EXPECT_NEAR(src.row_spacing(), 12.5 * v_p / (0.4 * 0.02 * 0.02), 1e-12);
  EXPECT_NEAR(src.lattice_capacity(), 12.5 * v_p / (0.02 * 0.02 * std::sqrt(2.0) * 0.0025), 1e-12);
  double worst_behind = 0, worst_overlap = 0;
  long k = 0;
  while (sim.time() < 0.015) {
    sim.step();
    worst_behind = std::max(worst_behind, src.expected(sim.time()) - static_cast<double>(src.injected()));
    if (++k % 50 == 0) worst_overlap = std::max(worst_overlap, sim.max_overlap_ratio());
  }
  if (sim.rank() == 0)
    std::printf(
        "[slot 3-D, phi 0.4, 5 m/s] t = %.5f s: injected %zu, analytic %.2f, layer %zu points, worst behind %.2f\n",
        sim.time(), src.injected(), src.expected(sim.time()), layer, worst_behind);
  EXPECT_LE(worst_behind, static_cast<double>(layer) + 0.5);
  EXPECT_LT(worst_overlap, 1e-3);
  for (const auto& p : sim.gather()) {  // inside the slot's footprint
    EXPECT_GE(p.x.x(), -0.01 + 0.0025 - 1e-9);
    EXPECT_LE(p.x.x(), 0.01 - 0.0025 + 1e-9);
    EXPECT_GE(p.x.z(), -0.01 + 0.0025 - 1e-9);
    EXPECT_LE(p.x.z(), 0.01 - 0.0025 + 1e-9);
  }
}

// A dense noisy 3-D stream in a periodic slice: the 3-D cases' inlet (the paper's noise), R = 2 mm in a
// 24 x 20 mm periodic slot.
const char* kSlot3dNoisy = R"(
dimension: 3
domain: {lo: [-0.03, 0.0, 0.0], hi: [0.03, 0.25, 0.02], periodic: [false, false, true]}
time: {end: 0.05, dt: auto, collision_steps: 10}
gravity: [0, -9.81, 0]
materials:
  sand: {youngs_modulus: 5.88e8, poisson_ratio: 0.3, density: 2100}
interactions:
  - {materials: [sand, sand], restitution: 0.01, friction: 0.5}
sources:
  - {type: slot, name: shot, material: sand, radius: 0.002, from: [-0.012, 0.24], to: [0.012, 0.24], depth: [0, 0.02],
     direction: [0, -1, 0], speed: {times: [0], values: [3.0]}, packing_fraction: 0.6,
     noise: {along_sd: 0.1, along_truncate: 0.2, across_max: 1.0}, end: 1, seed: 3}
)";

// A case with its simulation and the standard hooks attached; slot() is its first slot source.
struct SlotCase {
  explicit SlotCase(const std::string& yaml) : cfg(io::parse_case(yaml, "slot3.yaml")), sim(cfg, MPI_COMM_WORLD), hooks(cfg) {
    hooks.attach(sim);
  }
  const cases::SlotSource& slot() const { return *hooks.slots()[0]; }
  io::CaseConfig cfg;
  engine::Simulation sim;
  cases::StandardCaseHooks hooks;
};

// Steps to t_end; the largest overlap / R seen (sampled every 20 steps).
double run_sampling_overlap(engine::Simulation& sim, double t_end) {
  double worst = 0;
  for (long k = 1; sim.time() < t_end; ++k) {
    sim.step();
    if (k % 20 == 0) worst = std::max(worst, sim.max_overlap_ratio());
  }
  return worst;
}

// Before the hold, the paper's
// noise moved the last layer's grains 0.1-0.3 R sideways per layer time and blocked the next layer's
// sites: 69.4 % delivered with the FCC sites alone, 83.7 % with positions tried around the blocked ones
// (measured on this setup to 0.04 s). With the two newest layers held (they move rigidly and
// get their noise on release) and square layers that wrap across the seam: 98.4 % (the rest is the
// credit of the layer being filled).
TEST(SlotSource, NoisyDenseStreamInAPeriodicSliceIsMostlyDelivered) {
  SlotCase c(kSlot3dNoisy);
  auto& sim = c.sim;
  const auto& src = c.slot();
  const double worst_overlap = run_sampling_overlap(sim, 0.04);
  const double delivered = static_cast<double>(src.injected()) / src.expected(sim.time());
  if (sim.rank() == 0)
    std::printf("[slot 3-D, phi 0.6, 3 m/s + noise, periodic] t = %.4f s: injected %zu of %.1f (%.3f), worst overlap/R %.2e\n",
                sim.time(), src.injected(), src.expected(sim.time()), delivered, worst_overlap);
  EXPECT_GT(delivered, 0.97);
  EXPECT_EQ(src.short_rows(), 0);
  EXPECT_LT(worst_overlap, 0.01);  // contacts of the noisy stream; an overlapping placement would be ~R
}

std::set<GlobalId> held_ids(engine::Simulation& sim) {
  std::set<GlobalId> ids;
  const auto& v = sim.extra_state().at("source.shot.held");
  std::size_t at = 2;
  for (std::size_t l = 0; l < static_cast<std::size_t>(v[1]); ++l) {
    const auto first = static_cast<GlobalId>(v[at + 1]);
    const auto n = static_cast<std::size_t>(v[at + 2]);
    at += 3;
    for (std::size_t k = 0; k < n; ++k, at += 5)
      if (v[at + 4] == 0.0) ids.insert(first + static_cast<GlobalId>(k));
  }
  return ids;
}

// The 3-D slot's hold, on the dense noisy stream: held grains move rigidly at U (all by the same
// U dt per step), a layer leaves the hold with u(s) and the paper's noise (along within +-0.2 m/s,
// across uniform in +-1 m/s: sd 1/sqrt 3), and a stream that stops ahead (a floor 15 mm below the slot)
// releases the held grains it presses instead of being rammed (overlaps stay those of the noisy
// collisions, well under the 5 % R the fast presets allow at their largest impact).
TEST(SlotSource, HeldLayersMoveRigidlyAndLeaveWithTheirNoise) {
  SlotCase c(kSlot3dNoisy);
  auto& sim = c.sim;
  const auto& src = c.slot();
  EXPECT_EQ(src.held_layers(), 2);
  std::map<GlobalId, Vec3> before;
  std::set<GlobalId> held_before;
  double worst_rigid = 0, sa = 0, scx = 0, scz = 0, amax = 0, cmax = 0;
  long released = 0, rigid_checked = 0;
  while (sim.time() < 0.02) {
    sim.step();
    const auto held = held_ids(sim);
    std::map<GlobalId, Vec3> now;
    for (const auto& p : sim.gather()) {
      now[p.id] = p.x;
      if (held.count(p.id)) {
        EXPECT_EQ(p.v, Vec3(0, -3.0, 0)) << "held id " << p.id;
        if (before.count(p.id)) {
          worst_rigid = std::max(worst_rigid, (p.x - before[p.id] - Vec3(0, -3.0 * sim.dt(), 0)).norm());
          ++rigid_checked;
        }
      } else if (held_before.count(p.id)) {  // released in this step: its velocity is u + noise exactly
        const Vec3 noise = p.v - Vec3(0, -3.0, 0);
        sa += noise.y() * noise.y(), scx += noise.x() * noise.x(), scz += noise.z() * noise.z();
        amax = std::max(amax, std::abs(noise.y())), cmax = std::max({cmax, std::abs(noise.x()), std::abs(noise.z())});
        ++released;
      }
    }
    before = std::move(now);
    held_before = held;
  }
  const double n = static_cast<double>(released);
  if (sim.rank() == 0)
    std::printf("[slot 3-D hold] %ld released: along rms %.4f max %.4f, across rms %.4f %.4f max %.4f; rigid drift error %.1e m "
                "(%ld checks); early releases %ld\n",
                released, std::sqrt(sa / n), amax, std::sqrt(scx / n), std::sqrt(scz / n), cmax, worst_rigid, rigid_checked,
                src.early_releases());
  ASSERT_GT(released, 300);
  EXPECT_GT(rigid_checked, 10000);
  EXPECT_LT(worst_rigid, 1e-12);
  EXPECT_LE(amax, 0.2 + 1e-12);
  EXPECT_NEAR(std::sqrt(sa / n), 0.0880, 0.01);  // N(0, 0.1) truncated at 2 sd: sd 0.0880
  EXPECT_LE(cmax, 1.0 + 1e-12);
  EXPECT_NEAR(std::sqrt(scx / n), 1 / std::sqrt(3.0), 0.05);
  EXPECT_NEAR(std::sqrt(scz / n), 1 / std::sqrt(3.0), 0.05);
  EXPECT_EQ(src.early_releases(), 0);  // the free stream never presses the hold
}

TEST(SlotSource, AStoppedStreamReleasesTheHold) {
  auto y = std::string(kSlot3dNoisy) +
           "walls:\n  - {type: plane, material: sand, point: [0, 0.225, 0], normal: [0, 1, 0]}\n";
  SlotCase c(y);
  auto& sim = c.sim;
  const auto& src = c.slot();
  const double worst_overlap = run_sampling_overlap(sim, 0.05);
  const double delivered = static_cast<double>(src.injected()) / src.expected(sim.time());
  if (sim.rank() == 0)
    std::printf("[slot 3-D hold, floor 15 mm below] t = %.3f s: delivered %.3f, early releases %ld, held %zu, worst overlap/R %.2e\n",
                sim.time(), delivered, src.early_releases(), src.held_particles(), worst_overlap);
  EXPECT_GT(src.early_releases(), 50);
  EXPECT_LT(delivered, 0.9);  // the gap below the slot is full: the stream backs up
  EXPECT_LT(worst_overlap, 0.05);
  EXPECT_LE(src.held_particles(), 2 * src.row_points(0).size());
}

// A 3-D stream asked for more than its layers can carry is refused, naming the key and the capacity.
TEST(SlotSource, ThreeDimensionalCapacityIsChecked) {
  const auto cfg = io::parse_case(replaced(kSlot3dNoisy, "packing_fraction: 0.6", "packing_fraction: 0.7"), "slot3.yaml");
  try {
    cases::SlotSource src(cfg.sources[0], cfg);
    FAIL() << "no error";
  } catch (const io::ConfigError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("source 'shot'"), std::string::npos) << what;
    EXPECT_NE(what.find("packing_fraction 0.7"), std::string::npos) << what;
    EXPECT_NE(what.find("carries (0.67"), std::string::npos) << what;  // 55 spheres per two layers of 2.83 mm
  }
}

// (3) Velocity noise (seed paper Section 5.4): along N(0, 0.1) truncated at +-0.2 m/s, across uniform in +-1 m/s.
TEST(SlotSource, NoiseStatistics) {
  const auto cfg = io::parse_case(
      replaced(kSlot2d, "    seed: 7", "    seed: 7\n    noise: {along_sd: 0.1, along_truncate: 0.2, across_max: 1.0}"),
      "slot.yaml");
  cases::SlotSource src(cfg.sources[0], cfg);
  const int n = 50000;
  const double t = 0.02, U = 8.0;
  double sa = 0, saa = 0, sc = 0, scc = 0, amax = 0, cmax = 0;
  for (int i = 0; i < n; ++i) {
    const Vec3 v = src.draw_velocity(src.rng(), t, 0.02);
    const double along = -v.y() - U, across = v.x();
    sa += along, saa += along * along, sc += across, scc += across * across;
    amax = std::max(amax, std::abs(along)), cmax = std::max(cmax, std::abs(across));
  }
  const double ma = sa / n, sda = std::sqrt(saa / n - ma * ma), mc = sc / n, sdc = std::sqrt(scc / n - mc * mc);
  // sd of N(0, s) truncated at +-c s: s sqrt(1 - 2 c phi(c) / (2 Phi(c) - 1)); c = 2.
  const double c = 2.0, phi = std::exp(-0.5 * c * c) / std::sqrt(2 * M_PI), Phi = 0.5 * std::erfc(-c / std::sqrt(2.0));
  const double sd_trunc = 0.1 * std::sqrt(1 - 2 * c * phi / (2 * Phi - 1));
  EXPECT_NEAR(sd_trunc, 0.0880, 5e-5);
  if (sim_rank0())
    std::printf(
        "[noise, n = %d] along mean %.5f sd %.5f (analytic %.5f) max %.4f; across mean %.5f sd %.5f (analytic %.5f) "
        "max %.4f\n",
        n, ma, sda, sd_trunc, amax, mc, sdc, 1 / std::sqrt(3.0), cmax);
  EXPECT_NEAR(ma, 0.0, 4 * sd_trunc / std::sqrt(n));
  EXPECT_NEAR(sda, sd_trunc, 1.5e-3);
  EXPECT_LE(amax, 0.2 + 1e-12);
  EXPECT_GT(amax, 0.19);
  EXPECT_NEAR(mc, 0.0, 4 * (1 / std::sqrt(3.0)) / std::sqrt(n));
  EXPECT_NEAR(sdc, 1 / std::sqrt(3.0), 5e-3);
  EXPECT_LE(cmax, 1.0);
  EXPECT_GT(cmax, 0.99);
  // 3-D: across noise along both transverse axes (x and z for a downward inflow through an x-z slot).
  {
    const char* y3 = R"(
dimension: 3
domain: {lo: [-0.03, 0.0, -0.02], hi: [0.03, 0.25, 0.02]}
time: {end: 0.02, dt: auto}
materials:
  sand: {youngs_modulus: 1.0e7, poisson_ratio: 0.3, density: 1720}
interactions:
  - {materials: [sand, sand], restitution: 0.3, friction: 0.5}
sources:
  - {type: slot, material: sand, radius: 0.0025, from: [-0.01, 0.24], to: [0.01, 0.24], depth: [-0.01, 0.01],
     direction: [0, -1, 0], speed: {times: [0], values: [5.0]}, packing_fraction: 0.4, count: 10,
     noise: {across_max: 1.0}}
)";
    const auto c3 = io::parse_case(y3, "slot3.yaml");
    cases::SlotSource s3(c3.sources[0], c3);
    double sx = 0, sz = 0, sy = 0;
    for (int i = 0; i < n; ++i) {
      const Vec3 v = s3.draw_velocity(s3.rng(), 0.0, 0.01);
      sx += v.x() * v.x(), sz += v.z() * v.z(), sy += (v.y() + 5.0) * (v.y() + 5.0);
    }
    EXPECT_NEAR(std::sqrt(sx / n), 1 / std::sqrt(3.0), 5e-3);
    EXPECT_NEAR(std::sqrt(sz / n), 1 / std::sqrt(3.0), 5e-3);
    EXPECT_NEAR(sy, 0.0, 1e-20);  // no along noise asked for
  }
  // Without noise (the default) the velocity is exactly U along the direction.
  const auto quiet = io::parse_case(kSlot2d, "slot.yaml");
  cases::SlotSource q(quiet.sources[0], quiet);
  const auto before = q.rng().state;
  const Vec3 v = q.draw_velocity(q.rng(), t, 0.01);
  EXPECT_EQ(v, Vec3(0, -U, 0));
  EXPECT_EQ(q.rng().state, before);  // no draws
}

// (4) The inflow profile across the slot has mean 1 (the mass flux stays phi U W).
TEST(SlotSource, ProfileMeanIsTheSpeed) {
  for (const std::string prof :
       {"{kind: flat}", "{kind: power, exponent: 2}", "{kind: power, exponent: 0.5}", "{kind: power, exponent: 7}"}) {
    SCOPED_TRACE(prof);
    const auto c = slot_config(replaced(kSlot2d, "    seed: 7", "    seed: 7\n    profile: " + prof));
    const int m = 200000;
    double sum = 0;
    for (int i = 0; i < m; ++i) sum += cases::profile_factor(c, (i + 0.5) / m);
    EXPECT_NEAR(sum / m, 1.0, 1e-6);
    EXPECT_NEAR(cases::profile_factor(c, 0.0), prof == "{kind: flat}" ? 1.0 : 0.0, 1e-15);
    cases::SlotSource src(c, io::parse_case(kSlot2d, "slot.yaml"));
    // No noise: u(s) = U f(s), and its mean over the slot is U(t).
    double mean = 0;
    for (int i = 0; i < m; ++i) mean += -src.draw_velocity(src.rng(), 0.02, 0.04 * (i + 0.5) / m).y();
    EXPECT_NEAR(mean / m, cases::speed_at(c.speed, 0.02), 1e-5);
  }
  const auto parab =
      slot_config(replaced(kSlot2d, "    seed: 7", "    seed: 7\n    profile: {kind: power, exponent: 2}"));
  EXPECT_NEAR(cases::profile_factor(parab, 0.5), 1.5, 1e-15);  // the parabola's centre: 3/2 of the mean
}

// The placement follows the profile: with a parabolic profile (and credit well below the lattice's
// capacity, ~1 particle per row) particles go nearer the centre than with a flat one: mean |2s/W - 1|
// about 0.38 on this lattice if the choice were exactly proportional to u(s), 0.5 if flat.
TEST(SlotSource, ProfileWeightsThePlacement) {
  const auto mean_offcentre = [](const std::string& prof) {
    std::string y = replaced(kSlot2d, "packing_fraction: 0.8", "packing_fraction: 0.15");
    y = replaced(y, "    seed: 7", "    seed: 7\n    profile: " + prof);
    const auto cfg = io::parse_case(y, "slot.yaml");
    engine::Simulation sim(cfg, MPI_COMM_WORLD);
    cases::StandardCaseHooks hooks(cfg);
    hooks.attach(sim);
    // Where each particle was placed (its first step; one rank holds it), before collisions move it.
    double sum = 0;
    std::size_t count = 0;
    GlobalId seen = -1;
    sim.add_hook([&](engine::Simulation& s) {
      const auto& p = s.particles();
      GlobalId top = seen;
      for (std::size_t i = 0; i < p.n_local; ++i)
        if (p.gid[i] > seen) {
          sum += std::abs(p.x[i].x()) / 0.02;
          ++count;
          top = std::max(top, p.gid[i]);
        }
      long long t = top;
      MPI_Allreduce(MPI_IN_PLACE, &t, 1, MPI_LONG_LONG, MPI_MAX, s.comm());
      seen = static_cast<GlobalId>(t);
    });
    while (sim.time() < 0.06) sim.step();
    double tot[2] = {sum, static_cast<double>(count)};
    MPI_Allreduce(MPI_IN_PLACE, tot, 2, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
    return std::make_pair(tot[0] / tot[1], static_cast<std::size_t>(tot[1]));
  };
  const auto [flat, nf] = mean_offcentre("{kind: flat}");
  const auto [parab, np] = mean_offcentre("{kind: power, exponent: 2}");
  if (sim_rank0())
    std::printf("[profile] mean |2s/W - 1| of placed particles: flat %.4f (%zu), parabola %.4f (%zu)\n", flat, nf,
                parab, np);
  EXPECT_LT(parab, flat - 0.05);
  EXPECT_EQ(nf, np);  // the profile leaves the rate alone
}

// (5) Radius distributions: sample moments against the closed forms.
TEST(SlotSource, RadiusDistributionMoments) {
  io::RadiusDistribution u{"uniform", 0.001, 0.003, 0, 0, {}, {}};
  EXPECT_NEAR(engine::radius_moment(u, 0, 1), 0.002, 1e-15);
  EXPECT_NEAR(engine::radius_moment(u, 0, 2), (1 + 3 + 9) / 3.0 * 1e-6, 1e-18);
  EXPECT_NEAR(engine::radius_moment(u, 0, 3), 0.004 * 10e-6 / 4, 1e-20);
  io::RadiusDistribution ln{"lognormal", 0.0006, 0.0018, 0.001, 0.3, {}, {}};
  // Truncated lognormal moments by quadrature over ln r (independent of the closed form).
  for (int k = 1; k <= 3; ++k) {
    const int m = 200000;
    const double a = std::log(ln.min), b = std::log(ln.max), mu = std::log(ln.median);
    double num = 0, den = 0;
    for (int i = 0; i < m; ++i) {
      const double y = a + (b - a) * (i + 0.5) / m;
      const double w = std::exp(-0.5 * std::pow((y - mu) / ln.sigma, 2));
      num += w * std::exp(k * y), den += w;
    }
    EXPECT_NEAR(engine::radius_moment(ln, 0, k) / (num / den), 1.0, 1e-8) << k;
  }
  for (const auto& d : {u, ln}) {
    SCOPED_TRACE(d.kind);
    SplitMix64 rng{42};
    const int n = 40000;
    double s1 = 0, s2 = 0, s3 = 0, lo = 1, hi = 0;
    for (int i = 0; i < n; ++i) {
      const double r = engine::draw_radius(rng, d, 0);
      s1 += r, s2 += r * r, s3 += r * r * r, lo = std::min(lo, r), hi = std::max(hi, r);
    }
    const double m1 = engine::radius_moment(d, 0, 1), m2 = engine::radius_moment(d, 0, 2);
    const double sd = std::sqrt(m2 - m1 * m1);
    if (sim_rank0())
      std::printf(
          "[PSD %s, n = %d] mean %.6e (analytic %.6e), <r^2> %.6e (%.6e), <r^3> %.6e (%.6e), range [%.3e, %.3e]\n",
          d.kind.c_str(), n, s1 / n, m1, s2 / n, m2, s3 / n, engine::radius_moment(d, 0, 3), lo, hi);
    EXPECT_NEAR(s1 / n, m1, 4 * sd / std::sqrt(n));
    EXPECT_NEAR(s2 / n / m2, 1.0, 0.01);
    EXPECT_NEAR(s3 / n / engine::radius_moment(d, 0, 3), 1.0, 0.015);
    EXPECT_GE(lo, d.min);
    EXPECT_LE(hi, d.max);
  }
  // A slot with a distribution: the rate uses the mean particle area; dt and the cutoff see min and max.
  const std::string y =
      replaced(kSlot2d, "radius: 0.0025", "radius_distribution: {kind: uniform, min: 0.001, max: 0.0025}");
  const auto cfg = io::parse_case(y, "slot.yaml");
  EXPECT_DOUBLE_EQ(cfg.sources[0].min_radius(), 0.001);
  EXPECT_DOUBLE_EQ(cfg.sources[0].max_radius(), 0.0025);
  cases::SlotSource src(cfg.sources[0], cfg);
  EXPECT_NEAR(src.mean_particle_measure(), M_PI * (0.001 * 0.001 + 0.001 * 0.0025 + 0.0025 * 0.0025) / 3, 1e-18);
  EXPECT_DOUBLE_EQ(src.lattice_radius(), 0.0025);
  const auto mono = io::parse_case(replaced(kSlot2d, "radius: 0.0025", "radius: 0.001"), "slot.yaml");
  engine::Simulation a(cfg, MPI_COMM_WORLD), b(mono, MPI_COMM_WORLD);
  EXPECT_DOUBLE_EQ(a.dt(), b.dt());  // the smallest radius sets the time step
  engine::Simulation run(cfg, MPI_COMM_WORLD);
  cases::StandardCaseHooks hooks(cfg);
  hooks.attach(run);
  while (run.time() < 0.005) run.step();
  double rmin = 1, rmax = 0;
  for (const auto& p : run.gather()) rmin = std::min(rmin, p.radius), rmax = std::max(rmax, p.radius);
  EXPECT_GT(hooks.slots()[0]->injected(), 20u);
  EXPECT_GE(rmin, 0.001);
  EXPECT_LE(rmax, 0.0025);
  EXPECT_LT(rmax - rmin, 0.0015 + 1e-12);
  EXPECT_GT(rmax - rmin, 0.0005);  // really drawn
}

// A line source with a radius distribution.
TEST(SlotSource, LineSourceRadiusDistribution) {
  const char* y = R"(
dimension: 2
domain: {lo: [0, 0], hi: [0.1, 0.1]}
time: {end: 0.2, dt: auto, collision_steps: 10}
materials:
  sand: {youngs_modulus: 1.0e7, poisson_ratio: 0.3, density: 1720}
interactions:
  - {materials: [sand, sand], restitution: 0.3, friction: 0.5}
sources:
  - {type: line, name: fill, material: sand, radius_distribution: {kind: lognormal, median: 0.0015, sigma: 0.2, min: 0.001, max: 0.002},
     from: [0.01, 0.09], to: [0.09, 0.09], points: 30, rate: 2000, velocity: [0, -1], count: 60, seed: 5}
neighbor: {max_radius: 0.002}
)";
  const auto cfg = io::parse_case(y, "line.yaml");
  engine::Simulation sim(cfg, MPI_COMM_WORLD);
  cases::StandardCaseHooks hooks(cfg);
  hooks.attach(sim);
  while (sim.time() < 0.04) sim.step();
  double rmin = 1, rmax = 0;
  for (const auto& p : sim.gather()) rmin = std::min(rmin, p.radius), rmax = std::max(rmax, p.radius);
  EXPECT_GT(hooks.sources()[0]->injected(), 30u);
  EXPECT_GE(rmin, 0.001);
  EXPECT_LE(rmax, 0.002);
  EXPECT_GT(rmax - rmin, 0.0003);
}

// (6) Same seed: identical particles; another seed: different ones.
TEST(SlotSource, SeedDeterminesTheStream) {
  const std::string noisy =
      replaced(kSlot2d, "    seed: 7", "    seed: 7\n    noise: {along_sd: 0.1, along_truncate: 0.2, across_max: 1.0}");
  const auto run = [](const std::string& y) {
    const auto cfg = io::parse_case(y, "slot.yaml");
    engine::Simulation sim(cfg, MPI_COMM_WORLD);
    cases::StandardCaseHooks hooks(cfg);
    hooks.attach(sim);
    while (sim.time() < 0.004) sim.step();
    return sim.gather();
  };
  const auto a = run(noisy), b = run(noisy), c = run(replaced(noisy, "seed: 7", "seed: 8"));
  ASSERT_GT(a.size(), 20u);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].x, b[i].x);
    EXPECT_EQ(a[i].v, b[i].v);
  }
  bool differ = a.size() != c.size();
  for (std::size_t i = 0; !differ && i < a.size(); ++i) differ = a[i].v != c[i].v;
  EXPECT_TRUE(differ);
}

// (7) Case-file errors name the key.
TEST(SlotSource, ConfigErrorsNameTheKey) {
  const auto message = [](const std::string& y) {
    try {
      io::parse_case(y, "slot.yaml");
    } catch (const io::ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  const auto has = [](const std::string& msg, const std::string& part) { return msg.find(part) != std::string::npos; };
  std::string m = message(replaced(kSlot2d, "radius: 0.0025",
                                   "radius: 0.0025\n    radius_distribution: {kind: uniform, min: 0.001, max: 0.002}"));
  EXPECT_TRUE(has(m, "sources.0.radius_distribution") && has(m, "not both")) << m;
  m = message(replaced(kSlot2d, "times: [0.0, 0.02, 0.04]", "times: [0.0, 0.04, 0.04]"));
  EXPECT_TRUE(has(m, "sources.0.speed.times") && has(m, "strictly increasing")) << m;
  m = message(replaced(kSlot2d, "values: [7.9, 8.0, 8.1]", "values: [7.9, -8.0, 8.1]"));
  EXPECT_TRUE(has(m, "sources.0.speed.values.1")) << m;
  m = message(replaced(kSlot2d, "values: [7.9, 8.0, 8.1]", "values: [7.9, 8.0]"));
  EXPECT_TRUE(has(m, "sources.0.speed.values")) << m;
  m = message(replaced(kSlot2d, "    seed: 7", "    seed: 7\n    noise: {along_sdd: 0.1}"));
  EXPECT_TRUE(has(m, "sources.0.noise.along_sdd") && has(m, "unknown key") && has(m, "along_sd")) << m;
  m = message(replaced(kSlot2d, "    seed: 7", "    seed: 7\n    nozzle: 3"));
  EXPECT_TRUE(has(m, "sources.0.nozzle") && has(m, "unknown key")) << m;
  m = message(replaced(kSlot2d, "    seed: 7", "    seed: 7\n    depth: [0, 0.1]"));
  EXPECT_TRUE(has(m, "sources.0.depth") && has(m, "3-D")) << m;
  m = message(replaced(kSlot2d, "direction: [0, -1]", "direction: [0, 0]"));
  EXPECT_TRUE(has(m, "sources.0.direction") && has(m, "zero")) << m;
  m = message(replaced(kSlot2d, "direction: [0, -1]", "direction: [1, 0]"));
  EXPECT_TRUE(has(m, "sources.0.direction")) << m;
  m = message(replaced(kSlot2d, "    end: 0.74\n", ""));
  EXPECT_TRUE(has(m, "'end'") && has(m, "'count'")) << m;
  m = message(replaced(kSlot2d, "packing_fraction: 0.8", "packing_fraction: 1.2"));
  EXPECT_TRUE(has(m, "sources.0.packing_fraction")) << m;
  m = message(replaced(kSlot2d, "    radius: 0.0025\n", ""));
  EXPECT_TRUE(has(m, "sources.0.radius") && has(m, "missing")) << m;
  m = message(replaced(kSlot2d, "radius: 0.0025",
                       "radius_distribution: {kind: lognormal, median: 0.001, sigma: 0.2, min: 0.002, max: 0.003}"));
  EXPECT_TRUE(has(m, "sources.0.radius_distribution.max")) << m;
  EXPECT_EQ(message(kSlot2d), "(no error)");
  const auto with_profile = [](const std::string& profile) {
    return replaced(kSlot2d, "    seed: 7", "    seed: 7\n    profile: " + profile);
  };
  m = message(with_profile("{kind: power}"));
  EXPECT_TRUE(has(m, "sources.0.profile") && has(m, "'exponent'") && has(m, "'peaking'")) << m;
  m = message(with_profile("{kind: power, exponent: 2, peaking: 0.5}"));
  EXPECT_TRUE(has(m, "sources.0.profile") && has(m, "not both")) << m;
  m = message(with_profile("{kind: power, peaking: -0.5}"));
  EXPECT_TRUE(has(m, "sources.0.profile.peaking")) << m;
  m = message(with_profile("{kind: power, peakingg: 0.5}"));
  EXPECT_TRUE(has(m, "sources.0.profile") && has(m, "peakingg")) << m;
  m = message(with_profile("{kind: flat, exponent: 2}"));
  EXPECT_TRUE(has(m, "sources.0.profile") && has(m, "kind: power")) << m;
  // peaking q = 1/n: 0.5 is the parabola (n = 2), 0 the flat profile.
  const auto peaked = io::parse_case(with_profile("{kind: power, peaking: 0.5}"), "p.yaml");
  EXPECT_EQ(peaked.sources[0].profile, "power");
  EXPECT_DOUBLE_EQ(peaked.sources[0].profile_exponent, 2.0);
  const auto flat = io::parse_case(with_profile("{kind: power, peaking: 0}"), "p.yaml");
  EXPECT_EQ(flat.sources[0].profile, "flat");
  // 3-D: depth is required; from/to are [x, y].
  std::string three = replaced(kSlot2d, "dimension: 2", "dimension: 3");
  three = replaced(three, "domain: {lo: [-0.05, 0.0], hi: [0.05, 0.52]}",
                   "domain: {lo: [-0.05, 0.0, -0.1], hi: [0.05, 0.52, 0.1]}");
  three = replaced(three, "gravity: [0, -9.81]", "gravity: [0, -9.81, 0]");
  three = replaced(three, "direction: [0, -1]", "direction: [0, -1, 0]");
  m = message(three);
  EXPECT_TRUE(has(m, "sources.0.depth") && has(m, "missing")) << m;
  EXPECT_EQ(message(replaced(three, "    seed: 7", "    seed: 7\n    depth: [-0.05, 0.05]")), "(no error)");
  m = message(replaced(three, "    seed: 7", "    seed: 7\n    depth: [0.05, -0.05]"));
  EXPECT_TRUE(has(m, "sources.0.depth")) << m;
}

// (8) A restart from a saved state continues the injection bitwise.
// with_pending: save in a step whose hook added particles (they join at the next rebuild, so the state
// must carry them); otherwise (3-D, whose layers come every ~800 steps and rarely in a rebuild's step)
// in the first step after 0.004 s, with layers held, and on for `steps` (3-D: long enough for layers to
// be placed and released after the restart).
void expect_continues_exactly(const std::string& y, bool with_pending = true, int steps = 600) {
  const auto cfg = io::parse_case(y, "slot.yaml");
  engine::Simulation a(cfg, MPI_COMM_WORLD);
  cases::StandardCaseHooks ha(cfg);
  ha.attach(a);
  while (a.time() < 0.004 ||
         (with_pending && (!a.rebuilt_this_step() || a.extra_state().count("source.shot.pending") == 0)))
    a.step();
  if (!with_pending) {
    ASSERT_GT(ha.slots()[0]->held_particles(), 0u);
  }
  const auto& sa_src = *ha.slots()[0];
  const std::size_t at_save = sa_src.injected();
  ASSERT_GT(at_save, 0u);
  const auto state = a.export_state();
  ASSERT_EQ(state.extra.at("source.shot").size(), 11u);
  engine::Simulation b(cfg, MPI_COMM_WORLD, state);
  cases::StandardCaseHooks hb(cfg);
  hb.attach(b);
  const auto& sb_src = *hb.slots()[0];
  EXPECT_EQ(sb_src.injected(), at_save);
  EXPECT_EQ(sb_src.rows(), sa_src.rows());
  for (int k = 0; k < steps; ++k) {
    a.step();
    b.step();
  }
  EXPECT_GT(sa_src.injected(), at_save);
  EXPECT_EQ(sa_src.injected(), sb_src.injected());
  EXPECT_EQ(sa_src.deficit(), sb_src.deficit());
  EXPECT_EQ(a.extra_state().at("source.shot"), b.extra_state().at("source.shot"));
  EXPECT_EQ(a.extra_state().count("source.shot.held"), b.extra_state().count("source.shot.held"));
  if (a.extra_state().count("source.shot.held")) {
    EXPECT_EQ(a.extra_state().at("source.shot.held"), b.extra_state().at("source.shot.held"));
  }
  const auto pa = a.gather(), pb = b.gather();
  ASSERT_EQ(pa.size(), pb.size());
  for (std::size_t i = 0; i < pa.size(); ++i) {
    ASSERT_EQ(pa[i].id, pb[i].id);
    EXPECT_EQ(pa[i].x, pb[i].x) << "id " << pa[i].id;
    EXPECT_EQ(pa[i].v, pb[i].v) << "id " << pa[i].id;
  }
}

TEST(SlotSource, ContinuesExactlyFromSavedState) {
  const std::string y = replaced(kSlot2d, "    seed: 7",
                                 "    seed: 7\n    noise: {along_sd: 0.1, along_truncate: 0.2, across_max: 1.0}") +
                        "deterministic: true\n";
  expect_continues_exactly(y);
  // 3-D with the hold, whose state includes the held layers
  expect_continues_exactly(std::string(kSlot3dNoisy) + "deterministic: true\n", false, 2500);
  // parked rows (a distribution), whose state includes the radius waiting for a position
  expect_continues_exactly(replaced(y, "radius: 0.0025", "radius_distribution: {kind: lognormal, median: 0.0025, sigma: 0.3, min: 0.00125, max: 0.005}"));
}

// 2-D slot with a size distribution (parked rows): the stream delivers its rate, and the radii delivered
// follow the distribution (a lattice of the largest radius, or skipping blocked points, would not).
TEST(SlotSource, DistributionIsDeliveredAtItsRateAndSizes) {
  const std::string y = replaced(replaced(replaced(kSlot2d, "radius: 0.0025",
                                                   "radius_distribution: {kind: lognormal, median: 0.002, sigma: 0.3, min: 0.001, max: 0.004}"),
                                          "packing_fraction: 0.8", "packing_fraction: 0.55"),
                                 "    seed: 7", "    seed: 7\n    noise: {along_sd: 0.1, along_truncate: 0.2, across_max: 1.0}");
  const auto cfg = io::parse_case(y, "slot.yaml");
  engine::Simulation run(cfg, MPI_COMM_WORLD);
  cases::StandardCaseHooks hooks(cfg);
  hooks.attach(run);
  while (run.time() < 0.04) run.step();
  const auto& src = *hooks.slots()[0];
  const auto ps = run.gather();
  double s2 = 0, s4 = 0;
  for (const auto& p : ps) s2 += p.radius * p.radius, s4 += std::pow(p.radius, 4);
  const double n = static_cast<double>(ps.size()), m2 = s2 / n, sd2 = std::sqrt(s4 / n - m2 * m2);
  const double expect_m2 = engine::radius_moment(cfg.sources[0].radius_distribution, 0, 2);
  if (sim_rank0())
    std::printf("[parked slot] injected %zu of %.1f expected (deficit %zu); <r^2> %.4e against %.4e (se %.1e)\n", src.injected(),
                src.expected(run.time()), src.deficit(), m2, expect_m2, sd2 / std::sqrt(n));
  EXPECT_GT(n, 300);
  EXPECT_GE(static_cast<double>(src.injected()), 0.97 * src.expected(run.time()));
  EXPECT_NEAR(m2, expect_m2, 4 * sd2 / std::sqrt(n));
}

}  // namespace

namespace {

using namespace sandshot;

// The line source too: a state saved in a step whose round added particles (they join at the next
// rebuild) restores them from "source.<name>.pending", so the restart matches the uninterrupted run.
TEST(LineSource, ContinuesExactlyFromARoundStep) {
  const char* y = R"(
dimension: 2
domain: {lo: [0, 0], hi: [0.1, 0.1]}
time: {end: 0.2, dt: auto, collision_steps: 10}
materials:
  sand: {youngs_modulus: 1.0e7, poisson_ratio: 0.3, density: 1720}
interactions:
  - {materials: [sand, sand], restitution: 0.3, friction: 0.5}
walls:
  - {type: box, name: container, lo: [0, 0], hi: [0.1, 0.1], material: sand}
sources:
  - {type: line, name: fill, material: sand, radius: 0.002, from: [0.01, 0.09], to: [0.09, 0.09], points: 30,
     rate: 2000, velocity: [0, -1], count: 150, seed: 5}
neighbor: {max_radius: 0.002}
deterministic: true
)";
  const auto cfg = io::parse_case(y, "line.yaml");
  engine::Simulation a(cfg, MPI_COMM_WORLD);
  cases::StandardCaseHooks ha(cfg);
  ha.attach(a);
  // Rounds rarely fall on a rebuild step: ask for a rebuild every step until one does (deterministic
  // mode sums forces in id order, so the rebuild schedule does not change the run).
  for (long k = 0; a.time() < 0.01 || !a.rebuilt_this_step() || a.extra_state().count("source.fill.pending") == 0;
       ++k) {
    ASSERT_LT(k, 20000) << "no round on a rebuild step";
    if (a.time() >= 0.01) a.request_rebuild();
    a.step();
  }
  const std::size_t at_save = ha.injected();
  ASSERT_LT(at_save, 150u);
  engine::Simulation b(cfg, MPI_COMM_WORLD, a.export_state());
  cases::StandardCaseHooks hb(cfg);
  hb.attach(b);
  for (int k = 0; k < 1500; ++k) {
    a.step();
    b.step();
  }
  EXPECT_GT(ha.injected(), at_save);
  EXPECT_EQ(ha.injected(), hb.injected());
  const auto pa = a.gather(), pb = b.gather();
  ASSERT_EQ(pa.size(), pb.size());
  for (std::size_t i = 0; i < pa.size(); ++i) {
    ASSERT_EQ(pa[i].id, pb[i].id);
    EXPECT_EQ(pa[i].x, pb[i].x) << "id " << pa[i].id;
  }
}

}  // namespace
