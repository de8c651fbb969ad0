#pragma once
// Time-step limits (seed Section 3.6): Rayleigh wave time, Hertz collision duration at the case's
// largest expected impact speed, and ten steps to travel one radius at that speed. The collision and
// dashpot times are the contact law's (contact::PairLaw::collision_time, dashpot_time).
#include <sandshot/io/config.hpp>

namespace sandshot::engine {

struct TimestepLimits {
  double rayleigh = 0;    // s, pi R sqrt(rho/G) / (0.1631 nu + 0.8766), smallest over particle materials
  double collision = 0;   // s, elastic Hertz contact duration at max_impact_speed (shortest pair type)
  double travel = 0;      // s, R / (10 max_impact_speed)
  double damping = 0;     // s, m_eq / gamma_n at the deepest overlap (explicit dashpot stability is 2 m/gamma)
  double limit = 0;       // s, min(rayleigh * dt_fraction, collision / collision_steps, travel, damping)
  double chosen = 0;      // s, the dt used
  bool forced = false;    // explicit dt above the limit, allowed by force_dt
};

// Particle radii and materials in use are given by (material index, smallest radius) pairs.
TimestepLimits timestep_limits(const io::CaseConfig& c, const std::vector<std::pair<int, double>>& smallest_radius);

}  // namespace sandshot::engine
