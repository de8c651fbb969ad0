// The communication verbs carry exactly the fields their phase flags name in the field table
// (core/fields.hpp): every particle field gets a value that encodes its particle, its field and a tag, so
// that after migrate, build_ghosts and update_ghosts each field is either the owner's value (the field has
// the verb's phase) or zero (it has not), and the history records travel with every history field.
#include <sandshot/core/fields.hpp>
#include <sandshot/neighbor/neighbor_list.hpp>
#include <sandshot/parallel/allgather.hpp>
#include <sandshot/parallel/comm.hpp>
#include <sandshot/parallel/decomposition.hpp>

#include <gtest/gtest.h>
#include <mpi.h>

#include <cstring>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

using namespace sandshot;

namespace {

int rank_of_world() {
  int r = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &r);
  return r;
}
int size_of_world() {
  int n = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &n);
  return n;
}

constexpr double kBox = 1.0, kBlock = 0.25;  // 4 x 4 x 4 blocks, periodic: every block has 26 neighbours

// Centre of particle ID's block (one particle per block, 64 in all).
Vec3 home(GlobalId id) {
  const int b = static_cast<int>(id);
  return kBlock * Vec3(b % 4 + 0.5, (b / 4) % 4 + 0.5, b / 16 + 0.5);
}

// The value of field number FIELD of particle ID at TAG: distinct for every (id, field, tag), never zero.
// x stays in the particle's block (migration routes by it) and gid is the id.
template <class T>
T marker(GlobalId id, int field, int tag, std::string_view name) {
  const double base = 1.0 + static_cast<double>(id) + 100.0 * field + 10000.0 * tag;
  if constexpr (std::is_same_v<T, Vec3>) {
    if (name == "x") return home(id) + Vec3(1e-3 * tag, -1e-3 * tag, 2e-3 * tag);
    return Vec3(base, -base, 0.5 * base);
  } else if constexpr (std::is_integral_v<T>) {
    if (name == "gid") return static_cast<T>(id);
    return static_cast<T>(base);
  } else {
    return static_cast<T>(base);
  }
}

// Set every field of local I to its marker at TAG.
void mark(ParticleStore& p, std::size_t i, int tag) {
  const GlobalId id = p.gid[i];
  int field = 0;
#define SANDSHOT_MARK(type, name, unit, phases, meaning) p.name[i] = marker<type>(id, field++, tag, #name);
  SANDSHOT_PARTICLE_FIELDS(SANDSHOT_MARK)
#undef SANDSHOT_MARK
}

bool same_bits(const Vec3& a, const Vec3& b) { return std::memcmp(a.data(), b.data(), sizeof(Vec3)) == 0; }
template <class T>
bool same_bits(const T& a, const T& b) {
  return a == b;
}

// Fields of entry I that are not what their phases say: a field that carried(phases) is its marker at the
// tag tag_of(phases), any other is zero; the field named SKIP is not looked at.
template <class Carried, class TagOf>
std::vector<std::string> wrong_fields(const ParticleStore& p, std::size_t i, Carried carried, TagOf tag_of,
                                      std::string_view skip = {}) {
  std::vector<std::string> wrong;
  const GlobalId id = p.gid[i];
  int field = 0;
#define SANDSHOT_CHECK(type, name, unit, phases, meaning)                                                       \
  {                                                                                                           \
    const type want = carried(phases) ? marker<type>(id, field, tag_of(phases), #name) : field_zero<type>();    \
    if (skip != #name && !same_bits(p.name[i], want)) wrong.push_back(#name);                                 \
    ++field;                                                                                                  \
  }
  SANDSHOT_PARTICLE_FIELDS(SANDSHOT_CHECK)
#undef SANDSHOT_CHECK
  return wrong;
}

std::string joined(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

// The problems every rank found (its first four, one line each), on every rank (only rank 0 prints a test's result, and a
// particle arrives on the other ranks).
std::string problems_of_all(const std::vector<std::string>& mine) {
  std::string text;
  const std::string rank = "rank " + std::to_string(rank_of_world()) + ": ";
  for (std::size_t k = 0; k < mine.size() && k < 4; ++k) text += rank + mine[k] + "\n";
  if (mine.size() > 4) text += rank + std::to_string(mine.size() - 4) + " more\n";
  const std::vector<char> all = parallel::all_gathered(std::vector<char>(text.begin(), text.end()), MPI_COMM_WORLD);
  return std::string(all.begin(), all.end());
}

// Records of particle ID: id % 3 of them, partner key 1000 id + r, each history field a marker.
contact::ContactHistory history_marker(GlobalId id, int r) {
  contact::ContactHistory h;
  int field = 0;
#define SANDSHOT_HISTORY_MARK(type, name, unit, phases, meaning) h.name = marker<type>(id, field++, 7 + r, #name);
  SANDSHOT_HISTORY_FIELDS(SANDSHOT_HISTORY_MARK)
#undef SANDSHOT_HISTORY_MARK
  return h;
}

struct World {
  parallel::Decomposition dec{MPI_COMM_WORLD, Vec3::Zero(), Vec3::Constant(kBox), {true, true, true}, 3, kBlock};
  ParticleStore p;
  neighbor::HistoryRecords records;
  World() {
    std::vector<int> owners(dec.block_count());
    for (std::size_t b = 0; b < owners.size(); ++b) owners[b] = static_cast<int>(b) % size_of_world();
    dec.set_owners(owners);
    records.clear();
    if (rank_of_world() != 0) return;
    // Rank 0 starts with every particle: the migration sends each to its block's owner.
    for (GlobalId id = 0; id < 64; ++id) {
      const std::size_t i = p.add_local(home(id), Vec3::Zero(), Vec3::Zero(), 1, 1, 1, id, 0);
      mark(p, i, 1);
      for (int r = 0; r < static_cast<int>(id % 3); ++r) {
        records.partner_key.push_back(1000 * id + r);
        records.history.push_back(history_marker(id, r));
      }
      records.offset.push_back(static_cast<Index>(records.partner_key.size()));
    }
  }
};

TEST(FieldPhases, MigrateCarriesEveryMigrateFieldAndHistoryField) {
  World w;
  parallel::Comm comm(w.dec);
  const auto stats = comm.migrate(w.p, w.records);
  EXPECT_EQ(stats.lost, 0u);
  unsigned long mine = w.p.n_local, total = 0;
  MPI_Allreduce(&mine, &total, 1, MPI_UNSIGNED_LONG, MPI_SUM, MPI_COMM_WORLD);
  EXPECT_EQ(total, 64u);
  const auto first_tag = [](unsigned) { return 1; };
  const auto migrated = [](unsigned phases) { return has_phase(phases, in_migrate); };
  const auto every = [](unsigned) { return true; };
  std::vector<std::string> problems;
  for (std::size_t i = 0; i < w.p.n_local; ++i) {
    const GlobalId id = w.p.gid[i];
    const std::string who = "particle " + std::to_string(id);
    if (w.dec.owner(w.dec.block_of(w.p.x[i])) != rank_of_world()) problems.push_back(who + " is not in a block of its rank");
    // Rank 0 keeps the particles of its own blocks as they were; every other rank's arrived.
    const auto wrong = rank_of_world() == 0 ? wrong_fields(w.p, i, every, first_tag) : wrong_fields(w.p, i, migrated, first_tag);
    if (!wrong.empty()) problems.push_back(who + " arrived with wrong " + joined(wrong));
    if (w.records.count(static_cast<Index>(i)) != static_cast<std::size_t>(id % 3)) {
      problems.push_back(who + " has " + std::to_string(w.records.count(static_cast<Index>(i))) + " history records");
      continue;
    }
    for (Index r = w.records.offset[i]; r < w.records.offset[i + 1]; ++r) {
      const int k = static_cast<int>(r - w.records.offset[i]);
      const std::string rec = who + " record " + std::to_string(k);
      if (w.records.partner_key[static_cast<std::size_t>(r)] != 1000 * id + k) problems.push_back(rec + ": partner key");
      const contact::ContactHistory want = history_marker(id, k), &got = w.records.history[static_cast<std::size_t>(r)];
#define SANDSHOT_HISTORY_CHECK(type, name, unit, phases, meaning) \
  if (!same_bits(got.name, want.name)) problems.push_back(rec + ": history field " #name);
      SANDSHOT_HISTORY_FIELDS(SANDSHOT_HISTORY_CHECK)
#undef SANDSHOT_HISTORY_CHECK
    }
  }
  EXPECT_EQ(problems_of_all(problems), "");
}

TEST(FieldPhases, GhostsGetTheGhostFieldsAndTheUpdateRefreshesTheUpdateFields) {
  World w;
  parallel::Comm comm(w.dec);
  comm.migrate(w.p, w.records);
  // The migration zeroes image_shift of arrivals only; zero it here too, so that every local is "as marked
  // but for the fields without in_migrate" on every rank count alike.
  for (std::size_t i = 0; i < w.p.n_local; ++i) w.p.image_shift[i] = Vec3::Zero();
  comm.build_ghosts(w.p);
  unsigned long ghosts = w.p.n_ghost, all_ghosts = 0;
  MPI_Allreduce(&ghosts, &all_ghosts, 1, MPI_UNSIGNED_LONG, MPI_SUM, MPI_COMM_WORLD);
  // Each particle goes to its 26 neighbour blocks; copies to the own rank without a shift are not ghosts.
  EXPECT_GT(all_ghosts, 0u);
  const auto ghosted = [](unsigned phases) { return has_phase(phases, in_ghost); };
  const auto built = [](unsigned) { return 1; };
  std::vector<std::string> problems;
  for (std::size_t g = w.p.n_local; g < w.p.size(); ++g) {
    const auto wrong = wrong_fields(w.p, g, ghosted, built, "image_shift");
    if (!wrong.empty()) problems.push_back("ghost " + std::to_string(w.p.gid[g]) + " built with wrong " + joined(wrong));
  }
  EXPECT_EQ(problems_of_all(problems), "");
  // Owners change every field; the update refreshes the in_ghost_update ones, the rest stay as built.
  for (std::size_t i = 0; i < w.p.n_local; ++i) mark(w.p, i, 2);
  comm.update_ghosts(w.p);
  const auto updated = [](unsigned phases) { return has_phase(phases, in_ghost_update) ? 2 : 1; };
  problems.clear();
  for (std::size_t g = w.p.n_local; g < w.p.size(); ++g) {
    const auto wrong = wrong_fields(w.p, g, ghosted, updated, "image_shift");
    if (!wrong.empty()) problems.push_back("ghost " + std::to_string(w.p.gid[g]) + " after the update: wrong " + joined(wrong));
  }
  EXPECT_EQ(problems_of_all(problems), "");
  EXPECT_EQ(parallel::Comm::ghost_update_bytes_per_particle(), phase_bytes(kParticleFields, in_ghost_update));
}

// The table itself: the phases the verbs and files rely on (a change here is a change of the file
// layouts and of the messages, and wants a new format version).
TEST(FieldPhases, TableNamesThePhasesOfEachField) {
  const auto names = [](FieldPhase phase) {
    std::string s;
    for (const FieldInfo& f : kParticleFields)
      if (has_phase(f.phases, phase)) s += (s.empty() ? "" : " ") + std::string(f.name);
    return s;
  };
  EXPECT_EQ(names(in_checkpoint), "x v omega force torque radius mass inertia gid material");
  EXPECT_EQ(names(in_migrate), "x v omega force torque radius mass inertia gid material");
  EXPECT_EQ(names(in_ghost), "x v omega radius mass inertia gid material");
  EXPECT_EQ(names(in_ghost_update), "x v omega");
  EXPECT_EQ(names(in_snapshot), "x v omega force radius mass gid material");
  std::string history;
  for (const FieldInfo& f : kHistoryFields) history += (history.empty() ? "" : " ") + std::string(f.name);
  EXPECT_EQ(history, "tangential rolling normal_force");
  for (const FieldInfo& f : kParticleFields) EXPECT_FALSE(f.unit.empty() || f.meaning.empty()) << f.name;
  for (const FieldInfo& f : kHistoryFields) EXPECT_FALSE(f.unit.empty() || f.meaning.empty()) << f.name;
}

}  // namespace
