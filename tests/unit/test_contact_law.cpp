// Unit tests of the Hertz-Mindlin contact law (include/sandshot/contact/hertz_mindlin.hpp,
// src/contact/hertz_mindlin.cpp). Every check compares against a closed form or against a reference
// integrated here, independently of the engine; the tolerance of each check is stated next to it.
// Materials are the seed paper's Table 2 (sand E = 17 GPa, nu = 0.3, rho = 2100; steel wall E = 200 GPa,
// nu = 0.3) unless a benchmark (Chung & Ooi 2011, shared/data/chung_ooi_2011.md) says otherwise.
#include <sandshot/contact/hertz_mindlin.hpp>
#include <sandshot/contact/restitution_map.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstddef>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <random>
#include <stdexcept>

namespace {

using sandshot::Vec3;
using namespace sandshot::contact;

constexpr double kPi = std::numbers::pi;

Material sand() { return {17.0e9, 0.3, 2100.0}; }
Material steel() { return {200.0e9, 0.3, 7500.0}; }

double sphere_mass(double r, double rho) { return 4.0 / 3.0 * kPi * r * r * r * rho; }

PairLaw make_law(double e, Tension tension, double mu = 0.0, double mu_r = 0.0, double w = 0.0,
                 LimitForce rule = LimitForce::hertz, bool tangential_damping = true,
                 const Material& a = sand(), const Material& b = sand()) {
  PairInput in;
  in.restitution = e;
  in.friction = mu;
  in.rolling_friction = mu_r;
  in.cohesion_energy = w;
  in.tangential_damping = tangential_damping;
  ModelOptions opt;
  opt.limit_force = rule;
  opt.tension = tension;
  return PairLaw::make(a, b, in, opt);
}

// Geometry of two spheres (rj > 0) or a sphere on a wall (rj == 0), at rest. The lever arms are the
// engine's (src/engine/simulation.cpp): centre to the contact point, R_i - delta/2 and R_j - delta/2 for a
// pair (they add up to the centre distance), R_i - delta at a wall (the contact point is on the wall surface).
PairGeometry pair_geometry(const Vec3& n, double overlap, double ri, double rj, double rho_i, double rho_j) {
  PairGeometry g;
  g.normal = n.normalized();
  g.overlap = overlap;
  g.radius_i = rj > 0.0 ? ri - 0.5 * overlap : ri - overlap;
  g.radius_j = rj > 0.0 ? rj - 0.5 * overlap : 0.0;
  const double mi = sphere_mass(ri, rho_i);
  const double ii = 1.4 * mi * ri * ri;  // about the contact point: 2/5 m R^2 + m R^2
  if (rj > 0.0) {
    const double mj = sphere_mass(rj, rho_j);
    const double ij = 1.4 * mj * rj * rj;
    g.r_eq = ri * rj / (ri + rj);
    g.r_pulloff = std::min(ri, rj);
    g.r_roll = g.r_eq;
    g.m_eq = mi * mj / (mi + mj);
    g.i_eq = 1.0 / (1.0 / ii + 1.0 / ij);
  } else {
    g.r_eq = ri;
    g.r_pulloff = ri;
    g.r_roll = ri;
    g.m_eq = mi;
    g.i_eq = ii;
  }
  g.v_rel = Vec3::Zero();
  g.omega_i = Vec3::Zero();
  g.omega_j = Vec3::Zero();
  return g;
}

// A unit vector orthogonal to n.
Vec3 some_tangent(const Vec3& n) {
  const Vec3 trial = std::abs(n.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY();
  return (trial - trial.dot(n) * n).normalized();
}

double hertz_force(double e_eq, double r_eq, double delta) {
  return 4.0 / 3.0 * e_eq * std::sqrt(r_eq) * std::pow(delta, 1.5);
}

// ---------------------------------------------------------------------------------------------
// Two-body head-on impact integrated with velocity Verlet. The force depends on velocity (dashpot),
// so the closing half-kick uses the force at a predicted end-of-step velocity (one corrector pass):
// second order in dt for velocity-dependent forces as well.
struct ImpactResult {
  double restitution = 0;  // -v_rel_after / v_rel_before (normal component)
  double max_overlap = 0;  // m
  double max_force = 0;    // N, max |force_i|
  double duration = 0;     // s, from overlap crossing 0 upwards to crossing 0 downwards (interpolated)
  double dt = 0;
  long steps_in_contact = 0;
};

ImpactResult binary_impact(const PairLaw& law, double radius, double rho, double v_rel, double dt) {
  const double m = sphere_mass(radius, rho);
  // Sphere i on +x moving -v/2, sphere j on -x moving +v/2; a small initial gap.
  const double gap = 5.0 * v_rel * dt;
  Vec3 xi(radius + 0.5 * gap, 0, 0), xj(-radius - 0.5 * gap, 0, 0);
  Vec3 vi(-0.5 * v_rel, 0, 0), vj(0.5 * v_rel, 0, 0);
  ContactHistory hist;
  PairGeometry g = pair_geometry(Vec3::UnitX(), 0.0, radius, radius, rho, rho);

  auto force = [&](const Vec3& pi, const Vec3& pj, const Vec3& ui, const Vec3& uj, ContactHistory& h,
                   double& overlap_out) {
    const Vec3 d = pi - pj;
    const double dist = d.norm();
    g.normal = d / dist;
    g.overlap = 2.0 * radius - dist;
    g.v_rel = ui - uj;
    overlap_out = g.overlap;
    return evaluate(law, g, h, dt).force_i;
  };

  ImpactResult res;
  res.dt = dt;
  double overlap = 0;
  Vec3 f = force(xi, xj, vi, vj, hist, overlap);
  double t = 0, prev_overlap = overlap, t_enter = -1;
  bool touched = false;
  for (long step = 0; step < 50000000L; ++step) {
    const Vec3 vi_half = vi + 0.5 * dt * f / m, vj_half = vj - 0.5 * dt * f / m;
    xi += dt * vi_half;
    xj += dt * vj_half;
    ContactHistory scratch = hist;
    double ov = 0;
    const Vec3 f_pred = force(xi, xj, vi_half, vj_half, scratch, ov);
    const Vec3 vi_pred = vi_half + 0.5 * dt * f_pred / m, vj_pred = vj_half - 0.5 * dt * f_pred / m;
    f = force(xi, xj, vi_pred, vj_pred, hist, overlap);
    vi = vi_half + 0.5 * dt * f / m;
    vj = vj_half - 0.5 * dt * f / m;
    t += dt;
    if (overlap > 0) {
      if (!touched) t_enter = t - dt * overlap / (overlap - prev_overlap);
      touched = true;
      ++res.steps_in_contact;
      res.max_overlap = std::max(res.max_overlap, overlap);
      res.max_force = std::max(res.max_force, f.norm());
    } else if (touched) {
      const double t_exit = t - dt * overlap / (overlap - prev_overlap);
      res.duration = t_exit - t_enter;
      res.restitution = (vi - vj).x() / v_rel;  // before: (vi - vj).x = -v_rel
      return res;
    }
    prev_overlap = overlap;
  }
  throw std::runtime_error("binary_impact: the contact did not end");
}

// Hertz closed forms for a head-on impact (relative speed v, Chung & Ooi CO-1 formulas).
struct HertzImpact {
  double d_max, f_max, t_c;
};
HertzImpact hertz_impact(double e_eq, double r_eq, double m_eq, double v) {
  const double k = 4.0 / 3.0 * e_eq * std::sqrt(r_eq);
  const double d_max = std::pow(15.0 * m_eq * v * v / (16.0 * e_eq * std::sqrt(r_eq)), 0.4);
  return {d_max, k * std::pow(d_max, 1.5), 2.94326 * d_max / v};
}

}  // namespace

// =============================================================================================
// 1. Derived constants.
// =============================================================================================

// Closed forms of the paper (Section 3.3/3.4) for identical materials; 1e-14 relative (roundoff).
TEST(ContactLawConstants, SandSandEquivalentModuli) {
  const PairLaw law = make_law(0.01, Tension::clipped);
  const double e = 17.0e9, nu = 0.3;
  const double e_eq = e / (2.0 * (1.0 - nu * nu));              // 9.3406593e9 Pa
  const double g_eq = e / (4.0 * (2.0 - nu) * (1.0 + nu));      // 1.9230769e9 Pa
  EXPECT_NEAR(law.e_eq, e_eq, 1e-14 * e_eq);
  EXPECT_NEAR(law.g_eq, g_eq, 1e-14 * g_eq);
  EXPECT_NEAR(law.e_eq, 9.340659340659341e9, 1e-12 * e_eq);  // hand value, 17e9/1.82
  EXPECT_NEAR(law.g_eq, 1.923076923076923e9, 1e-12 * g_eq);  // hand value, 17e9/8.84
}

// Mixed formula for sand on steel, and symmetry of the pair; 1e-14 relative.
TEST(ContactLawConstants, SandSteelEquivalentModuli) {
  const PairLaw ab = make_law(0.01, Tension::clipped, 0.35, 0.0, 0.0, LimitForce::hertz, true, sand(), steel());
  const PairLaw ba = make_law(0.01, Tension::clipped, 0.35, 0.0, 0.0, LimitForce::hertz, true, steel(), sand());
  const double es = 17.0e9, ew = 200.0e9, nu = 0.3;
  const double e_eq = 1.0 / ((1 - nu * nu) / es + (1 - nu * nu) / ew);
  const double g_eq = 1.0 / (2 * (2 - nu) * (1 + nu) / es + 2 * (2 - nu) * (1 + nu) / ew);
  EXPECT_NEAR(ab.e_eq, e_eq, 1e-14 * e_eq);
  EXPECT_NEAR(ab.g_eq, g_eq, 1e-14 * g_eq);
  EXPECT_NEAR(ab.e_eq, 1.72178052362e10, 1e-10 * e_eq);  // hand value
  EXPECT_NEAR(ab.g_eq, 3.54484225452e9, 1e-10 * g_eq);  // hand value
  EXPECT_DOUBLE_EQ(ab.e_eq, ba.e_eq);
  EXPECT_DOUBLE_EQ(ab.g_eq, ba.g_eq);
  // Table 2 has nu = 0.3 on both sides, which cannot tell nu_i from nu_j: glass (48 GPa, 0.2) on steel.
  const Material glass{48.0e9, 0.2, 2800.0};
  const PairLaw gs = make_law(0.5, Tension::clipped, 0.0, 0.0, 0.0, LimitForce::hertz, true, glass, steel());
  const PairLaw sg = make_law(0.5, Tension::clipped, 0.0, 0.0, 0.0, LimitForce::hertz, true, steel(), glass);
  for (const PairLaw* l : {&gs, &sg}) {
    EXPECT_NEAR(l->e_eq, 4.0733197556e10, 1e-10 * 4.07e10);  // 1/((1-0.04)/48e9 + (1-0.09)/200e9)
    EXPECT_NEAR(l->g_eq, 8.920606601e9, 1e-10 * 8.92e9);     // 1/(2*1.8*1.2/48e9 + 2*1.7*1.3/200e9)
  }
}

// Pull-off 1.5 pi R_min W (eq. 6), read both from the constant and from the force function at a
// contact with Hertz force exactly 0 in the limit (tiny overlap): 1e-12 relative.
TEST(ContactLawConstants, PullOffForce) {
  for (double w : {0.3, 0.5, 0.7}) {
    const PairLaw law = make_law(0.01, Tension::clipped, 0.5, 0.3, w);
    EXPECT_TRUE(law.cohesive());
    EXPECT_NEAR(law.pulloff_per_radius, 1.5 * kPi * w, 1e-14 * w);
    // Unequal spheres: R_min = 1 mm. Hertz at delta = 1e-16 m is ~1e-16 N, far below 1e-12 * pull-off.
    PairGeometry g = pair_geometry(Vec3::UnitZ(), 1e-16, 1.0e-3, 2.0e-3, 2100, 2100);
    const double pulloff = 1.5 * kPi * 1.0e-3 * w;  // 2.356e-3 N for W = 0.5
    ContactHistory h;
    h.normal_force = -pulloff;  // a resting contact: its last force was the same
    const ContactForce f = evaluate(law, g, h, 1e-6);
    EXPECT_NEAR(f.force_i.z(), -pulloff, 1e-12 * pulloff);
  }
  EXPECT_FALSE(make_law(0.5, Tension::clipped).cohesive());
}

// Tangential dashpot: coefficient sqrt(2/3) alpha (1e-14 relative), and the force it gives at zero spring
// (dt = 0, so the spring stays 0): F_t = -sqrt(2/3) alpha sqrt(m_eq k_t) v_t, 1e-12 relative.
TEST(ContactLawConstants, TangentialDampingIsSqrtTwoThirdsOfNormal) {
  for (Tension t : {Tension::clipped, Tension::allowed}) {
    for (double e : {0.01, 0.3, 0.5, 0.9}) {
      const PairLaw law = make_law(e, t, 0.5);
      const double alpha = damping_for_restitution(e, t);
      EXPECT_NEAR(law.damping_normal, alpha, 1e-14 * alpha);
      EXPECT_NEAR(law.damping_tangential, std::sqrt(2.0 / 3.0) * alpha, 1e-14 * alpha);

      const Vec3 n = Vec3(1, 2, 3).normalized();
      PairGeometry g = pair_geometry(n, 1e-6, 1e-3, 1e-3, 2100, 2100);
      const Vec3 vt = 1e-3 * some_tangent(n);
      g.v_rel = vt;
      ContactHistory h;
      const ContactForce f = evaluate(law, g, h, 0.0);
      const double kt = 8.0 * law.g_eq * std::sqrt(g.r_eq * g.overlap);
      const Vec3 expected = -std::sqrt(2.0 / 3.0) * alpha * std::sqrt(g.m_eq * kt) * vt;
      const Vec3 ft = f.force_i - f.force_i.dot(n) * n;
      EXPECT_NEAR((ft - expected).norm(), 0.0, 1e-12 * expected.norm()) << "e=" << e;
    }
  }
  // e = 1: alpha = 0, no dashpot at all.
  const PairLaw elastic = make_law(1.0, Tension::allowed, 0.5);
  EXPECT_EQ(elastic.damping_normal, 0.0);
  EXPECT_EQ(elastic.damping_tangential, 0.0);
}

// Disabled tangential damping: coefficient exactly 0 and F_t exactly 0 at zero spring.
TEST(ContactLawConstants, TangentialDampingDisabled) {
  const PairLaw law = make_law(0.01, Tension::clipped, 0.5, 0.0, 0.0, LimitForce::hertz, false);
  EXPECT_GT(law.damping_normal, 0.0);
  EXPECT_EQ(law.damping_tangential, 0.0);
  PairGeometry g = pair_geometry(Vec3::UnitZ(), 1e-6, 1e-3, 1e-3, 2100, 2100);
  g.v_rel = Vec3(1e-2, -2e-2, 0);
  ContactHistory h;
  const ContactForce f = evaluate(law, g, h, 0.0);
  EXPECT_EQ(f.force_i.x(), 0.0);
  EXPECT_EQ(f.force_i.y(), 0.0);
}

TEST(ContactLawConstants, MakeRejectsBadInputs) {
  const auto make = [](Material a, Material b, double e) {
    PairInput in;
    in.restitution = e;
    return PairLaw::make(a, b, in, ModelOptions{});
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (double nu : {-1.0, -1.5, 0.5, 0.6, nan}) {
    EXPECT_THROW(make({17e9, nu, 2100}, sand(), 0.5), std::invalid_argument) << "nu=" << nu;
    EXPECT_THROW(make(sand(), {17e9, nu, 2100}, 0.5), std::invalid_argument) << "nu=" << nu;
  }
  for (double e : {0.0, -0.1, 1.0 + 1e-12, 1.5, nan})
    EXPECT_THROW(make(sand(), sand(), e), std::invalid_argument) << "e=" << e;
  for (double ym : {0.0, -17e9, nan}) {
    EXPECT_THROW(make({ym, 0.3, 2100}, sand(), 0.5), std::invalid_argument) << "E=" << ym;
    EXPECT_THROW(make(sand(), {ym, 0.3, 2100}, 0.5), std::invalid_argument) << "E=" << ym;
  }
  // Boundaries that are inside the admissible set.
  EXPECT_NO_THROW(make({17e9, -0.99, 2100}, sand(), 0.5));
  EXPECT_NO_THROW(make({17e9, 0.499, 2100}, sand(), 0.5));
  EXPECT_NO_THROW(make(sand(), sand(), 1.0));
  EXPECT_NO_THROW(make(sand(), sand(), 1e-3));
  // Negative friction, rolling friction, cohesion.
  PairInput bad;
  bad.friction = -0.1;
  EXPECT_THROW(PairLaw::make(sand(), sand(), bad, {}), std::invalid_argument);
  bad = PairInput{};
  bad.rolling_friction = -0.1;
  EXPECT_THROW(PairLaw::make(sand(), sand(), bad, {}), std::invalid_argument);
  bad = PairInput{};
  bad.cohesion_energy = -0.1;
  EXPECT_THROW(PairLaw::make(sand(), sand(), bad, {}), std::invalid_argument);
}

// With Tension::allowed the impact is captured (never separates) for alpha above ~2.25 (e(2.0) = 1.87e-3,
// e(2.1) = 1.86e-4, e(2.2) = 3.1e-8); the map must treat a captured impact as e = 0 while bracketing, so
// small attainable restitutions (alpha in (2, 2.05) gives e = 1e-3) are still found, quickly.
TEST(ContactLawConstants, AllowedTensionSmallRestitutionIsReachable) {
  PairLaw law;
  ASSERT_NO_THROW(law = make_law(1e-3, Tension::allowed));
  EXPECT_GT(law.damping_normal, 2.0);
  EXPECT_LT(law.damping_normal, 2.05);
  EXPECT_NEAR(restitution_of_damping(law.damping_normal, Tension::allowed), 1e-3, 1e-9);
}

// =============================================================================================
// 2. Normal force.
// =============================================================================================

// Static contact: F = (4/3 E_eq sqrt(R_eq) delta^1.5 - 1.5 pi R_min W) n, no tangential part, no torque,
// for a resting contact (its last normal force the same, so the implicit dashpot's estimate of the
// end-of-step normal velocity is 0). 1e-12 relative to the larger of the two terms (roundoff only).
TEST(ContactLawNormal, StaticForceIsHertzMinusPullOff) {
  const Vec3 n = Vec3(-0.3, 0.5, 0.8).normalized();
  for (Tension t : {Tension::clipped, Tension::allowed}) {
    for (double w : {0.0, 0.3, 0.5}) {
      const PairLaw law = make_law(0.01, t, 0.5, 0.3, w);
      for (double delta : {1e-9, 1e-7, 1e-6, 1e-5}) {
        for (double rj : {1.0e-3, 2.5e-3, 0.0}) {  // equal, unequal, wall
          PairGeometry g = pair_geometry(n, delta, 1.0e-3, rj, 2100, 2100);
          const double hz = hertz_force(law.e_eq, g.r_eq, delta);
          const double pulloff = 1.5 * kPi * g.r_pulloff * w;
          ContactHistory h;
          h.normal_force = hz - pulloff;
          const ContactForce f = evaluate(law, g, h, 1e-6);
          const double scale = std::max(hz, pulloff);
          EXPECT_NEAR((f.force_i - (hz - pulloff) * n).norm(), 0.0, 1e-12 * scale)
              << "delta=" << delta << " rj=" << rj << " W=" << w;
          EXPECT_NEAR(f.normal_elastic, hz, 1e-12 * hz);
          EXPECT_NEAR(h.normal_force, hz - pulloff, 1e-12 * scale);  // the history carries the force applied
          EXPECT_EQ(f.torque_i.norm(), 0.0);
          EXPECT_EQ(f.torque_j.norm(), 0.0);
        }
      }
    }
  }
}

// Moving contact: F_n = K delta^1.5 - gamma v_end - pull-off, gamma = alpha sqrt(m_eq K) delta^(1/4), with the
// visco-elastic part clipped at 0 for Tension::clipped. The dashpot sees the end-of-step estimate
// v_end = (v_n + c (K delta^1.5 - P - F_last)) / (1 + c gamma), c = dt / (2 m_eq), F_last the contact's force of
// the last step (history): implicit in the contact's own force. dt = 0 gives the explicit v_end = v_n.
// 1e-12 relative.
TEST(ContactLawNormal, DashpotAndTensionRule) {
  const Vec3 n = Vec3::UnitZ();
  const double w = 0.5, delta = 1e-6;
  for (double dt : {0.0, 1e-7, 1e-6})
    for (double f_last : {0.0, 0.05})
      for (double vn : {-1.0, -0.01, 0.01, 0.1, 1.0}) {  // > 0: separating
        for (Tension t : {Tension::clipped, Tension::allowed}) {
          const PairLaw law = make_law(0.3, t, 0.0, 0.0, w);
          PairGeometry g = pair_geometry(n, delta, 1.0e-3, 1.0e-3, 2100, 2100);
          g.v_rel = vn * n;
          ContactHistory h;
          h.normal_force = f_last;
          const ContactForce f = evaluate(law, g, h, dt);
          const double k = 4.0 / 3.0 * law.e_eq * std::sqrt(g.r_eq);
          const double alpha = damping_for_restitution(0.3, t);
          const double hz = k * std::pow(delta, 1.5), pulloff = 1.5 * kPi * 1e-3 * w;
          const double gamma = alpha * std::sqrt(g.m_eq * k) * std::pow(delta, 0.25);
          const double c = 0.5 * dt / g.m_eq;
          const double v_end = (vn + c * (hz - pulloff - f_last)) / (1 + c * gamma);
          double visco = hz - gamma * v_end;
          if (t == Tension::clipped) visco = std::max(visco, 0.0);
          const double expected = visco - pulloff;
          EXPECT_NEAR(f.force_i.z(), expected, 1e-12 * std::max(std::abs(expected), 1e-3)) << "vn=" << vn << " dt=" << dt;
          EXPECT_NEAR(h.normal_force, expected, 1e-12 * std::max(std::abs(expected), 1e-3));
        }
      }
}

TEST(ContactLawNormal, OpenContactGivesZeroAndResetsHistory) {
  const PairLaw law = make_law(0.3, Tension::clipped, 0.5, 0.3, 0.5);
  PairGeometry g = pair_geometry(Vec3::UnitZ(), 0.0, 1e-3, 1e-3, 2100, 2100);
  g.v_rel = Vec3(1, 2, -3);
  g.omega_i = Vec3(10, 0, 0);
  for (double ov : {0.0, -1e-9}) {
    g.overlap = ov;
    ContactHistory h;
    h.tangential = Vec3(1e-7, 0, 0);
    h.rolling = Vec3(0, 1e-3, 0);
    const ContactForce f = evaluate(law, g, h, 1e-6);
    EXPECT_EQ(f.force_i.norm(), 0.0);
    EXPECT_EQ(f.torque_i.norm() + f.torque_j.norm(), 0.0);
    EXPECT_EQ(h.tangential.norm() + h.rolling.norm(), 0.0);
  }
}

// =============================================================================================
// 3. Restitution of a binary impact integrated with the force function.
// =============================================================================================

// Two equal sand spheres, R = 1 mm, rho = 2100, paper material, no cohesion or friction; dt = t_c / 2000
// with t_c the damped contact duration from the scaled map (t* = delta*/v, delta* = (m v^2/K)^(2/5)) or
// the elastic Hertz duration, whichever is shorter. Tolerance: |e_out - e| <= 2e-3 at 0.1, 1, 10 m/s,
// and the three speeds agree to 1e-3 (velocity independence of the delta^(1/4) dashpot).
TEST(ContactLawImpact, RestitutionReproducedForBothTensionRules) {
  const double radius = 1e-3, rho = 2100;
  const double m_eq = 0.5 * sphere_mass(radius, rho), r_eq = 0.5 * radius;
  for (Tension t : {Tension::allowed, Tension::clipped}) {
    for (double e : {0.01, 0.3, 0.5, 0.9}) {
      const PairLaw law = make_law(e, t);
      const double k = 4.0 / 3.0 * law.e_eq * std::sqrt(r_eq);
      double e_min = 1e9, e_max = -1e9;
      for (double v : {0.1, 1.0, 10.0}) {
        const double delta_star = std::pow(m_eq * v * v / k, 0.4);
        const double tc_damped = scaled_contact_duration(law.damping_normal, t) * delta_star / v;
        const double tc_elastic = hertz_impact(law.e_eq, r_eq, m_eq, v).t_c;
        const double dt = std::min(tc_damped, tc_elastic) / 2000.0;
        const ImpactResult r = binary_impact(law, radius, rho, v, dt);
        std::printf("[ e_out  ] tension=%-7s e=%.2f v=%5.1f m/s: e_out=%.6f (err %+.2e) t_c=%.4e s steps=%ld\n",
                    t == Tension::allowed ? "allowed" : "clipped", e, v, r.restitution, r.restitution - e,
                    r.duration, r.steps_in_contact);
        EXPECT_NEAR(r.restitution, e, 2e-3) << "e=" << e << " v=" << v;
        e_min = std::min(e_min, r.restitution);
        e_max = std::max(e_max, r.restitution);
      }
      EXPECT_LT(e_max - e_min, 1e-3) << "velocity dependence, e=" << e;
    }
  }
}

// The tension rule matters: the alpha built for Tension::allowed, used with the clipped force, loses
// less energy (no attractive dashpot phase) and gives e well above the request. Assert e_out - 0.3 > 0.01.
TEST(ContactLawImpact, AllowedAlphaWithClippedRuleGivesDifferentRestitution) {
  const double radius = 1e-3, rho = 2100, v = 1.0;
  PairLaw law = make_law(0.3, Tension::allowed);
  law.tension = Tension::clipped;  // alpha of `allowed`, force rule `clipped`
  const double m_eq = 0.5 * sphere_mass(radius, rho);
  const double dt = hertz_impact(law.e_eq, 0.5 * radius, m_eq, v).t_c / 2000.0;
  const ImpactResult r = binary_impact(law, radius, rho, v, dt);
  // Independent reference for this mismatched case: the scaled map with the clipped rule.
  const double e_ref = restitution_of_damping(law.damping_normal, Tension::clipped);
  std::printf("[ e_out  ] alpha(allowed, e=0.3)=%.6f with clipped force: e_out=%.6f (map: %.6f)\n",
              law.damping_normal, r.restitution, e_ref);
  EXPECT_GT(r.restitution - 0.3, 0.01);
  EXPECT_NEAR(r.restitution, e_ref, 2e-3);
}

// =============================================================================================
// 4. Hertz elastic impact, Chung & Ooi (2011) CO-1, glass.
// =============================================================================================

// Glass R = 0.01 m, E = 48 GPa, nu = 0.2, rho = 2800, v = +-10 m/s, e = 1. Reference table (4 digits):
// d_max = 274.1 um, F_max = 10.697 kN, t_c = 40.34 us, within 0.5 %; and the unrounded closed forms
// within 1e-4; rebound |v'|/|v| = 1 +- 1e-4. dt = t_c / 2000.
TEST(ContactLawImpact, HertzElasticImpactChungOoiCO1) {
  const Material glass{48.0e9, 0.20, 2800.0};
  const double radius = 0.01, rho = 2800, v = 20.0;
  const PairLaw law = make_law(1.0, Tension::allowed, 0.35, 0.0, 0.0, LimitForce::hertz, true, glass, glass);
  EXPECT_NEAR(law.e_eq, 25.0e9, 1e-3 * 25.0e9);  // table: E* = 25.00 GPa
  const double m_eq = 0.5 * sphere_mass(radius, rho);
  EXPECT_NEAR(m_eq, 5.8643e-3, 1e-4 * 5.8643e-3);  // table: M* = 5.8643e-3 kg
  const HertzImpact ref = hertz_impact(law.e_eq, 0.5 * radius, m_eq, v);
  const ImpactResult r = binary_impact(law, radius, rho, v, ref.t_c / 2000.0);
  std::printf("[ CO-1   ] d_max=%.5f um (274.1)  F_max=%.5f kN (10.697)  t_c=%.5f us (40.34)  e=%.8f\n",
              r.max_overlap * 1e6, r.max_force * 1e-3, r.duration * 1e6, r.restitution);
  EXPECT_NEAR(r.max_overlap, 274.1e-6, 5e-3 * 274.1e-6);
  EXPECT_NEAR(r.max_force, 10.697e3, 5e-3 * 10.697e3);
  EXPECT_NEAR(r.duration, 40.34e-6, 5e-3 * 40.34e-6);
  EXPECT_NEAR(r.max_overlap, ref.d_max, 1e-4 * ref.d_max);
  EXPECT_NEAR(r.max_force, ref.f_max, 1e-4 * ref.f_max);
  EXPECT_NEAR(r.duration, ref.t_c, 1e-4 * ref.t_c);
  EXPECT_NEAR(r.restitution, 1.0, 1e-4);
}

// =============================================================================================
// 5. Tangential force.
// =============================================================================================

// Constant overlap, constant tangential sliding velocity. Before slip:
//   F_t = -k_t (k v_t dt) - gamma_t v_t,  k_t = 8 G_eq sqrt(R_eq delta), gamma_t = sqrt(2/3) alpha sqrt(m k_t)
// (1e-10 relative: the spring is a running sum of k increments). After slip: |F_t| = mu K delta^1.5
// exactly (1e-12), F_t antiparallel to v_t (1e-12), and the spring alone carries the cap, k_t|xi| = cap
// (1e-12; the old LAMMPS-style rule stored k_t|xi| + gamma_t|v_t| = cap), and stays constant. The normal force
// stays the Hertz force (1e-12).
TEST(ContactLawTangential, LinearSpringThenCoulombCap) {
  const double mu = 0.5, delta = 1e-6, dt = 1e-7;
  const PairLaw law = make_law(0.5, Tension::clipped, mu);
  const Vec3 n = Vec3(0.2, -0.4, 1.0).normalized();
  PairGeometry g = pair_geometry(n, delta, 1e-3, 1e-3, 2100, 2100);
  const Vec3 vt = 1e-3 * some_tangent(n);
  g.v_rel = vt;
  const double kt = 8.0 * law.g_eq * std::sqrt(g.r_eq * delta);
  const double gamma_t = std::sqrt(2.0 / 3.0) * damping_for_restitution(0.5, Tension::clipped) * std::sqrt(g.m_eq * kt);
  const double hz = hertz_force(law.e_eq, g.r_eq, delta);
  const double cap = mu * hz;
  ASSERT_LT(gamma_t * vt.norm(), 0.1 * cap);  // damping alone well below the cap
  ContactHistory h;
  h.normal_force = hz;  // a resting contact: the normal force stays the Hertz force
  int linear_steps = 0, capped_steps = 0;
  for (int k = 1; k <= 6000; ++k) {
    const ContactForce f = evaluate(law, g, h, dt);
    const Vec3 ft = f.force_i - f.force_i.dot(n) * n;
    EXPECT_NEAR(f.force_i.dot(n), hz, 1e-12 * hz);
    const Vec3 linear = -kt * (k * dt) * vt - gamma_t * vt;
    if (linear.norm() < cap * (1 - 1e-9)) {
      ++linear_steps;
      EXPECT_NEAR((ft - linear).norm(), 0.0, 1e-10 * linear.norm()) << "step " << k;
      EXPECT_NEAR((h.tangential - k * dt * vt).norm(), 0.0, 1e-10 * k * dt * vt.norm());
    } else if (linear.norm() > cap * (1 + 1e-9)) {
      ++capped_steps;
      EXPECT_NEAR(ft.norm(), cap, 1e-12 * cap) << "step " << k;
      EXPECT_NEAR((ft + cap * vt.normalized()).norm(), 0.0, 1e-12 * cap);
      EXPECT_NEAR(kt * h.tangential.norm(), cap, 1e-12 * cap);
      EXPECT_NEAR((kt * h.tangential + ft).norm(), 0.0, 1e-12 * cap);  // xi = -F_t / k_t
      EXPECT_NEAR(h.tangential.dot(n), 0.0, 1e-12 * h.tangential.norm());
    }
  }
  std::printf("[ slip   ] k_t=%.6e N/m cap=%.6e N linear steps=%d capped steps=%d (expected slip at step %.1f)\n",
              kt, cap, linear_steps, capped_steps, (cap - gamma_t * vt.norm()) / (kt * dt * vt.norm()));
  EXPECT_GT(linear_steps, 1000);
  EXPECT_GT(capped_steps, 1000);
}

// The spring is rotated into the new tangent plane keeping its length: |xi'| = |xi| (1e-14),
// xi'.n' = 0 (1e-14 |xi|), xi' parallel to the projection of xi (1e-14), and F_t = -k_t xi' at v = 0.
TEST(ContactLawTangential, SpringRotatedIntoNewTangentPlane) {
  const PairLaw law = make_law(0.5, Tension::clipped, 0.5);
  const Vec3 n0 = Vec3(0.3, 0.1, 1.0).normalized();
  const Vec3 xi0 = 1e-8 * (some_tangent(n0) + 0.5 * n0.cross(some_tangent(n0)));
  for (double angle : {1e-6, 0.01, 0.3}) {
    const Eigen::AngleAxisd rot(angle, Vec3(1.0, -2.0, 0.5).normalized());
    const Vec3 n1 = (rot * n0).normalized();
    PairGeometry g = pair_geometry(n1, 1e-6, 1e-3, 1e-3, 2100, 2100);
    ContactHistory h;
    h.tangential = xi0;
    const ContactForce f = evaluate(law, g, h, 1e-7);
    const Vec3 xi1 = h.tangential;
    const Vec3 projected = xi0 - xi0.dot(n1) * n1;
    EXPECT_NEAR(xi1.norm(), xi0.norm(), 1e-14 * xi0.norm()) << "angle " << angle;
    EXPECT_NEAR(xi1.dot(n1), 0.0, 1e-14 * xi0.norm());
    EXPECT_NEAR((xi1.normalized() - projected.normalized()).norm(), 0.0, 1e-14);
    const double kt = 8.0 * law.g_eq * std::sqrt(g.r_eq * g.overlap);
    ASSERT_LT(kt * xi0.norm(), 0.5 * hertz_force(law.e_eq, g.r_eq, g.overlap));  // below the cap
    const Vec3 ft = f.force_i - f.force_i.dot(n1) * n1;
    EXPECT_NEAR((ft + kt * xi1).norm(), 0.0, 1e-12 * kt * xi0.norm());
  }
}

// Contact-point velocity from spin, v_c = v_ij - (r_i w_i + r_j w_j) x n with the lever arms r = R - delta/2
// (Chung & Ooi CO-7 sign check): counter-rotating equal spheres (contact points move together) give no
// tangential force (exactly 0); co-rotating ones give the damping force of v_t = -(r_i + r_j) w x n, i.e. of
// the slip 2 (R - delta/2) w (1e-12).
TEST(ContactLawTangential, ContactPointVelocityFromSpin) {
  const PairLaw law = make_law(0.5, Tension::clipped, 0.4);
  const Vec3 n = Vec3::UnitX();
  const double r = 1e-3, w = 7.0;
  PairGeometry g = pair_geometry(n, 1e-6, r, r, 2100, 2100);
  ContactHistory h;
  g.omega_i = w * Vec3::UnitY();
  g.omega_j = -w * Vec3::UnitY();
  ContactForce f = evaluate(law, g, h, 0.0);
  EXPECT_EQ(f.force_i.y(), 0.0);
  EXPECT_EQ(f.force_i.z(), 0.0);
  g.omega_j = w * Vec3::UnitY();
  f = evaluate(law, g, h, 0.0);
  ASSERT_DOUBLE_EQ(g.radius_i + g.radius_j, 2.0 * r - 1e-6);  // the centre distance
  const Vec3 vt = -((g.radius_i + g.radius_j) * w * Vec3::UnitY()).cross(n);  // = +(2 R - delta) w z
  const double kt = 8.0 * law.g_eq * std::sqrt(g.r_eq * g.overlap);
  const Vec3 expected = -law.damping_tangential * std::sqrt(g.m_eq * kt) * vt;
  EXPECT_NEAR((f.force_i - f.force_i.dot(n) * n - expected).norm(), 0.0, 1e-12 * expected.norm());
}

// =============================================================================================
// 6. Limit-force rules on an inclined resting contact with cohesion.
// =============================================================================================

// A sand sphere (R = 1 mm, rho = 2100) resting on a steel wall inclined at 30 deg, W = 0.5 J/m^2,
// mu = 0.5, mu_r = 0.3. The overlap is the static equilibrium Hertz = P + L with P = 1.5 pi R W the pull-off
// and L = m g cos(30) the normal load. Size of the effect: P = 2.356e-3 N = 27.3 particle weights
// (m g = 8.64e-5 N; 16.4 weights for the 3-D W = 0.3), so with L = 0.866 m g the caps are in the ratio
//   hertz : net : hertz_pulloff = (P + L) : L : (2P + L) = 32.5 : 1 : 64.0
// i.e. rule `net` lets a resting cohesive contact slide ~30x more easily than `hertz`. The default
// `repulsive` (Hertz + dashpot >= 0, no cohesion) equals `hertz` at rest (v_n = 0): P + L. Its dashpot
// part is checked by ContactLawLimitForce.RepulsiveRuleIsClippedViscoElasticWithoutCohesion.
// Caps read by driving the spring (tangential / rolling) to slip: 1e-10 relative.
TEST(ContactLawLimitForce, CoulombAndRollingCapsPerRule) {
  const double radius = 1e-3, rho = 2100, w = 0.5, mu = 0.5, mu_r = 0.3, g_acc = 9.82;
  const double theta = 30.0 * kPi / 180.0;
  const double m = sphere_mass(radius, rho);
  const double load = m * g_acc * std::cos(theta);
  const double pulloff = 1.5 * kPi * radius * w;
  const Vec3 n = Vec3(-std::sin(theta), 0.0, std::cos(theta));  // wall normal, pointing to the sphere
  const Vec3 downslope = Vec3(-std::cos(theta), 0.0, -std::sin(theta));
  ASSERT_NEAR(n.dot(downslope), 0.0, 1e-15);
  std::printf("[ limit  ] pull-off = %.4e N = %.2f particle weights; L = %.4e N\n", pulloff, pulloff / (m * g_acc),
              load);
  double caps[4] = {0, 0, 0, 0};
  int idx = 0;
  for (LimitForce rule : {LimitForce::hertz, LimitForce::net, LimitForce::hertz_pulloff, LimitForce::repulsive}) {
    for (Tension t : {Tension::clipped, Tension::allowed}) {
      const PairLaw law = make_law(0.01, t, mu, mu_r, w, rule, true, sand(), steel());
      const double k = 4.0 / 3.0 * law.e_eq * std::sqrt(radius);
      const double delta = std::pow((pulloff + load) / k, 2.0 / 3.0);
      PairGeometry g = pair_geometry(n, delta, radius, 0.0, rho, 0.0);
      // Static equilibrium: the net normal force carries exactly the load (1e-12 relative to P).
      {
        ContactHistory h0;
        h0.normal_force = load;  // resting
        const ContactForce f0 = evaluate(law, g, h0, 1e-6);
        EXPECT_NEAR(f0.force_i.dot(n), load, 1e-12 * pulloff);
      }
      const double expected_limit = rule == LimitForce::hertz || rule == LimitForce::repulsive ? pulloff + load
                                    : rule == LimitForce::net                                   ? load
                                                                                                : 2.0 * pulloff + load;
      // Tangential: slide down-slope slowly until the force saturates.
      // (1 um/s, dt = 10 us: the dashpot force 4e-6 N stays below even the `net` cap 3.7e-5 N.)
      g.v_rel = 1e-6 * downslope;
      ContactHistory h;
      h.normal_force = load;
      ContactForce f;
      for (int s = 0; s < 20000; ++s) f = evaluate(law, g, h, 1e-5);
      const Vec3 ft = f.force_i - f.force_i.dot(n) * n;
      EXPECT_NEAR(ft.norm(), mu * expected_limit, 1e-10 * mu * expected_limit) << "rule " << idx;
      EXPECT_LT(ft.dot(downslope), 0.0);  // friction acts up-slope
      // Rolling without slip: v_rel = r_i w x n (r_i = R - delta, the lever arm to the wall surface) cancels
      // the contact-point velocity; w = 1e-3 rad/s keeps
      // the rolling dashpot (~1e-9 N m) below the `net` cap (2.2e-8 N m).
      g.omega_i = 1e-3 * n.cross(downslope);
      g.v_rel = g.radius_i * g.omega_i.cross(n);
      ContactHistory hr;
      hr.normal_force = load;
      ContactForce fr;
      for (int s = 0; s < 20000; ++s) fr = evaluate(law, g, hr, 1e-5);
      EXPECT_NEAR((fr.force_i - fr.force_i.dot(n) * n).norm(), 0.0, 1e-12 * load);  // no sliding
      const double m_cap = mu_r * radius * expected_limit;
      EXPECT_NEAR(fr.torque_i.norm(), m_cap, 1e-10 * m_cap) << "rule " << idx;
      EXPECT_LT(fr.torque_i.dot(g.omega_i), 0.0);
      g.omega_i = Vec3::Zero();
      if (t == Tension::clipped) caps[idx] = ft.norm();
    }
    ++idx;
  }
  std::printf("[ limit  ] Coulomb caps: hertz=%.4e net=%.4e hertz_pulloff=%.4e repulsive=%.4e N; ratio %.2f : 1 : %.2f : %.2f\n",
              caps[0], caps[1], caps[2], caps[3], caps[0] / caps[1], caps[2] / caps[1], caps[3] / caps[1]);
  EXPECT_NEAR(caps[0] / caps[1], (pulloff + load) / load, 1e-9 * caps[0] / caps[1]);
  EXPECT_NEAR(caps[2] / caps[1], (2 * pulloff + load) / load, 1e-9 * caps[2] / caps[1]);
  EXPECT_NEAR(caps[3] / caps[1], (pulloff + load) / load, 1e-9 * caps[3] / caps[1]);
}

// The default `repulsive` rule: cap = mu max(K delta^1.5 - gamma_n v_n, 0) for both tension rules (the
// visco-elastic force clipped at 0, the pull-off excluded; LIGGGHTS). Approaching contacts (v_n < 0) raise
// the cap by the dashpot, separating ones lower it, to exactly 0 once the dashpot exceeds the Hertz force
// (also for Tension::allowed, whose normal force then turns attractive); with and without cohesion the same.
// First step with a spring preloaded beyond the cap: 1e-12 relative (1e-12 of the Hertz force at cap 0).
TEST(ContactLawLimitForce, RepulsiveRuleIsClippedViscoElasticWithoutCohesion) {
  const double mu = 0.5, delta = 1e-7;
  int zero_caps = 0, raised_caps = 0;
  for (Tension t : {Tension::clipped, Tension::allowed}) {
    for (double w : {0.0, 0.5}) {
      for (double vn : {-1.0, -0.1, 0.0, 0.1, 0.5, 2.0}) {  // > 0: separating
        const PairLaw law = make_law(0.3, t, mu, 0.0, w, LimitForce::repulsive);
        PairGeometry g = pair_geometry(Vec3::UnitZ(), delta, 1e-3, 1e-3, 2100, 2100);
        g.v_rel = vn * Vec3::UnitZ();
        ContactHistory h;
        h.tangential = Vec3(1e-5, 0, 0);  // far beyond the cap
        const ContactForce f = evaluate(law, g, h, 0.0);
        const double k = 4.0 / 3.0 * law.e_eq * std::sqrt(g.r_eq);
        const double hz = k * std::pow(delta, 1.5);
        const double visco = hz - law.damping_normal * std::sqrt(g.m_eq * k) * std::pow(delta, 0.25) * vn;
        const double cap = mu * std::max(visco, 0.0);
        EXPECT_NEAR(std::hypot(f.force_i.x(), f.force_i.y()), cap, 1e-12 * std::max(cap, hz))
            << "vn=" << vn << " W=" << w;
        // The normal force still carries the cohesion and the tension rule.
        const double fn = (t == Tension::clipped ? std::max(visco, 0.0) : visco) - 1.5 * kPi * 1e-3 * w;
        EXPECT_NEAR(f.force_i.z(), fn, 1e-12 * std::max({std::abs(fn), hz, 1.5 * kPi * 1e-3 * w}));
        zero_caps += cap == 0.0 ? 1 : 0;
        raised_caps += cap > mu * hz * (1 + 1e-3) ? 1 : 0;
      }
    }
  }
  EXPECT_GT(zero_caps, 0);    // the clip at 0 was exercised
  EXPECT_GT(raised_caps, 0);  // and the dashpot's raise on approach
}

// The `net` rule uses |visco - pull-off| including the dashpot: on a separating contact with clipped
// tension the visco-elastic part is 0, so the cap is mu * pull-off; with `allowed`, mu |K d^1.5 - gamma v - P|.
// Checked on the very first step with a spring preloaded beyond the cap: 1e-12 relative.
TEST(ContactLawLimitForce, NetRuleIncludesDashpotAndTension) {
  const double mu = 0.5, w = 0.5, delta = 1e-7, vn = 0.5;
  for (Tension t : {Tension::clipped, Tension::allowed}) {
    const PairLaw law = make_law(0.3, t, mu, 0.0, w, LimitForce::net);
    PairGeometry g = pair_geometry(Vec3::UnitZ(), delta, 1e-3, 1e-3, 2100, 2100);
    g.v_rel = vn * Vec3::UnitZ();
    ContactHistory h;
    h.tangential = Vec3(1e-5, 0, 0);  // far beyond the cap
    const ContactForce f = evaluate(law, g, h, 0.0);
    const double k = 4.0 / 3.0 * law.e_eq * std::sqrt(g.r_eq);
    double visco = k * std::pow(delta, 1.5) - law.damping_normal * std::sqrt(g.m_eq * k) * std::pow(delta, 0.25) * vn;
    if (t == Tension::clipped) visco = std::max(0.0, visco);
    const double cap = mu * std::abs(visco - 1.5 * kPi * 1e-3 * w);
    EXPECT_NEAR(std::hypot(f.force_i.x(), f.force_i.y()), cap, 1e-12 * cap);
  }
}

// =============================================================================================
// 7. Rolling resistance.
// =============================================================================================

// Unequal spheres (R_i = 1 mm, R_j = 1.5 mm) rolling without slip: w_i = w a, w_j = -(r_i/r_j) w a, a _|_ n,
// with r = R - delta/2 the lever arms, so the contact points do not slide and only the rolling part acts. First step: the elastic
// spring-dashpot M = -k_r w dt - eta w, k_r = 2.25 mu_r^2 R_eq^2 (2 E_eq a), eta = 2 zeta sqrt(I_eq k_r)
// (1e-12). Held for many steps: M = -mu_r R_eq F_limit w/|w| exactly (1e-12 in magnitude and direction),
// torque_j = -torque_i (exact), and the spring alone carries the cap: k_r |theta| = cap, theta = -M / k_r
// (1e-12; the old rule stored k_r |theta| + eta |w| = cap).
TEST(ContactLawRolling, SaturatesAtConstantTorqueOpposingSpin) {
  const double mu_r = 0.3, delta = 1e-6, dt = 1e-6, w = 10.0, ri = 1e-3, rj = 1.5e-3;
  const PairLaw law = make_law(0.01, Tension::clipped, 0.5, mu_r);
  const Vec3 n = Vec3(1.0, 1.0, -0.5).normalized();
  const Vec3 a = some_tangent(n);
  PairGeometry g = pair_geometry(n, delta, ri, rj, 2100, 2100);
  g.omega_i = w * a;
  g.omega_j = -(g.radius_i / g.radius_j) * w * a;
  const Vec3 w_rel = g.omega_i - g.omega_j;
  const double contact_a = std::sqrt(g.r_eq * delta);
  const double kr = 2.25 * mu_r * mu_r * g.r_eq * g.r_eq * 2.0 * law.e_eq * contact_a;
  const double eta = 2.0 * 1.0 * std::sqrt(g.i_eq * kr);
  const double cap = mu_r * g.r_eq * hertz_force(law.e_eq, g.r_eq, delta);
  ContactHistory h;
  ContactForce f = evaluate(law, g, h, dt);
  const Vec3 first = -kr * dt * w_rel - eta * w_rel;
  ASSERT_LT(first.norm(), cap);
  EXPECT_NEAR((f.torque_i - first).norm(), 0.0, 1e-12 * first.norm());
  // No sliding: no tangential force, up to the roundoff of r_i w - r_j (r_i/r_j) w (1e-12 of the Hertz force).
  EXPECT_NEAR(f.force_i.dot(a), 0.0, 1e-12 * hertz_force(law.e_eq, g.r_eq, delta));
  for (int s = 0; s < 5000; ++s) f = evaluate(law, g, h, dt);
  std::printf("[ rolling] cap=%.6e N m, |M|=%.6e, first-step M=%.3e, k_r=%.4e N m/rad\n", cap, f.torque_i.norm(),
              first.norm(), kr);
  EXPECT_NEAR(f.torque_i.norm(), cap, 1e-12 * cap);
  EXPECT_NEAR((f.torque_i + cap * w_rel.normalized()).norm(), 0.0, 1e-12 * cap);
  EXPECT_NEAR((f.torque_i + f.torque_j).norm(), 0.0, 1e-12 * cap);  // rolling parts cancel
  EXPECT_NEAR(kr * h.rolling.norm(), cap, 1e-12 * cap);
  EXPECT_NEAR((kr * h.rolling + f.torque_i).norm(), 0.0, 1e-12 * cap);
}

// Model A (contact.rolling_model: constant_torque, the seed's Eq. 11): the first step, with no history,
// already gives the full cap M = -mu_r R_r F w/|w| (1e-12), R_r = R_eq (rolling_radius: reduced) or 2 R_eq
// (harmonic, the tool's harmonic mean: R for equal spheres); no rolling history is kept; w = 0 gives no
// torque; the limiter caps M at f i_eq |w| / dt (1e-12). The elastic model C's cap and spring scale with the
// same R_r: its saturated torque is mu_r R_r F too.
TEST(ContactLawRolling, ConstantTorqueModelAndRollingRadiusRules) {
  const double mu_r = 0.3, delta = 1e-6, dt = 1e-6, ri = 1e-3, rj = 1.5e-3;
  const Vec3 n = Vec3(0.3, -0.2, 0.9).normalized();
  const Vec3 a = some_tangent(n);
  for (RollingRadius rule : {RollingRadius::reduced, RollingRadius::harmonic}) {
    PairInput in;
    in.restitution = 0.3;
    in.friction = 0.5;
    in.rolling_friction = mu_r;
    ModelOptions opt;
    opt.rolling_model = RollingModel::constant_torque;
    opt.rolling_radius = rule;
    const PairLaw law = PairLaw::make(sand(), sand(), in, opt);
    PairGeometry g = pair_geometry(n, delta, ri, rj, 2100, 2100);
    g.r_roll = rule == RollingRadius::harmonic ? 2.0 * g.r_eq : g.r_eq;  // as the engine sets it
    const double hz = hertz_force(law.e_eq, g.r_eq, delta);
    const double cap = mu_r * g.r_roll * hz;  // the default limit force: repulsive = Hertz at rest
    // Rolling without slip: w_i = 2 a, w_j = -(r_i / r_j) 2 a.
    g.omega_i = 2.0 * a;
    g.omega_j = -(g.radius_i / g.radius_j) * 2.0 * a;
    const Vec3 w_rel = g.omega_i - g.omega_j;
    ContactHistory h;
    h.normal_force = hz;
    const ContactForce f = evaluate(law, g, h, dt);
    EXPECT_NEAR((f.torque_i + cap * w_rel.normalized()).norm(), 0.0, 1e-12 * cap);
    EXPECT_NEAR((f.torque_i + f.torque_j).norm(), 0.0, 1e-12 * cap);
    EXPECT_EQ(h.rolling, Vec3::Zero());
    if (rule == RollingRadius::harmonic) {
      EXPECT_NEAR(g.r_roll, 2 * ri * rj / (ri + rj), 1e-18);
    }
    // The rolling part of torque_i: torque_i minus the tangential force's moment -r_i n x F_t.
    auto rolling_torque = [&](const ContactForce& cf) {
      const Vec3 ft = cf.force_i - cf.force_i.dot(n) * n;
      return Vec3(cf.torque_i + g.radius_i * n.cross(ft));
    };
    // No relative rolling: no rolling torque (to the roundoff of recovering it, 1e-12 of r_i |F|).
    const double recovery = 1e-12 * g.radius_i * hz;
    g.omega_i = g.omega_j = Vec3::Zero();
    EXPECT_LT(rolling_torque(evaluate(law, g, h, dt)).norm(), recovery);
    // The limiter: a slow relative rolling (w = 1e-3 rad/s) gets f i_eq |w| / dt, far below the cap.
    ModelOptions lim = opt;
    lim.rolling_limiter = 0.08;
    const PairLaw limited = PairLaw::make(sand(), sand(), in, lim);
    g.omega_i = 1e-3 * a;
    const double m_lim = 0.08 * g.i_eq * 1e-3 / dt;
    ASSERT_LT(m_lim, cap);
    EXPECT_NEAR((rolling_torque(evaluate(limited, g, h, dt)) + m_lim * a).norm(), 0.0, 1e-12 * m_lim + recovery);
    // Model C under the same rule saturates at the same cap.
    ModelOptions elastic = opt;
    elastic.rolling_model = RollingModel::elastic;
    const PairLaw model_c = PairLaw::make(sand(), sand(), in, elastic);
    g.omega_i = 2.0 * a;
    g.omega_j = -(g.radius_i / g.radius_j) * 2.0 * a;
    ContactHistory hc;
    hc.normal_force = hz;
    ContactForce fc;
    for (int s = 0; s < 5000; ++s) fc = evaluate(model_c, g, hc, dt);
    EXPECT_NEAR((fc.torque_i + cap * w_rel.normalized()).norm(), 0.0, 1e-12 * cap);
  }
}

// contact.pulloff_radius: min (the seed's R_min, default) or reduced (JKR's R_eq) between particles; the
// engine passes the chosen radius as r_pulloff. The law's static force is Hertz - 1.5 pi r_pulloff W (1e-12).
TEST(ContactLawConstants, PullOffRadiusRules) {
  const double w = 0.5, delta = 1e-6, ri = 1e-3, rj = 3e-3;
  const PairLaw law = make_law(0.3, Tension::clipped, 0.5, 0.0, w);
  for (PulloffRadius rule : {PulloffRadius::min, PulloffRadius::reduced}) {
    PairGeometry g = pair_geometry(Vec3::UnitZ(), delta, ri, rj, 2100, 2100);
    g.r_pulloff = rule == PulloffRadius::reduced ? g.r_eq : std::min(ri, rj);
    const double hz = hertz_force(law.e_eq, g.r_eq, delta);
    const double pulloff = 1.5 * kPi * (rule == PulloffRadius::reduced ? ri * rj / (ri + rj) : ri) * w;
    ContactHistory h;
    h.normal_force = hz - pulloff;
    EXPECT_NEAR(evaluate(law, g, h, 1e-6).force_i.z(), hz - pulloff, 1e-12 * std::max(hz, pulloff));
  }
}

// contact.damping: tool sets alpha = sqrt(5) beta(e), beta = -ln e / sqrt(pi^2 + ln^2 e), whatever the tension
// rule. That coefficient is the exact one for the allowed-tension impact (the map inverts to it within 1e-4
// relative, e = 0.01 .. 0.9), so with tension allowed the tool's rule and the default agree; with the
// default clipping it under-damps: the scaled impact gives e = 0.173 for a requested 0.01 (documented in
// cases/README.md; 3 digits).
TEST(ContactLawConstants, ToolDampingRule) {
  for (double e : {0.01, 0.03, 0.07, 0.2, 0.5, 0.9}) {
    const double ln_e = std::log(e);
    const double tool = std::sqrt(5.0) * -ln_e / std::sqrt(kPi * kPi + ln_e * ln_e);
    EXPECT_NEAR(tool_damping_coefficient(e), tool, 1e-14 * tool);
    EXPECT_NEAR(damping_for_restitution(e, Tension::allowed), tool, 1e-4 * tool) << e;
    ModelOptions opt;
    opt.damping = DampingRule::tool;
    PairInput in;
    in.restitution = e;
    EXPECT_NEAR(PairLaw::make(sand(), sand(), in, opt).damping_normal, tool, 1e-14 * tool);
    opt.damping = DampingRule::exact;
    EXPECT_NEAR(PairLaw::make(sand(), sand(), in, opt).damping_normal, damping_for_restitution(e, Tension::clipped),
                1e-14 * tool);
  }
  EXPECT_NEAR(restitution_of_damping(tool_damping_coefficient(0.01), Tension::clipped), 0.173, 5e-4);
  EXPECT_THROW(tool_damping_coefficient(0.0), std::invalid_argument);
}

// contact.preset: star_ccm is the documented set; "default" the engine's own; any other name is refused.
TEST(ContactLawConstants, ModelPresets) {
  const ModelOptions d = model_preset("default");
  EXPECT_EQ(d.rolling_model, RollingModel::elastic);
  EXPECT_EQ(d.damping, DampingRule::exact);
  const ModelOptions s = model_preset("star_ccm");
  EXPECT_EQ(s.rolling_model, RollingModel::constant_torque);
  EXPECT_EQ(s.rolling_radius, RollingRadius::harmonic);
  EXPECT_EQ(s.damping, DampingRule::tool);
  const ModelOptions p = model_preset("paper_calibrated");
  EXPECT_EQ(p.rolling_radius, RollingRadius::harmonic);
  EXPECT_EQ(p.rolling_model, RollingModel::elastic);
  EXPECT_EQ(p.damping, DampingRule::tool);
  EXPECT_EQ(p.tension, d.tension);
  EXPECT_EQ(p.limit_force, d.limit_force);
  EXPECT_THROW(model_preset("lammps"), std::invalid_argument);
}

// Twisting (relative spin along n) gives no rolling torque (1e-12 of the rolling cap: the roundoff of
// projecting w_rel on the tangent plane), and a spin with both parts is resisted only in its rolling part:
// M antiparallel to the tangential part of w_rel (1e-12).
TEST(ContactLawRolling, TwistingGivesNoRollingTorque) {
  const PairLaw law = make_law(0.3, Tension::clipped, 0.5, 0.3, 0.5);
  const Vec3 n = Vec3(0.0, 0.6, 0.8);
  PairGeometry g = pair_geometry(n, 1e-6, 1e-3, 1e-3, 2100, 2100);
  g.omega_i = 30.0 * n;
  g.omega_j = -20.0 * n;
  const double cap = 0.3 * g.r_eq * hertz_force(law.e_eq, g.r_eq, 1e-6);
  ContactHistory h;
  ContactForce f;
  for (int s = 0; s < 1000; ++s) f = evaluate(law, g, h, 1e-6);
  EXPECT_NEAR(f.torque_i.norm(), 0.0, 1e-12 * cap);
  EXPECT_NEAR(f.torque_j.norm(), 0.0, 1e-12 * cap);
  EXPECT_LT(h.rolling.norm(), 1e-12 * 1000 * 1e-6 * 50.0);  // vs 0.05 rad had the twist been counted
  // Mixed: equal radii, w_i = -w_j, so no sliding from the rolling part; twisting part along n added.
  const Vec3 a = some_tangent(n);
  g.omega_i = 5.0 * a + 30.0 * n;
  g.omega_j = -5.0 * a;
  for (int s = 0; s < 20000; ++s) f = evaluate(law, g, h, 1e-6);
  EXPECT_NEAR((f.torque_i + cap * a).norm(), 0.0, 1e-12 * cap);
  EXPECT_NEAR(f.torque_i.dot(n), 0.0, 1e-12 * cap);
}

// Sliding plus rolling: the tangential torques are -r_i n x F_t and -r_j n x F_t (r = R - delta/2, the lever
// arms), the rolling torques +M and -M, so torque_i + torque_j = -(r_i + r_j) n x F_t. 1e-12 relative to
// R |F_t| + |M|.
TEST(ContactLawRolling, TangentialAndRollingTorqueSplit) {
  const double ri = 1e-3, rj = 2e-3;
  const PairLaw law = make_law(0.3, Tension::clipped, 0.5, 0.3, 0.5);
  const Vec3 n = Vec3(0.5, -0.5, 0.7071).normalized();
  const Vec3 a = some_tangent(n), b = n.cross(a);
  PairGeometry g = pair_geometry(n, 2e-6, ri, rj, 2100, 2100);
  g.v_rel = 0.01 * b;
  g.omega_i = 4.0 * a;
  g.omega_j = -1.0 * a;
  ContactHistory h;
  ContactForce f;
  for (int s = 0; s < 3000; ++s) f = evaluate(law, g, h, 1e-6);
  const Vec3 ft = f.force_i - f.force_i.dot(n) * n;
  const Vec3 m_roll_i = f.torque_i + g.radius_i * n.cross(ft);
  const Vec3 m_roll_j = f.torque_j + g.radius_j * n.cross(ft);
  const double cap = 0.3 * g.r_eq * hertz_force(law.e_eq, g.r_eq, 2e-6);
  const double scale = rj * ft.norm() + cap;
  EXPECT_GT(ft.norm(), 0.0);
  EXPECT_NEAR(m_roll_i.norm(), cap, 1e-12 * scale);  // saturated rolling torque
  EXPECT_NEAR((m_roll_i + m_roll_j).norm(), 0.0, 1e-12 * scale);
  EXPECT_NEAR((m_roll_i + cap * a).norm(), 0.0, 1e-12 * scale);
  EXPECT_NEAR((f.torque_i + f.torque_j + (g.radius_i + g.radius_j) * n.cross(ft)).norm(), 0.0, 1e-12 * scale);
}

// =============================================================================================
// 8. Action-reaction of torques, random geometries.
// =============================================================================================

// The force on j is -force_i by construction. With the lever arms r_i, r_j of the geometry the identity of
// the law is
//   torque_i + torque_j = -(r_i + r_j) n x F_t,   F_t = force_i - (force_i.n) n,
// (the rolling torques cancel). With the engine's arms (r_i + r_j = R_i + R_j - delta = |x_i - x_j|, the
// branch vectors to the mid-overlap point) the rate of total angular momentum about any point,
//   (x_i - x_j) x F_i + torque_i + torque_j = (r_i + r_j) n x F_i + torque_i + torque_j,
// vanishes to round-off (with arms R_i, R_j it was -delta n x F_t, O(delta/R)). At a wall (r_i = R - delta,
// the contact point on the wall surface) the moment of the contact force about the contact point,
// r_i n x F_i + torque_i, is the rolling torque alone. Also: torques have no component along n (no twisting
// torque), F_t _|_ n, |F_t| <= mu F_limit, |M| <= mu_r R_eq F_limit with F_limit per rule (repulsive:
// max(Hertz + dashpot, 0)). 1e-12 relative to R |F| + |M|. 500 random cases (particle-particle and
// particle-wall, all four rules).
TEST(ContactLawActionReaction, RandomGeometriesTorqueBalance) {
  std::mt19937_64 rng(20240611);
  std::uniform_real_distribution<double> u(-1.0, 1.0), u01(0.0, 1.0);
  const LimitForce rules[4] = {LimitForce::repulsive, LimitForce::hertz, LimitForce::net, LimitForce::hertz_pulloff};
  for (int c = 0; c < 500; ++c) {
    const Tension t = c % 2 ? Tension::allowed : Tension::clipped;
    const LimitForce rule = rules[c % 4];
    const double e = std::array{0.01, 0.3, 0.5, 0.9, 1.0}[static_cast<std::size_t>(c % 5)];  // cached map
    const double mu = 0.6 * u01(rng), mu_r = 0.4 * u01(rng), w = 0.7 * u01(rng);
    const PairLaw law = make_law(e, t, mu, mu_r, w, rule, c % 5 != 0, sand(), c % 7 == 0 ? steel() : sand());
    const Vec3 n = Vec3(u(rng), u(rng), u(rng)).normalized();
    const double ri = 0.5e-3 + 1.5e-3 * u01(rng);
    const double rj = c % 7 == 0 ? 0.0 : 0.5e-3 + 1.5e-3 * u01(rng);
    const double delta = std::pow(10.0, -8.0 + 3.0 * u01(rng));
    PairGeometry g = pair_geometry(n, delta, ri, rj, 2100, 2100);
    g.v_rel = Vec3(u(rng), u(rng), u(rng));
    g.omega_i = 100.0 * Vec3(u(rng), u(rng), u(rng));
    g.omega_j = rj > 0 ? Vec3(100.0 * Vec3(u(rng), u(rng), u(rng))) : Vec3(Vec3::Zero());
    ContactHistory h;
    h.tangential = 1e-6 * u01(rng) * Vec3(u(rng), u(rng), u(rng));  // arbitrary, rotated by the law
    h.rolling = 1e-2 * u01(rng) * Vec3(u(rng), u(rng), u(rng));
    const double f_last = 1e-3 * u(rng);
    h.normal_force = f_last;
    const double dt = 1e-7;
    const ContactForce f = evaluate(law, g, h, dt);
    const Vec3 ft = f.force_i - f.force_i.dot(n) * n;
    // Independent limit force from closed forms.
    const double k = 4.0 / 3.0 * law.e_eq * std::sqrt(g.r_eq);
    const double hz = k * std::pow(delta, 1.5);
    const double ai = rj > 0 ? ri - 0.5 * delta : ri - delta, aj = rj > 0 ? rj - 0.5 * delta : 0.0;  // lever arms
    EXPECT_DOUBLE_EQ(g.radius_i, ai);
    EXPECT_DOUBLE_EQ(g.radius_j, aj);
    const Vec3 vc = g.v_rel - (ai * g.omega_i + aj * g.omega_j).cross(n);
    const double pulloff = 1.5 * kPi * g.r_pulloff * w;
    const double gamma = law.damping_normal * std::sqrt(g.m_eq * k) * std::pow(delta, 0.25);
    const double half_dt_per_mass = 0.5 * dt / g.m_eq;
    double visco = hz - gamma * (vc.dot(n) + half_dt_per_mass * (hz - pulloff - f_last)) / (1 + half_dt_per_mass * gamma);
    if (t == Tension::clipped) visco = std::max(visco, 0.0);
    const double limit = rule == LimitForce::repulsive ? std::max(visco, 0.0)
                         : rule == LimitForce::hertz   ? hz
                         : rule == LimitForce::net     ? std::abs(visco - pulloff)
                                                       : hz + pulloff;
    const Vec3 m_roll = f.torque_i + ai * n.cross(ft);
    const double scale = (ri + rj) * f.force_i.norm() + m_roll.norm() + 1e-300;
    EXPECT_NEAR((f.torque_i + f.torque_j + (ai + aj) * n.cross(ft)).norm(), 0.0, 1e-12 * scale) << "case " << c;
    EXPECT_NEAR((f.torque_j + aj * n.cross(ft) + m_roll).norm(), 0.0, 1e-12 * scale) << "case " << c;
    if (rj > 0) {
      // Angular momentum: x_i - x_j = (r_i + r_j) n; the moment of the pair of forces plus both torques is 0.
      const Vec3 branch = (ri + rj - delta) * n;
      EXPECT_NEAR((branch.cross(f.force_i) + f.torque_i + f.torque_j).norm(), 0.0, 1e-12 * scale) << "case " << c;
    } else {
      // Wall: moment about the contact point (x_i - r_i n) is the rolling torque only.
      EXPECT_NEAR((ai * n.cross(f.force_i) + f.torque_i - m_roll).norm(), 0.0, 1e-12 * scale) << "case " << c;
    }
    EXPECT_NEAR(f.torque_i.dot(n), 0.0, 1e-12 * scale) << "case " << c;
    EXPECT_NEAR(f.torque_j.dot(n), 0.0, 1e-12 * scale) << "case " << c;
    EXPECT_NEAR(f.force_i.dot(n), visco - pulloff, 1e-12 * std::max(hz, pulloff) + 1e-12 * std::abs(visco))
        << "case " << c;
    // Caps: F_t and M are recovered from force_i and torque_i, so the roundoff is 1e-12 of |F| and of scale.
    EXPECT_LE(ft.norm(), mu * limit * (1 + 1e-12) + 1e-12 * f.force_i.norm()) << "case " << c;
    EXPECT_LE(m_roll.norm(), mu_r * g.r_eq * limit * (1 + 1e-12) + 1e-12 * scale) << "case " << c;
    EXPECT_NEAR(h.tangential.dot(n), 0.0, 1e-12 * (h.tangential.norm() + 1e-300)) << "case " << c;
    EXPECT_NEAR(h.rolling.dot(n), 0.0, 1e-12 * (h.rolling.norm() + 1e-300)) << "case " << c;
  }
}
