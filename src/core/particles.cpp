#include <sandshot/core/particles.hpp>

#include <stdexcept>

namespace sandshot {

void ParticleStore::resize(std::size_t n) {
#define SANDSHOT_RESIZE_FIELD(type, name, unit, phases, meaning) name.resize(n);
  SANDSHOT_PARTICLE_FIELDS(SANDSHOT_RESIZE_FIELD)
#undef SANDSHOT_RESIZE_FIELD
}

void ParticleStore::reserve(std::size_t n) {
#define SANDSHOT_RESERVE_FIELD(type, name, unit, phases, meaning) name.reserve(n);
  SANDSHOT_PARTICLE_FIELDS(SANDSHOT_RESERVE_FIELD)
#undef SANDSHOT_RESERVE_FIELD
}

void ParticleStore::clear_ghosts() {
  n_ghost = 0;
  resize(n_local);
}

Index ParticleStore::add_local(const Vec3& position, const Vec3& velocity, const Vec3& spin, double r, double m,
                               double moment, GlobalId id, std::int32_t mat) {
  if (n_ghost != 0) throw std::logic_error("ParticleStore::add_local with ghosts present");
  // Every field starts at zero (a new field needs no line here); then the given ones.
#define SANDSHOT_APPEND_FIELD(type, name, unit, phases, meaning) name.push_back(field_zero<type>());
  SANDSHOT_PARTICLE_FIELDS(SANDSHOT_APPEND_FIELD)
#undef SANDSHOT_APPEND_FIELD
  x.back() = position;
  v.back() = velocity;
  omega.back() = spin;
  radius.back() = r;
  mass.back() = m;
  inertia.back() = moment;
  gid.back() = id;
  material.back() = mat;
  return static_cast<Index>(n_local++);
}

void ParticleStore::compact_locals(const std::vector<char>& keep) {
  if (n_ghost != 0) throw std::logic_error("ParticleStore::compact_locals with ghosts present");
  std::size_t out = 0;
  for (std::size_t i = 0; i < n_local; ++i) {
    if (!keep[i]) continue;
    if (out != i) {
#define SANDSHOT_MOVE_FIELD(type, name, unit, phases, meaning) name[out] = name[i];
      SANDSHOT_PARTICLE_FIELDS(SANDSHOT_MOVE_FIELD)
#undef SANDSHOT_MOVE_FIELD
    }
    ++out;
  }
  n_local = out;
  resize(n_local);
}

void ParticleStore::permute_locals(const std::vector<Index>& order) {
  if (n_ghost != 0) throw std::logic_error("ParticleStore::permute_locals with ghosts present");
  if (order.size() != n_local) throw std::logic_error("ParticleStore::permute_locals: order does not cover the locals");
  // In place, one cycle of the permutation at a time: no field is reallocated (new arrays are page-faulted in
  // at every rebuild and drop the capacity the ghosts are appended into), and a rebuild's order is close to
  // the identity, so the cycles are short and local.
  std::vector<char> done(n_local, 0);
  for (std::size_t k = 0; k < n_local; ++k) {
    if (done[k]) continue;
    done[k] = 1;
    auto from = static_cast<std::size_t>(order[k]);
    if (from == k) continue;
#define SANDSHOT_SAVE_FIELD(type, name, unit, phases, meaning) const type saved_##name = name[k];
    SANDSHOT_PARTICLE_FIELDS(SANDSHOT_SAVE_FIELD)
#undef SANDSHOT_SAVE_FIELD
    std::size_t to = k;
    while (from != k) {
#define SANDSHOT_MOVE_FIELD(type, name, unit, phases, meaning) name[to] = name[from];
      SANDSHOT_PARTICLE_FIELDS(SANDSHOT_MOVE_FIELD)
#undef SANDSHOT_MOVE_FIELD
      to = from;
      done[to] = 1;
      from = static_cast<std::size_t>(order[to]);
    }
#define SANDSHOT_RESTORE_FIELD(type, name, unit, phases, meaning) name[to] = saved_##name;
    SANDSHOT_PARTICLE_FIELDS(SANDSHOT_RESTORE_FIELD)
#undef SANDSHOT_RESTORE_FIELD
  }
}

}  // namespace sandshot
