#pragma once
// Helpers for tests that run small simulations from YAML text.
#include <sandshot/engine/simulation.hpp>
#include <sandshot/io/config.hpp>

#include <mpi.h>

#include <string>

namespace sandshot::testing {

inline engine::Simulation make_sim(const std::string& yaml, const std::string& name = "test.yaml") {
  return engine::Simulation(io::parse_case(yaml, name), MPI_COMM_WORLD);
}

// State of one particle by id, on every rank (collective).
inline engine::ParticleState state_of(const engine::Simulation& sim, GlobalId id) {
  for (const auto& s : sim.gather())
    if (s.id == id) return s;
  return {};
}

}  // namespace sandshot::testing
