#pragma once
// The Chung & Ooi (2011) impacts of tests/physics/test_chung_ooi.cpp, shared with the report of the
// stick regime (bench/chung_ooi_stick.cpp): the materials, the YAML of a sphere hitting a rigid wall,
// the impact loop with its impulse and overlap moment, and the CO-6 spinning-sphere run.
#include "sim_helpers.hpp"

#include <sandshot/engine/simulation.hpp>

#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

namespace sandshot::testing::chung_ooi {

using sandshot::Vec3;
using sandshot::engine::ParticleState;
using sandshot::engine::Simulation;

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kDeg = kPi / 180.0;

inline std::string num(double x) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", x);
  return buf;
}
inline std::string vec(const Vec3& v) { return "[" + num(v[0]) + ", " + num(v[1]) + ", " + num(v[2]) + "]"; }

struct Mat {
  const char* name;
  double e, nu, rho;
};
// C&O materials (sections as cited per test).
inline const Mat kGlass{"glass", 48e9, 0.20, 2800};
inline const Mat kLimestone{"limestone", 20e9, 0.25, 2500};
inline const Mat kAlCO2{"al_alloy", 70e9, 0.30, 2699};
inline const Mat kMg{"mg_alloy", 40e9, 0.35, 1800};
inline const Mat kAlOxide{"al_oxide", 380e9, 0.23, 4000};
inline const Mat kCastIron{"cast_iron", 100e9, 0.25, 7000};
inline const Mat kAlAlloy{"al_alloy", 70e9, 0.33, 2700};
inline const Mat kSteel{"steel", 208e9, 0.30, 7850};
inline const Mat kPolyethylene{"polyethylene", 1e9, 0.40, 1400};
inline const Mat kNylon{"nylon", 2.5e9, 0.40, 1000};
inline const Mat kCopper{"copper", 120e9, 0.35, 8900};

inline double sphere_mass(const Mat& m, double r) { return 4.0 / 3.0 * kPi * m.rho * r * r * r; }
inline double e_star_rigid(const Mat& m) { return m.e / (1 - m.nu * m.nu); }
inline double e_star_pair(const Mat& m) { return m.e / (2 * (1 - m.nu * m.nu)); }
// Hertz closed forms (C&O CO-1): d_max = (15 M v^2 / (16 E sqrt R))^(2/5), t_c = 2.94326 d_max / v.
inline double hertz_dmax(double es, double rs, double ms, double v) {
  return std::pow(15 * ms * v * v / (16 * es * std::sqrt(rs)), 0.4);
}
inline double hertz_tc(double es, double rs, double ms, double v) { return 2.94326 * hertz_dmax(es, rs, ms, v) / v; }

struct Inter {
  double restitution = 1.0, friction = 0.0;
  bool tangential_damping = true;
};

inline std::string material_line(const Mat& m, const char* name = nullptr) {
  return std::string("  ") + (name ? name : m.name) + ": {youngs_modulus: " + num(m.e) + ", poisson_ratio: " + num(m.nu) +
         ", density: " + num(m.rho) + "}\n";
}
inline std::string inter_line(const char* a, const char* b, const Inter& in0) {
  const Inter& in = in0;
  return std::string("  - {materials: [") + a + ", " + b + "], restitution: " + num(in.restitution) +
         ", friction: " + num(in.friction) + ", tangential_damping: " + (in.tangential_damping ? "true" : "false") + "}\n";
}

struct Options {  // default: the engine's default law (limit_force repulsive, tension clipped, damping exact)
  std::string limit_force = "repulsive";
  std::string tension = "clipped";
  std::string damping = "exact";
};

// A sphere of material m and radius r hitting a rigid wall at y = 0 (normal +y) with velocity v and
// spin omega (set after construction). wall_yaml: the wall's YAML entry with material "rigid".
struct WallImpact {
  Mat m;
  double r;
  Vec3 x, v, omega = Vec3::Zero();
  Inter inter;
  Options opt;
  double dt;
  std::string wall_yaml;
};

inline std::string wall_impact_yaml(const WallImpact& c) {
  Mat rigid{"rigid", c.m.e * 1e9, 0.3, 7800};
  const double l = 20 * c.r + 2 * std::abs(c.x[0]) + 2 * std::abs(c.x[2]);
  return "dimension: 3\n"
         "domain: {lo: " + vec({-l, -4 * c.r, -l}) + ", hi: " + vec({l, c.x[1] + 4 * c.r, l}) + "}\n"
         "time: {steps: 1, dt: " + num(c.dt) + ", max_impact_speed: " + num(c.v.norm()) + ", force_dt: true}\n"
         "gravity: [0, 0, 0]\n"
         "contact: {limit_force: " + c.opt.limit_force + ", tension: " + c.opt.tension + ", damping: " + c.opt.damping + "}\n"
         "materials:\n" + material_line(c.m) + material_line(rigid) +
         "interactions:\n" + inter_line(c.m.name, c.m.name, c.inter) + inter_line(c.m.name, "rigid", c.inter) +
         "walls:\n" + c.wall_yaml +
         "particles:\n  - {type: list, material: " + c.m.name + ", radius: " + num(c.r) + ", positions: [" + vec(c.x) +
         "], velocities: [" + vec(c.v) + "]}\n";
}

inline std::size_t local_index(const Simulation& sim, sandshot::GlobalId id) {
  const auto& p = sim.particles();
  for (std::size_t i = 0; i < p.n_local; ++i)
    if (p.gid[i] == id) return i;
  throw std::runtime_error("particle " + std::to_string(id) + " not found");
}

struct ImpactResult {
  double d_max = 0, f_max = 0;
  double t_in = std::numeric_limits<double>::quiet_NaN(), t_out = std::numeric_limits<double>::quiet_NaN();
  double hertz_rel = 0;  // worst |F - K d^1.5| / (K d^1.5) during contact (when k_hertz > 0)
  // Normal impulse J = sum F_n dt and its overlap moment M = sum delta F_n dt (velocity Verlet applies exactly
  // dt sum F_k): the contact-point lever arm R - c delta (c = 1 at a wall, 1/2 for a pair of one material)
  // turns the rigid-body spin change mu R J / I into mu (R J - c M) / I in gross sliding.
  double impulse = 0, overlap_moment = 0;
  bool separated = false;
  std::vector<ParticleState> after;
  std::vector<std::vector<double>> trace;  // per step: x, v of every particle (for mesh/plane comparisons)
  double t_c() const { return t_out - t_in; }
};

// Steps until the contact measured by overlap() has opened and closed again.
inline ImpactResult run_impact(Simulation& sim, const std::function<double(Simulation&)>& overlap,
                        const std::function<double(Simulation&)>& normal_force, double k_hertz, long max_steps,
                        bool keep_trace = false) {
  ImpactResult r;
  double prev = overlap(sim);
  const double dt = sim.dt();
  for (long s = 0; s < max_steps; ++s) {
    sim.step();
    const double o = overlap(sim);
    const double t = sim.time();
    if (o > 0 && prev <= 0) r.t_in = t - dt + dt * (-prev) / (o - prev);
    if (o > 0) {
      r.d_max = std::max(r.d_max, o);
      const double f = normal_force(sim);
      r.f_max = std::max(r.f_max, f);
      r.impulse += f * dt;
      r.overlap_moment += o * f * dt;
      if (k_hertz > 0) r.hertz_rel = std::max(r.hertz_rel, std::abs(f - k_hertz * std::pow(o, 1.5)) / (k_hertz * std::pow(o, 1.5)));
    }
    if (keep_trace) {
      std::vector<double> row;
      const auto& p = sim.particles();
      for (std::size_t i = 0; i < p.n_local; ++i)
        for (int k = 0; k < 3; ++k) {
          row.push_back(p.x[i][k]);
          row.push_back(p.v[i][k]);
        }
      r.trace.push_back(row);
    }
    if (o <= 0 && prev > 0) {
      r.t_out = t - dt + dt * prev / (prev - o);
      r.separated = true;
      break;
    }
    prev = o;
  }
  r.after = sim.gather();
  return r;
}

inline ImpactResult run_wall_impact(const WallImpact& c, double k_hertz = 0, bool keep_trace = false) {
  auto sim = make_sim(wall_impact_yaml(c));
  sim.particles().omega[local_index(sim, 0)] = c.omega;
  const double r = c.r;
  return run_impact(
      sim, [r](Simulation& s) { return r - s.particles().x[0][1]; },
      [](Simulation& s) { return s.particles().force[0][1]; }, k_hertz, 2000000, keep_trace);
}

inline std::string plane_wall() { return "  - {type: plane, point: [0, 0, 0], normal: [0, 1, 0], material: rigid}\n"; }

// A standard oblique impact onto the plane at y = 0: start 3 steps above contact.
inline WallImpact oblique(const Mat& m, double r, double vn, double vt, double omega_z, const Inter& in, const Options& opt,
                   double steps_per_contact = 200) {
  WallImpact c{m, r, {}, {vt, -vn, 0}, {0, 0, omega_z}, in, opt, 0, plane_wall()};
  c.dt = hertz_tc(e_star_rigid(m), r, sphere_mass(m, r), vn) / steps_per_contact;
  c.x = Vec3(0, r + 3 * c.dt * vn, 0);
  return c;
}

// ---------------------------------------------------------------------------------------------
// CO-6: spinning sphere (R = 0.1 m, V_n = 0.2 m/s, centre V_t = 0, R w0 = V_n tan theta), mu 0.4, e 0.5.
struct Co6 {
  double beta_t, vt, w, tan_recoil;
  double impulse = 0, overlap_moment = 0;  // J = sum F_n dt, M = sum delta F_n dt (see ImpactResult)
  bool separated = false;
};

inline Co6 co6_run(const Mat& m, double w0, const Options& opt, bool tangential_damping = false) {
  const double r = 0.1, vn = 0.2;
  // omega_z = +w0 makes the contact point move in +x at R w0 (contact point velocity = v + omega x (-R n)).
  const auto c = oblique(m, r, vn, 0, w0, Inter{0.5, 0.4, tangential_damping}, opt);
  const auto res = run_wall_impact(c);
  const auto& s = res.after[0];
  const double vct = s.v[0] + r * s.omega[2];
  return {-vct / (r * w0), s.v[0], s.omega[2], vct / s.v[1], res.impulse, res.overlap_moment, res.separated};
}

}  // namespace sandshot::testing::chung_ooi
