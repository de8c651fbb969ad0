// The effects in the engine (cases/README.md, "Effects"):
//  - air drag: a sphere (3-D) or disc (2-D) released at rest in a uniform upward or downward gas flow
//    reaches the terminal slip velocity v_t of m g = F_drag(v_t) (v_t by bisection here) within 0.5 %;
//    without gravity it relaxes to the gas velocity along the solution of m dv/dt = F_drag(u - v)
//    integrated here with RK4 (2-D discs get the sphere's drag per unit mass, so both follow the same ODE);
//  - liquid bridges: a pair that starts apart at half the rupture gap, with a neighbour skin smaller
//    than that gap, feels F0 / 2 at once and closes (so the cutoff and ghost layer cover the range);
//    beyond rupture or with bridge_range 0 nothing acts; a sphere below a ceiling at half the rupture
//    gap rises into contact when F0 / 2 > m g and falls when F0 / 2 < m g.
//  - front and back walls (the 3-D catalogue's front_back_walls, applied with its own --set lines to the
//    3-D mini chamber): a sphere pressed on the front wall by gravity along -z and launched along x slides
//    with v = v0 - mu g t (mu the effect's parameter) until it rolls; frictionless walls leave v0;
//  - a size distribution (the 2-D catalogue's size_distribution on chamber_2d_mini): its lines swap the
//    slot's radius for the lognormal at the parameter, and the radii injected follow it (delivery at the
//    rate and the sizes: test_sources.cpp SlotSource.DistributionIsDeliveredAtItsRateAndSizes).
// (Particle-wall JKR pull-off and rolling resistance at walls: test_cohesion_energy.cpp
// Cohesion.SphereUnderCeilingStaysOrFalls, test_rolling_sliding.cpp RollingSliding.*StoppedByRollingResistance.)
#include "sim_helpers.hpp"

#include <sandshot/cases/sources.hpp>
#include <sandshot/cases/standard_hooks.hpp>
#include <sandshot/diagnose/diagnose.hpp>
#include <sandshot/effects/air_drag.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

using sandshot::Vec3;
using sandshot::testing::make_sim;
using sandshot::testing::state_of;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kG = 9.81;
constexpr double kRhoGas = 1.2, kMu = 1.8e-5;

std::string num(double x) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", x);
  return buf;
}

std::string vec(int dim, double x, double y) { return "[" + num(x) + ", " + num(y) + (dim == 2 ? "]" : ", 0]"); }

// One particle of radius r at the origin in a 5 cm x- and y-periodic box, uniform gas velocity (ux, uy).
std::string drag_case(int dim, double r, double ux, double uy, double gravity, double dt) {
  const std::string lo = dim == 2 ? "[-0.025, -0.025]" : "[-0.025, -0.025, -0.025]";
  const std::string hi = dim == 2 ? "[0.025, 0.025]" : "[0.025, 0.025, 0.025]";
  const std::string per = dim == 2 ? "[true, true]" : "[true, true, false]";
  return "dimension: " + std::to_string(dim) + "\n"
         "domain: {lo: " + lo + ", hi: " + hi + ", periodic: " + per + "}\n"
         "time: {steps: 1, dt: " + num(dt) + ", force_dt: true}\n"
         "gravity: " + vec(dim, 0, -gravity) + "\n"
         "materials:\n"
         "  sand: {youngs_modulus: 1.0e7, poisson_ratio: 0.3, density: 2600}\n"
         "interactions:\n"
         "  - {materials: [sand, sand], restitution: 0.5, friction: 0.5}\n"
         "effects:\n"
         "  air_drag:\n"
         "    gas: {density: " + num(kRhoGas) + ", viscosity: " + num(kMu) + "}\n"
         "    law: di_felice\n"
         "    porosity: 1.0\n"
         "    field: {kind: uniform, velocity: " + vec(dim, ux, uy) + "}\n"
         "neighbor: {skin: 0.005}\n"  // a coarse grid: the lone particle moves up to 0.7 mm per step
         "particles:\n"
         "  - {type: list, material: sand, radius: " + num(r) + ", positions: [" + vec(dim, 0, 0) + "]}\n";
}

double sphere_drag(double w, double r) {
  return sandshot::effects::di_felice_force(Vec3(w, 0, 0), r, 1.0, kRhoGas, kMu).x();
}

void check_terminal(int dim, double uy) {
  const double r = 2.5e-4, rho = 2600;
  const double weight = 4.0 / 3.0 * kPi * rho * r * r * r * kG;  // the sphere's; the disc's 1.5x with 1.5x drag
  double lo = 0, hi = 100;
  for (int k = 0; k < 200; ++k) {
    const double mid = 0.5 * (lo + hi);
    (sphere_drag(mid, r) < weight ? lo : hi) = mid;
  }
  const double v_t = 0.5 * (lo + hi);
  auto sim = make_sim(drag_case(dim, r, 0.0, uy, kG, 1e-4));
  sim.run_steps(30000);  // 3 s, ~8 relaxation times v_t / g
  const auto s = state_of(sim, 0);
  const double slip = uy - s.v.y();
  std::printf("[AirDrag %dD terminal] gas %+.1f m/s: slip %.6f m/s, v_t (bisection) %.6f m/s, rel. error %.2e\n", dim, uy, slip, v_t,
              slip / v_t - 1);
  EXPECT_NEAR(slip, v_t, 0.005 * v_t);
  EXPECT_NEAR(s.v.x(), 0.0, 1e-12);
}

void check_relaxation(int dim) {
  const double r = 1.0e-4, rho = 2600;
  const double m = 4.0 / 3.0 * kPi * rho * r * r * r;  // sphere ODE: the disc's factor 1.5 cancels
  const Vec3 u = dim == 2 ? Vec3(3, -1, 0) : Vec3(3, -1, 0);
  auto rhs = [&](const Vec3& v) {
    return Vec3(sandshot::effects::di_felice_force(u - v, r, 1.0, kRhoGas, kMu) / m);
  };
  const double dt = 1e-4;
  auto sim = make_sim(drag_case(dim, r, u.x(), u.y(), 0.0, dt));
  Vec3 v_ref = Vec3::Zero();
  double worst = 0;
  for (int n = 1; n <= 40000; ++n) {  // 4 s ~ 12 Stokes times (rho d^2 / (18 mu) = 0.32 s)
    // RK4 reference with 10 substeps per step.
    for (int k = 0; k < 10; ++k) {
      const double h = dt / 10;
      const Vec3 k1 = rhs(v_ref), k2 = rhs(v_ref + 0.5 * h * k1), k3 = rhs(v_ref + 0.5 * h * k2), k4 = rhs(v_ref + h * k3);
      v_ref += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
    }
    sim.step();
    if (n % 100 == 0) worst = std::max(worst, (sim.particles().v[0] - v_ref).norm() / u.norm());
  }
  const Vec3 v = state_of(sim, 0).v;
  std::printf("[AirDrag %dD relaxation] v after 4 s (%.6f, %.6f), gas (%.1f, %.1f); max |v - v_RK4| / |u| = %.2e\n", dim, v.x(), v.y(),
              u.x(), u.y(), worst);
  EXPECT_LT((v - u).norm(), 1e-4 * u.norm());
  // Velocity Verlet evaluates the drag with v(n+1/2): first order in dt / tau (3e-4 here).
  EXPECT_LT(worst, 2e-3);
}

}  // namespace

TEST(AirDrag, SphereReachesTerminalVelocityInUpwardFlow) { check_terminal(3, 1.0); }
TEST(AirDrag, SphereReachesTerminalVelocityInDownwardFlow) { check_terminal(3, -5.0); }
TEST(AirDrag, DiscReachesTheSphereTerminalVelocity) { check_terminal(2, -5.0); }
TEST(AirDrag, SphereRelaxesToTheGasVelocity) { check_relaxation(3); }
TEST(AirDrag, DiscRelaxesToTheGasVelocity) { check_relaxation(2); }

TEST(AirDrag, BodyForceHookAddsToForcePhase) {
  // A user body force: constant +2 m g upwards cancels gravity twice: the particle accelerates at +g.
  auto sim = make_sim(drag_case(3, 2.5e-4, 0, 0, kG, 1e-4));
  const double m = sim.particles().mass[0];
  sim.add_body_force([m](sandshot::ParticleStore& p, std::size_t n, double) {
    for (std::size_t i = 0; i < n; ++i) p.force[i] += Vec3(0, 2 * m * kG, 0);
  });
  sim.run_steps(10);  // 1 ms: drag (v ~ 1e-2 m/s) is ~1e-3 of the weight
  EXPECT_NEAR(state_of(sim, 0).v.y(), kG * 1e-3, 2e-3 * kG * 1e-3);
}

// ---------------------------------------------------------------------------------------------
// Liquid bridges.
namespace {

constexpr double kR = 1e-3, kRho = 2500, kE = 1e7;

// Two equal spheres on the x axis, centres at +-(R + gap / 2), no gravity; skin 1e-5 m (< the gaps used).
sandshot::engine::Simulation bridge_pair(double gap, double w, double range) {
  const double x = kR + 0.5 * gap;
  return make_sim(
      "dimension: 3\n"
      // x longest, 8 blocks of 2.25 mm (>= the 2.21 mm cutoff): a block edge at x = 0 between the two, so that
      // the slab partition at 2 ranks puts one on each rank.
      "domain: {lo: [-0.009, -0.004, -0.004], hi: [0.009, 0.004, 0.004]}\n"
      "time: {steps: 1, max_impact_speed: 0.1}\n"
      "gravity: [0, 0, 0]\n"
      "materials:\n"
      "  sand: {youngs_modulus: " + num(kE) + ", poisson_ratio: 0.3, density: " + num(kRho) + "}\n"
      "interactions:\n"
      "  - {materials: [sand, sand], restitution: 0.5, friction: 0.5, cohesion_energy: " + num(w) + ", bridge_range: " + num(range) + "}\n"
      "neighbor: {skin: 1.0e-5}\n"
      "particles:\n"
      "  - {type: list, material: sand, radius: " + num(kR) + ", positions: [[" + num(-x) + ", 0, 0], [" + num(x) + ", 0, 0]]}\n");
}

}  // namespace

TEST(LiquidBridge, PairAtHalfTheRuptureGapAttractsAndCloses) {
  const double w = 0.1, range = 0.2;
  const double s_r = range * 0.5 * kR;  // R_eq = R / 2: 1e-4 m
  const double f0 = 1.5 * kPi * w * kR;
  auto sim = bridge_pair(0.5 * s_r, w, range);
  EXPECT_GE(sim.interaction_range(), s_r);
  // At 2 ranks (ctest physics_bridge_np2) each rank owns one: the partner is a ghost.
  if (sim.ranks() == 2) {
    EXPECT_EQ(sim.particles().n_local, 1u);
  }
  // Force at construction: F0 / 2 towards the partner.
  const auto a = state_of(sim, 0), b = state_of(sim, 1);
  std::printf("[LiquidBridge pair] gap 0.5 s_r = %.2e m, skin %.1e m: force on 0 = %.6e N (F0/2 = %.6e N)\n", 0.5 * s_r, sim.skin(), a.force.x(),
              0.5 * f0);
  EXPECT_NEAR(a.force.x(), 0.5 * f0, 1e-9 * f0);
  EXPECT_NEAR(b.force.x(), -0.5 * f0, 1e-9 * f0);
  // Closing time from rest under the linear law ~ sqrt(2 gap m / F0) ~ 1 ms; run 10 ms.
  bool touched = false;
  for (int k = 0; k < 100 && !touched; ++k) {
    sim.run_steps(static_cast<long>(std::ceil(1e-4 / sim.dt())));
    touched = sim.contacts() > 0;
  }
  EXPECT_TRUE(touched) << "the bridged pair never came into contact";
}

TEST(LiquidBridge, NothingActsBeyondRuptureOrWithoutRange) {
  const double w = 0.1, range = 0.2, s_r = range * 0.5 * kR;
  {
    auto sim = bridge_pair(1.2 * s_r, w, range);
    EXPECT_EQ(state_of(sim, 0).force, Vec3::Zero());
    sim.run_steps(200);
    EXPECT_EQ(state_of(sim, 0).v, Vec3::Zero());
  }
  {
    auto sim = bridge_pair(0.5 * s_r, w, 0.0);
    EXPECT_EQ(sim.interaction_range(), 0.0);
    EXPECT_EQ(state_of(sim, 0).force, Vec3::Zero());
  }
}

namespace {

// Sphere below a ceiling (y = 0.05, rigid) at gap 0.5 s_r, s_r = range R (wall R_eq = R), gravity -g;
// W so that F0 = ratio m g. Returns the final gap (m) after 0.05 s (< 0: in contact).
double hang_below_ceiling(double ratio) {
  const double range = 0.1, s_r = range * kR;
  const double m = 4.0 / 3.0 * kPi * kRho * kR * kR * kR;
  const double w = ratio * m * kG / (1.5 * kPi * kR);
  const double y0 = 0.05 - kR - 0.5 * s_r;
  auto sim = make_sim(
      "dimension: 3\n"
      "domain: {lo: [-0.005, 0.03, -0.005], hi: [0.005, 0.052, 0.005]}\n"  // small: the grid is rebuilt often
      "time: {steps: 1, max_impact_speed: 0.1}\n"
      "gravity: [0, -9.81, 0]\n"
      "materials:\n"
      "  ball: {youngs_modulus: " + num(kE) + ", poisson_ratio: 0.3, density: " + num(kRho) + "}\n"
      "  rigid: {youngs_modulus: 1e16, poisson_ratio: 0.3, density: 7800}\n"
      "interactions:\n"
      "  - {materials: [ball, ball], restitution: 0.5, friction: 0.5}\n"
      "  - {materials: [ball, rigid], restitution: 0.5, friction: 0.5, cohesion_energy: " + num(w) + ", bridge_range: " + num(range) + "}\n"
      "walls:\n"
      "  - {type: plane, point: [0, 0.05, 0], normal: [0, -1, 0], material: rigid}\n"
      "neighbor: {skin: 1.0e-5}\n"
      "particles:\n"
      "  - {type: list, material: ball, radius: " + num(kR) + ", positions: [[0, " + num(y0) + ", 0]]}\n");
  // At construction: F = F0 / 2 - m g upwards.
  EXPECT_NEAR(state_of(sim, 0).force.y(), (0.5 * ratio - 1) * m * kG, 1e-9 * m * kG);
  sim.run_steps(static_cast<long>(std::ceil(0.05 / sim.dt())));
  return 0.05 - kR - state_of(sim, 0).x.y();
}

}  // namespace

TEST(LiquidBridge, SphereBelowCeilingRisesOrFalls) {
  const double rises = hang_below_ceiling(4.0), falls = hang_below_ceiling(1.5);  // F(s_r / 2) = 2 m g, 0.75 m g
  std::printf("[LiquidBridge wall] F0 = 4 m g: final gap %.3e m; F0 = 1.5 m g: final gap %.3e m (s_r = %.1e m)\n", rises, falls, 0.1 * kR);
  EXPECT_LT(rises, 0.0);        // in contact (held by the pull-off 4 m g)
  EXPECT_GT(falls, 10 * kR);    // free fall over 0.05 s: 12 mm
}

namespace {
const sandshot::diagnose::EffectSpec& catalogue_effect(const sandshot::diagnose::Catalogue& catalogue, const std::string& name) {
  for (const auto& e : catalogue.effects)
    if (e.name == name) return e;
  throw std::runtime_error(catalogue.file + " has no effect " + name);
}

// x velocity after t of a sphere (R = 2 mm) launched at 1 m/s along x while resting on the front wall of
// the case made by the catalogue's effect at friction mu (gravity along -z).
struct FrontWallSlide {
  double v = 0;
  int walls = 0;
  bool z_periodic = true;
};
FrontWallSlide slide_on_front_wall(const std::string& case_name, const std::string& catalogue_name, const std::string& effect,
                                   double mu, double t) {
  const std::string dir = std::string(SANDSHOT_SOURCE_DIR) + "/cases/disamatic/";
  const auto catalogue = sandshot::diagnose::load_catalogue(dir + catalogue_name);
  std::vector<sandshot::io::Override> sets;
  for (const auto& s : sandshot::diagnose::effect_sets(catalogue_effect(catalogue, effect), mu))
    sets.push_back(sandshot::io::parse_override(s));
  for (const char* s : {"sources=[]", "gravity=[0, 0, -9.82]", "time.end=1",
                        "particles=[{type: list, material: sand, radius: 0.002, positions: [[0.03, 0.06, 0.002]], velocities: [[1, 0, 0]]}]"})
    sets.push_back(sandshot::io::parse_override(s));
  auto config = sandshot::io::load_case(dir + case_name, sets);
  FrontWallSlide out;
  out.walls = static_cast<int>(config.walls.size());
  out.z_periodic = config.domain.periodic[2];
  sandshot::engine::Simulation sim(std::move(config), MPI_COMM_WORLD);
  sim.run_steps(static_cast<long>(std::ceil(t / sim.dt())));
  out.v = state_of(sim, 0).v.x();
  return out;
}

// The periodic mini's front_back_walls, and the 3-D test bed's side_wall_friction (its walls are in the case).
void expect_coulomb_slide(const std::string& case_name, const std::string& catalogue_name, const std::string& effect) {
  constexpr double kWallFriction = 0.3, kT = 0.05, kGz = 9.82;  // rolling starts at 2 v0 / (7 mu g) = 0.097 s
  const auto rough = slide_on_front_wall(case_name, catalogue_name, effect, kWallFriction, kT);
  const auto smooth = slide_on_front_wall(case_name, catalogue_name, effect, 0.0, kT);
  std::printf("[FrontBackWalls] %s %s mu %.2f: v(%.3f s) = %.5f m/s (Coulomb %.5f); mu 0: %.6f\n", case_name.c_str(),
              effect.c_str(), kWallFriction, kT, rough.v, 1.0 - kWallFriction * kGz * kT, smooth.v);
  EXPECT_EQ(rough.walls, 19);  // the chamber's 17 and the two planes
  EXPECT_FALSE(rough.z_periodic);
  EXPECT_NEAR(rough.v, 1.0 - kWallFriction * kGz * kT, 1e-3);  // measured: 0.85270 against 0.85270
  EXPECT_NEAR(smooth.v, 1.0, 1e-6);
}
}  // namespace

TEST(FrontBackWalls, SphereSlidesWithTheEffectsFriction) {
  expect_coulomb_slide("chamber_3d_mini.yaml", "effects_3d_mini.yaml", "front_back_walls");
}

TEST(FrontBackWalls, TestBedsSideWallFrictionIsCoulomb) {
  expect_coulomb_slide("chamber_3d_bed.yaml", "effects_3d_bed.yaml", "side_wall_friction");
}

TEST(SizeDistribution, CatalogueLinesGiveTheLognormalAndItsRadii) {
  const std::string dir = std::string(SANDSHOT_SOURCE_DIR) + "/cases/disamatic/";
  const auto catalogue = sandshot::diagnose::load_catalogue(dir + "effects_mini.yaml");
  const auto& effect = catalogue_effect(catalogue, "size_distribution");
  for (double sigma : {0.0, 0.3}) {
    std::vector<sandshot::io::Override> sets;
    for (const auto& s : sandshot::diagnose::effect_sets(effect, sigma)) sets.push_back(sandshot::io::parse_override(s));
    sets.push_back(sandshot::io::parse_override("time.end=0.03"));
    auto config = sandshot::io::load_case(dir + "chamber_2d_mini.yaml", sets);
    const auto& d = config.sources[0].radius_distribution;
    EXPECT_EQ(d.kind, "lognormal");
    EXPECT_DOUBLE_EQ(d.sigma, sigma);
    EXPECT_DOUBLE_EQ(d.median, 0.002);
    sandshot::engine::Simulation sim(config, MPI_COMM_WORLD);
    sandshot::cases::StandardCaseHooks hooks(config);
    hooks.attach(sim);
    while (sim.time() < 0.03) sim.step();
    double lo = 1, hi = 0;
    for (const auto& p : sim.gather()) lo = std::min(lo, p.radius), hi = std::max(hi, p.radius);
    std::printf("[SizeDistribution] sigma %.1f: %zu injected, radii %.4e .. %.4e m\n", sigma, hooks.slots()[0]->injected(), lo, hi);
    EXPECT_GT(hooks.slots()[0]->injected(), 50u);
    if (sigma == 0) {
      EXPECT_DOUBLE_EQ(lo, 0.002);
      EXPECT_DOUBLE_EQ(hi, 0.002);
    } else {
      EXPECT_LT(lo, 0.002 * std::exp(-0.3));  // beyond one sd on both sides: really drawn
      EXPECT_GT(hi, 0.002 * std::exp(0.3));
      EXPECT_GE(lo, 0.001);
      EXPECT_LE(hi, 0.004);
    }
  }
}
