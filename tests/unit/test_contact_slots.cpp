// The sub-model slots of the contact law (include/sandshot/contact/hertz_mindlin.hpp): each slot's declared
// history size and reach are the ones the law reports and the ones the force function actually uses; the
// law's geometry builders follow its radius rules; its time scales are the Hertz impact's and the ones the
// time step was sized by before the law owned them. Materials: the seed paper's sand (E = 17 GPa, nu = 0.3,
// rho = 2100) and steel (E = 200 GPa, nu = 0.3).
#include <sandshot/contact/hertz_mindlin.hpp>
#include <sandshot/engine/timestep.hpp>
#include <sandshot/io/config.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>

namespace {

using sandshot::Vec3;
using namespace sandshot::contact;

Material sand() { return {17.0e9, 0.3, 2100.0}; }
Material steel() { return {200.0e9, 0.3, 7500.0}; }

PairLaw law_with(double mu_r, double w, double bridge, RollingModel model = RollingModel::elastic) {
  PairInput in;
  in.restitution = 0.5;
  in.friction = 0.5;
  in.rolling_friction = mu_r;
  in.cohesion_energy = w;
  in.bridge_range = bridge;
  ModelOptions opt;
  opt.rolling_model = model;
  return PairLaw::make(sand(), sand(), in, opt);
}

int slot_sum(const PairLaw& law) {
  return law.slot<HertzNormal>().history_size() + law.slot<NormalDamping>().history_size() +
         law.slot<MindlinTangential>().history_size() + law.slot<RollingResistance>().history_size() +
         law.slot<Cohesion>().history_size();
}

// Two 1 mm sand spheres pressed by delta, sliding and rolling against each other.
PairGeometry loaded_pair(double delta) {
  const double r = 1e-3, m = 4.0 / 3.0 * std::numbers::pi * r * r * r * 2100.0, inertia = 0.4 * m * r * r;
  const double inv_m = 1.0 / m, inv_i = 1.0 / (inertia + m * r * r);
  const Vec3 d = (2 * r - delta) * Vec3::UnitZ();
  return law_with(0, 0, 0).pair_geometry(d, d.squaredNorm(), r, r, inv_m, inv_m, inv_i, inv_i, Vec3(1e-3, 0, -1e-4),
                                         Vec3(0, 5.0, 0), Vec3(0, -5.0, 0));
}

}  // namespace

// The law's history size is the sum of its slots': the dashpot's last normal force (1), the Mindlin spring
// (3) and the rolling spring (3) only when rolling resistance is on with model C; pull-off and bridge keep none.
TEST(ContactSlots, HistorySizeIsTheSumOfTheSlots) {
  struct Case {
    PairLaw law;
    int rolling, total;
  };
  const Case cases[] = {
      {law_with(0.0, 0.0, 0.0), 0, 4},
      {law_with(0.0, 0.3, 0.1), 0, 4},
      {law_with(0.3, 0.0, 0.0), 3, 7},
      {law_with(0.3, 0.3, 0.1), 3, 7},
      {law_with(0.3, 0.0, 0.0, RollingModel::constant_torque), 0, 4},
  };
  for (const auto& c : cases) {
    EXPECT_EQ(c.law.slot<HertzNormal>().history_size(), 0);
    EXPECT_EQ(c.law.slot<NormalDamping>().history_size(), 1);
    EXPECT_EQ(c.law.slot<MindlinTangential>().history_size(), 3);
    EXPECT_EQ(c.law.slot<RollingResistance>().history_size(), c.rolling);
    EXPECT_EQ(c.law.slot<Cohesion>().history_size(), 0);
    EXPECT_EQ(c.law.history_size(), slot_sum(c.law));
    EXPECT_EQ(c.law.history_size(), c.total);
    EXPECT_LE(c.law.history_size(), ContactHistory::history_capacity);
  }
  EXPECT_EQ(sizeof(ContactHistory), ContactHistory::history_capacity * sizeof(double));
}

// What a slot declares is what the force function keeps: after a few steps of a sliding, rolling contact
// the history parts of the slots that declare none are still zero, and those of the others are not.
TEST(ContactSlots, DeclaredHistoryIsTheHistoryKept) {
  const PairGeometry g = loaded_pair(1e-6);
  for (const PairLaw& law : {law_with(0.0, 0.3, 0.0), law_with(0.3, 0.3, 0.0),
                             law_with(0.3, 0.3, 0.0, RollingModel::constant_torque)}) {
    ContactHistory h;
    for (int step = 0; step < 5; ++step) evaluate(law, g, h, 1e-7);
    EXPECT_NE(h.normal_force, 0.0);  // NormalDamping: 1
    EXPECT_GT(h.tangential.norm(), 0.0);  // MindlinTangential: 3
    EXPECT_EQ(h.rolling.norm() > 0.0, law.slot<RollingResistance>().history_size() == 3);
  }
}

// The law's reach is the cohesion slot's (the bridge's rupture gap bridge_range x R_eq); the other slots
// act only in contact. A bridging pair attracts just inside its reach and not just beyond it.
TEST(ContactSlots, ReachIsTheBridgeSlots) {
  const double r_eq = 0.5e-3;
  const PairLaw jkr = law_with(0.3, 0.3, 0.0), bridged = law_with(0.3, 0.3, 0.05);
  EXPECT_EQ(jkr.reach(r_eq), 0.0);
  EXPECT_FALSE(jkr.beyond_contact());
  EXPECT_TRUE(bridged.beyond_contact());
  EXPECT_EQ(bridged.reach(r_eq), bridged.slot<Cohesion>().reach(r_eq));
  EXPECT_EQ(bridged.reach(r_eq), 0.05 * r_eq);
  for (const PairLaw& law : {jkr, bridged}) {
    EXPECT_EQ(law.slot<HertzNormal>().reach(r_eq), 0.0);
    EXPECT_EQ(law.slot<NormalDamping>().reach(r_eq), 0.0);
    EXPECT_EQ(law.slot<MindlinTangential>().reach(r_eq), 0.0);
    EXPECT_EQ(law.slot<RollingResistance>().reach(r_eq), 0.0);
  }
  PairGeometry g = loaded_pair(1e-6);
  ASSERT_EQ(g.r_eq, r_eq);
  ContactHistory h;
  g.overlap = -bridged.reach(r_eq) * (1 - 1e-6);
  EXPECT_LT(evaluate(bridged, g, h, 1e-7).force_i.dot(g.normal), 0.0);  // attraction
  g.overlap = -bridged.reach(r_eq) * (1 + 1e-6);
  EXPECT_EQ(evaluate(bridged, g, h, 1e-7).force_i.norm(), 0.0);
  g.overlap = -1e-9;
  EXPECT_EQ(evaluate(jkr, g, h, 1e-7).force_i.norm(), 0.0);
  // The engine compiles its kernels for the features its laws need.
  const Features none = Features::of({law_with(0, 0.3, 0)});
  EXPECT_FALSE(none.rolling);
  EXPECT_FALSE(none.bridge);
  const Features both = Features::of({law_with(0, 0, 0), jkr, bridged});
  EXPECT_TRUE(both.rolling);
  EXPECT_TRUE(both.bridge);
}

// The pair builder takes the pull-off radius and the rolling lever from the law's rules; the wall builder
// uses the particle's radius for R_eq, both and the contact-point inertia I + m R^2.
TEST(ContactSlots, GeometryBuildersFollowTheLawsRadiusRules) {
  PairInput in;
  in.rolling_friction = 0.3;
  in.cohesion_energy = 0.3;
  ModelOptions tool;
  tool.rolling_radius = RollingRadius::harmonic;
  tool.pulloff_radius = PulloffRadius::reduced;
  const PairLaw by_default = PairLaw::make(sand(), sand(), in, ModelOptions{});
  const PairLaw harmonic = PairLaw::make(sand(), sand(), in, tool);
  const double ra = 1e-3, rb = 2e-3, r_eq = ra * rb / (ra + rb);
  const Vec3 d(0, 2.9e-3, 0);
  const auto build = [&](const PairLaw& law) {
    return law.pair_geometry(d, d.squaredNorm(), ra, rb, 1.0, 0.5, 2.0, 4.0, Vec3(1, 0, 0), Vec3(0, 0, 1), Vec3::Zero());
  };
  const PairGeometry gd = build(by_default), gh = build(harmonic);
  EXPECT_EQ(gd.r_eq, r_eq);
  EXPECT_EQ(gd.r_pulloff, ra);  // min(R_i, R_j)
  EXPECT_EQ(gd.r_roll, r_eq);
  EXPECT_EQ(gh.r_pulloff, r_eq);
  EXPECT_EQ(gh.r_roll, 2 * r_eq);
  EXPECT_NEAR(gd.overlap, 0.1e-3, 1e-18);
  EXPECT_EQ(gd.m_eq, 1.0 / 1.5);
  EXPECT_EQ(gd.i_eq, 1.0 / 6.0);
  EXPECT_EQ(gd.radius_i + gd.radius_j, std::sqrt(d.squaredNorm()));  // the lever arms meet mid-overlap

  const PairGeometry w = harmonic.wall_geometry(Vec3::UnitY(), 1e-6, ra - 1e-6, ra, 2.0, 3.0, Vec3(0, -1, 0), Vec3(0, 0, 4));
  EXPECT_EQ(w.r_eq, ra);
  EXPECT_EQ(w.r_pulloff, ra);
  EXPECT_EQ(w.r_roll, ra);
  EXPECT_EQ(w.radius_i, ra - 1e-6);
  EXPECT_EQ(w.radius_j, 0.0);
  EXPECT_EQ(w.m_eq, 2.0);
  EXPECT_EQ(w.i_eq, 3.0 + 2.0 * ra * ra);
  EXPECT_EQ(w.omega_j, Vec3::Zero());
}

// The law's collision time is the duration of an undamped Hertz impact: integrated here with the law
// itself (e = 1, velocity Verlet at t_c / 20000), it agrees with 2.94326 delta_max / v to 1e-3.
TEST(ContactSlots, CollisionTimeIsTheHertzImpactDuration) {
  PairInput in;
  in.restitution = 1.0;
  in.friction = 0.0;
  const PairLaw law = PairLaw::make(sand(), steel(), in, ModelOptions{});
  const double r = 1e-3, m = 4.0 / 3.0 * std::numbers::pi * r * r * r * 2100.0, v0 = 2.0;
  const double tc = law.collision_time(r, m, v0);
  EXPECT_EQ(law.dashpot_time(r, m, v0), std::numeric_limits<double>::infinity());  // no dashpot at e = 1
  const double dt = tc / 20000;
  PairGeometry g = law.wall_geometry(Vec3::UnitZ(), 0.0, r, r, m, 0.4 * m * r * r, Vec3::Zero(), Vec3::Zero());
  ContactHistory h;
  double delta = 0, v = -v0, a = 0, t = 0;
  do {
    delta -= v * dt + 0.5 * a * dt * dt;
    t += dt;
    g.overlap = delta;
    g.radius_i = r - delta;
    g.v_rel = Vec3(0, 0, v);
    const double a_new = evaluate(law, g, h, dt).force_i.z() / m;
    v += 0.5 * (a + a_new) * dt;
    a = a_new;
  } while (delta > 0 && t < 10 * tc);
  EXPECT_NEAR(t, tc, 1e-3 * tc);
  EXPECT_NEAR(v, v0, 1e-4 * v0);  // elastic: the speed comes back
}

// The time step asks the law; its collision and dashpot limits are bitwise the formulas the time step
// used before (E* mixed and alpha derived there), on a case with two particle materials and two walls.
TEST(ContactSlots, TimestepLimitsEqualTheFormerComputation) {
  const auto c = sandshot::io::parse_case(R"(
dimension: 3
domain: {lo: [0, 0, 0], hi: [0.1, 0.1, 0.1]}
time: {end: 1.0, max_impact_speed: 7.3}
materials:
  sand: {youngs_modulus: 1.7e10, poisson_ratio: 0.3, density: 2100}
  glass: {youngs_modulus: 6.3e10, poisson_ratio: 0.23, density: 2500}
  steel: {youngs_modulus: 2.0e11, poisson_ratio: 0.29, density: 7500}
  rubber: {youngs_modulus: 1.0e7, poisson_ratio: 0.45, density: 1100}
contact: {tension: allowed}
interactions:
  - {materials: [sand, sand], restitution: 0.3, friction: 0.5}
  - {materials: [glass, glass], restitution: 0.9, friction: 0.3}
  - {materials: [sand, glass], restitution: 0.5, friction: 0.4}
  - {materials: [steel, sand], restitution: 0.2, friction: 0.35}
  - {materials: [glass, steel], restitution: 0.7, friction: 0.35}
  - {materials: [sand, rubber], restitution: 0.05, friction: 0.8}
  - {materials: [glass, rubber], restitution: 0.6, friction: 0.8}
walls:
  - {type: plane, point: [0, 0, 0], normal: [0, 1, 0], material: steel}
  - {type: plane, point: [0, 0.1, 0], normal: [0, -1, 0], material: rubber}
particles:
  - {type: list, material: sand, radius: 0.001, positions: [[0.05, 0.05, 0.05]]}
  - {type: list, material: glass, radius: 0.0007, positions: [[0.02, 0.05, 0.05]]}
)",
                                       "slots.yaml");
  const std::vector<std::pair<int, double>> smallest = {{0, 1e-3}, {1, 0.7e-3}};
  const auto lim = sandshot::engine::timestep_limits(c, smallest);
  // The former computation (src/engine/timestep.cpp before the law owned its time scales).
  double collision = std::numeric_limits<double>::infinity(), damping = collision;
  const double v = 7.3;
  for (const auto& [mi, r] : smallest) {
    const auto& m = c.materials[static_cast<std::size_t>(mi)].material;
    const double mass = sandshot::body_mass(3, sandshot::TwoDBody::cylinder, m.density, r);
    auto hertz_duration = [v](double e_eq, double r_eq, double m_eq) {
      const double dmax = std::pow(15 * m_eq * v * v / (16 * e_eq * std::sqrt(r_eq)), 0.4);
      return 2.94326 * dmax / v;
    };
    auto damping_time = [v, &c](double e_eq, double r_eq, double m_eq, double restitution) {
      const double alpha = normal_damping_coefficient(restitution, c.model);
      if (alpha <= 0) return std::numeric_limits<double>::infinity();
      const double k = 4.0 / 3.0 * e_eq * std::sqrt(r_eq);
      const double dmax = std::pow(15 * m_eq * v * v / (16 * e_eq * std::sqrt(r_eq)), 0.4);
      return m_eq / (alpha * std::sqrt(m_eq * k) * std::pow(dmax, 0.25));
    };
    const double epp = 1.0 / (2 * (1 - m.poisson_ratio * m.poisson_ratio) / m.youngs_modulus);
    collision = std::min(collision, hertz_duration(epp, r / 2, mass / 2));
    const std::string& name = c.materials[static_cast<std::size_t>(mi)].name;
    for (const auto& inter : c.interactions)
      if (inter.a == name && inter.b == name) damping = std::min(damping, damping_time(epp, r / 2, mass / 2, inter.input.restitution));
    for (const auto& w : c.walls) {
      const auto& wm = c.materials[static_cast<std::size_t>(w.wall.material)].material;
      const double epw = 1.0 / ((1 - m.poisson_ratio * m.poisson_ratio) / m.youngs_modulus +
                                (1 - wm.poisson_ratio * wm.poisson_ratio) / wm.youngs_modulus);
      collision = std::min(collision, hertz_duration(epw, r, mass));
      const std::string& wname = c.materials[static_cast<std::size_t>(w.wall.material)].name;
      for (const auto& inter : c.interactions)
        if ((inter.a == name && inter.b == wname) || (inter.b == name && inter.a == wname))
          damping = std::min(damping, damping_time(epw, r, mass, inter.input.restitution));
    }
  }
  EXPECT_EQ(lim.collision, collision);
  EXPECT_EQ(lim.damping, damping);
  EXPECT_EQ(lim.chosen, std::min({lim.rayleigh * c.time.dt_fraction_rayleigh, collision / c.time.collision_steps,
                                  lim.travel, damping}));
}
