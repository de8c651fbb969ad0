#pragma once
// The field table: every per-particle field and every field of a contact-history record, declared once
// with its type, name, unit, the phases it takes part in and its meaning. Whatever walks fields derives
// its list from here (ARCHITECTURE.md, "The field table"):
//   in_checkpoint    a dataset of the checkpoints (/particles/<name>, /history/<name>) and of the particle
//                    files final.h5 and snapshots/snap-<step>.h5 (/particles/<name>), with the attributes
//                    "unit" and "description" (io/checkpoint.hpp, io/particle_io.hpp)
//   in_migrate       sent with a particle (or its history records) that changes rank (parallel::Comm::migrate)
//   in_ghost         copied to a ghost when the ghosts are built (Comm::build_ghosts); compared with the
//                    owner's by the invariant check "ghost owners" (engine/invariants.hpp)
//   in_ghost_update  refreshed on the ghosts every step (Comm::update_ghosts); a subset of in_ghost
//   in_snapshot      a point array of the ParaView series snapshots.xdmf (io/snapshot.hpp); x is its geometry
// A field that a phase does not carry is zero where that phase makes a particle (a ghost, an arriving
// particle, a particle read back from a checkpoint). The history records' bookkeeping (owner, partner key,
// first record of each particle) is the records' structure, not a field: io/checkpoint.hpp.
#include <sandshot/core/vec.hpp>

#include <cstddef>
#include <cstdint>
#include <string_view>
#include <type_traits>

namespace sandshot {

enum FieldPhase : unsigned {
  in_checkpoint = 1u << 0,
  in_migrate = 1u << 1,
  in_ghost = 1u << 2,
  in_ghost_update = 1u << 3,
  in_snapshot = 1u << 4,
};

// X(type, name, unit, phases, meaning): the members of ParticleStore (one std::vector<type> each).
#define SANDSHOT_PARTICLE_FIELDS(X)                                                                               \
  X(Vec3, x, "m", in_checkpoint | in_migrate | in_ghost | in_ghost_update | in_snapshot,                           \
    "position of the centre (owner's wrapped position, also for ghosts)")                                         \
  X(Vec3, v, "m/s", in_checkpoint | in_migrate | in_ghost | in_ghost_update | in_snapshot,                         \
    "velocity (full step between steps)")                                                                         \
  X(Vec3, omega, "rad/s", in_checkpoint | in_migrate | in_ghost | in_ghost_update | in_snapshot, "angular velocity") \
  X(Vec3, force, "N", in_checkpoint | in_migrate | in_snapshot,                                                   \
    "total force of the last force evaluation (velocity Verlet needs it)")                                        \
  X(Vec3, torque, "N m", in_checkpoint | in_migrate, "total torque of the last force evaluation")                 \
  X(Vec3, image_shift, "m", 0u,                                                                                   \
    "periodic image offset: a ghost sits at x + image_shift (set per copy by the ghost build); 0 for locals")     \
  X(double, radius, "m", in_checkpoint | in_migrate | in_ghost | in_snapshot, "radius")                           \
  X(double, mass, "kg", in_checkpoint | in_migrate | in_ghost | in_snapshot,                                      \
    "mass (body_mass: in 2-D a cylinder of thickness 2R unless two_d_body: sphere)")                              \
  X(double, inertia, "kg m^2", in_checkpoint | in_migrate | in_ghost,                                             \
    "moment of inertia (body_inertia: 2/5 m R^2 sphere, 1/2 m R^2 cylinder)")                                     \
  X(GlobalId, gid, "1", in_checkpoint | in_migrate | in_ghost | in_snapshot, "global id")                         \
  X(std::int32_t, material, "1", in_checkpoint | in_migrate | in_ghost | in_snapshot, "material index")

// X(type, name, unit, phases, meaning): the members of contact::ContactHistory, the state a contact
// keeps from step to step (neighbor/neighbor_list.hpp checks that the table covers the struct).
#define SANDSHOT_HISTORY_FIELDS(X)                                                                                \
  X(Vec3, tangential, "m", in_checkpoint | in_migrate,                                                            \
    "Mindlin tangential spring displacement of the contact (its force is k_t times it, Coulomb-capped)")          \
  X(Vec3, rolling, "rad", in_checkpoint | in_migrate, "elastic rolling spring angle of the contact (model C)")    \
  X(double, normal_force, "N", in_checkpoint | in_migrate,                                                        \
    "normal force of the contact's last step (the implicit dashpot's state)")

constexpr bool has_phase(unsigned phases, FieldPhase phase) { return (phases & phase) != 0; }

// The value a field has where no phase set it.
template <class T>
T field_zero() {
  if constexpr (std::is_same_v<T, Vec3>) return Vec3::Zero();
  else return T{};
}

// One row of a table, for code that walks it at run time (tests, documentation, messages).
struct FieldInfo {
  std::string_view name, unit, meaning;
  unsigned phases;
  std::size_t bytes;  // of one value
};

#define SANDSHOT_FIELD_INFO(type, name, unit, phases, meaning) FieldInfo{#name, unit, meaning, phases, sizeof(type)},
inline constexpr FieldInfo kParticleFields[] = {SANDSHOT_PARTICLE_FIELDS(SANDSHOT_FIELD_INFO)};
inline constexpr FieldInfo kHistoryFields[] = {SANDSHOT_HISTORY_FIELDS(SANDSHOT_FIELD_INFO)};
#undef SANDSHOT_FIELD_INFO

// Bytes of one value of every field of TABLE that takes part in PHASE (one particle's message record).
template <std::size_t N>
constexpr std::size_t phase_bytes(const FieldInfo (&table)[N], FieldPhase phase) {
  std::size_t n = 0;
  for (const FieldInfo& f : table) n += has_phase(f.phases, phase) ? f.bytes : 0;
  return n;
}

// Bytes of one value of every field of TABLE.
template <std::size_t N>
constexpr std::size_t record_bytes(const FieldInfo (&table)[N]) {
  std::size_t n = 0;
  for (const FieldInfo& f : table) n += f.bytes;
  return n;
}

namespace field_table_rules {
// Every field of TABLE that has phase IF also has phase THEN.
template <std::size_t N>
constexpr bool implies(const FieldInfo (&table)[N], FieldPhase if_phase, FieldPhase then_phase) {
  for (const FieldInfo& f : table)
    if (has_phase(f.phases, if_phase) && !has_phase(f.phases, then_phase)) return false;
  return true;
}
constexpr bool x_is_snapshot_geometry() {
  for (const FieldInfo& f : kParticleFields)
    if (f.name == "x") return has_phase(f.phases, in_snapshot);
  return false;
}
}  // namespace field_table_rules
static_assert(field_table_rules::implies(kParticleFields, in_ghost_update, in_ghost), "an in_ghost_update field must be in_ghost");
static_assert(field_table_rules::implies(kParticleFields, in_snapshot, in_checkpoint),
              "the snapshot series points into the particle files: an in_snapshot field must be in_checkpoint");
static_assert(field_table_rules::x_is_snapshot_geometry(), "x is the geometry of the snapshot series");
static_assert(phase_bytes(kHistoryFields, in_checkpoint) == record_bytes(kHistoryFields) &&
                  phase_bytes(kHistoryFields, in_migrate) == record_bytes(kHistoryFields),
              "a contact's state must survive a restart and a change of rank: every history field is in_checkpoint and in_migrate");
static_assert(phase_bytes(kHistoryFields, in_ghost) == 0 && phase_bytes(kHistoryFields, in_snapshot) == 0,
              "history records stay with their owner: no ghost or snapshot phase");

}  // namespace sandshot
