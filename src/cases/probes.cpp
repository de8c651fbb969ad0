#include <sandshot/cases/probes.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

namespace sandshot::cases {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
}

namespace {
io::Json numbers(const std::vector<double>& v) {
  io::Json a = io::Json::array();
  for (double x : v) a.push_back(io::json_number(x));
  return a;
}
}  // namespace

io::Json scalar_observable(double value, const std::string& unit) {
  return {{"value", io::json_number(value)}, {"unit", unit}, {"std", nullptr}};
}

io::Json count_observable(std::size_t n) { return {{"value", n}, {"unit", "1"}, {"std", nullptr}}; }

io::Json profile_observable(const std::vector<double>& x, const std::vector<double>& value, const std::string& unit) {
  return {{"x", numbers(x)}, {"value", numbers(value)}, {"unit", unit}, {"std", nullptr}};
}

io::Json series_observable(const std::vector<double>& t, const std::vector<double>& value, const std::string& unit) {
  return {{"t", numbers(t)}, {"value", numbers(value)}, {"unit", unit}, {"std", nullptr}};
}

PileMeasure measure_pile(const std::vector<engine::ParticleState>& all, const io::PileProbeConfig& c) {
  PileMeasure m;
  m.rim = c.box_hi.y();
  const double x0 = c.box_lo.x(), x1 = c.box_hi.x(), floor = c.box_lo.y();
  const double top = c.count_top > 0 ? c.count_top : m.rim + (x1 - x0);
  const double p0 = c.profile_range ? (*c.profile_range)[0] : x0;
  const double p1 = c.profile_range ? (*c.profile_range)[1] : x1;
  const auto nbins = static_cast<std::size_t>(std::max(1.0, std::ceil((p1 - p0) / c.bin_width - 1e-9)));
  m.profile.assign(nbins, kNaN);
  for (std::size_t b = 0; b < nbins; ++b) m.profile_x.push_back(p0 + (static_cast<double>(b) + 0.5) * c.bin_width);
  m.h_p = kNaN;
  for (const auto& p : all) {
    const double x = p.x.x(), y = p.x.y();
    const bool in_box = x >= x0 && x <= x1 && y >= floor && y <= top;
    const bool resting = p.v.norm() < c.rest_speed;
    if (in_box) {
      ++m.particles_in_box;
      m.mass_in_box += p.mass;
    } else {
      ++m.particles_outside;
      m.mass_outside += p.mass;
    }
    if (y > top) m.mass_above_box += p.mass;
    if (!resting || y < floor || y > top) continue;
    const double h = y + p.radius - m.rim;
    if (in_box) {
      ++m.resting_in_box;
      if (!(h <= m.h_p)) m.h_p = std::isnan(m.h_p) ? h : std::max(m.h_p, h);
    }
    if (x >= p0 && x < p1) {
      const auto b = std::min(nbins - 1, static_cast<std::size_t>((x - p0) / c.bin_width));
      if (std::isnan(m.profile[b]) || h > m.profile[b]) m.profile[b] = h;
    }
  }
  m.arched = !(m.h_p >= 0) && m.mass_above_box > 0;
  const double total = m.mass_in_box + m.mass_outside;
  m.hung_up = total > 0 && m.mass_above_box > c.hang_up_fraction * total;
  return m;
}

void PileProbe::attach(engine::Simulation& sim) {
  auto& extra = sim.extra_state();
  const auto it = extra.find("probe.pile");
  // Checkpoints before the time was kept hold the maximum alone; its time is then unknown (NaN).
  if (it != extra.end() && !it->second.empty()) {
    max_overlap_ = it->second[0];
    max_overlap_time_ = it->second.size() > 1 ? it->second[1] : kNaN;
  }
  if (c_.overlap_every <= 0) return;
  sim.add_hook([this](engine::Simulation& s) {
    if (s.step_count() % c_.overlap_every != 0) return;
    const double now = s.max_overlap_ratio();  // collective
    if (now > max_overlap_) {
      max_overlap_ = now;
      max_overlap_time_ = s.time();
    }
    s.extra_state()["probe.pile"] = {max_overlap_, max_overlap_time_};
  });
}

io::Json PileProbe::json(const engine::Simulation& sim) const {
  const PileMeasure m = measure(sim);
  io::Json j;
  j["h_p"] = scalar_observable(m.h_p, "m");
  j["pile_profile"] = profile_observable(m.profile_x, m.profile, "m");
  j["pile_bin_width"] = scalar_observable(c_.bin_width, "m");
  j["mass_in_box"] = scalar_observable(m.mass_in_box, "kg");
  j["mass_outside"] = scalar_observable(m.mass_outside, "kg");
  j["mass_above_box"] = scalar_observable(m.mass_above_box, "kg");
  j["pile_arched"] = count_observable(m.arched ? 1 : 0);
  j["pile_hung_up"] = count_observable(m.hung_up ? 1 : 0);
  j["particles_in_box"] = count_observable(m.particles_in_box);
  j["particles_outside"] = count_observable(m.particles_outside);
  j["particles_removed"] = count_observable(sim.removed());
  if (c_.overlap_every > 0) {
    j["max_overlap_ratio"] = scalar_observable(max_overlap_, "1");
    j["max_overlap_time"] = scalar_observable(max_overlap_time_, "s");
  }
  return j;
}

void AtRest::attach(engine::Simulation& sim) {
  sim_ = &sim;
  reached_at_ = kNaN;
  auto& extra = sim.extra_state();
  const auto it = extra.find("stop.at_rest");
  if (it != extra.end() && it->second.size() == 1) below_since_ = it->second[0];
}

bool AtRest::check(const engine::Simulation& sim) {
  if (reached_) return true;
  if (sim.time() < c_.after || sim.step_count() % c_.every != 0) return false;
  const double n = static_cast<double>(sim.global_count());
  const double ke = c_.translational_only ? sim.translational_kinetic_energy() : sim.kinetic_energy();  // collective
  const double e = n > 0 ? ke / n : 0.0;
  last_e_ = e;
  if (e < c_.energy_per_particle) {
    if (below_since_ < 0) below_since_ = sim.time();
    if (sim.time() - below_since_ >= c_.hold - 1e-12) {
      reached_ = true;
      reached_at_ = sim.time();
    }
  } else {
    below_since_ = -1;
  }
  if (sim_) sim_->extra_state()["stop.at_rest"] = {below_since_};
  return reached_;
}

}  // namespace sandshot::cases
