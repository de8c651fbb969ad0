// The sand-pile case (cases/sand_pile/): the geometry as intended, the `sources:`/`probes:`/`stop:`
// keys, the line injector (rate, no overlaps, exact continuation from a saved state), the pile
// probe's saved state (both formats), and the small 2-D pile end to end: exact particle accounting,
// the lid opening at its time, the pile coming to rest, and h_p within a band of a stored reference.
#include <sandshot/cases/probes.hpp>
#include <sandshot/cases/standard_hooks.hpp>
#include <sandshot/engine/simulation.hpp>
#include <sandshot/io/config.hpp>

#include <gtest/gtest.h>
#include <mpi.h>

#include <cmath>
#include <string>

#include "sim_helpers.hpp"

namespace {

using namespace sandshot;

const std::string kSmall = std::string(SANDSHOT_SOURCE_DIR) + "/cases/sand_pile/sand_pile_2d_small.yaml";

const geometry::Wall& wall_named(const engine::Simulation& sim, const std::string& name) {
  for (const auto& w : sim.walls().walls())
    if (w.name == name) return w;
  throw std::runtime_error("no wall " + name);
}

TEST(SandPileCase, GeometryLoadsAsIntended) {
  for (const char* file : {"sand_pile_2d.yaml", "sand_pile_2d_fast.yaml", "sand_pile_2d_small.yaml"}) {
    SCOPED_TRACE(file);
    const auto cfg = io::load_case(std::string(SANDSHOT_SOURCE_DIR) + "/cases/sand_pile/" + file);
    engine::Simulation sim(cfg, MPI_COMM_WORLD);
    ASSERT_EQ(sim.walls().size(), 5u);
    // Table plane at y = 0, normal up.
    const auto& table = wall_named(sim, "table");
    ASSERT_EQ(table.primitives.size(), 1u);
    EXPECT_EQ(table.primitives[0].kind, geometry::PrimitiveKind::plane);
    EXPECT_DOUBLE_EQ(table.primitives[0].vertices[0].y(), 0.0);
    EXPECT_DOUBLE_EQ(table.primitives[0].normal.y(), 1.0);
    // Box: closed outline of 8 segments: 7 mm walls and bottom, inside 120 mm, outside 134 mm, 82 mm high.
    const auto& box = wall_named(sim, "box");
    ASSERT_EQ(box.primitives.size(), 8u);
    double xmin = 1, xmax = -1, ymax = -1, floor = 1;
    for (const auto& p : box.primitives)
      for (const auto& v : p.vertices) {
        xmin = std::min(xmin, v.x()), xmax = std::max(xmax, v.x()), ymax = std::max(ymax, v.y());
        if (std::abs(v.x()) < 0.0605 && v.y() > 0) floor = std::min(floor, v.y());
      }
    EXPECT_NEAR(xmax - xmin, 0.134, 1e-12);
    EXPECT_NEAR(ymax, 0.082, 1e-12);
    EXPECT_NEAR(floor, 0.007, 1e-12);
    EXPECT_NEAR(cfg.probes.pile.box_hi.x() - cfg.probes.pile.box_lo.x(), 0.120, 1e-12);
    EXPECT_NEAR(cfg.probes.pile.box_hi.y(), 0.082, 1e-12);  // rim
    // Hopper: 40 mm orifice 169 mm above the rim, 180 mm wide 150 mm higher.
    const auto& left = wall_named(sim, "hopper_left").primitives.at(0).vertices;
    const auto& right = wall_named(sim, "hopper_right").primitives.at(0).vertices;
    EXPECT_NEAR(right[0].x() - left[0].x(), 0.040, 1e-12);
    EXPECT_NEAR(left[0].y() - 0.082, 0.169, 1e-12);
    EXPECT_NEAR(right[1].x() - left[1].x(), 0.180, 1e-12);
    EXPECT_NEAR(left[1].y() - left[0].y(), 0.150, 1e-12);
    // Lid closes the orifice and goes at its time.
    const auto& lid = wall_named(sim, "lid");
    EXPECT_NEAR(lid.primitives.at(0).vertices[0].y(), 0.251, 1e-12);
    EXPECT_TRUE(std::isfinite(lid.remove_at));
    ASSERT_EQ(cfg.sources.size(), 1u);
    EXPECT_TRUE(cfg.probes.pile.enabled);
    EXPECT_TRUE(cfg.stop.at_rest.enabled);
  }
  // The paper's material in the full file; only E differs in the fast one.
  const auto full = io::load_case(std::string(SANDSHOT_SOURCE_DIR) + "/cases/sand_pile/sand_pile_2d.yaml");
  const auto fast = io::load_case(std::string(SANDSHOT_SOURCE_DIR) + "/cases/sand_pile/sand_pile_2d_fast.yaml");
  EXPECT_DOUBLE_EQ(full.materials[0].material.youngs_modulus, 1.7e10);
  EXPECT_DOUBLE_EQ(fast.materials[0].material.youngs_modulus, 1.0e8);
  EXPECT_DOUBLE_EQ(full.materials[0].material.density, 1720);
  EXPECT_EQ(full.sources[0].points, 100);
  EXPECT_DOUBLE_EQ(full.sources[0].radius, 0.001);
}

const char* kTiny = R"(
dimension: 2
domain: {lo: [0, 0], hi: [0.1, 0.1]}
time: {end: 0.2, dt: auto, collision_steps: 10}
materials:
  sand: {youngs_modulus: 1.0e7, poisson_ratio: 0.3, density: 1720}
interactions:
  - {materials: [sand, sand], restitution: 0.3, friction: 0.5}
walls:
  - {type: box, name: container, lo: [0, 0], hi: [0.1, 0.1], material: sand}
particles:
  - {type: list, material: sand, radius: 0.002, positions: [[0.05, 0.002]]}
sources:
  - {type: line, name: fill, material: sand, radius: 0.002, from: [0.01, 0.09], to: [0.09, 0.09], points: 30,
     rate: 2000, velocity: [0, -1], count: 150, seed: 5}
neighbor: {max_radius: 0.002}
)";

TEST(SandPileCase, SourceKeysAreValidated) {
  const auto bad = [](const std::string& find, const std::string& repl) {
    std::string y = kTiny;
    y.replace(y.find(find), find.size(), repl);
    return y;
  };
  EXPECT_THROW(io::parse_case(bad("rate: 2000", "rat: 2000"), "t.yaml"), io::ConfigError);
  try {
    io::parse_case(bad("rate: 2000", "rate: 2000, colour: red"), "t.yaml");
    FAIL();
  } catch (const io::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("sources.0.colour"), std::string::npos) << e.what();
  }
  // A source radius beyond the neighbour cutoff (initial particles and neighbor.max_radius: 2 mm).
  EXPECT_THROW(io::parse_case(bad("radius: 0.002, from", "radius: 0.003, from"), "t.yaml"), io::ConfigError);
  EXPECT_THROW(io::parse_case(bad("material: sand, radius: 0.002, from", "material: rock, radius: 0.002, from"), "t.yaml"),
               io::ConfigError);
  EXPECT_THROW(io::parse_case(std::string(kTiny) + "probes: {pile: {box: {lo: [0, 0], hi: [0.1, 0.05]}, bin: 1}}\n", "t.yaml"),
               io::ConfigError);
  EXPECT_THROW(io::parse_case(std::string(kTiny) + "stop: {at_rest: {after: 0.1}}\n", "t.yaml"), io::ConfigError);
  const auto ok = io::parse_case(std::string(kTiny) + "stop: {at_rest: {after: 0.1, energy_per_particle: 1e-9}}\n", "t.yaml");
  EXPECT_TRUE(ok.stop.at_rest.enabled);
  EXPECT_DOUBLE_EQ(ok.stop.at_rest.hold, 0.05);
}

TEST(SandPileCase, LineSourceInjectsAtRateWithoutOverlap) {
  const auto cfg = io::parse_case(kTiny, "tiny.yaml");
  engine::Simulation sim(cfg, MPI_COMM_WORLD);
  cases::StandardCaseHooks hooks(cfg);
  hooks.attach(sim);
  const auto& src = *hooks.sources().at(0);
  EXPECT_NEAR(src.interval(), 2.2 * 0.002 / 1.0, 1e-15);
  double worst = 0;
  while (sim.time() < 0.05) {
    sim.step();
    worst = std::max(worst, sim.max_overlap_ratio());
  }
  // Mean rate: floor(rate t) + 1 by the last round, never ahead of it.
  const double t = sim.time();
  EXPECT_LE(static_cast<double>(src.injected()), std::floor(2000 * t) + 1);
  EXPECT_GE(static_cast<double>(src.injected()), 2000 * t - 30);
  EXPECT_LT(worst, 0.05);  // injected into free points only
  while (!src.finished() && sim.time() < 0.2) sim.step();
  sim.step();
  EXPECT_TRUE(src.finished());
  EXPECT_EQ(src.injected(), 150u);
  EXPECT_EQ(sim.global_count() + sim.lost() + sim.removed(), 151u);
}

TEST(SandPileCase, LineSourceContinuesExactlyFromSavedState) {
  const auto cfg = io::parse_case(std::string(kTiny) + "deterministic: true\n", "tiny.yaml");
  engine::Simulation a(cfg, MPI_COMM_WORLD);
  cases::StandardCaseHooks ha(cfg);
  ha.attach(a);
  while (a.time() < 0.03 || !a.rebuilt_this_step()) a.step();
  const std::size_t at_save = ha.injected();
  ASSERT_GT(at_save, 0u);
  ASSERT_LT(at_save, 150u);
  engine::Simulation b(cfg, MPI_COMM_WORLD, a.export_state());
  cases::StandardCaseHooks hb(cfg);
  hb.attach(b);  // restores the injector from b.extra_state()
  EXPECT_EQ(hb.injected(), at_save);
  for (int k = 0; k < 3000; ++k) {
    a.step();
    b.step();
  }
  EXPECT_EQ(ha.injected(), hb.injected());
  EXPECT_GT(ha.injected(), at_save);
  const auto sa = a.gather(), sb = b.gather();
  ASSERT_EQ(sa.size(), sb.size());
  for (std::size_t i = 0; i < sa.size(); ++i) {
    ASSERT_EQ(sa[i].id, sb[i].id);
    EXPECT_EQ(sa[i].x, sb[i].x) << "id " << sa[i].id;
  }
}

// A sphere resting on the table and spinning about the contact normal: the contact law has no twisting
// resistance (relative slip at a point contact is zero for a spin along its normal), so the spin is kept
// exactly, while the settling dies out. This is what held the 3-D fast pile above a total-energy threshold
// (spheres hanging from one cohesive contact, spinning at ~250 rad/s). `energy: translational` comes to
// rest there, `total` never does.
TEST(SandPileCase, AtRestCanLeaveOutAnUndampedSpin) {
  const std::string base = R"(
dimension: 3
domain: {lo: [0, -0.005, 0], hi: [0.02, 0.02, 0.02]}
time: {end: 0.25, dt: auto, collision_steps: 10}
materials:
  sand: {youngs_modulus: 1.0e7, poisson_ratio: 0.3, density: 1720}
interactions:
  - {materials: [sand, sand], restitution: 0.3, friction: 0.5, rolling_friction: 0.3, cohesion_energy: 0.3}
walls:
  - {type: plane, name: table, point: [0, 0, 0], normal: [0, 1, 0], material: sand}
particles:
  - {type: list, material: sand, radius: 0.001, positions: [[0.01, 0.001, 0.01]]}
neighbor: {max_radius: 0.001}
)";
  const double spin = 100;  // rad/s about y, the table's normal; 0.5 I w^2 = 1.4e-8 J
  for (const char* energy : {"translational", "total"}) {
    SCOPED_TRACE(energy);
    const auto cfg = io::parse_case(base + "stop: {at_rest: {after: 0.02, energy_per_particle: 1.0e-12, hold: 0.02, every: 10, energy: " +
                                        energy + "}}\n",
                                    "spin.yaml");
    EXPECT_EQ(cfg.stop.at_rest.translational_only, std::string(energy) == "translational");
    engine::Simulation first(cfg, MPI_COMM_WORLD);
    auto state = first.export_state();
    for (std::size_t i = 0; i < state.particles.n_local; ++i) state.particles.omega[i] = Vec3(0, spin, 0);
    engine::Simulation sim(cfg, MPI_COMM_WORLD, state);
    cases::StandardCaseHooks hooks(cfg);
    hooks.attach(sim);
    bool done = false;
    while (!done && sim.step_count() < sim.total_steps()) {
      sim.step();
      done = hooks.done(sim);
    }
    const auto p = sim.gather();
    ASSERT_EQ(p.size(), 1u);
    EXPECT_NEAR(p[0].omega.y(), spin, 1e-9 * spin);  // kept
    EXPECT_LT(p[0].omega.x() * p[0].omega.x() + p[0].omega.z() * p[0].omega.z(), 1e-18);
    EXPECT_LT(sim.translational_kinetic_energy(), 1.0e-12);  // the settling is over either way
    EXPECT_NEAR(sim.kinetic_energy() - sim.translational_kinetic_energy(), 0.5 * 0.4 * p[0].mass * 1e-6 * spin * spin, 1e-3 * 1.4e-8);
    if (std::string(energy) == "translational") {
      EXPECT_TRUE(done);
      EXPECT_GE(hooks.at_rest()->reached_at(), 0.04 - 1e-12);  // after + hold at the earliest
    } else {
      EXPECT_FALSE(done);
      EXPECT_TRUE(std::isnan(hooks.at_rest()->reached_at()));
    }
  }
  // A misspelt choice names the key and the choices.
  try {
    io::parse_case(base + "stop: {at_rest: {energy_per_particle: 1.0e-12, energy: rotational}}\n", "spin.yaml");
    ADD_FAILURE() << "no error";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("energy"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("translational"), std::string::npos) << e.what();
  }
}

// A restart carries the probe's largest overlap and its time through the saved state, and reads a state
// saved before the time was kept (the maximum alone): the maximum survives, its time is unknown (NaN).
// A later, larger overlap then replaces both.
TEST(SandPileCase, PileProbeRestoresItsLargestOverlapFromBothStateFormats) {
  const auto cfg = io::parse_case(std::string(kTiny) +
                                      "probes: {pile: {box: {lo: [0.01, 0.0], hi: [0.09, 0.05]}, bin_width: 0.01,"
                                      " profile_range: [0.01, 0.09], rest_speed: 0.05, overlap_every: 10}}\n",
                                  "tiny.yaml");
  engine::Simulation a(cfg, MPI_COMM_WORLD);
  cases::StandardCaseHooks ha(cfg);
  ha.attach(a);
  while (a.time() < 0.12) a.step();  // the injected discs land on the floor and on each other
  const double max_a = ha.pile()->max_overlap_ratio(), time_a = ha.pile()->max_overlap_time();
  ASSERT_GT(max_a, 0.0);
  ASSERT_GT(time_a, 0.0);
  ASSERT_LE(time_a, a.time());
  {  // the current format, as a checkpoint restores it
    engine::Simulation b(cfg, MPI_COMM_WORLD, a.export_state());
    cases::StandardCaseHooks hb(cfg);
    hb.attach(b);
    EXPECT_EQ(hb.pile()->max_overlap_ratio(), max_a);
    EXPECT_EQ(hb.pile()->max_overlap_time(), time_a);
  }
  // The older one-value format, with a maximum no later sample reaches...
  auto old_state = a.export_state();
  old_state.extra["probe.pile"] = {0.9};
  {
    engine::Simulation b(cfg, MPI_COMM_WORLD, old_state);
    cases::StandardCaseHooks hb(cfg);
    hb.attach(b);
    EXPECT_EQ(hb.pile()->max_overlap_ratio(), 0.9);
    EXPECT_TRUE(std::isnan(hb.pile()->max_overlap_time()));
    for (int k = 0; k < 20; ++k) b.step();
    EXPECT_EQ(hb.pile()->max_overlap_ratio(), 0.9);
    EXPECT_TRUE(std::isnan(hb.pile()->max_overlap_time()));
    const auto& saved = b.extra_state().at("probe.pile");  // written back in the current format
    ASSERT_EQ(saved.size(), 2u);
    EXPECT_EQ(saved[0], 0.9);
    EXPECT_TRUE(std::isnan(saved[1]));
  }
  // ...and with one the next sample exceeds: the maximum and its time are replaced.
  old_state.extra["probe.pile"] = {1e-12};
  engine::Simulation b(cfg, MPI_COMM_WORLD, old_state);
  cases::StandardCaseHooks hb(cfg);
  hb.attach(b);
  for (int k = 0; k < 20; ++k) b.step();
  EXPECT_GT(hb.pile()->max_overlap_ratio(), 1e-12);
  EXPECT_GT(hb.pile()->max_overlap_time(), a.time());
}

// Reference h_p of sand_pile_2d_small.yaml, measured with `sandshot run` on this case with
// --set stop.at_rest.hold=0.3 (six times the case's hold: the same run, left longer at rest): seed 11
// (the case's) gave h_p = 37.0 mm (at rest at t = 2.07 s), seed 12 gave 39.5 mm, and an earlier version
// of the case (lid at 0.50 s instead of 0.45 s) 46.6 mm. h_p is the top of the single highest resting
// disc of a rough pile, so it moves by about a diameter (5 mm) between equivalent runs: the band is
// +-10 mm (two diameters) around 38 mm.
constexpr double kRefHp = 0.038;
constexpr double kBand = 0.010;

// The pile measure on hand-made states: a normal pile (h_p above the rim, some sand left on the hopper's
// sides) and an arched one (the box holds a thin layer below its rim while the sand sits above the box).
TEST(SandPileCase, MeasureFlagsAnArchedDischarge) {
  io::PileProbeConfig c;
  c.enabled = true;
  c.box_lo = Vec3(-0.06, 0.007, 0);
  c.box_hi = Vec3(0.06, 0.082, 0);
  c.count_top = 0.2;
  const auto grain = [](double x, double y) {
    engine::ParticleState p;
    p.x = Vec3(x, y, 0);
    p.v = p.omega = p.force = p.torque = Vec3::Zero();  // at rest
    p.radius = 0.001;
    p.mass = 1e-5;
    return p;
  };
  std::vector<engine::ParticleState> pile = {grain(0, 0.090), grain(0.01, 0.085), grain(0.03, 0.05), grain(0.1, 0.3)};
  const auto m = cases::measure_pile(pile, c);
  EXPECT_NEAR(m.h_p, 0.090 + 0.001 - 0.082, 1e-12);
  EXPECT_NEAR(m.mass_above_box, 1e-5, 1e-18);
  EXPECT_FALSE(m.arched);
  // A quarter of the mass left above the box: the pile formed, but part of the sand hung up.
  EXPECT_TRUE(m.hung_up);
  c.hang_up_fraction = 0.3;
  EXPECT_FALSE(cases::measure_pile(pile, c).hung_up);
  c.hang_up_fraction = 0.01;
  std::vector<engine::ParticleState> arch = {grain(0, 0.010), grain(0.02, 0.012), grain(0, 0.26), grain(0.01, 0.27)};
  const auto a = cases::measure_pile(arch, c);
  EXPECT_LT(a.h_p, 0);
  EXPECT_NEAR(a.mass_above_box, 2e-5, 1e-18);
  EXPECT_TRUE(a.arched);
  EXPECT_TRUE(a.hung_up);  // an arch leaves sand above the box
  // an empty box below a full hopper is arched too (no resting grain in the box: h_p NaN)
  EXPECT_TRUE(cases::measure_pile({grain(0, 0.26)}, c).arched);
  // and a box that is merely low with nothing left above is not (the sand ran out)
  EXPECT_FALSE(cases::measure_pile({grain(0, 0.010)}, c).arched);
  EXPECT_FALSE(cases::measure_pile({grain(0, 0.010)}, c).hung_up);
}

TEST(SandPileCase, SmallPileFillsOpensAndComesToRest) {
  const auto cfg = io::load_case(kSmall);
  engine::Simulation sim(cfg, MPI_COMM_WORLD);
  cases::StandardCaseHooks hooks(cfg);
  hooks.attach(sim);
  const double lid_time = wall_named(sim, "lid").remove_at;
  const long total = sim.total_steps();
  bool done = false;
  std::size_t below_orifice_before = 0, below_orifice_after = 0;
  const auto below_orifice = [&] {  // particles below the lid line (collective)
    std::size_t n = 0;
    for (const auto& p : sim.gather())
      if (p.x.y() < 0.251) ++n;
    return n;
  };
  bool checked_before = false, checked_after = false;
  // The probe's largest overlap and its time, sampled here independently on the probe's steps.
  const long overlap_every = cfg.probes.pile.overlap_every;
  ASSERT_GT(overlap_every, 0);
  double own_max_overlap = 0, own_max_overlap_time = -1;
  while (sim.step_count() < total) {
    sim.step();
    if (sim.step_count() % overlap_every == 0) {
      const double o = sim.max_overlap_ratio();
      if (o > own_max_overlap) {
        own_max_overlap = o;
        own_max_overlap_time = sim.time();
      }
    }
    if (!checked_before && sim.time() >= lid_time - 2 * sim.dt()) {
      EXPECT_TRUE(wall_named(sim, "lid").active(sim.time()));
      EXPECT_TRUE(hooks.sources_finished());  // filled before the lid opens
      below_orifice_before = below_orifice();
      checked_before = true;
    }
    if (!checked_after && sim.time() >= lid_time + 0.1) {
      EXPECT_FALSE(wall_named(sim, "lid").active(sim.time()));
      below_orifice_after = below_orifice();
      checked_after = true;
    }
    if (hooks.done(sim)) {
      done = true;
      break;
    }
  }
  EXPECT_TRUE(checked_before && checked_after);
  EXPECT_EQ(below_orifice_before, 0u);  // the lid held everything
  EXPECT_GT(below_orifice_after, 10u);  // and the sand runs once it is gone (32 in the reference run)
  ASSERT_TRUE(done) << "not at rest by t = " << sim.time();
  ASSERT_NE(hooks.at_rest(), nullptr);
  EXPECT_GT(hooks.at_rest()->reached_at(), lid_time);
  // Exact accounting: initial + injected = in the box + outside + removed + lost.
  const auto m = hooks.pile()->measure(sim);
  EXPECT_EQ(hooks.injected(), cfg.sources[0].count);
  EXPECT_EQ(hooks.initial_particles() + hooks.injected(), m.particles_in_box + m.particles_outside + sim.removed() + sim.lost());
  EXPECT_EQ(m.particles_in_box + m.particles_outside, sim.global_count());
  EXPECT_GT(m.particles_in_box, 300u);
  // The pile stands above the rim, near the reference.
  EXPECT_NEAR(m.h_p, kRefHp, kBand);
  EXPECT_LT(hooks.pile()->max_overlap_ratio(), 0.05);
  EXPECT_EQ(hooks.pile()->max_overlap_ratio(), own_max_overlap);
  EXPECT_GT(own_max_overlap, 0.0);
  EXPECT_EQ(hooks.pile()->max_overlap_time(), own_max_overlap_time);
  const io::Json json = hooks.observables_json(sim);
  EXPECT_EQ(json.at("h_p").at("value").get<double>(), m.h_p);
  EXPECT_EQ(json.at("pile_profile").at("x").size(), m.profile_x.size());
  EXPECT_EQ(json.at("max_overlap_time").at("value").get<double>(), own_max_overlap_time);
  // Everything left the hopper: no hang-up.
  EXPECT_FALSE(m.hung_up);
  EXPECT_EQ(json.at("pile_hung_up").at("value"), 0);
}

// A hung-up pile: with particle-wall cohesion at 1 J/m^2 about 4 % of the sand stays stuck in the hopper
// (mass_above_box 0.0035 kg of 0.088 kg at the case's end, t = 3 s, in `sandshot run` with these settings;
// not flagged without the cohesion, at rest at 2.0 s), while a pile forms in the box: flagged hung up, not
// arched. At 1.3 s the hopper is still draining (h_p < 0, flagged arched), so the run goes to the end.
TEST(SandPileCase, HungUpPileIsFlagged) {
  const auto cfg = io::load_case(kSmall, {io::parse_override("interactions.1.cohesion_energy=1.0")});
  engine::Simulation sim(cfg, MPI_COMM_WORLD);
  cases::StandardCaseHooks hooks(cfg);
  hooks.attach(sim);
  while (sim.step_count() < sim.total_steps() && !hooks.done(sim)) sim.step();
  const auto m = hooks.pile()->measure(sim);
  EXPECT_GT(m.mass_above_box, 0.02 * (m.mass_in_box + m.mass_outside));
  EXPECT_TRUE(m.hung_up);
  EXPECT_FALSE(m.arched);
  EXPECT_GT(m.h_p, 0.0);
  EXPECT_EQ(hooks.observables_json(sim).at("pile_hung_up").at("value"), 1);
}

}  // namespace
