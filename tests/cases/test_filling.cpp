// Filling-time probes in a running simulation (src/cases/filling.cpp): the event time of one falling
// particle against free fall (analytic within one step), threshold events and their robust variant,
// the fill-fraction time series, a front captured at its event, the after_event stop through
// run_case (observables.json), and an exact continuation from a saved state.
#include <sandshot/cases/standard_hooks.hpp>
#include <sandshot/engine/run.hpp>
#include <sandshot/engine/simulation.hpp>
#include <sandshot/io/config.hpp>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <mpi.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

namespace {

using namespace sandshot;

constexpr double kPi = 3.14159265358979323846;

// One disc (R = 2 mm) falling from y = 0.4 m from rest; dt = 1e-4 s (velocity Verlet is exact for a
// constant force: y_n = y0 - g (n dt)^2 / 2).
const std::string kFall = R"(
dimension: 2
domain: {lo: [0, 0], hi: [0.1, 0.5]}
time: {end: 0.25, dt: 1.0e-4, force_dt: true}
materials:
  sand: {youngs_modulus: 1.0e7, poisson_ratio: 0.3, density: 2500}
interactions:
  - {materials: [sand, sand], restitution: 0.5, friction: 0.5}
particles:
  - {type: list, material: sand, radius: 0.002, positions: [[0.05, 0.4]]}
output: {thermo_every: 100000, final_state: false}
probes:
  regions:
    cavity: {lo: [0.0, 0.0], hi: [0.1, 0.3]}
    slot: {lo: [0.04, 0.2], hi: [0.06, 0.21]}
  filling:
    sample_every: 0.01
    packing_reference: 0.5
    robust_fraction: 0.1
    robust_hold: 0.002
    events:
      t_cav: {region: cavity}
      t_slot: {region: slot, fill_fraction: 0.1}
  flow_front:
    at: [t_cav, 0.05]
    bin_width: 0.02
    cell_height: 0.01
)";

constexpr double kG = 9.81, kY0 = 0.4, kDt = 1e-4;
double fall_time(double y) { return std::sqrt(2 * (kY0 - y) / kG); }

TEST(FillingCase, FallingParticleEventTimes) {
  const auto cfg = io::parse_case(kFall, "fall.yaml");
  engine::Simulation sim(cfg, MPI_COMM_WORLD);
  cases::StandardCaseHooks hooks(cfg);
  hooks.attach(sim);
  sim.run_steps(sim.total_steps());
  const auto* f = hooks.filling();
  ASSERT_NE(f, nullptr);
  // First particle (centre) inside: the first step with y < 0.3 (regions are half-open [lo, hi)).
  const double t_cav = f->fired_at("t_cav"), ta = fall_time(0.3);
  EXPECT_GE(t_cav, ta - 1e-12);
  EXPECT_LT(t_cav, ta + kDt + 1e-12);
  // One disc is 8.4e-4 of the cavity when full: its robust variant never fires.
  EXPECT_TRUE(std::isnan(f->fired_at("t_cav_robust")));
  // Threshold event: one disc is fill fraction pi R^2 / (1e-4 m^2) / 0.5 = 0.126 >= 0.1 of the slot.
  const double t_slot = f->fired_at("t_slot"), ts = fall_time(0.21);
  EXPECT_GE(t_slot, ts - 1e-12);
  EXPECT_LT(t_slot, ts + kDt + 1e-12);
  // It stays in the slot for ~5 ms > robust_hold = 2 ms: the robust time is the start of that stretch.
  EXPECT_DOUBLE_EQ(f->fired_at("t_slot_robust"), t_slot);
  // Time series: every 0.01 s from 0 to 0.25 s.
  const auto& t = f->sample_times();
  ASSERT_EQ(t.size(), 26u);
  const double one = kPi * 0.002 * 0.002 / (0.1 * 0.3) / 0.5;
  for (std::size_t k = 0; k < t.size(); ++k) {
    EXPECT_NEAR(t[k], 0.01 * static_cast<double>(k), 1e-12);
    EXPECT_NEAR(f->fill_series(0)[k], t[k] >= t_cav ? one : 0.0, 1e-15) << "t = " << t[k];
  }
  // The front at t_cav was measured at that step; at 0.05 s at the step of that time.
  EXPECT_DOUBLE_EQ(f->front_time(0), t_cav);
  EXPECT_NEAR(f->front_time(1), 0.05, 1e-12);
  ASSERT_EQ(f->front(0).height.size(), 5u);
  for (double h : f->front(0).height) EXPECT_EQ(h, 0.0);  // one disc is no deposit: the front is the floor
  EXPECT_TRUE(std::isnan(f->fired_at("t_other")));
}

TEST(FillingCase, ThreeDimensionalRegionSpansTheDomainDepth) {
  // The same fall in 3-D: the region's volume is its x-y area times the domain's z extent (0.04 m).
  std::string text = kFall;
  text.replace(text.find("dimension: 2"), 12, "dimension: 3");
  text.replace(text.find("{lo: [0, 0], hi: [0.1, 0.5]}"), 28, "{lo: [0, 0, 0], hi: [0.1, 0.5, 0.04]}");
  text.replace(text.find("[[0.05, 0.4]]"), 13, "[[0.05, 0.4, 0.013]]");
  const auto cfg = io::parse_case(text, "fall3d.yaml");
  engine::Simulation sim(cfg, MPI_COMM_WORLD);
  cases::StandardCaseHooks hooks(cfg);
  hooks.attach(sim);
  sim.run_steps(sim.total_steps());
  const auto* f = hooks.filling();
  const double ta = fall_time(0.3);
  EXPECT_GE(f->fired_at("t_cav"), ta - 1e-12);
  EXPECT_LT(f->fired_at("t_cav"), ta + kDt + 1e-12);
  const double one = 4.0 / 3.0 * kPi * std::pow(0.002, 3) / (0.1 * 0.3 * 0.04) / 0.5;
  EXPECT_NEAR(f->fill_series(0).back(), one, 1e-15);
  // A sphere in the slot (1e-4 m^2 x 0.04 m) is 0.0017 of it: the threshold event never fires.
  EXPECT_TRUE(std::isnan(f->fired_at("t_slot")));
}

// A scalar of observables.json; null (an event that never fired) is NaN.
double json_value(const nlohmann::json& obs, const std::string& name) {
  const auto& v = obs.at(name).at("value");
  return v.is_null() ? std::nan("") : v.get<double>();
}

TEST(FillingCase, StopAfterEventWritesObservables) {
  int ranks = 1, rank = 0;
  MPI_Comm_size(MPI_COMM_WORLD, &ranks);
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  const auto cfg = io::parse_case(kFall + "stop: {after_event: {event: t_cav, delay: 0.02}}\n", "fall.yaml");
  engine::RunOptions opt;
  opt.quiet = true;
  opt.out_dir = (std::filesystem::temp_directory_path() / ("sandshot-filling-test-" + std::to_string(ranks))).string();
  const auto summary = engine::run_case(cfg, opt, MPI_COMM_WORLD);
  const double ta = fall_time(0.3);
  // Stopped at the first step at or after t_cav + delay.
  const long expected = static_cast<long>(std::ceil((ta + 0.02) / kDt - 1e-6));
  EXPECT_NEAR(static_cast<double>(summary.steps), static_cast<double>(expected), 1.0);
  if (rank == 0) {
    std::ifstream in(opt.out_dir + "/observables.json");
    const auto json = nlohmann::json::parse(in);
    const double t_cav = json_value(json, "t_cav");
    EXPECT_GE(t_cav, ta - 1e-12);
    EXPECT_LT(t_cav, ta + kDt + 1e-12);
    EXPECT_NEAR(json_value(json, "time"), t_cav + 0.02, kDt + 1e-12);
    EXPECT_TRUE(std::isnan(json_value(json, "t_cav_robust"))) << json;
    EXPECT_EQ(json.at("fill_cavity").at("t").at(0).get<double>(), 0.0) << json;
    EXPECT_EQ(json.at("fill_cavity").at("t").size(), json.at("fill_cavity").at("value").size()) << json;
    EXPECT_EQ(json.at("fill_cavity").at("unit"), "1");
    EXPECT_TRUE(json.at("fill_cavity").at("std").is_null());
    EXPECT_FALSE(json.at("fill_slot").at("t").empty()) << json;
    EXPECT_NEAR(json.at("front_t_cav").at("x").at(0).get<double>(), 0.01, 1e-15) << json;
    EXPECT_FALSE(json.at("front_0.05").at("x").empty()) << json;
    EXPECT_NEAR(json_value(json, "front_t_cav_time"), t_cav, 1e-15);
    // t_slot (y = 0.21) comes after the stop: unfired, null.
    EXPECT_TRUE(std::isnan(json_value(json, "t_slot"))) << json;
  }
  MPI_Barrier(MPI_COMM_WORLD);
  if (rank == 0) std::filesystem::remove_all(opt.out_dir);
}

TEST(FillingCase, SavedStateContinuesExactly) {
  // Several discs so that events fire on both sides of the saved step.
  std::string text = kFall;
  text.replace(text.find("positions: [[0.05, 0.4]]"), 24,
               "positions: [[0.01, 0.4], [0.03, 0.35], [0.05, 0.32], [0.07, 0.25], [0.09, 0.45]]");
  const auto cfg = io::parse_case(text, "fall.yaml");
  engine::Simulation a(cfg, MPI_COMM_WORLD);
  cases::StandardCaseHooks ha(cfg);
  ha.attach(a);
  a.run_steps(900);
  a.request_rebuild();
  a.step();
  ASSERT_TRUE(a.rebuilt_this_step());
  auto state = a.export_state();
  ASSERT_TRUE(state.extra.count("probe.filling"));
  ASSERT_TRUE(state.extra.count("probe.filling.series"));
  ASSERT_TRUE(state.extra.count("probe.front.0.05"));  // captured before the save
  engine::Simulation b(cfg, MPI_COMM_WORLD, std::move(state));
  cases::StandardCaseHooks hb(cfg);
  hb.attach(b);
  const long rest = a.total_steps() - a.step_count();
  a.run_steps(rest);
  b.run_steps(rest);
  EXPECT_EQ(ha.filling()->json(), hb.filling()->json());
  EXPECT_TRUE(std::isfinite(hb.filling()->fired_at("t_slot")));
  EXPECT_EQ(hb.filling()->sample_times().size(), 26u);
}

}  // namespace
