#pragma once
// What a case adds to the bare engine: sources (injectors, fill generators), sinks, and probes that
// measure the paper's observables (pile height and profile, filling times, flow fronts, fill
// fractions). run_case() attaches them, and writes their observables to observables.json.
#include <sandshot/engine/simulation.hpp>
#include <sandshot/io/json.hpp>

#include <limits>
#include <memory>
#include <string>

namespace sandshot::cases {

class CaseHooks {
 public:
  virtual ~CaseHooks() = default;
  // Called once after the Simulation is built (registers Simulation hooks).
  virtual void attach(engine::Simulation& sim) = 0;
  // Whether the case wants to stop early (e.g. pile at rest); collective, same answer on all ranks.
  virtual bool done(const engine::Simulation& sim) { (void)sim; return false; }
  // The simulated time (s) at which the case's stop rule will end the run, where it can be estimated
  // (the progress line's ETA uses it); NaN where it cannot (no rule, or one not predictable yet). Not
  // collective: it reads state that is the same on every rank.
  virtual double estimated_end_time(const engine::Simulation& sim) const { (void)sim; return std::numeric_limits<double>::quiet_NaN(); }
  // This case's members of observables.json (an object, "name": {...}); rank 0 only writes, but the
  // call is collective.
  virtual io::Json observables_json(const engine::Simulation& sim) = 0;
};

// The hooks for a case's `sources:`/`probes:` keys; never null (a case without them gets empty hooks).
std::unique_ptr<CaseHooks> make_case_hooks(const io::CaseConfig& config);

}  // namespace sandshot::cases
