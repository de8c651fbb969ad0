#include <sandshot/contact/hertz_mindlin.hpp>
#include <sandshot/contact/restitution_map.hpp>

#include <cmath>
#include <stdexcept>

namespace sandshot::contact {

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
  PairLaw law;
  const double na = a.poisson_ratio, nb = b.poisson_ratio;
  law.e_eq = 1.0 / ((1 - na * na) / a.youngs_modulus + (1 - nb * nb) / b.youngs_modulus);
  law.g_eq = 1.0 / (2 * (2 - na) * (1 + na) / a.youngs_modulus + 2 * (2 - nb) * (1 + nb) / b.youngs_modulus);
  law.tension = opt.tension;
  law.limit_force = opt.limit_force;
  law.damping_normal = damping_for_restitution(in.restitution, opt.tension);
  // Same form as the normal dashpot with the tangential stiffness: EDEM/LIGGGHTS write both as
  // 2 sqrt(5/6) beta sqrt(m S); our normal alpha sqrt(m K_n) delta^(1/4) equals alpha sqrt(2/3) sqrt(m S_n).
  law.damping_tangential = in.tangential_damping ? law.damping_normal * std::sqrt(2.0 / 3.0) : 0.0;
  law.damping_normal_scaled = law.damping_normal * std::sqrt(4.0 / 3.0 * law.e_eq);
  law.damping_tangential_scaled = law.damping_tangential * std::sqrt(8.0 * law.g_eq);
  law.friction = in.friction;
  law.rolling_friction = in.rolling_friction;
  law.rolling_damping_ratio = in.rolling_damping_ratio;
  law.pulloff_per_radius = 1.5 * M_PI * in.cohesion_energy;
  law.bridge_range = in.bridge_range;
  return law;
}

}  // namespace sandshot::contact
