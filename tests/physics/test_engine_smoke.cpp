// Free fall: the velocity-Verlet integrator is exact for constant acceleration.
#include "sim_helpers.hpp"

#include <gtest/gtest.h>

using sandshot::testing::make_sim;
using sandshot::testing::state_of;

TEST(EngineFreeFall, VelocityVerletIsExactForConstantGravity) {
  auto sim = make_sim(R"(
dimension: 3
domain: {lo: [-0.1, -1, -0.1], hi: [0.1, 1, 0.1]}
time: {steps: 1000, dt: 1.0e-7}
gravity: [0, -9.81, 0]
materials:
  glass: {youngs_modulus: 6.3e10, poisson_ratio: 0.24, density: 2500}
interactions:
  - {materials: [glass, glass], restitution: 0.9, friction: 0.3}
particles:
  - {type: list, material: glass, radius: 0.001, positions: [[0, 0.5, 0]], velocities: [[0.1, 0, 0]]}
)");
  sim.run_steps(1000);
  const auto s = state_of(sim, 0);
  const double t = 1000 * 1.0e-7;
  EXPECT_NEAR(s.x[1], 0.5 - 0.5 * 9.81 * t * t, 1e-13);
  EXPECT_NEAR(s.v[1], -9.81 * t, 1e-12);
  EXPECT_NEAR(s.x[0], 0.1 * t, 1e-14);
}
