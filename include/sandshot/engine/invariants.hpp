#pragma once
// Invariant checkers of the parallel machinery (they read the Simulation, so they live in engine/), that can be switched on (tests, debugging runs).
// Every check is collective over the simulation's communicator, gathers compact records of all ranks
// (MPI_Allgatherv) and returns the same report on every rank, so callers may branch or throw on it.
//   particles conserved   global count == expected - lost - removed; ids unique across ranks
//   ghost owners          every ghost's id is a local particle on exactly one rank, every in_ghost field
//                         of the field table (core/fields.hpp; v and omega as sent by the last ghost
//                         update) equals the owner's bitwise, its image shift is a whole number of periods
//                         on periodic axes and zero elsewhere, and no rank holds the same (id, shift) ghost twice
//   history symmetry      every touching pair listed on two sides (two ranks, or one rank via a periodic
//                         image) is listed exactly twice, touching on both sides, with bitwise equal
//                         fields of SANDSHOT_HISTORY_FIELDS; a touching cross pair listed on one side only
//                         is a violation
// Switched on with enable_invariant_checks(sim, options) (a hook every `every` steps), or for any run
// whose environment sets SANDSHOT_CHECK_INVARIANTS=N (check every N steps; see invariant_checks_from_env).
#include <sandshot/core/vec.hpp>

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

namespace sandshot::engine {

class Simulation;

struct InvariantReport {
  std::string name;            // which invariant
  std::size_t checked = 0;     // items checked, all ranks together (particles, ghosts or pair entries)
  std::size_t violations = 0;  // all ranks together; 0 = the invariant holds
  std::string message;         // a summary and the first few violations (identical on every rank)
  bool ok() const { return violations == 0; }
};

// (a) Particles: global count == expected - sim.lost() - sim.removed() and every id is owned once.
// `expected` is the number of particles ever inserted (initial plus added).
InvariantReport check_particles_conserved(const engine::Simulation& sim, std::size_t expected);

// (b) Ghosts: each ghost's owner exists exactly once and the copy's in_ghost fields equal the owner's
// bitwise. x and the fields sent only at the ghost build are compared as they are. The last ghost update sent the owner's predicted v, omega of the step (Simulation::step), so after
// a step the ghost's v, omega corrected with the owner's half kicks (exactly as Simulation::correct does it)
// must equal the owner's bitwise; before this object's first step (has_stepped() false: a new or restarted run) they must be equal as they are.
InvariantReport check_ghost_owners(const engine::Simulation& sim);

// (c) Contact histories of pairs listed on two sides are bitwise equal (see the header comment).
InvariantReport check_history_symmetry(const engine::Simulation& sim);

// All three; the report's violations are the sum, the message joins the failing ones.
InvariantReport check_all(const engine::Simulation& sim, std::size_t expected);

struct InvariantOptions {
  long every = 50;                // check after every `every`-th step
  std::size_t expected = 0;       // particles ever inserted (see check_particles_conserved); 0 = from the first check
  bool throw_on_violation = true; // throw std::runtime_error (on every rank alike) at the first violation
};

// What the hook saw: number of checks and the reports that failed.
struct InvariantLog {
  long checks = 0;
  std::vector<InvariantReport> failures;
};

// Switch the checks on for this simulation (adds a hook). The log is shared with the hook.
std::shared_ptr<InvariantLog> enable_invariant_checks(engine::Simulation& sim, InvariantOptions options);

// SANDSHOT_CHECK_INVARIANTS=N in the environment (N > 0): the interval to pass as options.every; 0 = off.
long invariant_checks_from_env();

}  // namespace sandshot::engine
