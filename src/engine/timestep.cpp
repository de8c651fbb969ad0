#include <sandshot/contact/hertz_mindlin.hpp>
#include <sandshot/engine/timestep.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace sandshot::engine {

TimestepLimits timestep_limits(const io::CaseConfig& c, const std::vector<std::pair<int, double>>& smallest_radius) {
  TimestepLimits lim;
  const double inf = std::numeric_limits<double>::infinity();
  lim.rayleigh = lim.collision = lim.travel = lim.damping = inf;
  const double v = std::max(c.time.max_impact_speed, 1e-12);
  for (const auto& [mi, r] : smallest_radius) {
    const auto& m = c.materials[static_cast<std::size_t>(mi)].material;
    const double g = m.youngs_modulus / (2 * (1 + m.poisson_ratio));
    lim.rayleigh = std::min(lim.rayleigh, M_PI * r * std::sqrt(m.density / g) / (0.1631 * m.poisson_ratio + 0.8766));
    lim.travel = std::min(lim.travel, r / (10 * v));
    const double mass = body_mass(c.dimension, c.two_d_body, m.density, r);
    // The contact law's time scales, against an equal particle (R_eq = R/2, m_eq = m/2) and against each
    // wall material (rigid-ish wall: R_eq = R, m_eq = m): the elastic Hertz duration for every pair that
    // can meet, the dashpot's m_eq / gamma_n for the pairs with an interaction.
    const std::string& name = c.materials[static_cast<std::size_t>(mi)].name;
    const auto consider = [&](const std::string& other_name, const contact::Material& other, double r_eq,
                              double m_eq) {
      lim.collision = std::min(lim.collision, contact::HertzNormal::between(m, other).collision_time(r_eq, m_eq, v));
      if (const auto* inter = c.interaction(name, other_name))
        lim.damping = std::min(lim.damping,
                               contact::PairLaw::make(m, other, inter->input, c.model).dashpot_time(r_eq, m_eq, v));
    };
    consider(name, m, r / 2, mass / 2);
    for (const auto& w : c.walls) {
      const auto& wall_material = c.materials[static_cast<std::size_t>(w.wall.material)];
      consider(wall_material.name, wall_material.material, r, mass);
    }
  }
  lim.limit = std::min({lim.rayleigh * c.time.dt_fraction_rayleigh, lim.collision / c.time.collision_steps, lim.travel,
                        lim.damping});
  if (c.time.dt) {
    lim.chosen = *c.time.dt;
    if (lim.chosen > lim.limit) {
      if (!c.time.force_dt) {
        std::ostringstream msg;
        msg << c.file << ": key 'time.dt': " << lim.chosen << " s exceeds the stability limit " << lim.limit
            << " s (Rayleigh " << lim.rayleigh << " s x dt_fraction " << c.time.dt_fraction_rayleigh
            << ", Hertz collision " << lim.collision << " s / " << c.time.collision_steps << " steps, travel "
            << lim.travel << " s, dashpot " << lim.damping << " s); set time.force_dt: true to run anyway";
        throw io::ConfigError(msg.str());
      }
      lim.forced = true;
    }
  } else {
    lim.chosen = lim.limit;
  }
  return lim;
}

}  // namespace sandshot::engine
