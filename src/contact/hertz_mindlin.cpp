#include <sandshot/contact/hertz_mindlin.hpp>
#include <sandshot/contact/restitution_map.hpp>

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace sandshot::contact {

std::string describe(const ModelOptions& o) {
  const char* lf[] = {"repulsive", "hertz", "net", "hertz_pulloff"};
  std::string s = std::string("limit_force: ") + lf[static_cast<int>(o.limit_force)] +
                  ", tension: " + (o.tension == Tension::clipped ? "clipped" : "allowed") +
                  ", damping: " + (o.damping == DampingRule::exact ? "exact" : "tool") +
                  ", rolling_model: " + (o.rolling_model == RollingModel::elastic ? "elastic" : "constant_torque");
  if (o.rolling_model == RollingModel::constant_torque) {
    std::ostringstream f;
    f << o.rolling_limiter;
    s += ", rolling_limiter: " + f.str();
  }
  s += std::string(", rolling_radius: ") + (o.rolling_radius == RollingRadius::reduced ? "reduced" : "harmonic") +
       ", pulloff_radius: " + (o.pulloff_radius == PulloffRadius::min ? "min" : "reduced");
  return s;
}

const std::vector<std::string>& model_preset_names() {
  static const std::vector<std::string> names{"default", "star_ccm", "paper_calibrated"};
  return names;
}

ModelOptions model_preset(const std::string& name) {
  ModelOptions o;  // "default": the engine's own choices
  if (name == "default") return o;
  if (name == "star_ccm") {
    // The paper's tool as its documentation reads (shared/data/paper_tool_model.md): the constant-torque
    // method without its limiter (off by default there), R_eq the harmonic mean of the radii, and the
    // damping coefficient sqrt(5) beta(e) with the normal force clipped at zero.
    o.rolling_model = RollingModel::constant_torque;
    o.rolling_radius = RollingRadius::harmonic;
    o.damping = DampingRule::tool;
    return o;
  }
  if (name == "paper_calibrated") {
    // The model forms that bring the paper's calibrated pile to its measured height (cases/results/sand_pile.md):
    // the tool's rolling lever (R for equal spheres) and the tool's damping coefficient under the clipped
    // normal force; the rolling spring (model C) stays, as model A's chatter keeps a pile from coming to rest.
    o.rolling_radius = RollingRadius::harmonic;
    o.damping = DampingRule::tool;
    return o;
  }
  throw std::invalid_argument("unknown contact model preset '" + name + "'");
}

double tool_damping_coefficient(double restitution) {
  if (!(restitution > 0.0 && restitution <= 1.0)) throw std::invalid_argument("restitution must lie in (0, 1]");
  const double ln_e = std::log(restitution);
  return std::sqrt(5.0) * -ln_e / std::sqrt(M_PI * M_PI + ln_e * ln_e);
}

double normal_damping_coefficient(double restitution, const ModelOptions& opt) {
  return opt.damping == DampingRule::tool ? tool_damping_coefficient(restitution) : damping_for_restitution(restitution, opt.tension);
}

NormalDamping NormalDamping::make(double restitution, const ModelOptions& opt, const HertzNormal& normal) {
  NormalDamping d;
  d.damping_normal = normal_damping_coefficient(restitution, opt);
  d.damping_normal_scaled = d.damping_normal * std::sqrt(4.0 / 3.0 * normal.e_eq);
  d.tension = opt.tension;
  return d;
}

MindlinTangential MindlinTangential::make(const Material& a, const Material& b, const PairInput& in,
                                          const ModelOptions& opt, const NormalDamping& damping) {
  MindlinTangential t;
  const double na = a.poisson_ratio, nb = b.poisson_ratio;
  t.g_eq = 1.0 / (2 * (2 - na) * (1 + na) / a.youngs_modulus + 2 * (2 - nb) * (1 + nb) / b.youngs_modulus);
  // Same form as the normal dashpot with the tangential stiffness: EDEM/LIGGGHTS write both as
  // 2 sqrt(5/6) beta sqrt(m S); our normal alpha sqrt(m K_n) delta^(1/4) equals alpha sqrt(2/3) sqrt(m S_n).
  t.damping_tangential = in.tangential_damping ? damping.damping_normal * std::sqrt(2.0 / 3.0) : 0.0;
  t.damping_tangential_scaled = t.damping_tangential * std::sqrt(8.0 * t.g_eq);
  t.friction = in.friction;
  t.limit_force = opt.limit_force;
  return t;
}

RollingResistance RollingResistance::make(const PairInput& in, const ModelOptions& opt) {
  RollingResistance r;
  r.rolling_friction = in.rolling_friction;
  r.rolling_damping_ratio = in.rolling_damping_ratio;
  r.rolling_model = opt.rolling_model;
  r.rolling_limiter = opt.rolling_limiter;
  r.rolling_radius = opt.rolling_radius;
  return r;
}

Cohesion Cohesion::make(const PairInput& in, const ModelOptions& opt) {
  Cohesion c;
  c.pulloff_per_radius = 1.5 * M_PI * in.cohesion_energy;
  c.bridge_range = in.bridge_range;
  c.pulloff_radius = opt.pulloff_radius;
  return c;
}

PairLaw PairLaw::make(const Material& a, const Material& b, const PairInput& in, const ModelOptions& opt) {
  for (const Material* m : {&a, &b}) {
    if (!(m->youngs_modulus > 0)) throw std::invalid_argument("Young's modulus must be > 0");
    if (!(m->poisson_ratio > -1.0 && m->poisson_ratio < 0.5)) throw std::invalid_argument("Poisson ratio must lie in (-1, 0.5)");
  }
  if (!(in.restitution > 0.0 && in.restitution <= 1.0)) throw std::invalid_argument("restitution must lie in (0, 1]");
  if (!(in.friction >= 0.0)) throw std::invalid_argument("friction must be >= 0");
  if (!(in.rolling_friction >= 0.0)) throw std::invalid_argument("rolling friction must be >= 0");
  if (!(in.cohesion_energy >= 0.0)) throw std::invalid_argument("cohesion energy must be >= 0");
  if (!(in.bridge_range >= 0.0)) throw std::invalid_argument("bridge range must be >= 0");
  if (!(in.rolling_damping_ratio >= 0.0)) throw std::invalid_argument("rolling damping ratio must be >= 0");
  if (!(opt.rolling_limiter >= 0.0)) throw std::invalid_argument("rolling limiter must be >= 0");
  PairLaw law;
  HertzNormal& normal = law;
  normal = HertzNormal::between(a, b);
  NormalDamping& damping = law;
  damping = NormalDamping::make(in.restitution, opt, normal);
  static_cast<MindlinTangential&>(law) = MindlinTangential::make(a, b, in, opt, damping);
  static_cast<RollingResistance&>(law) = RollingResistance::make(in, opt);
  static_cast<Cohesion&>(law) = Cohesion::make(in, opt);
  return law;
}

}  // namespace sandshot::contact
