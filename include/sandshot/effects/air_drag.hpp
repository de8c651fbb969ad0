#pragma once
// Air drag: one-way coupling of the particles to a prescribed gas velocity field u(x, t) (the
// compressed air of the sand shot), `effects.air_drag` in the case file (cases/README.md, "Effects").
// Di Felice (1994) drag on a sphere of radius R in a suspension of voidage eps, with w = u - v:
//   F = 0.5 C_d rho_g pi R^2 |w| w eps^(2 - chi),  C_d = (0.63 + 4.8 / sqrt(Re))^2,
//   Re = rho_g 2R |w| eps / mu,  chi = 3.7 - 0.65 exp(-(1.5 - log10 Re)^2 / 2).
// One-way: the gas does not feel the particles, eps is a constant, no buoyancy or pressure-gradient
// force (rho_g / rho_p ~ 5e-4). 2-D discs (mass 2 pi rho R^3, a disc of thickness 2R) get the sphere's
// drag per unit mass, i.e. 1.5 x the sphere force, so that a disc relaxes and settles like the sphere
// it stands for (same response time and terminal velocity in 2-D and 3-D).
#include <sandshot/core/particles.hpp>
#include <sandshot/core/vec.hpp>
#include <sandshot/io/config.hpp>

#include <cstddef>

namespace sandshot::effects {

// The law's pieces (public for tests).
double di_felice_cd(double re);   // (0.63 + 4.8 / sqrt(Re))^2
double di_felice_chi(double re);  // 3.7 - 0.65 exp(-(1.5 - log10 Re)^2 / 2); 3.7 at Re = 0
// Drag on one sphere (N); finite at w -> 0 (the Stokes-like limit is taken without dividing by Re).
Vec3 di_felice_force(const Vec3& w, double radius, double eps, double rho_g, double mu);
// |F| / |w| (N s / m) at relative speed |w| >= 0; at 0 the Stokes-like limit 5.76 pi mu R eps^(-1.7) / eps.
double di_felice_coefficient(double speed, double radius, double eps, double rho_g, double mu);

// The shot valve: 0 before field.start and from field.end, a linear rise over field.ramp, else 1.
double gas_on_fraction(const io::GasFieldConfig& field, double time);
// Force factor of a particle: 1.5 for a 2-D disc (its mass over the sphere's: the sphere's drag per unit mass).
inline double disc_drag_factor(int dimension) { return dimension == 2 ? 1.5 : 1.0; }

// The prescribed gas velocity u(x, t) (m/s), with the config's choices resolved once.
class GasField {
 public:
  explicit GasField(const io::GasFieldConfig& config);
  Vec3 velocity(const Vec3& x, double time) const;

 private:
  io::GasFieldConfig cfg_;
  bool jet_ = false, gaussian_ = false;
  Vec3 across_ = Vec3::Zero();  // t = z x d
  double tan_spread_ = 0;
};
inline Vec3 gas_velocity(const io::GasFieldConfig& field, const Vec3& x, double time) { return GasField(field).velocity(x, time); }

// The body force the engine calls in its force phase (adds to force[i] of the local particles).
class AirDrag {
 public:
  AirDrag(io::AirDragConfig config, int dimension);
  void operator()(ParticleStore& p, std::size_t n_local, double time) const;
  // The force on a particle of radius r at x moving with v (N, with the 2-D factor).
  Vec3 force(const Vec3& x, const Vec3& v, double radius, double time) const;

 private:
  io::AirDragConfig cfg_;
  GasField field_;
  int dimension_ = 3;
  double factor_ = 1.0;  // 1.5 in 2-D (disc mass / sphere mass)
};

}  // namespace sandshot::effects
