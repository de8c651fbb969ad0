#pragma once
// Structure-of-arrays particle storage. Every per-particle field is declared once, in the field table
// SANDSHOT_PARTICLE_FIELDS (core/fields.hpp), with its type, unit, phases and meaning.
#include <sandshot/core/fields.hpp>
#include <sandshot/core/vec.hpp>

#include <cstddef>
#include <string_view>
#include <vector>

namespace sandshot {

// The body a 2-D particle stands for (case key `two_d_body`): a cylinder of thickness 2R (default: its
// areal packing gives the bulk density the seed's rho_2D = 2 sqrt(3) rho_bulk / pi assumes) or a sphere
// whose centre moves in the plane.
enum class TwoDBody { cylinder, sphere };

// Mass (kg) of a particle of radius r (m) and density rho (kg/m^3): a sphere in 3-D; in 2-D per `body`.
inline double body_mass(int dimension, TwoDBody body, double rho, double r) {
  const double pi = 3.14159265358979323846;
  const double cube = r * r * r;
  return dimension == 2 && body == TwoDBody::cylinder ? 2.0 * pi * rho * cube : 4.0 / 3.0 * pi * rho * cube;
}
// Moment of inertia (kg m^2) about a centre axis: 2/5 m r^2 (sphere), 1/2 m r^2 (cylinder about its axis).
inline double body_inertia(int dimension, TwoDBody body, double mass, double r) {
  return (dimension == 2 && body == TwoDBody::cylinder ? 0.5 : 0.4) * mass * r * r;
}

struct ParticleStore {
#define SANDSHOT_DECLARE_FIELD(type, name, unit, phases, meaning) std::vector<type> name;
  SANDSHOT_PARTICLE_FIELDS(SANDSHOT_DECLARE_FIELD)
#undef SANDSHOT_DECLARE_FIELD

  std::size_t n_local = 0;  // particles [0, n_local) are owned here
  std::size_t n_ghost = 0;  // particles [n_local, n_local + n_ghost) are copies of other ranks' (or periodic images)

  std::size_t size() const { return n_local + n_ghost; }
  // Resize every field to n entries (locals and ghosts alike).
  void resize(std::size_t n);
  // Room for n entries in every field, so that appending up to n grows no field by doubling.
  void reserve(std::size_t n);
  // Drop all ghosts (before a rebuild).
  void clear_ghosts();
  // Append one owned particle (only when there are no ghosts); returns its local index.
  Index add_local(const Vec3& position, const Vec3& velocity, const Vec3& spin, double radius, double mass,
                  double inertia, GlobalId id, std::int32_t material);
  // Keep the locals for which keep[i] is true, preserving order; ghosts must be cleared first.
  void compact_locals(const std::vector<char>& keep);
  // Reorder locals: new local k takes old local order[k]; ghosts must be cleared first.
  void permute_locals(const std::vector<Index>& order);
};

}  // namespace sandshot
