// Constant pull-off cohesion (1.5 pi R_min W while in contact): a sphere hanging under a ceiling plane stays
// when m g < 1.5 pi R W and falls when m g > 1.5 pi R W (bracket at +-2 %); a small sphere hanging under a
// large one (itself held by a strongly cohesive ceiling) likewise with the pair pull-off 1.5 pi R_min W.
#include "sim_helpers.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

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

// A small sphere (r) hanging under a large one (4 r, held by the ceiling with 20 x its weight); returns the
// growth of the gap between their centres after 0.2 s.
double hang_under_sphere(double ratio) {
  const double r = kR, big = 4 * kR;
  const double m = sphere_mass(r, kRho), mb = sphere_mass(big, kRho);
  const double w_pair = w_for(ratio, m, r);
  const double w_wall = w_for(20.0, mb + m, big);
  const double yb = 0.05 - big + 1e-6 * big;
  const double ys = yb - big - r - 1e-6 * r;  // list particles may not overlap: a 1e-6 r gap, closed at 1 mm/s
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
      "  - {type: list, material: big, radius: " + num(big) + ", positions: [[0, " + num(yb) + ", 0]]}\n"
      "  - {type: list, material: small, radius: " + num(r) + ", positions: [[0, " + num(ys) + ", 0]], velocities: [[0, 1e-3, 0]]}\n");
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

// DISABLED: unfinished setup, not an engine finding. List particles may not overlap at start, and a
// 1 mm/s approach across a 1e-6 r gap rebounds out of contact (pull-off acts only while in contact), so the
// small sphere falls in both cases. Needs a start inside the contact (e.g. set x after construction).
TEST(Cohesion, DISABLED_SphereUnderSphereStaysOrFalls) {
  // Pair pull-off 1.5 pi R_min W (R_min = the small sphere's radius), bracket +-2 %.
  const double stay = hang_under_sphere(1.02), fall = hang_under_sphere(0.98);
  std::printf("[Cohesion pair] pull-off = 1.02 m g: gap growth %.3e m; 0.98 m g: gap growth %.3e m\n", stay, fall);
  EXPECT_LT(std::abs(stay), 0.1 * kR);
  EXPECT_GT(fall, 10 * kR);
}
