// Constant pull-off cohesion (1.5 pi R_min W while in contact): a sphere hanging under a ceiling plane stays
// when m g < 1.5 pi R W and falls when m g > 1.5 pi R W (bracket at +-2 %); a small sphere hanging under a
// large one (itself held by a strongly cohesive ceiling) likewise with the pair pull-off 1.5 pi R_min W.
#include "sim_helpers.hpp"

#include <sandshot/core/random.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

using sandshot::testing::make_sim;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kG = 9.81;

std::string num(double x) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", x);
  return buf;
}

const double kR = 0.005, kRho = 2500, kE = 1e7;  // soft, so dt = 2e-5 s is stable
double sphere_mass(double r, double rho) { return 4.0 / 3.0 * kPi * rho * r * r * r; }

// W such that the pull-off equals ratio x m g.
double w_for(double ratio, double m, double r_min) { return ratio * m * kG / (1.5 * kPi * r_min); }

// Returns the drop of the hanging sphere (m) after 0.2 s.
double hang_under_ceiling(double ratio) {
  const double m = sphere_mass(kR, kRho);
  const double w = w_for(ratio, m, kR);
  const double y0 = 0.05 - kR + 1e-6 * kR;  // touching the ceiling at y = 0.05 with a tiny overlap (Hertz << m g)
  auto sim = make_sim(
      "dimension: 3\n"
      "domain: {lo: [-0.05, -0.2, -0.05], hi: [0.05, 0.06, 0.05]}\n"
      "time: {steps: 1, dt: 2e-5, max_impact_speed: 0.1}\n"
      "gravity: [0, -9.81, 0]\n"
      "materials:\n"
      "  ball: {youngs_modulus: " + num(kE) + ", poisson_ratio: 0.3, density: " + num(kRho) + "}\n"
      "  rigid: {youngs_modulus: 1e16, poisson_ratio: 0.3, density: 7800}\n"
      "interactions:\n"
      "  - {materials: [ball, ball], restitution: 0.5, friction: 0.5}\n"
      "  - {materials: [ball, rigid], restitution: 0.5, friction: 0.5, cohesion_energy: " + num(w) + "}\n"
      "walls:\n"
      "  - {type: plane, point: [0, 0.05, 0], normal: [0, -1, 0], material: rigid}\n"
      "particles:\n"
      "  - {type: list, material: ball, radius: " + num(kR) + ", positions: [[0, " + num(y0) + ", 0]]}\n");
  sim.run_steps(10000);
  return y0 - sim.particles().x[0][1];
}

// A small sphere (r) hanging under a large one (4 r, held by the ceiling with 20 x the weight of both); returns
// the growth of the gap between their centres after 0.2 s. List particles may not overlap, so both start
// apart and are moved into their contacts after construction, each at its static equilibrium overlap
// (Hertz = pull-off - load, or a 1e-6 R touch where the pull-off is below the load), at rest.
double hang_under_sphere(double ratio) {
  const double r = kR, big = 4 * kR;
  const double m = sphere_mass(r, kRho), mb = sphere_mass(big, kRho);
  const double w_pair = w_for(ratio, m, r);
  const double w_wall = w_for(20.0, mb + m, big);
  const double nu = 0.3;
  // Ceiling (rigid, E = 1e16): E* = E / (1 - nu^2) to 1e-9; pair: E* = E / (2 (1 - nu^2)), R* = 4 r / 5.
  const double k_wall = 4.0 / 3.0 * kE / (1 - nu * nu) * std::sqrt(big);
  const double k_pair = 4.0 / 3.0 * kE / (2 * (1 - nu * nu)) * std::sqrt(0.8 * r);
  const double d_wall = std::pow(19.0 * (mb + m) * kG / k_wall, 2.0 / 3.0);
  const double load = 1.5 * kPi * r * w_pair - m * kG;  // net pull the pair's Hertz force balances
  const double d_pair = load > 0 ? std::pow(load / k_pair, 2.0 / 3.0) : 1e-6 * r;
  const double yb = 0.05 - big + d_wall;
  const double ys = yb - big - r + d_pair;
  auto sim = make_sim(
      "dimension: 3\n"
      "domain: {lo: [-0.05, -0.2, -0.05], hi: [0.05, 0.06, 0.05]}\n"
      "time: {steps: 1, dt: 2e-5, max_impact_speed: 0.1}\n"
      "gravity: [0, -9.81, 0]\n"
      "materials:\n"
      "  small: {youngs_modulus: " + num(kE) + ", poisson_ratio: 0.3, density: " + num(kRho) + "}\n"
      "  big: {youngs_modulus: " + num(kE) + ", poisson_ratio: 0.3, density: " + num(kRho) + "}\n"
      "  rigid: {youngs_modulus: 1e16, poisson_ratio: 0.3, density: 7800}\n"
      "interactions:\n"
      "  - {materials: [small, small], restitution: 0.5, friction: 0.5}\n"
      "  - {materials: [big, big], restitution: 0.5, friction: 0.5}\n"
      "  - {materials: [small, big], restitution: 0.5, friction: 0.5, cohesion_energy: " + num(w_pair) + "}\n"
      "  - {materials: [small, rigid], restitution: 0.5, friction: 0.5}\n"
      "  - {materials: [big, rigid], restitution: 0.5, friction: 0.5, cohesion_energy: " + num(w_wall) + "}\n"
      "walls:\n"
      "  - {type: plane, point: [0, 0.05, 0], normal: [0, -1, 0], material: rigid}\n"
      "particles:\n"
      "  - {type: list, material: big, radius: " + num(big) + ", positions: [[0, 0.02, 0]]}\n"
      "  - {type: list, material: small, radius: " + num(r) + ", positions: [[0, -0.05, 0]]}\n");
  auto& p = sim.particles();
  for (std::size_t i = 0; i < p.n_local; ++i) p.x[i] = sandshot::Vec3(0, p.gid[i] == 0 ? yb : ys, 0);
  sim.request_rebuild();
  sim.run_steps(10000);
  const auto all = sim.gather();
  return (all[0].x - all[1].x).norm() - (yb - ys);
}

}  // namespace

TEST(Cohesion, SphereUnderCeilingStaysOrFalls) {
  // Pull-off 1.5 pi R W vs weight: bracket +-2 % (brief). Falls: in 0.2 s free fall drops ~0.2 m; "stays":
  // moves less than R/10 (it settles at the Hertz overlap where Hertz = pull-off - m g).
  const double stay = hang_under_ceiling(1.02), fall = hang_under_ceiling(0.98);
  std::printf("[Cohesion wall] pull-off = 1.02 m g: drop %.3e m; 0.98 m g: drop %.3e m\n", stay, fall);
  EXPECT_LT(std::abs(stay), 0.1 * kR);
  EXPECT_GT(fall, 10 * kR);
}

TEST(Cohesion, SphereUnderSphereStaysOrFalls) {
  // Pair pull-off 1.5 pi R_min W (R_min = the small sphere's radius), bracket +-2 %.
  const double stay = hang_under_sphere(1.02), fall = hang_under_sphere(0.98);
  std::printf("[Cohesion pair] pull-off = 1.02 m g: gap growth %.3e m; 0.98 m g: gap growth %.3e m\n", stay, fall);
  EXPECT_LT(std::abs(stay), 0.1 * kR);
  EXPECT_GT(fall, 10 * kR);
}

// ---------------------------------------------------------------------------------------------
// Energy conservation and decay.
namespace {

// 50 spheres (R = 5 mm, E = 1e7, rho = 2500) in a closed 6 cm box, e = 1, no friction, no gravity, random
// velocities (each component uniform in +-1 m/s, seed fixed). The mean free time is ~0.01 s (pairs ~100/s,
// walls ~16/s per particle), so 0.2 s is ~20 collision times. Elastic Hertz contacts with velocity Verlet
// (dt = 1e-5 s: >= 80 steps per contact at the fastest relative speeds ~3 m/s) conserve the energy to
// O(dt^2) inside a contact and exactly between contacts.
// Total energy = kinetic + Hertz elastic energy of every contact, U = 2/5 K delta^(5/2) with
// K = 4/3 E_eq sqrt(R_eq) (pairs: R_eq = R/2; box faces of the same material: R_eq = R).
double total_energy(const sandshot::engine::Simulation& sim, double r, double e_young, double nu, double box) {
  const auto all = sim.gather();
  const double e_eq = e_young / (2 * (1 - nu * nu));
  const double k_pair = 4.0 / 3.0 * e_eq * std::sqrt(0.5 * r), k_wall = 4.0 / 3.0 * e_eq * std::sqrt(r);
  double u = 0;
  for (std::size_t i = 0; i < all.size(); ++i) {
    for (std::size_t j = i + 1; j < all.size(); ++j) {
      const double d = 2 * r - (all[i].x - all[j].x).norm();
      if (d > 0) u += 0.4 * k_pair * std::pow(d, 2.5);
    }
    for (int k = 0; k < 3; ++k)
      for (double gap : {all[i].x[k], box - all[i].x[k]}) {
        const double d = r - gap;
        if (d > 0) u += 0.4 * k_wall * std::pow(d, 2.5);
      }
  }
  return sim.kinetic_energy() + u;
}

double elastic_gas_drift(double* ke0_out) {
  auto sim = make_sim(
      "dimension: 3\n"
      "domain: {lo: [0, 0, 0], hi: [0.06, 0.06, 0.06]}\n"
      "time: {steps: 1, dt: 1e-5, max_impact_speed: 3.5}\n"
      "gravity: [0, 0, 0]\n"
      "materials:\n"
      "  ball: {youngs_modulus: 1e7, poisson_ratio: 0.3, density: 2500}\n"
      "interactions:\n"
      "  - {materials: [ball, ball], restitution: 1.0, friction: 0.0}\n"
      "walls:\n"
      "  - {type: box, lo: [0, 0, 0], hi: [0.06, 0.06, 0.06], inside: true, material: ball}\n"
      "particles:\n"
      "  - {type: random_fill, material: ball, radius: 0.005, region: {lo: [0.006, 0.006, 0.006], hi: [0.054, 0.054, 0.054]}, "
      "count: 50, seed: 11}\n");
  sandshot::SplitMix64 rng{4242};
  const auto u = [](sandshot::SplitMix64& g) { return 2 * g.uniform() - 1; };
  auto& p = sim.particles();
  for (std::size_t i = 0; i < p.n_local; ++i) p.v[i] = sandshot::Vec3(u(rng), u(rng), u(rng));
  const double e0 = total_energy(sim, 0.005, 1e7, 0.3, 0.06);
  double worst = 0;
  for (int chunk = 0; chunk < 40; ++chunk) {  // 0.2 s in 40 chunks, read in and between contacts
    sim.run_steps(500);
    worst = std::max(worst, std::abs(total_energy(sim, 0.005, 1e7, 0.3, 0.06) - e0) / e0);
  }
  *ke0_out = e0;
  return worst;
}

// A small pile settled under gravity in a closed box: rolling resistance mu_r = 0.3, cohesion W = 0.3,
// e = 0.5, mu = 0.5, soft E = 1e7 (dt = 2e-5 s). Settle 0.6 s, then over a further 0.2 s (in 10 chunks) the
// kinetic energy keeps decaying and no particle moves more than 1e-3 R.
struct PileResult {
  double ke_start, ke_end, ke_max_later, max_move_over_r;
  int n;
};

PileResult settled_pile(int dim) {
  const double r = 0.005;
  const std::string lo = dim == 2 ? "[0, 0]" : "[0, 0, 0]";
  const std::string hi = dim == 2 ? "[0.06, 0.1]" : "[0.04, 0.1, 0.04]";
  const std::string rlo = dim == 2 ? "[0.006, 0.006]" : "[0.006, 0.006, 0.006]";
  const std::string rhi = dim == 2 ? "[0.054, 0.06]" : "[0.034, 0.06, 0.034]";
  const int count = dim == 2 ? 12 : 16;
  auto sim = make_sim(
      "dimension: " + std::to_string(dim) + "\n"
      "domain: {lo: " + lo + ", hi: " + hi + "}\n"
      "time: {steps: 1, dt: 2e-5, max_impact_speed: 1.0}\n"
      "gravity: " + std::string(dim == 2 ? "[0, -9.81]" : "[0, -9.81, 0]") + "\n"
      "materials:\n"
      "  ball: {youngs_modulus: 1e7, poisson_ratio: 0.3, density: 2500}\n"
      "interactions:\n"
      "  - {materials: [ball, ball], restitution: 0.5, friction: 0.5, rolling_friction: 0.3, cohesion_energy: 0.3}\n"
      "walls:\n"
      "  - {type: box, lo: " + lo + ", hi: " + hi + ", inside: true, material: ball}\n"
      "particles:\n"
      "  - {type: random_fill, material: ball, radius: " + num(r) + ", region: {lo: " + rlo + ", hi: " + rhi + "}, count: " +
      std::to_string(count) + ", seed: 5}\n");
  sim.run_steps(30000);  // 0.6 s: fall (< 0.06 m, 0.11 s) and settle
  // Translational kinetic energy: the paper's model has no twisting resistance, so a particle may keep
  // spinning about a contact normal (e.g. about the vertical on the floor) without moving.
  auto translational = [&sim]() {
    double e = 0;
    for (const auto& s_ : sim.gather()) e += 0.5 * s_.mass * s_.v.squaredNorm();
    return e;
  };
  const auto before = sim.gather();
  PileResult out{translational(), 0, 0, 0, static_cast<int>(before.size())};
  for (int chunk = 0; chunk < 10; ++chunk) {
    sim.run_steps(1000);
    const double ke = translational();
    if (chunk >= 5) out.ke_max_later = std::max(out.ke_max_later, ke);
    std::printf("[EnergyConservation pile %dD] t = %.2f s: translational KE %.3e J, total KE %.3e J\n", dim,
                0.6 + 0.02 * (chunk + 1), ke, sim.kinetic_energy());
    out.ke_end = ke;
  }
  const auto after = sim.gather();
  for (std::size_t i = 0; i < after.size(); ++i)
    out.max_move_over_r = std::max(out.max_move_over_r, (after[i].x - before[i].x).norm() / r);
  return out;
}

void check_pile(int dim) {
  const auto p = settled_pile(dim);
  std::printf("[EnergyConservation pile %dD] %d particles: KE after settling %.3e J, after 0.2 s %.3e J (max over the last "
              "0.1 s %.3e); max displacement %.3e R\n",
              dim, p.n, p.ke_start, p.ke_end, p.ke_max_later, p.max_move_over_r);
  // Keeps decaying (or already at round-off level: 1e-24 J is a speed of ~1e-10 m/s here).
  EXPECT_LE(p.ke_end, std::max(p.ke_start, 1e-24));
  EXPECT_LE(p.ke_max_later, std::max(p.ke_start, 1e-24));  // no re-energisation in the second half
  EXPECT_LT(p.max_move_over_r, 1e-3);     // brief: < 1e-3 R over 0.2 s
}

}  // namespace

TEST(EnergyConservation, ElasticFrictionlessGasInClosedBox) {
  double ke0 = 0;
  const double drift = elastic_gas_drift(&ke0);
  std::printf("[EnergyConservation gas] 50 spheres, E0 %.6e J, worst |E - E0| / E0 over 0.2 s: %.3e\n", ke0, drift);
  EXPECT_LT(drift, 1e-4);
}
TEST(EnergyConservation, SettledCohesivePile2DStaysPut) { check_pile(2); }
TEST(EnergyConservation, SettledCohesivePile3DStaysPut) { check_pile(3); }
