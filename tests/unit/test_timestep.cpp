// Time-step limits (seed Section 3.6) for the paper's material, against closed forms.
#include <sandshot/contact/restitution_map.hpp>
#include <sandshot/engine/timestep.hpp>
#include <sandshot/io/config.hpp>

#include <gtest/gtest.h>

#include <cmath>

using namespace sandshot;

namespace {

io::CaseConfig paper_case(const std::string& dt) {
  return io::parse_case(R"(
dimension: 3
domain: {lo: [0, 0, 0], hi: [0.48, 0.5, 0.01], periodic: [false, false, true]}
time: {end: 1.0, dt: )" + dt + R"(, max_impact_speed: 16}
materials:
  sand: {youngs_modulus: 1.7e10, poisson_ratio: 0.3, density: 2100}
  steel: {youngs_modulus: 2.0e11, poisson_ratio: 0.3, density: 7500}
interactions:
  - {materials: [sand, sand], restitution: 0.01, friction: 0.5}
  - {materials: [sand, steel], restitution: 0.01, friction: 0.35}
walls:
  - {type: plane, point: [0, 0, 0], normal: [0, 1, 0], material: steel}
particles:
  - {type: list, material: sand, radius: 0.001, positions: [[0.2, 0.2, 0.005]]}
)",
                        "paper.yaml");
}

}  // namespace

TEST(Timestep, PaperMaterialLimitsMatchClosedForms) {
  const auto c = paper_case("auto");
  const auto lim = engine::timestep_limits(c, {{0, 1e-3}});
  // Rayleigh: pi R sqrt(rho/G) / (0.1631 nu + 0.8766), G = E / (2 (1 + nu)); shared/peer-bench quotes 1.924e-6 s.
  const double g = 1.7e10 / 2.6;
  EXPECT_NEAR(lim.rayleigh, M_PI * 1e-3 * std::sqrt(2100 / g) / (0.1631 * 0.3 + 0.8766), 1e-15);
  EXPECT_NEAR(lim.rayleigh, 1.924e-6, 1e-9);
  // Hertz collision of two equal spheres at 16 m/s (the pair is shorter than sphere-on-steel for
  // this E): t_c = 2.94326 d_max / v, d_max = (15 m* v^2 / (16 E* sqrt R*))^(2/5).
  const double m = 4.0 / 3.0 * M_PI * 2100 * 1e-9, v = 16;
  const double e_pp = 1.7e10 / (2 * (1 - 0.09));
  const double e_pw = 1 / ((1 - 0.09) / 1.7e10 + (1 - 0.09) / 2.0e11);
  const double t_pp = 2.94326 * std::pow(15 * (m / 2) * v * v / (16 * e_pp * std::sqrt(0.5e-3)), 0.4) / v;
  const double t_pw = 2.94326 * std::pow(15 * m * v * v / (16 * e_pw * std::sqrt(1e-3)), 0.4) / v;
  EXPECT_NEAR(lim.collision, std::min(t_pp, t_pw), 1e-15);
  EXPECT_NEAR(lim.travel, 1e-3 / (10 * 16), 1e-18);
  // Explicit dashpot stability: m_eq / gamma_n at the undamped peak overlap, gamma_n = alpha sqrt(m K) d^(1/4).
  const double alpha = contact::damping_for_restitution(0.01, contact::Tension::clipped);
  auto damping = [alpha, v](double e_eq, double r_eq, double m_eq) {
    const double k = 4.0 / 3.0 * e_eq * std::sqrt(r_eq);
    const double dmax = std::pow(15 * m_eq * v * v / (16 * e_eq * std::sqrt(r_eq)), 0.4);
    return m_eq / (alpha * std::sqrt(m_eq * k) * std::pow(dmax, 0.25));
  };
  EXPECT_NEAR(lim.damping, std::min(damping(e_pp, 0.5e-3, m / 2), damping(e_pw, 1e-3, m)), 1e-18);
  // In scaled units the dashpot time is t*/(alpha (5/4)^0.1) = 0.091 t*, above t_c/50 = 0.064 t*: the
  // default 50 steps per collision already keep the strongest damping (e = 0.01) stable.
  EXPECT_GT(lim.damping, lim.collision / 50);
  EXPECT_NEAR(lim.limit, std::min({0.25 * lim.rayleigh, lim.collision / 50, lim.travel, lim.damping}), 1e-18);
  EXPECT_EQ(lim.chosen, lim.limit);
}

// The paper's 1e-5 s exceeds the Rayleigh time (1.9e-6 s) and the 16 m/s collision (~5.9e-6 s):
// refused with a message naming the key and the limit, accepted only when forced.
TEST(Timestep, PaperTimeStepIsRefusedUnlessForced) {
  const auto c = paper_case("1.0e-5");
  try {
    engine::timestep_limits(c, {{0, 1e-3}});
    FAIL() << "dt = 1e-5 s accepted";
  } catch (const io::ConfigError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("paper.yaml: key 'time.dt'"), std::string::npos) << what;
    EXPECT_NE(what.find("exceeds the stability limit"), std::string::npos) << what;
  }
  auto forced = c;
  forced.time.force_dt = true;
  const auto lim = engine::timestep_limits(forced, {{0, 1e-3}});
  EXPECT_TRUE(lim.forced);
  EXPECT_EQ(lim.chosen, 1.0e-5);
  EXPECT_GT(1.0e-5, lim.rayleigh);
  EXPECT_GT(1.0e-5, lim.collision);
}
