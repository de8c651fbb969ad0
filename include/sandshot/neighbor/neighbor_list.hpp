#pragma once
// Cell lists plus Verlet lists with a skin. A half list: each local-local pair once, each
// local-ghost pair once on the local side (pairs that straddle ranks are computed on both ranks,
// so no force is sent back). Contact history sits beside each list entry and is carried over
// rebuilds by partner key (global id for particles, a negative key for wall primitives).
#include <sandshot/contact/hertz_mindlin.hpp>
#include <sandshot/core/particles.hpp>
#include <sandshot/geometry/walls.hpp>

#include <array>
#include <cstdint>
#include <type_traits>
#include <vector>

namespace sandshot::neighbor {

using contact::ContactHistory;

// The history rows of the field table (core/fields.hpp) are ContactHistory's members, with their types, and
// all of them: a member the table does not list would be lost by a checkpoint and by a migration.
#define SANDSHOT_HISTORY_MEMBER(type, name, unit, phases, meaning)                    \
  static_assert(std::is_same_v<decltype(ContactHistory::name), type>, \
                "SANDSHOT_HISTORY_FIELDS: " #name " is not a ContactHistory member of this type");
SANDSHOT_HISTORY_FIELDS(SANDSHOT_HISTORY_MEMBER)
#undef SANDSHOT_HISTORY_MEMBER
static_assert(record_bytes(kHistoryFields) == sizeof(ContactHistory),
              "SANDSHOT_HISTORY_FIELDS does not list every member of ContactHistory");

// Key of a wall primitive in history records (negative, so it never clashes with a particle id).
inline GlobalId wall_key(int wall, int primitive) {
  return -1 - ((static_cast<GlobalId>(wall) << 32) | static_cast<GlobalId>(primitive));
}

struct PairList {
  std::vector<Index> offset;   // n_local + 1 entries; pairs of local i: [offset[i], offset[i+1])
  std::vector<Index> partner;  // local or ghost index
  // Contact history only for the entries the law evaluates (touching, or within a liquid bridge's reach):
  // entry k's is pool[slot[k]], slot -1 meaning none (a zero history). The skin shell puts ~2.8 list
  // entries in a settled bed per touching pair, so the pool holds about a third of what a history beside
  // every entry would. Slots of contacts that open are reused.
  std::vector<std::int32_t> slot;
  std::vector<ContactHistory> pool;
  std::vector<std::int32_t> free_slots;
  std::size_t size() const { return partner.size(); }
  const ContactHistory& history(std::size_t k) const {
    static const ContactHistory none{};
    return slot[k] < 0 ? none : pool[static_cast<std::size_t>(slot[k])];
  }
  // Entry k's history, a zero one given to it first if it has none. References stay valid until the next acquire.
  ContactHistory& acquire(std::size_t k) {
    if (slot[k] < 0) {
      if (!free_slots.empty()) {
        slot[k] = free_slots.back();
        free_slots.pop_back();
        pool[static_cast<std::size_t>(slot[k])] = ContactHistory{};
      } else {
        slot[k] = static_cast<std::int32_t>(pool.size());
        pool.emplace_back();
      }
    }
    return pool[static_cast<std::size_t>(slot[k])];
  }
  // Entry k's contact opened: its history is zero again.
  void release(std::size_t k) {
    if (slot[k] < 0) return;
    free_slots.push_back(slot[k]);
    slot[k] = -1;
  }
};

struct WallList {
  std::vector<Index> offset;        // n_local + 1 entries
  std::vector<std::int32_t> wall;   // wall index
  std::vector<std::int32_t> primitive;
  std::vector<ContactHistory> history;
  std::size_t size() const { return wall.size(); }
};

// Contact histories of the local particles, by owner, between a list's end and the next list.
// They travel with their particle when it migrates and are re-sorted with it.
struct HistoryRecords {
  std::vector<Index> offset;  // n_local + 1
  std::vector<GlobalId> partner_key;
  std::vector<ContactHistory> history;
  void clear() { offset.assign(1, 0); partner_key.clear(); history.clear(); }
  std::size_t count(Index i) const { return static_cast<std::size_t>(offset[i + 1] - offset[i]); }
  // Find the history of (owner, key); nullptr if none.
  const ContactHistory* find(Index owner, GlobalId key) const;
  // Reorder by a permutation of owners: new owner k is old owner order[k].
  void permute(const std::vector<Index>& order);
};

// Export every non-zero history of pairs and wall contacts involving a local particle.
HistoryRecords export_history(const ParticleStore& p, const PairList& pairs, const WallList& walls);

// Uniform cell grid over a box; cells at least `cell_size` wide.
struct CellGrid {
  Vec3 lo = Vec3::Zero();
  Vec3 inv_size = Vec3::Ones();
  std::array<int, 3> n{1, 1, 1};
  std::vector<Index> start;  // n cells + 1
  std::vector<Index> items;  // particle indices sorted by cell
  void setup(const Vec3& lo, const Vec3& hi, double cell_size, int dimension);
  int cell_of(const Vec3& x) const;
  void bin(const std::vector<Vec3>& positions, std::size_t count);
  // The same for positions[i] + (*shift)[i] (periodic images), without forming a copy.
  void bin(const std::vector<Vec3>& positions, const std::vector<Vec3>* shift, std::size_t count);
};

struct BuildStats {
  std::size_t pairs = 0;
  std::size_t wall_entries = 0;
};

// Build the pair and wall lists from current positions; cutoff of a pair = R_i + R_j + range + skin.
BuildStats build_lists(const ParticleStore& p, int dimension, double skin, double range,
                       const geometry::WallSet& walls, double time, const HistoryRecords& records,
                       CellGrid& grid, PairList& pairs, WallList& wall_list);

// O(N^2) reference for tests: every (a, b) with a local, b any, a < b for local pairs, within the cutoff.
// Entries are {gid of the local particle, gid of the partner, 1 if the partner is a ghost}, local pairs
// ordered (smaller, larger); compare sorted with list_entries().
std::vector<std::array<GlobalId, 3>> brute_force_pairs(const ParticleStore& p, double skin, double range);
std::vector<std::array<GlobalId, 3>> list_entries(const ParticleStore& p, const PairList& pairs);

}  // namespace sandshot::neighbor
