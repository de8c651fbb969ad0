#pragma once
// All MPI traffic outside I/O. The verbs and the fields each one sends, by their phase in the field
// table (core/fields.hpp):
//   migrate        the in_migrate fields of SANDSHOT_PARTICLE_FIELDS, then the particle's history records
//                  (partner key and the in_migrate fields of SANDSHOT_HISTORY_FIELDS)
//   build_ghosts   the in_ghost fields, once per rebuild, with the image shift of each copy
//   update_ghosts  the in_ghost_update fields, every step
// A field a verb does not send is zero on the particle it makes (an arrival, a ghost). There is no
// reverse accumulation: a pair that straddles ranks is computed on both ranks (each keeps the force on
// its own particle), so no force travels back. Bytes per ghost per step: ghost_update_bytes_per_particle()
// (x, v, omega: 3 x Vec3 = 72 bytes).
#include <sandshot/core/particles.hpp>
#include <sandshot/neighbor/neighbor_list.hpp>
#include <sandshot/parallel/decomposition.hpp>

#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

namespace sandshot::parallel {

// What this rank sent, per verb, for the communication model of bench/README.md ("Scaling past this
// machine"): point-to-point messages and their payload bytes; a collective counts as one message of the
// bytes this rank contributes. Counted on every rank count; a rank's self-copies (periodic images) are
// not messages.
struct Traffic {
  long calls = 0;
  long messages = 0;
  long bytes = 0;
};
struct CommTraffic {
  Traffic ghost_update;  // update_ghosts, every step
  Traffic ghost_build;   // build_ghosts, per rebuild (sizes, then the ghosts)
  Traffic migrate;       // migrate, per rebuild (all-to-all of sizes, then the particles)
  Traffic collective;    // the engine's reductions (rebuild test every step, counts and balance per rebuild)
};

struct MigrateStats {
  std::size_t sent = 0;
  std::size_t received = 0;
  std::size_t lost = 0;  // left the domain through a non-periodic boundary (removed and counted)
};

class Comm {
 public:
  explicit Comm(const Decomposition& decomposition) : dec_(decomposition) {}

  // Wrap positions across periodic seams, remove (and count) particles outside the domain,
  // and send each particle (with its history records) to the owner of its block.
  MigrateStats migrate(ParticleStore& p, neighbor::HistoryRecords& records);
  // Build the ghost plan from the block ownership and copy the ghosts in (after migrate).
  void build_ghosts(ParticleStore& p);
  // Refresh ghost positions, velocities and spins from their owners (every step).
  void update_ghosts(ParticleStore& p);

  std::size_t ghost_count() const { return recv_total_; }
  const CommTraffic& traffic() const { return traffic_; }
  // The engine's own collectives (count, bytes this rank contributes), counted beside the verbs'.
  void count_collective(long bytes) {
    ++traffic_.collective.calls;
    ++traffic_.collective.messages;
    traffic_.collective.bytes += bytes;
  }
  static constexpr std::size_t ghost_update_bytes_per_particle() { return phase_bytes(kParticleFields, in_ghost_update); }

 private:
  struct Target {
    int rank;
    std::vector<Index> index;  // local particles sent
    std::vector<Vec3> shift;   // image shift of each copy
  };
  const Decomposition& dec_;
  std::vector<Target> send_;           // by rank, ascending (self included for periodic images)
  std::vector<int> partners_;          // ranks owning blocks next to mine (symmetric), ascending
  std::vector<int> recv_rank_;         // ranks we receive ghosts from, ascending
  std::vector<std::size_t> recv_count_;
  std::size_t recv_total_ = 0;
  std::vector<std::vector<char>> send_buf_, recv_buf_;  // update_ghosts' messages, kept between steps
  CommTraffic traffic_;
  // Derived from the owner map only (Decomposition::owners_version), kept between rebuilds: the ranks
  // owning blocks next to mine, and per block the (rank, shift) copies its particles go to, filled in for
  // the blocks that hold particles (-1: not yet).
  std::uint64_t plan_version_ = ~std::uint64_t{0};
  std::vector<std::int32_t> block_first_, block_count_;
  std::vector<std::pair<int, Vec3>> block_target_;
  std::vector<int> adjacent_;  // ranks owning blocks next to mine, ascending
  void refresh_plan();
};

}  // namespace sandshot::parallel
