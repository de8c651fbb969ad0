#include <sandshot/effects/air_drag.hpp>

#include <algorithm>
#include <cmath>
#include <utility>

namespace sandshot::effects {

double di_felice_cd(double re) {
  const double a = 0.63 + 4.8 / std::sqrt(re);
  return a * a;
}

double di_felice_chi(double re) {
  if (!(re > 0.0)) return 3.7;
  const double l = 1.5 - std::log10(re);
  return 3.7 - 0.65 * std::exp(-0.5 * l * l);
}

double di_felice_coefficient(double speed, double radius, double eps, double rho_g, double mu) {
  const double re = rho_g * 2.0 * radius * speed * eps / mu;
  // 0.5 C_d rho pi R^2 |w| = 0.5 rho pi R^2 (0.63 sqrt|w| + 4.8 sqrt(|w| / Re))^2, |w| / Re = mu / (2 rho R eps).
  const double root = 0.63 * std::sqrt(speed) + 4.8 * std::sqrt(mu / (2.0 * rho_g * radius * eps));
  const double coeff = 0.5 * rho_g * M_PI * radius * radius * root * root;
  const double voidage = eps == 1.0 ? 1.0 : std::pow(eps, 2.0 - di_felice_chi(re));
  return coeff * voidage;
}

Vec3 di_felice_force(const Vec3& w, double radius, double eps, double rho_g, double mu) {
  const double speed = w.norm();
  if (speed == 0.0) return Vec3::Zero();
  return di_felice_coefficient(speed, radius, eps, rho_g, mu) * w;
}

GasField::GasField(const io::GasFieldConfig& config)
    : cfg_(config), jet_(config.kind == "jet"), gaussian_(config.profile == "gaussian"),
      across_(-config.direction.y(), config.direction.x(), 0.0), tan_spread_(std::tan(config.spread * M_PI / 180.0)) {}

double gas_on_fraction(const io::GasFieldConfig& f, double time) {
  if (time < f.start || time >= f.end) return 0.0;
  return f.ramp > 0.0 ? std::min(1.0, (time - f.start) / f.ramp) : 1.0;
}

Vec3 GasField::velocity(const Vec3& x, double time) const {
  const auto& f = cfg_;
  const double on = gas_on_fraction(f, time);
  if (on == 0.0) return Vec3::Zero();
  if (!jet_) return on * f.velocity;
  // Planar jet: axial coordinate xi from the slot along the axis d, cross coordinate eta along t = z x d.
  const Vec3 r = x - f.slot_center;
  const double xi = r.dot(f.direction), eta = r.dot(across_);
  if (xi < 0.0 || xi > f.length) return Vec3::Zero();
  const double width = f.slot_width + 2.0 * xi * tan_spread_;
  const double centre = f.speed * f.slot_width / width;  // flux per unit depth speed x slot_width at every xi
  double cross = 0.0;
  if (!gaussian_)
    cross = std::abs(eta) <= 0.5 * width ? 1.0 : 0.0;
  else  // exp(-pi eta^2 / width^2): integrates to width, the same flux as the top hat
    cross = std::exp(-M_PI * eta * eta / (width * width));
  double vent = 1.0;
  if (f.vent_band > 0.0) vent = std::clamp((f.length - xi) / f.vent_band, 0.0, 1.0);
  return (on * centre * cross * vent) * f.direction;
}

AirDrag::AirDrag(io::AirDragConfig config, int dimension)
    : cfg_(std::move(config)), field_(cfg_.field), dimension_(dimension), factor_(disc_drag_factor(dimension)) {}

Vec3 AirDrag::force(const Vec3& x, const Vec3& v, double radius, double time) const {
  Vec3 w = field_.velocity(x, time) - v;
  if (dimension_ == 2) w.z() = 0.0;
  return factor_ * di_felice_force(w, radius, cfg_.porosity, cfg_.gas_density, cfg_.gas_viscosity);
}

void AirDrag::operator()(ParticleStore& p, std::size_t n_local, double time) const {
  for (std::size_t i = 0; i < n_local; ++i) p.force[i] += force(p.x[i], p.v[i], p.radius[i], time);
}

}  // namespace sandshot::effects
