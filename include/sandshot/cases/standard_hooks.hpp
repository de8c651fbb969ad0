#pragma once
// The hooks make_case_hooks() builds from a case's `sources:`, `probes:` and `stop:` keys. Public so
// that tests can query the sources' counters and the probes directly.
#include <sandshot/cases/case_hooks.hpp>
#include <sandshot/cases/filling.hpp>
#include <sandshot/cases/probes.hpp>
#include <sandshot/cases/sources.hpp>

#include <memory>
#include <optional>
#include <vector>

namespace sandshot::cases {

class StandardCaseHooks final : public CaseHooks {
 public:
  explicit StandardCaseHooks(const io::CaseConfig& config);
  void attach(engine::Simulation& sim) override;
  bool done(const engine::Simulation& sim) override;
  // after_event on a filling event: its (estimated) fire time plus the delay, or its detection if later;
  // NaN for at_rest (not predictable) and without a stop rule.
  double estimated_end_time(const engine::Simulation& sim) const override;
  io::Json observables_json(const engine::Simulation& sim) override;

  const std::vector<std::unique_ptr<LineSource>>& sources() const { return sources_; }   // `type: line`
  const std::vector<std::unique_ptr<SlotSource>>& slots() const { return slots_; }      // `type: slot`
  std::size_t injected() const;              // all sources together
  bool sources_finished() const;
  const PileProbe* pile() const { return pile_ ? &*pile_ : nullptr; }
  const AtRest* at_rest() const { return at_rest_ ? &*at_rest_ : nullptr; }
  const FillingProbe* filling() const { return filling_ ? &*filling_ : nullptr; }
  std::size_t initial_particles() const { return initial_; }

 private:
  std::vector<std::unique_ptr<LineSource>> sources_;
  std::vector<std::unique_ptr<SlotSource>> slots_;
  std::optional<PileProbe> pile_;
  std::optional<AtRest> at_rest_;
  std::optional<FillingProbe> filling_;
  io::AfterEventConfig after_event_;
  std::size_t initial_ = 0;
};

}  // namespace sandshot::cases
