#include <sandshot/cases/case_hooks.hpp>
#include <sandshot/cases/standard_hooks.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

namespace sandshot::cases {

StandardCaseHooks::StandardCaseHooks(const io::CaseConfig& config) {
  for (const auto& s : config.sources) {
    if (s.kind == "slot")
      slots_.push_back(std::make_unique<SlotSource>(s, config));
    else
      sources_.push_back(std::make_unique<LineSource>(s, config));
  }
  if (config.probes.pile.enabled) pile_.emplace(config.probes.pile);
  if (config.stop.at_rest.enabled) at_rest_.emplace(config.stop.at_rest);
  if (config.probes.filling.enabled || config.probes.flow_front.enabled) filling_.emplace(config);
  after_event_ = config.stop.after_event;
}

void StandardCaseHooks::attach(engine::Simulation& sim) {
  initial_ = sim.global_count();
  for (auto& s : sources_) s->attach(sim);
  for (auto& s : slots_) s->attach(sim);
  if (pile_) pile_->attach(sim);
  if (at_rest_) at_rest_->attach(sim);
  if (filling_) filling_->attach(sim);
}

std::size_t StandardCaseHooks::injected() const {
  std::size_t n = 0;
  for (const auto& s : sources_) n += s->injected();
  for (const auto& s : slots_) n += s->injected();
  return n;
}

bool StandardCaseHooks::sources_finished() const {
  for (const auto& s : sources_)
    if (!s->finished()) return false;
  for (const auto& s : slots_)
    if (!s->finished()) return false;
  return true;
}

bool StandardCaseHooks::done(const engine::Simulation& sim) {
  // After an event: its fire time is the same on every rank, so is the answer.
  if (after_event_.enabled && filling_) {
    const double t = filling_->fired_at(after_event_.event);
    if (std::isfinite(t) && sim.time() >= t + after_event_.delay - 1e-9 * sim.dt()) return true;
  }
  // At rest counts only once every source has delivered its count.
  if (!at_rest_ || !sources_finished()) return false;
  return at_rest_->check(sim);
}

double StandardCaseHooks::estimated_end_time(const engine::Simulation& sim) const {
  (void)sim;
  if (!after_event_.enabled || !filling_) return std::numeric_limits<double>::quiet_NaN();
  double detected = 0;
  const double t = filling_->estimated_fire_time(after_event_.event, &detected);
  return std::isfinite(t) ? std::max(t + after_event_.delay, detected) : t;
}

io::Json StandardCaseHooks::observables_json(const engine::Simulation& sim) {
  io::Json j = io::Json::object();
  for (const auto& src : sources_) j["injected_" + src->config().name] = count_observable(src->injected());
  for (const auto& src : slots_) {
    const std::string& name = src->config().name;
    j["injected_" + name] = count_observable(src->injected());
    j["inlet_expected_" + name] = scalar_observable(src->expected(sim.time()), "1");  // integral of n_dot
    j["inlet_deficit_" + name] = count_observable(src->deficit());
    j["inlet_short_rows_" + name] = count_observable(static_cast<std::size_t>(src->short_rows()));
    if (src->held_layers() > 0)
      j["inlet_early_releases_" + name] = count_observable(static_cast<std::size_t>(src->early_releases()));
  }
  if (!sources_.empty() || !slots_.empty()) j["particles_injected"] = count_observable(injected());
  if (pile_) j.update(pile_->json(sim));  // collective
  if (filling_) j.update(filling_->json());
  const double n = static_cast<double>(sim.global_count());
  const double ke = sim.kinetic_energy();  // collective
  j["kinetic_energy_per_particle"] = scalar_observable(n > 0 ? ke / n : 0.0, "J");
  if (at_rest_) j["at_rest_time"] = scalar_observable(at_rest_->reached_at(), "s");
  return j;
}

std::unique_ptr<CaseHooks> make_case_hooks(const io::CaseConfig& config) {
  return std::make_unique<StandardCaseHooks>(config);
}

}  // namespace sandshot::cases
