#pragma once
// Hertz-Mindlin contact law with non-linear (Tsuji-type) damping, Coulomb-limited incremental
// tangential spring, constant pull-off cohesion (the seed paper's "JKR" model; optionally continued
// beyond contact by a liquid bridge, bridge_force) and rolling resistance capped at a constant torque,
// either with an elastic spring-dashpot below the cap (Ai et al. 2011 model C, the default) or the
// pure constant-torque method (model A, the seed's Eq. 11). A small value type: built once from physical
// inputs, pure force function, no MPI, no containers. Seed paper Section 3; deviations from its
// printed formulas and the model-form options are listed in cases/README.md ("Physics: what the paper
// prints and what we use").
//
// Sign conventions: n points from particle j to particle i (j is the wall for wall contacts);
// overlap delta = R_i + R_j - |x_i - x_j| > 0 in contact. The result is the force on i (j gets
// minus it) and the torques on i and j.
#include <sandshot/core/particles.hpp>
#include <sandshot/core/vec.hpp>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

namespace sandshot::contact {

struct Material {
  double youngs_modulus = 0;  // Pa
  double poisson_ratio = 0;   // 1
  double density = 0;         // kg/m^3
};

// Which normal force scales the Coulomb cap and the rolling-torque cap (the paper does not say).
enum class LimitForce {
  repulsive,     // Hertz + dashpot (>= 0), cohesion excluded (default; LIGGGHTS): Coulomb's law with the
                 // contact's compressive force, so a cohesive contact keeps the friction of its
                 // adhesion-enlarged area, and a non-cohesive one obeys F_t <= mu F_n exactly
  hertz,         // elastic Hertz force K_n delta^1.5 only
  net,           // |elastic + damping - pull-off|: the net normal force
  hertz_pulloff  // LAMMPS: |F_ne + 2 F_pulloff| with F_ne = Hertz - pull-off, i.e. Hertz + pull-off
};
// Whether the visco-elastic normal force may turn attractive at the end of a damped contact.
enum class Tension { clipped, allowed };
// How the normal damping coefficient follows from the requested restitution e.
enum class DampingRule {
  exact,  // alpha from the damping-restitution map of the chosen tension rule: e is produced exactly (default)
  tool    // alpha = sqrt(5) beta(e), beta = -ln e / sqrt(pi^2 + ln^2 e) (STAR-CCM+, EDEM): exact only with tension allowed
};
// The rolling-resistance law below the constant-torque cap.
enum class RollingModel {
  elastic,         // Ai et al. 2011 model C: spring-dashpot capped at mu_r R_r |F| (default)
  constant_torque  // model A (Zhou et al. 1999; seed Eq. 11): the full cap opposes any relative rolling
};
// The lever R_r of the rolling torque mu_r R_r |F| between two particles (at a wall R_r = R either way).
enum class RollingRadius {
  reduced,  // R_i R_j / (R_i + R_j): R/2 for equal particles, as the seed prints R_eq (default)
  harmonic  // 2 R_i R_j / (R_i + R_j): R for equal particles, the tool's "harmonic mean of the radii"
};
// The radius in the pull-off force 1.5 pi R W between two particles (at a wall R either way).
enum class PulloffRadius {
  min,     // min(R_i, R_j): the seed's Eq. 6 (default)
  reduced  // R_i R_j / (R_i + R_j): JKR theory's effective radius (R/2 for equal particles)
};

struct PairInput {  // physical inputs per interaction pair (particle-particle or particle-wall)
  double restitution = 0.5;       // normal coefficient of restitution, (0, 1]
  double friction = 0.5;          // Coulomb (static = sliding) friction coefficient mu_s
  double rolling_friction = 0.0;  // mu_r: rolling torque cap = mu_r R_eq |F_limit|
  double cohesion_energy = 0.0;   // W (J/m^2): constant pull-off 1.5 pi R_min W while in contact
  double bridge_range = 0.0;      // liquid-bridge rupture gap / R_eq; 0 = no attraction beyond contact
  double rolling_damping_ratio = 1.0;  // of the rolling spring-dashpot regularisation (critical = 1)
  bool tangential_damping = true;      // tangential dashpot of the same form as the normal one
};

// Model-form choices shared by all pairs (case key `contact`).
struct ModelOptions {
  LimitForce limit_force = LimitForce::repulsive;
  Tension tension = Tension::clipped;
  DampingRule damping = DampingRule::exact;
  RollingModel rolling_model = RollingModel::elastic;
  double rolling_limiter = 0.0;  // constant_torque only: cap at this fraction of i_eq |w| / dt; 0 = off
  RollingRadius rolling_radius = RollingRadius::reduced;
  PulloffRadius pulloff_radius = PulloffRadius::min;
};

// The options as case-file text, every key spelt out: "limit_force: repulsive, tension: clipped, ...".
std::string describe(const ModelOptions& opt);

// Named presets of ModelOptions (case key contact.preset); documented in cases/README.md.
const std::vector<std::string>& model_preset_names();
ModelOptions model_preset(const std::string& name);  // throws std::invalid_argument for an unknown name
// The 2-D particle body a preset implies where the case does not set `two_d_body` (cylinder for most).
TwoDBody model_preset_two_d_body(const std::string& name);

// Coefficient of the tool's damping rule: sqrt(5) beta(e), beta = -ln e / sqrt(pi^2 + ln^2 e).
double tool_damping_coefficient(double restitution);
// The normal damping coefficient alpha (gamma_n = alpha sqrt(m K_n) delta^(1/4)) for restitution e under opt.
double normal_damping_coefficient(double restitution, const ModelOptions& opt);

// Derived, per-pair-type constants.
struct PairLaw {
  double e_eq = 0;          // Pa, 1 / ((1-nu_i^2)/E_i + (1-nu_j^2)/E_j)
  double g_eq = 0;          // Pa, 1 / (2(2-nu_i)(1+nu_i)/E_i + 2(2-nu_j)(1+nu_j)/E_j)
  double damping_normal = 0;      // alpha: gamma_n = alpha sqrt(m_eq K_n) delta^(1/4)
  double damping_tangential = 0;  // gamma_t = this * sqrt(m_eq k_t)
  double friction = 0;
  double rolling_friction = 0;
  double pulloff_per_radius = 0;  // 1.5 pi W; times R_min gives the pull-off force (N)
  double bridge_range = 0;        // rupture gap s_r = this * R_eq; 0 = JKR only (see bridge_force)
  double rolling_damping_ratio = 1.0;
  double damping_normal_scaled = 0;      // damping_normal * sqrt(4/3 e_eq)
  double damping_tangential_scaled = 0;  // damping_tangential * sqrt(8 g_eq)
  LimitForce limit_force = LimitForce::repulsive;
  Tension tension = Tension::clipped;
  RollingModel rolling_model = RollingModel::elastic;
  double rolling_limiter = 0.0;

  static PairLaw make(const Material& a, const Material& b, const PairInput& in, const ModelOptions& opt);
  bool cohesive() const { return pulloff_per_radius > 0; }
  bool rolling() const { return rolling_friction > 0; }
  bool bridging() const { return bridge_range > 0 && pulloff_per_radius > 0; }
};

// Geometry and kinematics of one contact, the same record for particle-particle and particle-wall.
struct PairGeometry {
  Vec3 normal;          // unit, from j to i
  double overlap = 0;   // m, > 0 in contact
  double radius_i = 0;  // m, lever arm of i: centre to contact point (R_i - delta/2; R - delta at a wall)
  double radius_j = 0;  // m, lever arm of j (0 for a wall)
  double r_eq = 0;      // m, R_i R_j / (R_i + R_j); R_i for a wall
  double r_pulloff = 0;  // m, radius of the pull-off 1.5 pi R W: min(R_i, R_j) or R_eq (contact.pulloff_radius); R_i for a wall
  double r_roll = 0;     // m, lever of the rolling torque: R_eq or 2 R_eq (contact.rolling_radius); R_i for a wall
  double m_eq = 0;      // kg, m_i m_j / (m_i + m_j); m_i for a wall
  double i_eq = 0;      // kg m^2, rolling inertia 1/(1/I_i' + 1/I_j'), I' about the contact point
  Vec3 v_rel;           // v_i - v_j (centre velocities; wall velocity for j)
  Vec3 omega_i, omega_j;
};

// The geometry of a particle pair (i the smaller id) from its centre vector d = x_i - x_j, r2 = |d|^2 > 0,
// radii, inverse masses and inverse contact-point inertias 1/(I + m R^2), relative velocity and spins.
// Lever arms reach the middle of the overlap: they add up to the centre distance, so the pair's
// tangential torques balance the moment of its forces and angular momentum is conserved exactly.
inline PairGeometry pair_geometry(const Vec3& d, double r2, double ra, double rb, double inv_mass_i, double inv_mass_j,
                                  double inv_inertia_i, double inv_inertia_j, const Vec3& v_rel, const Vec3& omega_i,
                                  const Vec3& omega_j, PulloffRadius pulloff_radius, RollingRadius rolling_radius) {
  PairGeometry g;
  const double rsum = ra + rb;
  const double dist = std::sqrt(r2);
  g.normal = d * (1.0 / dist);
  g.overlap = rsum - dist;
  g.radius_i = ra - 0.5 * g.overlap;
  g.radius_j = rb - 0.5 * g.overlap;
  g.r_eq = ra * rb / rsum;
  g.r_pulloff = pulloff_radius == PulloffRadius::reduced ? g.r_eq : std::min(ra, rb);
  g.r_roll = rolling_radius == RollingRadius::harmonic ? 2.0 * g.r_eq : g.r_eq;
  g.m_eq = 1.0 / (inv_mass_i + inv_mass_j);
  g.i_eq = 1.0 / (inv_inertia_i + inv_inertia_j);
  g.v_rel = v_rel;
  g.omega_i = omega_i;
  g.omega_j = omega_j;
  return g;
}

// History kept per contact across steps; zero when a contact opens.
struct ContactHistory {
  Vec3 tangential = Vec3::Zero();  // m, tangential spring displacement (in the tangent plane)
  Vec3 rolling = Vec3::Zero();     // rad, rolling spring angle (in the tangent plane)
  double normal_force = 0;         // N, this contact's net normal force of the last step (implicit dashpot)
};

struct ContactForce {
  Vec3 force_i = Vec3::Zero();  // N, on i; j receives -force_i
  Vec3 torque_i = Vec3::Zero();  // N m
  Vec3 torque_j = Vec3::Zero();  // N m
  double normal_elastic = 0;     // N, Hertz part (diagnostics)
};

#if defined(__GNUC__)
#define SANDSHOT_ALWAYS_INLINE [[gnu::always_inline]] inline
#else
#define SANDSHOT_ALWAYS_INLINE inline
#endif

// Hertz normal stiffness K_n = 4/3 E_eq sqrt(R_eq) (Pa m^0.5), so that F = K_n delta^1.5.
inline double hertz_stiffness(double e_eq, double r_eq) { return 4.0 / 3.0 * e_eq * std::sqrt(r_eq); }

// Rotate a history vector into the tangent plane of unit normal n, keeping its length.
SANDSHOT_ALWAYS_INLINE void rotate_into_plane(Vec3& h, const Vec3& n) {
  const double along = h.dot(n);
  if (along == 0.0) return;
  const double before = h.squaredNorm();
  h -= along * n;
  const double after = before - along * along;
  // Length-preserving rescale sqrt(before/after) = 1/sqrt(1 - q), q = along^2/before. The normal
  // turns little per step (q ~ 1e-10), where the series 1 + q/2 + 3q^2/8 is exact to round-off
  // and saves a square root and a division per contact.
  const double q = along * along / before;
  if (q < 1e-5)
    h *= 1.0 + q * (0.5 + 0.375 * q);
  else if (after > 0.0)
    h *= std::sqrt(before / after);
}

// The normal force that scales the Coulomb and rolling caps.
SANDSHOT_ALWAYS_INLINE double limit_normal_force(LimitForce rule, double hertz, double visco, double net, double pulloff) {
  switch (rule) {
    case LimitForce::repulsive: return visco > 0.0 ? visco : 0.0;
    case LimitForce::hertz: return hertz;
    case LimitForce::net: return std::abs(net);
    case LimitForce::hertz_pulloff: return hertz + pulloff;
  }
  return hertz;
}

// Liquid-bridge attraction (magnitude, N) at a gap s > 0 (s = -overlap): F_0 (1 - s / s_r) for s < s_r, else 0,
// with F_0 = 1.5 pi R_min W, the pull-off the law applies in contact. The law has no JKR hysteresis (the
// pull-off is constant down to delta = 0+, where the Hertz and dashpot forces vanish), so the physically
// consistent join is at delta = 0: the net normal force is -F_0 on both sides. Linear decay rather than
// Willett's F_0 / (1 + 1.05 s* + 2.5 s*^2): with the rupture gap as the only bridge parameter (no liquid
// volume to scale s*) the linear ramp is the one-parameter law continuous at both ends (Willett's, cut at
// rupture, jumps there), and its energy F_0 s_r / 2 is a closed form the diagnosis can reason with.
inline double bridge_force(double pulloff, double gap, double rupture_gap) {
  if (!(gap < rupture_gap) || rupture_gap <= 0.0) return 0.0;
  return gap <= 0.0 ? pulloff : pulloff * (1.0 - gap / rupture_gap);
}

// Which optional parts of the law a caller's laws can need, so that a hot loop can be compiled
// without the branches of features no law uses. A kernel instantiated with a feature still tests the
// law's own coefficient (a law with rolling_friction = 0 in a Rolling kernel skips rolling), so every
// instantiation gives the same, bitwise identical, result for every law whose features it includes.
struct Features {
  bool rolling = true;  // some law has rolling_friction > 0
  bool bridge = true;   // some law has bridge_range > 0
};


// The force function. history is updated in place (incremental spring, rotated into the current
// tangent plane, rescaled on Coulomb slip). Contacts with overlap <= 0 reset history and give 0, except
// a bridging law's pure normal attraction -bridge_force n within the rupture gap (no friction, no torque).
// evaluate_with<F> is the same law, inlined into the caller and without the parts F excludes; it is
// valid only for laws whose features F includes (evaluate() is evaluate_with<Features{}>).
//
// Velocities: g.v_rel and the spins are the engine's predicted end-of-step values (v + dt a of the last
// force evaluation; see Simulation::step). The normal dashpot is implicit in this contact's own force
// (trapezoidal) and explicit in everything else: the relative normal velocity at the end of the step is
//   vn_end = vn + c (F_new - F_last),  c = dt / (2 m_eq),  F_new = Hertz - gamma_n vn_end - pull-off,
// so that a binary impact is integrated by the trapezoidal rule in its dashpot (the produced restitution,
// averaged over where the contact starts within a step, is the requested one at 20 steps per collision),
// and a resting contact (F_new = F_last, vn = 0) keeps its static force exactly.
template <Features F>
SANDSHOT_ALWAYS_INLINE ContactForce evaluate_with(const PairLaw& law, const PairGeometry& g, ContactHistory& history,
                                                  double dt) {
  ContactForce out;
  if (g.overlap <= 0.0) {
    history = ContactHistory{};
    if (F.bridge && law.bridge_range > 0.0) {
      const double pull = bridge_force(law.pulloff_per_radius * g.r_pulloff, -g.overlap, law.bridge_range * g.r_eq);
      out.force_i = -pull * g.normal;
      history.normal_force = -pull;
    }
    return out;
  }
  const Vec3& n = g.normal;
  const double contact_radius = std::sqrt(g.r_eq * g.overlap);  // a = sqrt(R_eq delta)
  // Normal: Hertz F = 4/3 E sqrt(R) delta^1.5; dashpot gamma_n = alpha sqrt(m K_n) delta^(1/4)
  // (the paper prints 4/3 sqrt(5 K_n M) delta^(-1/4): see cases/README.md).
  const double hertz = 4.0 / 3.0 * law.e_eq * contact_radius * g.overlap;
  // Both dashpots scale with sqrt(m_eq a): gamma_n = alpha sqrt(m 4/3 E a), gamma_t = alpha_t sqrt(m 8 G a).
  const double sqrt_ma = std::sqrt(g.m_eq * contact_radius);
  const double gamma_n = law.damping_normal_scaled * sqrt_ma;
  // Velocity of i's contact point relative to j's: the contact point is at -radius_i n from i.
  const Vec3 v_contact = g.v_rel - (g.radius_i * g.omega_i + g.radius_j * g.omega_j).cross(n);
  const double vn = v_contact.dot(n);
  const Vec3 vt = v_contact - vn * n;
  const double pulloff = law.pulloff_per_radius * g.r_pulloff;
  const double c = 0.5 * dt / g.m_eq;
  const double vn_end = (vn + c * (hertz - pulloff - history.normal_force)) / (1.0 + c * gamma_n);
  double visco = hertz - gamma_n * vn_end;
  if (law.tension == Tension::clipped && visco < 0.0) visco = 0.0;
  const double net_normal = visco - pulloff;
  history.normal_force = net_normal;
  const double limit = limit_normal_force(law.limit_force, hertz, visco, net_normal, pulloff);

  // Tangential: Mindlin k_t = 8 G sqrt(R delta), incremental spring, Coulomb cap with spring rescaled.
  const double kt = 8.0 * law.g_eq * contact_radius;
  const double gamma_t = law.damping_tangential_scaled * sqrt_ma;
  Vec3& spring = history.tangential;
  rotate_into_plane(spring, n);
  spring += vt * dt;
  Vec3 ft = -kt * spring - gamma_t * vt;
  const double ft_cap = law.friction * limit;
  const double ft2 = ft.squaredNorm();
  if (ft2 > ft_cap * ft_cap) {
    // Slip: the force is the Coulomb cap along the trial direction, and the spring alone is set
    // to carry it. (Storing -(F_t + gamma_t v_t)/k_t instead, as LAMMPS does, lets the next step's
    // re-scaled k_t and dashpot pull the force below the cap: sliding impacts then transfer 6-20 %
    // less tangential impulse than Coulomb's mu (1 + e) m v_n; Chung & Ooi CO-6/CO-7.)
    ft *= ft_cap / std::sqrt(ft2);
    spring = -ft / kt;
  }

  out.force_i = net_normal * n + ft;
  const Vec3 n_cross_ft = n.cross(ft);
  out.torque_i = -g.radius_i * n_cross_ft;
  out.torque_j = -g.radius_j * n_cross_ft;
  out.normal_elastic = hertz;

  if (F.rolling && law.rolling_friction > 0.0) {
    // Rolling: torque opposing the rolling part of omega_i - omega_j (no twisting), capped at the
    // constant torque mu_r R_r |F|.
    Vec3 w_roll = g.omega_i - g.omega_j;
    w_roll -= w_roll.dot(n) * n;
    const double m_cap = law.rolling_friction * g.r_roll * limit;
    Vec3 m_roll;
    if (law.rolling_model == RollingModel::constant_torque) {
      // Model A: the full cap opposes any relative rolling. At rest it flips with the sign of w every
      // step (chatter); the optional limiter (STAR-CCM+'s "moment limiter") caps it at a fraction of
      // the moment that would stop the relative rolling within one step, i_eq |w| / dt.
      const double w = w_roll.norm();
      if (w > 0.0) {
        double cap = m_cap;
        if (law.rolling_limiter > 0.0) cap = std::min(cap, law.rolling_limiter * g.i_eq * w / dt);
        m_roll = (-cap / w) * w_roll;
      } else {
        m_roll = Vec3::Zero();
      }
    } else {
      // Model C: below the cap an elastic spring-dashpot (Ai et al. 2011, k_r = 2.25 (mu_r R_r)^2
      // dF/ddelta) holds the contact, so resting contacts neither creep nor chatter and the torque never
      // reverses the relative rotation within a step.
      Vec3& angle = history.rolling;
      rotate_into_plane(angle, n);
      angle += w_roll * dt;
      const double kn_tangent = 2.0 * law.e_eq * contact_radius;
      const double kr = 2.25 * law.rolling_friction * law.rolling_friction * g.r_roll * g.r_roll * kn_tangent;
      const double eta = 2.0 * law.rolling_damping_ratio * std::sqrt(g.i_eq * kr);
      m_roll = -kr * angle - eta * w_roll;
      const double m2 = m_roll.squaredNorm();
      if (m2 > m_cap * m_cap) {
        m_roll *= m_cap / std::sqrt(m2);
        angle = -m_roll / kr;  // as for the tangential spring: the spring alone carries the cap
      }
    }
    out.torque_i += m_roll;
    out.torque_j -= m_roll;
  }
  return out;
}

inline ContactForce evaluate(const PairLaw& law, const PairGeometry& g, ContactHistory& history, double dt) {
  return evaluate_with<Features{}>(law, g, history, dt);
}

}  // namespace sandshot::contact
