#include <sandshot/engine/invariants.hpp>
#include <sandshot/engine/simulation.hpp>
#include <sandshot/parallel/allgather.hpp>
#include <sandshot/parallel/collectives.hpp>

#include <mpi.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <sstream>
#include <stdexcept>
#include <string_view>
#include <tuple>

namespace sandshot::engine {
namespace {

constexpr int kMaxListed = 8;  // violations spelt out in a message

// Field values (of the field table's types: Vec3, double, integers) compared and printed.
template <class T>
bool same_bits(const T& a, const T& b) {
  return std::memcmp(static_cast<const void*>(&a), static_cast<const void*>(&b), sizeof(T)) == 0;
}
std::string fmt_value(const Vec3& v) {
  std::ostringstream s;
  s.precision(17);
  s << "[" << v[0] << ", " << v[1] << ", " << v[2] << "]";
  return s.str();
}
template <class T>
std::string fmt_value(const T& v) {
  std::ostringstream s;
  s.precision(17);
  s << v;
  return s.str();
}

// Violations found on this rank (as text), made global: total count and the first few lines of the
// lowest ranks, identical on every rank.
void finish(InvariantReport& rep, std::size_t checked_here, const std::vector<std::string>& found, MPI_Comm comm) {
  unsigned long counts[2] = {checked_here, found.size()};
  parallel::all_reduce(counts, 2, parallel::Op::sum, comm);
  rep.checked = counts[0];
  rep.violations = counts[1];
  std::string text;
  for (std::size_t k = 0; k < found.size() && k < static_cast<std::size_t>(kMaxListed); ++k) text += "\n  " + found[k];
  std::vector<char> bytes(text.begin(), text.end());
  const auto all = parallel::all_gathered(bytes, comm);
  std::string joined(all.begin(), all.end());
  std::ostringstream msg;
  msg << rep.name << ": " << rep.violations << " violation(s) in " << rep.checked << " checked";
  std::size_t pos = 0;
  for (int line = 0; line < kMaxListed && pos < joined.size(); ++line) {
    const std::size_t next = joined.find("\n  ", pos + 1);
    msg << joined.substr(pos, next == std::string::npos ? std::string::npos : next - pos);
    pos = next == std::string::npos ? joined.size() : next;
  }
  rep.message = msg.str();
}

// One local particle, for the ghost checks: every field of the table (the in_ghost ones are compared),
// its rank and its half kicks.
struct OwnerRecord {
#define SANDSHOT_OWNER_FIELD(type, name, unit, phases, meaning) type name;
  SANDSHOT_PARTICLE_FIELDS(SANDSHOT_OWNER_FIELD)
#undef SANDSHOT_OWNER_FIELD
  Vec3 half_kick_v, half_kick_omega;
  std::int32_t rank;
};

// The owner's value that a ghost's field must equal bitwise, given the ghost's: as sent, but for v and
// omega after a step. The last ghost update sent the owner's predicted velocity and spin of the step;
// the owner's correction, exactly as Simulation::correct computes it, must turn them into the owner's
// full-step values.
Vec3 as_owner_has(std::string_view field, const Vec3& ghost, const OwnerRecord& o, double half_dt, bool after_step) {
  if (after_step && field == "v") return (ghost - o.half_kick_v) + (half_dt / o.mass) * o.force;
  if (after_step && field == "omega") return (ghost - o.half_kick_omega) + (half_dt / o.inertia) * o.torque;
  return ghost;
}
template <class T>
T as_owner_has(std::string_view, const T& ghost, const OwnerRecord&, double, bool) {
  return ghost;
}

struct PairRecord {  // one pair-list entry whose partner is a ghost
  GlobalId lo, hi;          // ids, smaller first
  std::int32_t image[3];    // periods between the images of hi and lo: (shift_hi - shift_lo) / L
  std::int32_t touching;
  std::int32_t rank;
  contact::ContactHistory history;
  auto key() const { return std::tie(lo, hi, image[0], image[1], image[2]); }
};

// The history fields (of the table) in which two records differ, with both values; empty: bitwise equal.
std::string history_differences(const PairRecord& x, const PairRecord& y) {
  std::string out;
#define SANDSHOT_HISTORY_DIFF(type, name, unit, phases, meaning)                                              \
  if (!same_bits(x.history.name, y.history.name))                                                            \
    out += std::string(out.empty() ? "" : ", ") + #name + " " + fmt_value(x.history.name) + " on rank " +     \
           std::to_string(x.rank) + " != " + fmt_value(y.history.name) + " on rank " + std::to_string(y.rank);
  SANDSHOT_HISTORY_FIELDS(SANDSHOT_HISTORY_DIFF)
#undef SANDSHOT_HISTORY_DIFF
  return out;
}

}  // namespace

InvariantReport check_particles_conserved(const engine::Simulation& sim, std::size_t expected) {
  InvariantReport rep;
  rep.name = "particles conserved";
  const auto& p = sim.particles();
  std::vector<GlobalId> mine(p.gid.begin(), p.gid.begin() + static_cast<std::ptrdiff_t>(p.n_local));
  const auto all = parallel::all_gathered(mine, sim.comm());
  std::vector<std::string> found;
  // Every rank sees the same gathered list; rank 0 alone reports, so each violation counts once.
  if (sim.rank() == 0) {
    const std::size_t lost = sim.lost(), removed = sim.removed();
    const std::size_t want = expected >= lost + removed ? expected - lost - removed : 0;
    if (all.size() != want || expected < lost + removed) {
      std::ostringstream s;
      s << "global count " << all.size() << " != expected " << expected << " - lost " << lost << " - removed "
        << removed << " = " << static_cast<long long>(expected) - static_cast<long long>(lost + removed);
      found.push_back(s.str());
    }
    std::vector<GlobalId> ids = all;
    std::sort(ids.begin(), ids.end());
    for (std::size_t k = 1; k < ids.size(); ++k)
      if (ids[k] == ids[k - 1] && (k < 2 || ids[k - 2] != ids[k])) found.push_back("id " + std::to_string(ids[k]) + " is owned more than once");
    for (const GlobalId id : ids)
      if (id < 0) {
        found.push_back("negative id " + std::to_string(id));
        break;
      }
  }
  finish(rep, sim.rank() == 0 ? all.size() : 0, found, sim.comm());
  return rep;
}

InvariantReport check_ghost_owners(const engine::Simulation& sim) {
  InvariantReport rep;
  rep.name = "ghost owners";
  const auto& p = sim.particles();
  std::vector<OwnerRecord> mine(p.n_local);
  for (std::size_t i = 0; i < p.n_local; ++i) {
    OwnerRecord& r = mine[i];
    std::memset(static_cast<void*>(&r), 0, sizeof r);  // padding too: the records travel as bytes
#define SANDSHOT_OWNER_COPY(type, name, unit, phases, meaning) r.name = p.name[i];
    SANDSHOT_PARTICLE_FIELDS(SANDSHOT_OWNER_COPY)
#undef SANDSHOT_OWNER_COPY
    r.rank = sim.rank();
    const bool kicked = i < sim.half_kick_velocity().size();
    r.half_kick_v = kicked ? sim.half_kick_velocity()[i] : Vec3::Zero();
    r.half_kick_omega = kicked ? sim.half_kick_spin()[i] : Vec3::Zero();
  }
  auto owners = parallel::all_gathered(mine, sim.comm());
  std::sort(owners.begin(), owners.end(), [](const OwnerRecord& a, const OwnerRecord& b) {
    return a.gid != b.gid ? a.gid < b.gid : a.rank < b.rank;
  });
  const auto& dec = sim.decomposition();
  const Vec3 len = dec.length();
  const int dims = sim.config().dimension == 2 ? 2 : 3;
  const double half_dt = 0.5 * sim.dt();
  const bool after_step = sim.has_stepped();
  std::vector<std::string> found;
  std::vector<std::pair<GlobalId, std::array<long, 3>>> seen;
  seen.reserve(p.n_ghost);
  for (std::size_t g = p.n_local; g < p.size(); ++g) {
    const GlobalId id = p.gid[g];
    auto it = std::lower_bound(owners.begin(), owners.end(), id, [](const OwnerRecord& r, GlobalId key) { return r.gid < key; });
    const std::string who = "ghost " + std::to_string(id) + " on rank " + std::to_string(sim.rank());
    if (it == owners.end() || it->gid != id) {
      found.push_back(who + ": no rank owns this id");
      continue;
    }
    if (it + 1 != owners.end() && (it + 1)->gid == id) {
      found.push_back(who + ": owned by ranks " + std::to_string(it->rank) + " and " + std::to_string((it + 1)->rank));
      continue;
    }
    const OwnerRecord& o = *it;
    // Every field a ghost is built with, bitwise as the owner has it.
#define SANDSHOT_GHOST_FIELD_CHECK(type, name, unit, phases, meaning)                                           \
  if constexpr (has_phase(phases, in_ghost)) {                                                                 \
    const type seen_as = as_owner_has(#name, p.name[g], o, half_dt, after_step);                               \
    if (!same_bits(seen_as, o.name))                                                                           \
      found.push_back(who + ": " + #name + " " + fmt_value(p.name[g]) +                                        \
                      (same_bits(seen_as, p.name[g]) ? "" : " (corrected as the owner does: " + fmt_value(seen_as) + ")") + \
                      " != owner's " + fmt_value(o.name));                                                     \
  }
    SANDSHOT_PARTICLE_FIELDS(SANDSHOT_GHOST_FIELD_CHECK)
#undef SANDSHOT_GHOST_FIELD_CHECK
    std::array<long, 3> k{0, 0, 0};
    for (int d = 0; d < 3; ++d) {
      const double s = p.image_shift[g][d];
      const bool periodic = d < dims && dec.periodic()[static_cast<std::size_t>(d)];
      if (s == 0.0) continue;
      const double periods = s / len[d];
      k[static_cast<std::size_t>(d)] = std::lround(periods);
      if (!periodic || std::abs(periods - static_cast<double>(k[static_cast<std::size_t>(d)])) > 1e-9 || k[static_cast<std::size_t>(d)] == 0)
        found.push_back(who + ": image shift " + fmt_value(p.image_shift[g]) + " is not a whole number of periods on periodic axes");
    }
    if (o.rank == sim.rank() && k == std::array<long, 3>{0, 0, 0}) found.push_back(who + ": unshifted copy of a local particle");
    seen.emplace_back(id, k);
  }
  std::sort(seen.begin(), seen.end());
  for (std::size_t m = 1; m < seen.size(); ++m)
    if (seen[m] == seen[m - 1])
      found.push_back("ghost " + std::to_string(seen[m].first) + " on rank " + std::to_string(sim.rank()) + ": the same image twice");
  finish(rep, p.n_ghost, found, sim.comm());
  return rep;
}

InvariantReport check_history_symmetry(const engine::Simulation& sim) {
  InvariantReport rep;
  rep.name = "history symmetry";
  const auto& p = sim.particles();
  const auto& pairs = sim.pair_list();
  const auto& dec = sim.decomposition();
  const Vec3 len = dec.length();
  std::vector<PairRecord> mine;
  std::vector<std::string> found;
  if (pairs.offset.size() != p.n_local + 1) found.push_back("pair list offsets do not match the local count on rank " + std::to_string(sim.rank()));
  else
    for (std::size_t i = 0; i < p.n_local; ++i)
      for (Index k = pairs.offset[i]; k < pairs.offset[i + 1]; ++k) {
        const auto j = static_cast<std::size_t>(pairs.partner[static_cast<std::size_t>(k)]);
        if (j < p.n_local) continue;  // local-local: listed once, nothing to compare with
        // As Simulation::pair_forces: the smaller id is "a".
        std::size_t a = i, b = j;
        if (p.gid[b] < p.gid[a]) std::swap(a, b);
        const Vec3 d = (p.x[a] - p.x[b]) + (p.image_shift[a] - p.image_shift[b]);
        const double rsum = p.radius[a] + p.radius[b];
        PairRecord r;
        std::memset(static_cast<void*>(&r), 0, sizeof r);
        r.lo = p.gid[a];
        r.hi = p.gid[b];
        const Vec3 rel = p.image_shift[b] - p.image_shift[a];
        for (int c = 0; c < 3; ++c) r.image[c] = len[c] > 0 ? static_cast<std::int32_t>(std::lround(rel[c] / len[c])) : 0;
        r.touching = d.squaredNorm() < rsum * rsum ? 1 : 0;
        r.rank = sim.rank();
        r.history = pairs.history(static_cast<std::size_t>(k));
        mine.push_back(r);
      }
  auto all = parallel::all_gathered(mine, sim.comm());
  std::size_t checked = 0;
  if (sim.rank() == 0) {  // every rank holds the same records; rank 0 reports
    std::sort(all.begin(), all.end(), [](const PairRecord& x, const PairRecord& y) {
      return x.key() != y.key() ? x.key() < y.key() : x.rank < y.rank;
    });
    auto describe = [](const PairRecord& r) {
      std::ostringstream s;
      s << "pair (" << r.lo << ", " << r.hi << ") image [" << r.image[0] << " " << r.image[1] << " " << r.image[2] << "]";
      return s.str();
    };
    for (std::size_t m = 0; m < all.size();) {
      std::size_t e = m + 1;
      while (e < all.size() && all[e].key() == all[m].key()) ++e;
      bool touching = false;
      for (std::size_t q = m; q < e; ++q) touching = touching || all[q].touching;
      if (touching) {
        ++checked;
        if (e - m != 2) {
          std::string ranks;
          for (std::size_t q = m; q < e; ++q) ranks += " " + std::to_string(all[q].rank);
          found.push_back(describe(all[m]) + ": touching but listed " + std::to_string(e - m) + " time(s) (ranks" + ranks + "), want 2");
        } else {
          const PairRecord &x = all[m], &y = all[m + 1];
          if (x.touching != y.touching) {
            found.push_back(describe(x) + ": touching on rank " + std::to_string(x.touching ? x.rank : y.rank) + " only");
          } else {
            const std::string differ = history_differences(x, y);
            if (!differ.empty()) found.push_back(describe(x) + ": history " + differ);
          }
        }
      }
      m = e;
    }
  }
  finish(rep, checked, found, sim.comm());
  return rep;
}

InvariantReport check_all(const engine::Simulation& sim, std::size_t expected) {
  const InvariantReport parts[3] = {check_particles_conserved(sim, expected), check_ghost_owners(sim), check_history_symmetry(sim)};
  InvariantReport rep;
  rep.name = "invariants";
  for (const auto& r : parts) {
    rep.checked += r.checked;
    rep.violations += r.violations;
    if (!r.ok()) rep.message += (rep.message.empty() ? "" : "\n") + r.message;
  }
  if (rep.message.empty()) rep.message = "invariants hold (" + std::to_string(rep.checked) + " checked)";
  return rep;
}

std::shared_ptr<InvariantLog> enable_invariant_checks(engine::Simulation& sim, InvariantOptions options) {
  auto log = std::make_shared<InvariantLog>();
  if (options.every <= 0) return log;
  if (options.expected == 0) options.expected = sim.global_count() + sim.lost() + sim.removed();
  sim.add_hook([log, options](engine::Simulation& s) {
    if (s.step_count() % options.every != 0) return;
    const InvariantReport rep = check_all(s, options.expected);
    ++log->checks;
    if (rep.ok()) return;
    log->failures.push_back(rep);
    if (options.throw_on_violation)
      throw std::runtime_error("step " + std::to_string(s.step_count()) + ": " + rep.message);
  });
  return log;
}

long invariant_checks_from_env() {
  const char* v = std::getenv("SANDSHOT_CHECK_INVARIANTS");
  if (!v || !*v) return 0;
  char* end = nullptr;
  const long n = std::strtol(v, &end, 10);
  return end && *end == '\0' && n > 0 ? n : 0;
}

}  // namespace sandshot::engine
