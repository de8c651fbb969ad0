#include <sandshot/cases/filling.hpp>
#include <sandshot/cases/probes.hpp>
#include <sandshot/effects/darcy.hpp>
#include <sandshot/parallel/collectives.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

namespace sandshot::cases {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kPi = 3.14159265358979323846;
constexpr int kFixedBits = 52;  // sums in units of 2^-52 of a region's measure: exact, order-independent

using Fixed = long long;

Fixed to_fixed(double fraction) { return std::llround(std::ldexp(fraction, kFixedBits)); }
double from_fixed(Fixed v) { return std::ldexp(static_cast<double>(v), -kFixedBits); }

// The column/cell grid of a flow-front scan.
struct FrontGrid {
  std::size_t bins = 0, cells = 0;
  double x0 = 0, x1 = 0, y0 = 0, y1 = 0, w = 0, h = 0;
  explicit FrontGrid(const io::FlowFrontConfig& c)
      : x0(c.x_range[0]), x1(c.x_range[1]), y0(c.floor), y1(c.top), w(c.bin_width), h(c.cell_height) {
    bins = static_cast<std::size_t>(std::max(1.0, std::ceil((x1 - x0) / w - 1e-9)));
    cells = static_cast<std::size_t>(std::max(1.0, std::ceil((y1 - y0) / h - 1e-9)));
  }
  double bin_lo(std::size_t b) const { return x0 + static_cast<double>(b) * w; }
  double bin_hi(std::size_t b) const { return std::min(x1, x0 + static_cast<double>(b + 1) * w); }
  double cell_lo(std::size_t k) const { return y0 + static_cast<double>(k) * h; }
  double cell_hi(std::size_t k) const { return std::min(y1, y0 + static_cast<double>(k + 1) * h); }
  // Flat index of the cell holding centre x, or -1.
  long index(const Vec3& p) const {
    if (!(p.x() >= x0 && p.x() < x1 && p.y() >= y0 && p.y() < y1)) return -1;
    const auto b = std::min(bins - 1, static_cast<std::size_t>((p.x() - x0) / w));
    const auto k = std::min(cells - 1, static_cast<std::size_t>((p.y() - y0) / h));
    return static_cast<long>(b * cells + k);
  }
};

// Local fixed-point solid-fraction sums of the grid's cells, over the grains slower than max_speed.
std::vector<Fixed> front_sums(const Vec3* x, const Vec3* v, const double* r, std::size_t n, const FrontGrid& g,
                              int dimension, double z_extent, double max_speed) {
  std::vector<Fixed> s(g.bins * g.cells, 0);
  for (std::size_t i = 0; i < n; ++i) {
    if (!(v[i].norm() < max_speed)) continue;
    const long idx = g.index(x[i]);
    if (idx < 0) continue;
    const std::size_t b = static_cast<std::size_t>(idx) / g.cells, k = static_cast<std::size_t>(idx) % g.cells;
    const double cell = (g.bin_hi(b) - g.bin_lo(b)) * (g.cell_hi(k) - g.cell_lo(k)) * (dimension == 3 ? z_extent : 1.0);
    s[static_cast<std::size_t>(idx)] += to_fixed(particle_measure(r[i], dimension) / cell);
  }
  return s;
}

FrontProfile front_from_sums(const std::vector<Fixed>& s, const FrontGrid& g, double threshold) {
  FrontProfile f;
  for (std::size_t b = 0; b < g.bins; ++b) {
    f.x.push_back(0.5 * (g.bin_lo(b) + g.bin_hi(b)));
    double height = g.y1;  // every cell at or above the threshold: full to the top
    for (std::size_t k = 0; k < g.cells; ++k)
      if (from_fixed(s[b * g.cells + k]) < threshold) {
        height = g.cell_lo(k);
        break;
      }
    f.height.push_back(height);
  }
  return f;
}

}  // namespace

double particle_measure(double radius, int dimension) {
  return dimension == 2 ? kPi * radius * radius : 4.0 / 3.0 * kPi * radius * radius * radius;
}

double region_measure(const io::RegionConfig& r, int dimension, double z_extent) {
  const double area = (r.hi[0] - r.lo[0]) * (r.hi[1] - r.lo[1]);
  return dimension == 2 ? area : area * z_extent;
}

bool inside(const io::RegionConfig& r, const Vec3& x) { return r.contains(x.x(), x.y()); }

double solid_fraction(const std::vector<engine::ParticleState>& all, const io::RegionConfig& r, int dimension,
                      double z_extent) {
  const double m = region_measure(r, dimension, z_extent);
  Fixed s = 0;
  for (const auto& p : all)
    if (inside(r, p.x)) s += to_fixed(particle_measure(p.radius, dimension) / m);
  return from_fixed(s);
}

FrontProfile flow_front(const std::vector<engine::ParticleState>& all, const io::FlowFrontConfig& c, int dimension,
                        double z_extent) {
  std::vector<Vec3> x, v;
  std::vector<double> r;
  for (const auto& p : all) x.push_back(p.x), v.push_back(p.v), r.push_back(p.radius);
  const FrontGrid g(c);
  return front_from_sums(front_sums(x.data(), v.data(), r.data(), x.size(), g, dimension, z_extent, c.max_speed), g,
                         c.solid_fraction);
}

FillingProbe::FillingProbe(const io::CaseConfig& config) : c_(config.probes), dimension_(config.dimension) {
  z_extent_ = config.domain.hi.z() - config.domain.lo.z();
  for (const auto& r : c_.regions) measure_.push_back(region_measure(r, dimension_, z_extent_));
  const std::size_t ne = c_.filling.events.size();
  primary_.assign(ne, -1);
  robust_.assign(ne, -1);
  above_since_.assign(ne, -1);
  fill_.assign(c_.regions.size(), {});
  front_time_.assign(c_.flow_front.at.size(), -1);
  fronts_.assign(c_.flow_front.at.size(), {});
}

double FillingProbe::fired_at(const std::string& name) const {
  bool robust = false;
  const int i = c_.event_index(name, &robust);
  if (i < 0) return kNaN;
  const double t = robust ? robust_[static_cast<std::size_t>(i)] : primary_[static_cast<std::size_t>(i)];
  return t >= 0 ? t : kNaN;
}

double FillingProbe::estimated_fire_time(const std::string& name, double* detected) const {
  bool robust = false;
  const int i = c_.event_index(name, &robust);
  if (detected) *detected = kNaN;
  if (i < 0) return kNaN;
  const auto& e = c_.filling.events[static_cast<std::size_t>(i)];
  const double hold = robust && e.fill_fraction ? c_.filling.robust_hold : 0.0;
  const double fired = fired_at(name);
  if (std::isfinite(fired)) {
    if (detected) *detected = fired + hold;
    return fired;
  }
  if (!e.fill_fraction) return kNaN;
  const auto& f = fill_[static_cast<std::size_t>(c_.region(e.region) - c_.regions.data())];
  const std::size_t n = std::min<std::size_t>(4, times_.size());
  if (n < 3) return kNaN;
  double st = 0, sf = 0, stt = 0, stf = 0;
  for (std::size_t k = times_.size() - n; k < times_.size(); ++k) {
    st += times_[k], sf += f[k], stt += times_[k] * times_[k], stf += times_[k] * f[k];
  }
  const double nn = static_cast<double>(n), var = stt - st * st / nn;
  if (!(var > 0)) return kNaN;
  const double slope = (stf - st * sf / nn) / var;
  if (!(slope > 0)) return kNaN;
  const double t_mean = st / nn, f_mean = sf / nn;
  const double hit = std::max(times_.back(), t_mean + (*e.fill_fraction - f_mean) / slope);
  if (detected) *detected = hit + hold;
  return hit;
}

double FillingProbe::front_time(std::size_t k) const { return front_time_[k] >= 0 ? front_time_[k] : kNaN; }

void FillingProbe::save(engine::Simulation& sim) const {
  std::vector<double> v{next_sample_, static_cast<double>(primary_.size())};
  for (std::size_t i = 0; i < primary_.size(); ++i) v.insert(v.end(), {primary_[i], robust_[i], above_since_[i]});
  sim.extra_state()["probe.filling"] = std::move(v);
}

void FillingProbe::save_front(engine::Simulation& sim, std::size_t k) const {
  std::vector<double> v{front_time_[k]};
  v.insert(v.end(), fronts_[k].height.begin(), fronts_[k].height.end());
  sim.extra_state()["probe.front." + c_.flow_front.at[k].label] = std::move(v);
}

FrontProfile FillingProbe::measure_front(const engine::Simulation& sim) const {
  const auto& p = sim.particles();
  const FrontGrid g(c_.flow_front);
  auto s = front_sums(p.x.data(), p.v.data(), p.radius.data(), p.n_local, g, dimension_, z_extent_,
                      c_.flow_front.max_speed);
  parallel::all_reduce(s, parallel::Op::sum, sim.comm());
  return front_from_sums(s, g, c_.flow_front.solid_fraction);
}

void FillingProbe::attach(engine::Simulation& sim) {
  auto& extra = sim.extra_state();
  bool restored = false;
  const auto it = extra.find("probe.filling");
  const std::size_t ne = primary_.size(), nr = c_.regions.size();
  if (it != extra.end() && it->second.size() == 2 + 3 * ne && it->second[1] == static_cast<double>(ne)) {
    const auto& v = it->second;
    next_sample_ = v[0];
    for (std::size_t i = 0; i < ne; ++i) primary_[i] = v[2 + 3 * i], robust_[i] = v[3 + 3 * i], above_since_[i] = v[4 + 3 * i];
    restored = true;
    const auto st = extra.find("probe.filling.series");
    if (st != extra.end() && st->second.size() % (1 + nr) == 0)
      for (std::size_t k = 0; k < st->second.size(); k += 1 + nr) {
        times_.push_back(st->second[k]);
        for (std::size_t r = 0; r < nr; ++r) fill_[r].push_back(st->second[k + 1 + r]);
      }
  }
  if (restored) {
    const auto gp = extra.find("probe.filling.gas");
    if (gp != extra.end() && gp->second.size() == times_.size()) gas_pressure_ = gp->second;
  }
  const FrontGrid g(c_.flow_front);
  for (std::size_t k = 0; k < fronts_.size(); ++k) {
    const auto f = extra.find("probe.front." + c_.flow_front.at[k].label);
    if (f == extra.end() || f->second.size() != 1 + g.bins) continue;
    front_time_[k] = f->second[0];
    for (std::size_t b = 0; b < g.bins; ++b) fronts_[k].x.push_back(0.5 * (g.bin_lo(b) + g.bin_hi(b)));
    fronts_[k].height.assign(f->second.begin() + 1, f->second.end());
  }
  if (!restored) evaluate(sim);  // the initial state (time 0, or the state a run starts from)
  sim.add_hook([this](engine::Simulation& s) { evaluate(s); });
}

void FillingProbe::evaluate(engine::Simulation& sim) {
  const double t = sim.time(), dt = sim.dt();
  const auto& f = c_.filling;
  const std::size_t nr = c_.regions.size(), ne = f.events.size();
  // What this step needs, per region: a particle count (first-particle events) or the solid fraction.
  const bool sample = f.enabled && t + 0.5 * dt >= next_sample_ * f.sample_every;
  std::vector<char> need(nr, sample ? 1 : 0);
  std::vector<std::size_t> region_of(ne);
  for (std::size_t i = 0; i < ne; ++i) {
    region_of[i] = static_cast<std::size_t>(c_.region(f.events[i].region) - c_.regions.data());
    if (primary_[i] < 0 || robust_[i] < 0) need[region_of[i]] = 1;
  }
  std::vector<std::size_t> active;
  for (std::size_t r = 0; r < nr; ++r)
    if (need[r]) active.push_back(r);
  bool changed = false;
  if (!active.empty()) {
    // One pass over the local particles; counts and fixed-point sums reduced in one call.
    std::vector<Fixed> sums(2 * active.size(), 0);
    const auto& p = sim.particles();
    for (std::size_t i = 0; i < p.n_local; ++i)
      for (std::size_t a = 0; a < active.size(); ++a) {
        const std::size_t r = active[a];
        if (!inside(c_.regions[r], p.x[i])) continue;
        sums[2 * a] += 1;
        sums[2 * a + 1] += to_fixed(particle_measure(p.radius[i], dimension_) / measure_[r]);
      }
    parallel::all_reduce(sums, parallel::Op::sum, sim.comm());
    std::vector<double> count(nr, 0), fill(nr, 0);
    for (std::size_t a = 0; a < active.size(); ++a) {
      count[active[a]] = static_cast<double>(sums[2 * a]);
      fill[active[a]] = from_fixed(sums[2 * a + 1]) / f.packing_reference;
    }
    for (std::size_t i = 0; i < ne; ++i) {
      const std::size_t r = region_of[i];
      const auto& e = f.events[i];
      if (e.fill_fraction) {
        const bool above = fill[r] >= *e.fill_fraction;
        if (primary_[i] < 0 && above) primary_[i] = t, changed = true;
        if (robust_[i] < 0) {
          if (!above) {
            if (above_since_[i] >= 0) above_since_[i] = -1, changed = true;
          } else {
            if (above_since_[i] < 0) above_since_[i] = t, changed = true;
            if (t - above_since_[i] >= f.robust_hold - 1e-9 * dt) robust_[i] = above_since_[i], changed = true;
          }
        }
      } else {
        if (primary_[i] < 0 && count[r] > 0) primary_[i] = t, changed = true;
        if (robust_[i] < 0 && fill[r] >= f.robust_fraction) robust_[i] = t, changed = true;
      }
    }
    if (sample) {
      times_.push_back(t);
      std::vector<double>& row = sim.extra_state()["probe.filling.series"];
      row.push_back(t);
      for (std::size_t r = 0; r < nr; ++r) fill_[r].push_back(fill[r]), row.push_back(fill[r]);
      if (const auto* gas = sim.darcy_gas()) {  // every rank holds the same solved field
        gas_pressure_.push_back(gas->inlet_pressure());
        sim.extra_state()["probe.filling.gas"] = gas_pressure_;
      }
      next_sample_ = std::floor((t + 0.5 * dt) / f.sample_every) + 1;
      changed = true;
    }
  }
  if (changed || sim.extra_state().count("probe.filling") == 0) save(sim);
  // Fronts due now: their event has fired, or their time has come.
  for (std::size_t k = 0; k < fronts_.size(); ++k) {
    if (front_time_[k] >= 0) continue;
    const auto& a = c_.flow_front.at[k];
    const bool due = a.event.empty() ? t >= a.time - 0.5 * dt : std::isfinite(fired_at(a.event));
    if (!due) continue;
    fronts_[k] = measure_front(sim);
    front_time_[k] = t;
    save_front(sim, k);
  }
}

io::Json FillingProbe::json() const {
  io::Json j = io::Json::object();
  for (const auto& e : c_.filling.events) {
    j[e.name] = scalar_observable(fired_at(e.name), "s");
    j[e.name + "_robust"] = scalar_observable(fired_at(e.name + "_robust"), "s");
  }
  if (c_.filling.enabled)
    for (std::size_t r = 0; r < c_.regions.size(); ++r)
      j["fill_" + c_.regions[r].name] = series_observable(times_, fill_[r], "1");
  if (!gas_pressure_.empty() && gas_pressure_.size() == times_.size())
    j["gas_inlet_pressure"] = series_observable(times_, gas_pressure_, "Pa");
  const FrontGrid g(c_.flow_front);
  for (std::size_t k = 0; k < fronts_.size(); ++k) {
    const std::string name = "front_" + c_.flow_front.at[k].label;
    if (front_time_[k] >= 0) {
      j[name] = profile_observable(fronts_[k].x, fronts_[k].height, "m");
    } else {
      std::vector<double> x;
      for (std::size_t b = 0; b < g.bins; ++b) x.push_back(0.5 * (g.bin_lo(b) + g.bin_hi(b)));
      j[name] = profile_observable(x, std::vector<double>(g.bins, kNaN), "m");
    }
    j[name + "_time"] = scalar_observable(front_time(k), "s");
  }
  return j;
}

}  // namespace sandshot::cases
