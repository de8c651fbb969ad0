#pragma once
// Hertz-Mindlin contact law with non-linear (Tsuji-type) damping, Coulomb-limited incremental
// tangential spring, constant pull-off cohesion (the seed paper's "JKR" model; optionally continued
// beyond contact by a liquid bridge, bridge_force) and rolling resistance capped at a constant torque,
// either with an elastic spring-dashpot below the cap (Ai et al. 2011 model C, the default) or the
// pure constant-torque method (model A, the seed's Eq. 11). The law (PairLaw) is composed of five
// sub-model slots (normal, damping, tangential, rolling, cohesion; see "The sub-model slots" below),
// each declaring its history size and reach; the law owns the contact geometry builders and the time
// scales the time step is sized by. A small value type: built once from physical inputs, pure force
// function, no MPI, no containers. Seed paper Section 3; deviations from its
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
#include <limits>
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

// Coefficient of the tool's damping rule: sqrt(5) beta(e), beta = -ln e / sqrt(pi^2 + ln^2 e).
double tool_damping_coefficient(double restitution);
// The normal damping coefficient alpha (gamma_n = alpha sqrt(m K_n) delta^(1/4)) for restitution e under opt.
double normal_damping_coefficient(double restitution, const ModelOptions& opt);

// Geometry and kinematics of one contact, the same record for particle-particle and particle-wall
// (built by PairLaw::pair_geometry and PairLaw::wall_geometry).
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

// History kept per contact across steps; zero when a contact opens. Room for every slot's history
// (PairLaw::history_size() of any law is at most history_capacity doubles).
struct ContactHistory {
  Vec3 tangential = Vec3::Zero();  // m, tangential spring displacement (in the tangent plane): MindlinTangential
  Vec3 rolling = Vec3::Zero();     // rad, rolling spring angle (in the tangent plane): RollingResistance, model C
  double normal_force = 0;         // N, this contact's net normal force of the last step: NormalDamping (implicit dashpot)
  static constexpr int history_capacity = 7;  // doubles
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

// ---------------------------------------------------------------------------------------------------
// The sub-model slots (LAMMPS GRANULAR's structure: a granular model composed of normal, damping,
// tangential, rolling, twisting and heat sub-models, each declaring its history size and whether it acts
// beyond contact). Here the five slots are normal, damping, tangential, rolling and cohesion (LAMMPS
// folds cohesion into its JKR and DMT normal models; ours is a constant pull-off and a bridge). Each is a
// small value type holding its per-pair coefficients and its model-form choice (an option of
// `contact`, uniform over a case), and declares
//   history_size()  doubles per contact it keeps across steps (its part of ContactHistory), and
//   reach(r_eq)     how far beyond contact it acts (m, a gap) for a pair of effective radius r_eq: zero
//                   for every radius or positive for every radius (so beyond_contact() is reach(1) > 0).
// PairLaw derives from the five, so each coefficient is reached as law.<name> (law.e_eq is the normal
// slot's) and law.slot<S>() gives slot S; the law's history size and reach are derived from the slots'.
// The force function evaluate_with calls the slots in the order normal, cohesion, damping, tangential,
// rolling; every slot method is inlined into it, so splitting the law costs nothing per contact.

// Normal slot: Hertz, F = 4/3 E* sqrt(R_eq) delta^1.5.
struct HertzNormal {
  double e_eq = 0;  // Pa, 1 / ((1-nu_i^2)/E_i + (1-nu_j^2)/E_j)

  static HertzNormal between(const Material& a, const Material& b) {
    const double na = a.poisson_ratio, nb = b.poisson_ratio;
    return {1.0 / ((1 - na * na) / a.youngs_modulus + (1 - nb * nb) / b.youngs_modulus)};
  }
  int history_size() const { return 0; }
  double reach(double /*r_eq*/) const { return 0.0; }

  // K_n (Pa m^0.5).
  double stiffness(double r_eq) const { return hertz_stiffness(e_eq, r_eq); }
  // The elastic force at contact radius a = sqrt(R_eq delta): 4/3 E* a delta.
  SANDSHOT_ALWAYS_INLINE double force(double contact_radius, double overlap) const {
    return 4.0 / 3.0 * e_eq * contact_radius * overlap;
  }
  // dF/ddelta = 2 E* a (the rolling spring's scale).
  SANDSHOT_ALWAYS_INLINE double tangent_stiffness(double contact_radius) const { return 2.0 * e_eq * contact_radius; }
  // Undamped peak overlap of an impact at speed v: (15 m_eq v^2 / (16 E* sqrt(R_eq)))^(2/5).
  double peak_overlap(double r_eq, double m_eq, double v) const {
    return std::pow(15 * m_eq * v * v / (16 * e_eq * std::sqrt(r_eq)), 0.4);
  }
  // Elastic Hertz contact duration of an impact at speed v: 2.94326 delta_max / v.
  double collision_time(double r_eq, double m_eq, double v) const { return 2.94326 * peak_overlap(r_eq, m_eq, v) / v; }
};

// Damping slot: the normal dashpot gamma_n = alpha sqrt(m_eq K_n) delta^(1/4) (Tsuji-type), alpha from the
// restitution by the damping rule (exact or tool), implicit in this contact's own force; the tension rule
// (clipped or allowed) says whether the visco-elastic force may turn attractive. Its history is the
// contact's net normal force of the last step.
struct NormalDamping {
  double damping_normal = 0;         // alpha: gamma_n = alpha sqrt(m_eq K_n) delta^(1/4)
  double damping_normal_scaled = 0;  // damping_normal * sqrt(4/3 e_eq)
  Tension tension = Tension::clipped;

  static NormalDamping make(double restitution, const ModelOptions& opt, const HertzNormal& normal);
  int history_size() const { return 1; }
  double reach(double /*r_eq*/) const { return 0.0; }

  // gamma_n from sqrt(m_eq a).
  SANDSHOT_ALWAYS_INLINE double gamma(double sqrt_ma) const { return damping_normal_scaled * sqrt_ma; }
  // The visco-elastic normal force (elastic + dashpot, clipped at 0 under Tension::clipped), the dashpot
  // implicit in this contact's own force (see evaluate_with): vn_end = vn + c (F_new - F_last), c = dt / (2 m_eq).
  SANDSHOT_ALWAYS_INLINE double visco_elastic(double hertz, double gamma_n, double vn, double pulloff, double m_eq,
                                              double dt, double last_net_force) const {
    const double c = 0.5 * dt / m_eq;
    const double vn_end = (vn + c * (hertz - pulloff - last_net_force)) / (1.0 + c * gamma_n);
    double visco = hertz - gamma_n * vn_end;
    if (tension == Tension::clipped && visco < 0.0) visco = 0.0;
    return visco;
  }
  // m_eq / gamma_n at the undamped peak overlap of an impact at speed v (an explicit dashpot is stable
  // below 2 m / gamma); infinite without damping.
  double dashpot_time(const HertzNormal& normal, double r_eq, double m_eq, double v) const {
    if (damping_normal <= 0) return std::numeric_limits<double>::infinity();
    const double k = normal.stiffness(r_eq);
    const double dmax = normal.peak_overlap(r_eq, m_eq, v);
    return m_eq / (damping_normal * std::sqrt(m_eq * k) * std::pow(dmax, 0.25));
  }
};

// Tangential slot: Mindlin k_t = 8 G* a, an incremental spring (history: its displacement) rotated into
// the tangent plane, a dashpot of the normal one's form, the Coulomb cap mu |F_limit| with the normal
// force the limit-force rule names (which also scales the rolling cap).
struct MindlinTangential {
  double g_eq = 0;                       // Pa, 1 / (2(2-nu_i)(1+nu_i)/E_i + 2(2-nu_j)(1+nu_j)/E_j)
  double damping_tangential = 0;         // gamma_t = this * sqrt(m_eq k_t)
  double damping_tangential_scaled = 0;  // damping_tangential * sqrt(8 g_eq)
  double friction = 0;
  LimitForce limit_force = LimitForce::repulsive;

  static MindlinTangential make(const Material& a, const Material& b, const PairInput& in, const ModelOptions& opt,
                                const NormalDamping& damping);
  int history_size() const { return 3; }
  double reach(double /*r_eq*/) const { return 0.0; }

  SANDSHOT_ALWAYS_INLINE double limit(double hertz, double visco, double net, double pulloff) const {
    return limit_normal_force(limit_force, hertz, visco, net, pulloff);
  }
  // The tangential force for tangential velocity vt, updating the spring in place.
  SANDSHOT_ALWAYS_INLINE Vec3 force(double contact_radius, double sqrt_ma, const Vec3& n, const Vec3& vt, double limit,
                                    double dt, Vec3& spring) const {
    const double kt = 8.0 * g_eq * contact_radius;
    const double gamma_t = damping_tangential_scaled * sqrt_ma;
    rotate_into_plane(spring, n);
    spring += vt * dt;
    Vec3 ft = -kt * spring - gamma_t * vt;
    const double ft_cap = friction * limit;
    const double ft2 = ft.squaredNorm();
    if (ft2 > ft_cap * ft_cap) {
      // Slip: the force is the Coulomb cap along the trial direction, and the spring alone is set
      // to carry it. (Storing -(F_t + gamma_t v_t)/k_t instead, as LAMMPS does, lets the next step's
      // re-scaled k_t and dashpot pull the force below the cap: sliding impacts then transfer 6-20 %
      // less tangential impulse than Coulomb's mu (1 + e) m v_n; Chung & Ooi CO-6/CO-7.)
      ft *= ft_cap / std::sqrt(ft2);
      spring = -ft / kt;
    }
    return ft;
  }
};

// Rolling slot: resistance to the rolling part of omega_i - omega_j, capped at mu_r R_r |F_limit|, with
// an elastic spring-dashpot below the cap (model C; history: the spring's angle) or the full cap against
// any relative rolling (model A, no history; optional limiter); the rolling-radius rule gives the lever R_r.
struct RollingResistance {
  double rolling_friction = 0;  // mu_r
  double rolling_damping_ratio = 1.0;
  RollingModel rolling_model = RollingModel::elastic;
  double rolling_limiter = 0.0;
  RollingRadius rolling_radius = RollingRadius::reduced;

  static RollingResistance make(const PairInput& in, const ModelOptions& opt);
  int history_size() const { return rolling() && rolling_model == RollingModel::elastic ? 3 : 0; }
  double reach(double /*r_eq*/) const { return 0.0; }
  bool rolling() const { return rolling_friction > 0; }

  // The lever R_r of two particles of effective radius r_eq (PairGeometry::r_roll).
  SANDSHOT_ALWAYS_INLINE double lever(double r_eq) const {
    return rolling_radius == RollingRadius::harmonic ? 2.0 * r_eq : r_eq;
  }
  // The rolling torque on i (j gets minus it), updating the spring angle in place (model C).
  SANDSHOT_ALWAYS_INLINE Vec3 torque(const PairGeometry& g, const HertzNormal& normal, double contact_radius,
                                     double limit, double dt, Vec3& angle) const {
    const Vec3& n = g.normal;
    // No twisting: only the rolling part of the relative spin.
    Vec3 w_roll = g.omega_i - g.omega_j;
    w_roll -= w_roll.dot(n) * n;
    const double m_cap = rolling_friction * g.r_roll * limit;
    if (rolling_model == RollingModel::constant_torque) {
      // Model A: the full cap opposes any relative rolling. At rest it flips with the sign of w every
      // step (chatter); the optional limiter (STAR-CCM+'s "moment limiter") caps it at a fraction of
      // the moment that would stop the relative rolling within one step, i_eq |w| / dt.
      const double w = w_roll.norm();
      if (!(w > 0.0)) return Vec3::Zero();
      double cap = m_cap;
      if (rolling_limiter > 0.0) cap = std::min(cap, rolling_limiter * g.i_eq * w / dt);
      return (-cap / w) * w_roll;
    }
    // Model C: below the cap an elastic spring-dashpot (Ai et al. 2011, k_r = 2.25 (mu_r R_r)^2
    // dF/ddelta) holds the contact, so resting contacts neither creep nor chatter and the torque never
    // reverses the relative rotation within a step.
    rotate_into_plane(angle, n);
    angle += w_roll * dt;
    const double kn_tangent = normal.tangent_stiffness(contact_radius);
    const double kr = 2.25 * rolling_friction * rolling_friction * g.r_roll * g.r_roll * kn_tangent;
    const double eta = 2.0 * rolling_damping_ratio * std::sqrt(g.i_eq * kr);
    Vec3 m_roll = -kr * angle - eta * w_roll;
    const double m2 = m_roll.squaredNorm();
    if (m2 > m_cap * m_cap) {
      m_roll *= m_cap / std::sqrt(m2);
      angle = -m_roll / kr;  // as for the tangential spring: the spring alone carries the cap
    }
    return m_roll;
  }
};

// Cohesion slot: the constant pull-off 1.5 pi R W in contact (the radius rule gives R), continued beyond
// contact by a liquid bridge (bridge_force) up to the rupture gap bridge_range x R_eq, its reach.
struct Cohesion {
  double pulloff_per_radius = 0;  // 1.5 pi W; times PairGeometry::r_pulloff gives the pull-off force (N)
  double bridge_range = 0;        // rupture gap s_r = this * R_eq; 0 = JKR only (see bridge_force)
  PulloffRadius pulloff_radius = PulloffRadius::min;

  static Cohesion make(const PairInput& in, const ModelOptions& opt);
  int history_size() const { return 0; }
  double reach(double r_eq) const { return bridge_range * r_eq; }
  bool cohesive() const { return pulloff_per_radius > 0; }
  bool bridging() const { return bridge_range > 0 && pulloff_per_radius > 0; }

  // The radius of the pull-off between particles of radii ra, rb (PairGeometry::r_pulloff).
  SANDSHOT_ALWAYS_INLINE double radius(double ra, double rb, double r_eq) const {
    return pulloff_radius == PulloffRadius::reduced ? r_eq : std::min(ra, rb);
  }
  SANDSHOT_ALWAYS_INLINE double pulloff(const PairGeometry& g) const { return pulloff_per_radius * g.r_pulloff; }
  // The bridge's attraction (magnitude) of a contact that does not overlap.
  SANDSHOT_ALWAYS_INLINE double bridge_pull(const PairGeometry& g) const {
    return bridge_force(pulloff(g), -g.overlap, reach(g.r_eq));
  }
};

// The geometry of a particle pair (i the smaller id) from its centre vector d = x_i - x_j, r2 = |d|^2 > 0,
// radii, inverse masses and inverse contact-point inertias 1/(I + m R^2), relative velocity and spins,
// with the pull-off radius and rolling lever of the given rules (PairLaw::pair_geometry passes its slots').
// Lever arms reach the middle of the overlap: they add up to the centre distance, so the pair's
// tangential torques balance the moment of its forces and angular momentum is conserved exactly.
inline PairGeometry pair_geometry(const Vec3& d, double r2, double ra, double rb, double inv_mass_i, double inv_mass_j,
                                  double inv_inertia_i, double inv_inertia_j, const Vec3& v_rel, const Vec3& omega_i,
                                  const Vec3& omega_j, PulloffRadius pulloff_radius, RollingRadius rolling_radius) {
  Cohesion cohesion;
  cohesion.pulloff_radius = pulloff_radius;
  RollingResistance rolling;
  rolling.rolling_radius = rolling_radius;
  PairGeometry g;
  const double rsum = ra + rb;
  const double dist = std::sqrt(r2);
  g.normal = d * (1.0 / dist);
  g.overlap = rsum - dist;
  g.radius_i = ra - 0.5 * g.overlap;
  g.radius_j = rb - 0.5 * g.overlap;
  g.r_eq = ra * rb / rsum;
  g.r_pulloff = cohesion.radius(ra, rb, g.r_eq);
  g.r_roll = rolling.lever(g.r_eq);
  g.m_eq = 1.0 / (inv_mass_i + inv_mass_j);
  g.i_eq = 1.0 / (inv_inertia_i + inv_inertia_j);
  g.v_rel = v_rel;
  g.omega_i = omega_i;
  g.omega_j = omega_j;
  return g;
}

// The contact law of one pair type: the composition of its five slots.
struct PairLaw : HertzNormal, NormalDamping, MindlinTangential, RollingResistance, Cohesion {
  static PairLaw make(const Material& a, const Material& b, const PairInput& in, const ModelOptions& opt);

  template <class Slot>
  const Slot& slot() const {
    return *this;
  }
  // Doubles per contact of this law's history: the sum of its slots'.
  int history_size() const {
    return HertzNormal::history_size() + NormalDamping::history_size() + MindlinTangential::history_size() +
           RollingResistance::history_size() + Cohesion::history_size();
  }
  // How far beyond contact (m, a gap) this law acts between particles of effective radius r_eq: the
  // largest of its slots' reaches. A particle's neighbour cutoff and ghost layer reach 2 R_max plus
  // reach(R_max) (a wall's R_eq is the particle's radius, a pair's at most half the larger one).
  double reach(double r_eq) const {
    return std::max({HertzNormal::reach(r_eq), NormalDamping::reach(r_eq), MindlinTangential::reach(r_eq),
                     RollingResistance::reach(r_eq), Cohesion::reach(r_eq)});
  }
  bool beyond_contact() const { return reach(1.0) > 0.0; }

  // The contact geometry of a particle pair (pair_geometry with this law's radius rules).
  SANDSHOT_ALWAYS_INLINE PairGeometry pair_geometry(const Vec3& d, double r2, double ra, double rb, double inv_mass_i,
                                                    double inv_mass_j, double inv_inertia_i, double inv_inertia_j,
                                                    const Vec3& v_rel, const Vec3& omega_i, const Vec3& omega_j) const {
    return contact::pair_geometry(d, r2, ra, rb, inv_mass_i, inv_mass_j, inv_inertia_i, inv_inertia_j, v_rel, omega_i,
                                  omega_j, pulloff_radius, rolling_radius);
  }
  // The contact geometry of a particle (radius, mass, centre inertia) and a rigid wall, from the wall's
  // outward normal at the closest point, the centre's distance to it and the overlap radius - distance.
  // At a wall R_eq, the pull-off radius and the rolling lever are all the particle's radius.
  SANDSHOT_ALWAYS_INLINE PairGeometry wall_geometry(const Vec3& normal, double overlap, double distance, double radius,
                                                    double mass, double inertia, const Vec3& v_rel,
                                                    const Vec3& omega) const {
    PairGeometry g;
    g.normal = normal;
    g.overlap = overlap;
    g.radius_i = distance;  // the contact point lies on the (rigid) wall surface
    g.radius_j = 0;
    g.r_eq = radius;
    g.r_pulloff = radius;
    g.r_roll = radius;
    g.m_eq = mass;
    g.i_eq = inertia + mass * radius * radius;
    g.v_rel = v_rel;
    g.omega_i = omega;
    g.omega_j = Vec3::Zero();
    return g;
  }

  // Time scales of an impact at speed v between bodies of effective radius r_eq and mass m_eq (the time
  // step's limits): the elastic Hertz duration (normal slot) and the dashpot's m_eq / gamma_n (damping slot).
  double collision_time(double r_eq, double m_eq, double v) const { return HertzNormal::collision_time(r_eq, m_eq, v); }
  double dashpot_time(double r_eq, double m_eq, double v) const {
    return NormalDamping::dashpot_time(*this, r_eq, m_eq, v);
  }
};

// Which optional parts of the law a caller's laws can need, so that a hot loop can be compiled
// without the branches of features no law uses. A kernel instantiated with a feature still tests the
// law's own coefficient (a law with rolling_friction = 0 in a Rolling kernel skips rolling), so every
// instantiation gives the same, bitwise identical, result for every law whose features it includes.
struct Features {
  bool rolling = true;  // some law has rolling_friction > 0 (its rolling slot is on)
  bool bridge = true;   // some law acts beyond contact (bridge_range > 0)
  // The features the given laws need.
  static Features of(const std::vector<PairLaw>& laws) {
    Features f{false, false};
    for (const auto& l : laws) {
      f.rolling = f.rolling || l.rolling();
      f.bridge = f.bridge || l.beyond_contact();
    }
    return f;
  }
};

// The force function: the slots in turn. history is updated in place (incremental spring, rotated into
// the current tangent plane, rescaled on Coulomb slip). Contacts with overlap <= 0 reset history and give
// 0, except a bridging law's pure normal attraction -bridge_force n within the rupture gap (no friction,
// no torque). evaluate_with<F> is the same law, inlined into the caller and without the parts F
// excludes; it is valid only for laws whose features F includes (evaluate() is evaluate_with<Features{}>).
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
      const double pull = law.bridge_pull(g);
      out.force_i = -pull * g.normal;
      history.normal_force = -pull;
    }
    return out;
  }
  const Vec3& n = g.normal;
  const double contact_radius = std::sqrt(g.r_eq * g.overlap);  // a = sqrt(R_eq delta)
  // Normal: Hertz F = 4/3 E sqrt(R) delta^1.5; dashpot gamma_n = alpha sqrt(m K_n) delta^(1/4)
  // (the paper prints 4/3 sqrt(5 K_n M) delta^(-1/4): see cases/README.md).
  const double hertz = law.HertzNormal::force(contact_radius, g.overlap);
  // Both dashpots scale with sqrt(m_eq a): gamma_n = alpha sqrt(m 4/3 E a), gamma_t = alpha_t sqrt(m 8 G a).
  const double sqrt_ma = std::sqrt(g.m_eq * contact_radius);
  const double gamma_n = law.gamma(sqrt_ma);
  // Velocity of i's contact point relative to j's: the contact point is at -radius_i n from i.
  const Vec3 v_contact = g.v_rel - (g.radius_i * g.omega_i + g.radius_j * g.omega_j).cross(n);
  const double vn = v_contact.dot(n);
  const Vec3 vt = v_contact - vn * n;
  const double pulloff = law.pulloff(g);
  const double visco = law.visco_elastic(hertz, gamma_n, vn, pulloff, g.m_eq, dt, history.normal_force);
  const double net_normal = visco - pulloff;
  history.normal_force = net_normal;
  const double limit = law.limit(hertz, visco, net_normal, pulloff);

  const Vec3 ft = law.MindlinTangential::force(contact_radius, sqrt_ma, n, vt, limit, dt, history.tangential);
  out.force_i = net_normal * n + ft;
  const Vec3 n_cross_ft = n.cross(ft);
  out.torque_i = -g.radius_i * n_cross_ft;
  out.torque_j = -g.radius_j * n_cross_ft;
  out.normal_elastic = hertz;

  if (F.rolling && law.rolling_friction > 0.0) {
    const Vec3 m_roll = law.torque(g, law, contact_radius, limit, dt, history.rolling);
    out.torque_i += m_roll;
    out.torque_j -= m_roll;
  }
  return out;
}

inline ContactForce evaluate(const PairLaw& law, const PairGeometry& g, ContactHistory& history, double dt) {
  return evaluate_with<Features{}>(law, g, history, dt);
}

}  // namespace sandshot::contact
