// The two-way air drag (effects.air_drag.field.kind: darcy, src/effects/darcy.cpp, cases/README.md "Air drag"):
//  - a column of cells, the gas entering at the top and leaving through a vent at the bottom, through two
//    beds of different packing: the pressure is the series sum of the face resistances, each from the
//    documented law R = 12 mu / h^2 + (phi / V) F_DF(q / eps) / (eps q) evaluated here independently, and
//    the inflow leaves through the vent;
//  - the force on the grains at rest of a cell sums to -grad p V_cell less the empty-cell part;
//  - a 2-D grid with an impermeable rib and a random bed conserves the gas, and reads a disc area fraction
//    as the sphere packing 2 / sqrt(pi sqrt 3) phi2^1.5;
//  - a sphere in an empty column with the gas blowing down reaches the slip velocity of
//    m g + V R_open U = F_DF(slip) (bisection) in the engine.
#include "sim_helpers.hpp"

#include <sandshot/core/random.hpp>
#include <sandshot/effects/air_drag.hpp>
#include <sandshot/diagnose/diagnose.hpp>
#include <sandshot/effects/darcy.hpp>
#include <sandshot/io/config.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

using sandshot::ParticleStore;
using sandshot::Vec3;
using sandshot::effects::DarcyGas;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kRhoGas = 1.2, kMu = 1.8e-5;

sandshot::io::BoxXY box(double x0, double y0, double x1, double y1) {
  sandshot::io::BoxXY b;
  b.lo = {x0, y0};
  b.hi = {x1, y1};
  return b;
}

sandshot::io::AirDragConfig darcy_config(double speed, sandshot::io::BoxXY grid, double cell, sandshot::io::BoxXY inlet,
                                         sandshot::io::BoxXY vent) {
  sandshot::io::AirDragConfig a;
  a.enabled = true;
  a.gas_density = kRhoGas;
  a.gas_viscosity = kMu;
  a.field.kind = "darcy";
  a.field.speed = speed;
  a.field.darcy.grid = grid;
  a.field.darcy.cell = cell;
  a.field.darcy.inlet = inlet;
  a.field.darcy.vents = {vent};
  return a;
}

sandshot::io::DomainConfig domain(double width, double height, double depth) {
  sandshot::io::DomainConfig d;
  d.hi = Vec3(width, height, depth);
  return d;
}

void add_grain(ParticleStore& p, const Vec3& x, double r) {
  p.add_local(x, Vec3::Zero(), Vec3::Zero(), r, 1.0, 1.0, static_cast<sandshot::GlobalId>(p.n_local), 0);
}

// The documented cell resistance for n grains of radius r in a 3-D cell of volume vc at superficial speed q.
double cell_resistance(int n, double r, double vc, double h, double q) {
  const double v = 4.0 / 3.0 * kPi * r * r * r, phi = n * v / vc, eps = 1 - phi;
  double res = 12 * kMu / (h * h);
  if (n > 0) res += phi / v * sandshot::effects::di_felice_coefficient(q / eps, r, eps, kRhoGas, kMu) / (eps * eps);
  return res;
}

}  // namespace

TEST(DarcyGas, ColumnThroughTwoBedsGivesTheSeriesPressure) {
  // 3-D, depth 1 cm; one column of 10 cells of 1 cm: cell 0 the vent (empty), cells 1-4 a dense bed (40
  // grains of 1 mm), 5-8 a loose one (10 grains), 9 the inlet (empty).
  const double h = 0.01, depth = 0.01, r = 0.001, U = 2.0;
  DarcyGas gas(darcy_config(U, box(0, 0, h, 10 * h), h, box(0, 9 * h, h, 10 * h), box(0, 0, h, h)), domain(h, 10 * h, depth), 3, MPI_COMM_WORLD);
  ParticleStore p;
  sandshot::SplitMix64 rng{5};
  const auto u01 = [](sandshot::SplitMix64& g) { return 0.1 + 0.8 * g.uniform(); };
  std::vector<int> count(10, 0);
  for (int c = 1; c <= 8; ++c) {
    count[static_cast<std::size_t>(c)] = c <= 4 ? 40 : 10;
    for (int k = 0; k < count[static_cast<std::size_t>(c)]; ++k)
      add_grain(p, Vec3(u01(rng) * h, (c + u01(rng)) * h, u01(rng) * depth), r);
  }
  gas.update(p, p.n_local, 0.0);
  ASSERT_EQ(gas.nx(), 1);
  ASSERT_EQ(gas.ny(), 10);
  const double S = U * h, q = U, vc = h * h * depth;  // inflow per depth; every face carries S
  // Pressure of cell k: the sum over the faces below it of S times the face resistance (mean of its cells').
  // The vent cell has only its upper face: its speed is S / (2 h), but it is empty (R_open at any speed).
  std::vector<double> expect(10, 0.0), res(10);
  for (int c = 0; c < 10; ++c) res[static_cast<std::size_t>(c)] = cell_resistance(count[static_cast<std::size_t>(c)], r, vc, h, c == 0 ? q / 2 : q);
  for (int c = 1; c < 10; ++c)
    expect[static_cast<std::size_t>(c)] = expect[static_cast<std::size_t>(c - 1)] + S * 0.5 * (res[static_cast<std::size_t>(c)] + res[static_cast<std::size_t>(c - 1)]);
  double worst = 0;
  for (int c = 1; c < 10; ++c) worst = std::max(worst, std::abs(gas.pressure(c) / expect[static_cast<std::size_t>(c)] - 1));
  std::printf("[DarcyGas column] p(inlet) = %.6g Pa (series sum %.6g), dense bed R = %.4g, loose %.4g Pa s/m^2, "
              "eps %.4f / %.4f; worst rel. error %.2e; %d Picard iterations; vent outflow / inflow - 1 = %.1e\n",
              gas.pressure(9), expect[9], res[2], res[6], gas.porosity(2), gas.porosity(6), worst, gas.iterations(),
              gas.vent_outflow() / gas.inflow() - 1);
  EXPECT_LT(worst, 1e-5);  // the Picard iterations stop at a 1e-6 change of the speeds (measured: 6.7e-7)
  EXPECT_GT(res[2], 3 * res[6]);  // the dense bed resists more: the test sees the porosity
  EXPECT_NEAR(gas.vent_outflow(), S, 1e-12 * S);
  EXPECT_NEAR(gas.superficial_velocity(5).y(), -U, 1e-12 * U);
  EXPECT_NEAR(gas.porosity(2), 1 - 40 * 4.0 / 3.0 * kPi * r * r * r / vc, 1e-15);
}

TEST(DarcyGas, GrainsOfACellCarryItsPressureDrop) {
  const double h = 0.01, depth = 0.01, r = 0.001, U = 3.0;
  DarcyGas gas(darcy_config(U, box(0, 0, h, 4 * h), h, box(0, 3 * h, h, 4 * h), box(0, 0, h, h)), domain(h, 4 * h, depth), 3, MPI_COMM_WORLD);
  ParticleStore p;
  for (int k = 0; k < 30; ++k) add_grain(p, Vec3((0.1 + 0.027 * k) * h, 1.5 * h, 0.5 * depth), r);
  gas.update(p, p.n_local, 0.0);
  Vec3 total = Vec3::Zero();
  for (std::size_t k = 0; k < p.n_local; ++k) total += gas.force(p.x[k], Vec3::Zero(), r);
  const int c = 1;
  const Vec3 q = gas.superficial_velocity(c);
  const Vec3 expect = gas.cell_volume() * q * (gas.resistance(c) - gas.porosity(c) * gas.open_resistance());
  std::printf("[DarcyGas momentum] sum of grain forces %.6e N, V_cell q (R - eps R_open) %.6e N, -grad p V_cell %.6e N\n", total.y(),
              expect.y(), -gas.pressure_gradient(c).y() * gas.cell_volume());
  EXPECT_NEAR(total.y(), expect.y(), 1e-9 * std::abs(expect.y()));
  EXPECT_LT(total.y(), 0.0);  // the gas blows down
}

TEST(DarcyGas, TwoDimensionalGridWithARibConservesTheGas) {
  // 2-D, 12 x 12 cells of 1 cm; the inlet the top row's middle four cells, the vents the bottom row, a rib
  // (impermeable) from the right wall; discs of 1 mm scattered in the lower half.
  const double h = 0.01, r = 0.001, U = 5.0;
  auto cfg = darcy_config(U, box(0, 0, 12 * h, 12 * h), h, box(4 * h, 11 * h, 8 * h, 12 * h), box(0, 0, 12 * h, h));
  cfg.field.darcy.solids = {box(8 * h, 5 * h, 12 * h, 6 * h)};
  DarcyGas gas(cfg, domain(12 * h, 12 * h, 0.0), 2, MPI_COMM_WORLD);
  // The grains dealt out over the ranks (physics_darcy_np2 runs this on 2): the porosity is their sum.
  int rank = 0, ranks = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &ranks);
  ParticleStore p, all;
  sandshot::SplitMix64 rng{11};
  const auto ux = [&](sandshot::SplitMix64& g) { return 12 * h * g.uniform(); };
  const auto uy = [&](sandshot::SplitMix64& g) { return h + 5 * h * g.uniform(); };
  const auto deal = [&](int k, const Vec3& x) {
    add_grain(all, x, r);
    if (k % ranks == rank) add_grain(p, x, r);
  };
  for (int k = 0; k < 1500; ++k) deal(k, Vec3(ux(rng), uy(rng), 0));
  // One cell with a known content: four discs in cell (2, 8).
  for (int k = 0; k < 4; ++k) deal(k, Vec3((2.2 + 0.2 * k) * h, 8.5 * h, 0));
  gas.update(p, p.n_local, 0.0);
  const double inflow = U * 4 * h;
  const double phi2 = 4 * kPi * r * r / (h * h);
  const int probe = gas.cell_of(Vec3(2.5 * h, 8.5 * h, 0));
  const double p_inlet = gas.pressure(gas.cell_of(Vec3(6 * h, 11.5 * h, 0)));
  std::printf("[DarcyGas 2-D, %d rank(s)] inflow %.6e, vent outflow %.6e m^2/s; p(inlet) %.10g Pa; cell (2, 8): eps %.6f (expect %.6f); "
              "%d Picard iterations\n", ranks, inflow, gas.vent_outflow(), p_inlet, gas.porosity(probe),
              1 - 2 / std::sqrt(kPi * std::sqrt(3.0)) * std::pow(phi2, 1.5), gas.iterations());
  // Every rank alone with all the grains gets the same field.
  DarcyGas alone(cfg, domain(12 * h, 12 * h, 0.0), 2, MPI_COMM_SELF);
  alone.update(all, all.n_local, 0.0);
  double worst = 0;
  for (int c = 0; c < gas.nx() * gas.ny(); ++c)
    worst = std::max(worst, std::abs(gas.pressure(c) - alone.pressure(c)) / p_inlet);
  EXPECT_LT(worst, 1e-10);  // the ranks sum their grains in another order: rounding only (measured 1.4e-12)
  EXPECT_NEAR(gas.vent_outflow(), inflow, 1e-9 * inflow);
  EXPECT_NEAR(gas.porosity(probe), 1 - 2 / std::sqrt(kPi * std::sqrt(3.0)) * std::pow(phi2, 1.5), 1e-12);
  EXPECT_EQ(gas.superficial_velocity(gas.cell_of(Vec3(10 * h, 5.5 * h, 0))).norm(), 0.0);  // inside the rib
  // Under the rib's middle the gas is slower than beside it, where it passes on its way down.
  EXPECT_LT(gas.superficial_velocity(gas.cell_of(Vec3(10.5 * h, 4.5 * h, 0))).norm(),
            gas.superficial_velocity(gas.cell_of(Vec3(6.5 * h, 4.5 * h, 0))).norm());
}

namespace {
std::string num(double x) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", x);
  return buf;
}
}  // namespace

TEST(DarcyGas, SphereInAnEmptyColumnReachesItsSlipVelocity) {
  // A 5 cm periodic box, the grid one column of three 5 cm cells reaching beyond it in y: the sphere only
  // sees the middle cell, whose superficial speed is U exactly (a single column: the gas cannot pass the
  // sphere's cell by; on a wider grid it partly does, a two-way effect); gas blowing down at U = 5 m/s.
  const double r = 2.5e-4, rho = 2600, g = 9.81, U = 5.0, h = 0.05, depth = 0.05;
  auto sim = sandshot::testing::make_sim(
      "dimension: 3\n"
      "domain: {lo: [-0.025, -0.025, -0.025], hi: [0.025, 0.025, 0.025], periodic: [true, true, false]}\n"
      "time: {steps: 1, dt: 1e-4, force_dt: true}\n"
      "gravity: [0, " + num(-g) + ", 0]\n"
      "materials:\n  sand: {youngs_modulus: 1.0e7, poisson_ratio: 0.3, density: " + num(rho) + "}\n"
      "interactions:\n  - {materials: [sand, sand], restitution: 0.5, friction: 0.5}\n"
      "effects:\n  air_drag:\n    gas: {density: " + num(kRhoGas) + ", viscosity: " + num(kMu) + "}\n"
      "    field: {kind: darcy, speed: " + num(U) + ", grid: {lo: [-0.025, -0.075], hi: [0.025, 0.075]}, cell: 0.05,\n"
      "            inlet: {lo: [-0.025, 0.025], hi: [0.025, 0.075]}, vents: [{lo: [-0.025, -0.075], hi: [0.025, -0.025]}]}\n"
      "neighbor: {skin: 0.005}\n"
      "particles:\n  - {type: list, material: sand, radius: " + num(r) + ", positions: [[0, 0, 0]]}\n");
  const double v = 4.0 / 3.0 * kPi * r * r * r, m = rho * v;
  const double eps = 1 - v / (h * h * depth);
  // Downward: drag on the slip (particle faster than the gas) = weight + the pressure-gradient push V R q.
  const double push = v * cell_resistance(1, r, h * h * depth, h, U) * U;
  double lo = 0, hi = 100;
  for (int k = 0; k < 200; ++k) {
    const double mid = 0.5 * (lo + hi);
    (sandshot::effects::di_felice_coefficient(mid, r, eps, kRhoGas, kMu) * mid < m * g + push ? lo : hi) = mid;
  }
  const double slip = 0.5 * (lo + hi);
  sim.run_steps(30000);
  // The gas's inlet pressure: the series sum over the column's two faces, each at the mean resistance of
  // its cells (all empty but the sphere's; the vent cell's speed is half, but an empty cell's R does not
  // depend on it).
  const double r_open = 12 * kMu / (h * h), r_mid = cell_resistance(1, r, h * h * depth, h, U);
  const double p_inlet = U * h * (0.5 * (r_mid + r_open) + 0.5 * (r_mid + r_open));
  ASSERT_NE(sim.darcy_gas(), nullptr);
  std::printf("[DarcyGas sphere] inlet pressure %.9g Pa against the series sum %.9g (rel. error %.1e)\n",
              sim.darcy_gas()->inlet_pressure(), p_inlet, sim.darcy_gas()->inlet_pressure() / p_inlet - 1);
  EXPECT_NEAR(sim.darcy_gas()->inlet_pressure(), p_inlet, 1e-6 * p_inlet);
  const double v_y = sandshot::testing::state_of(sim, 0).v.y();
  const double measured = -U / eps - v_y;  // particle speed down minus the gas's interstitial speed
  std::printf("[DarcyGas sphere] slip %.6f m/s against %.6f (bisection; pressure push %.2e of the weight), rel. error %.2e\n", measured,
              slip, push / (m * g), measured / slip - 1);
  EXPECT_NEAR(measured, slip, 1e-4 * slip);  // measured: 1.1e-5
}

TEST(DarcyGas, InletBelowOpenCellsIsRefused) {
  const double h = 0.01;
  auto cfg = darcy_config(1.0, box(0, 0, h, 4 * h), h, box(0, 2 * h, h, 3 * h), box(0, 0, h, h));
  EXPECT_THROW(DarcyGas(cfg, domain(h, 4 * h, h), 3, MPI_COMM_WORLD), std::invalid_argument);  // the cell above is open
  cfg.field.darcy.solids = {box(0, 3 * h, h, 4 * h)};
  EXPECT_NO_THROW(DarcyGas(cfg, domain(h, 4 * h, h), 3, MPI_COMM_WORLD));  // under a solid cell: the roof
  cfg.field.darcy.solids = {box(0, h, h, 2 * h), box(0, 3 * h, h, 4 * h)};  // walled off from the vent
  EXPECT_THROW(DarcyGas(cfg, domain(h, 4 * h, h), 3, MPI_COMM_WORLD), std::invalid_argument);
}

TEST(DarcyGas, MiniCataloguesAirIsAValidGridOnItsChamber) {
  // effects_mini.yaml's air_darcy on chamber_2d_mini.yaml: 24 x 25 cells of 5 mm, the inlet under the roof
  // (its four cells in the slot), the three ribs impermeable, every open cell joined to the floor vents.
  const std::string dir = std::string(SANDSHOT_SOURCE_DIR) + "/cases/disamatic/";
  const auto catalogue = sandshot::diagnose::load_catalogue(dir + "effects_mini.yaml");
  const sandshot::diagnose::EffectSpec* effect = nullptr;
  for (const auto& e : catalogue.effects)
    if (e.name == "air_darcy") effect = &e;
  ASSERT_NE(effect, nullptr);
  std::vector<sandshot::io::Override> sets;
  for (const auto& s : sandshot::diagnose::effect_sets(*effect, 60.0)) sets.push_back(sandshot::io::parse_override(s));
  const auto config = sandshot::io::load_case(dir + "chamber_2d_mini.yaml", sets);
  ASSERT_EQ(config.effects.air_drag.field.kind, "darcy");
  DarcyGas gas(config.effects.air_drag, config.domain, 2, MPI_COMM_WORLD);
  EXPECT_EQ(gas.nx(), 24);
  EXPECT_EQ(gas.ny(), 25);
  ParticleStore none;
  gas.update(none, 0, 0.0);
  const double inflow = 60.0 * 0.024;
  EXPECT_NEAR(gas.vent_outflow(), inflow, 1e-9 * inflow);
  EXPECT_EQ(gas.superficial_velocity(gas.cell_of(Vec3(0.11, 0.0275, 0))).norm(), 0.0);  // rib 1
  // Empty chamber: the gas comes down under the slot.
  EXPECT_LT(gas.superficial_velocity(gas.cell_of(Vec3(0.06, 0.06, 0))).y(), 0.0);
}
