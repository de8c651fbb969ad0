// The `sources:`, `probes:` and `stop:` keys of the cases module (cases/sources.hpp, cases/probes.hpp,
// cases/standard_hooks.hpp). Part of the case reader (config_parser.hpp).
#include "config_parser.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <tuple>
#include <vector>

namespace sandshot::io::case_reader {

// `sources:` (cases): a typed entry per source.
SourceConfig CaseParser::source(const Value& v, std::size_t index, const CaseConfig& cfg) {
  const Map m = v.map();
  SourceConfig s;
  s.kind = m.need("type").choice({"line", "slot"});
  s.name = "source" + std::to_string(index);
  if (auto n = m.get("name")) s.name = n->string();
  for (const auto& other : cfg.sources)
    if (other.name == s.name) v.fail("duplicate source name '" + s.name + "'");
  const Value mv = m.need("material");
  s.material = material_name(mv, cfg);
  // Exactly one of `radius` and `radius_distribution`.
  const auto rv_opt = m.get("radius");
  const auto dv_opt = m.get("radius_distribution");
  if (rv_opt && dv_opt) dv_opt->fail("give either 'radius' or 'radius_distribution', not both");
  if (!rv_opt && !dv_opt) m.need("radius");  // fails: missing required key
  const Value rv = rv_opt ? *rv_opt : *dv_opt;
  if (rv_opt) s.radius = positive(*rv_opt);
  else s.radius_distribution = radius_distribution(*dv_opt);
  if (s.kind == "line") line_source(m, v, s);
  else slot_source(m, v, s, cfg);
  if (auto sd = m.get("seed")) {
    const long long seed = sd->integer();
    require(seed >= 0, *sd, "must not be negative, got " + sd->node().Scalar());
    s.seed = static_cast<std::uint64_t>(seed);
  }
  m.done();
  if (s.kind == "line") {
    const Value tv = m.need("to");
    // The points must lie inside the domain on non-periodic axes (with the particle's radius).
    for (const Vec3& x : {s.from, s.to})
      for (int k = 0; k < used_axes(dim_); ++k)
        if (!cfg.domain.periodic[static_cast<std::size_t>(k)] &&
            (x[k] - s.max_radius() < cfg.domain.lo[k] || x[k] + s.max_radius() > cfg.domain.hi[k]))
          tv.fail(std::string("the injection segment (with the radius) reaches outside the domain on ") + axis_name(k));
    // The neighbour cutoff must allow the radius (checked against the initial particles and
    // neighbor.max_radius; the engine also sizes it from the sources), when all of those parsed.
    if (src_.failed()) return s;
    double largest = cfg.neighbor.max_radius;
    bool unknown = false;
    for (const auto& b : cfg.particles) {
      if (b.kind == "lammps_data") unknown = true;
      largest = std::max(largest, b.radius);
    }
    if (!unknown && s.max_radius() > largest * (1 + 1e-12))
      rv.fail("radius " + std::to_string(s.max_radius()) + " exceeds the largest radius the neighbour cutoff is sized for (" +
              std::to_string(largest) + "); set neighbor.max_radius");
  }
  // Its particles meet each other and every wall material (when all interactions parsed).
  if (src_.failed()) return s;
  if (!cfg.interaction(s.material, s.material))
    mv.fail("no interaction for the pair (" + s.material + ", " + s.material + "): particles of this source meet each other");
  for (const auto& w : cfg.walls) {
    const std::string& wm = cfg.materials[static_cast<std::size_t>(w.wall.material)].name;
    if (!cfg.interaction(s.material, wm))
      mv.fail("no interaction for the pair (" + s.material + ", " + wm + "): particles of this source meet walls of '" + wm + "'");
  }
  for (const auto& b : cfg.particles)
    if (!cfg.interaction(s.material, b.material))
      mv.fail("no interaction for the pair (" + s.material + ", " + b.material + "): particles of this source meet particles of '" +
              b.material + "'");
  return s;
}

void CaseParser::line_source(const Map& m, const Value& v, SourceConfig& s) {
  s.from = m.need("from").vec(dim_);
  const Value tv = m.need("to");
  s.to = tv.vec(dim_);
  const Value pv = m.need("points");
  s.points = positive_long(pv);
  if (s.points > 1 && (s.to - s.from).norm() == 0.0) tv.fail("'from' and 'to' must differ when points > 1");
  if (s.points == 1 && (s.to - s.from).norm() != 0.0) pv.fail("one point needs from == to (the point)");
  s.rate = positive(m.need("rate"));
  if (auto vel = m.get("velocity")) s.velocity = vel->vec(dim_);
  s.count = static_cast<std::size_t>(positive_long(m.need("count")));
  if (auto st = m.get("start")) s.start = non_negative(*st);
  if (auto iv = m.get("interval")) {
    if (!(iv->is_scalar() && iv->node().Scalar() == "auto")) s.interval = positive(*iv);
  }
  if (s.interval == 0.0 && s.velocity.norm() == 0.0)
    v.fail("give 'interval' (s) or a non-zero 'velocity' (the automatic interval is 2.2 R / |velocity|)");
}

// A slot end point: [x, y] (also in 3-D, where the slot's z-extent is `depth`).
Vec3 CaseParser::slot_point(const Value& v) {
  if (dim_ == 2) return v.vec(2);
  const auto items = v.sequence();
  if (items.size() != 2) v.fail("in 3-D give the slot end as [x, y]; its z-extent is 'depth'");
  return Vec3(items[0].number(), items[1].number(), 0.0);
}

void CaseParser::slot_source(const Map& m, const Value& v, SourceConfig& s, const CaseConfig& cfg) {
  s.from = slot_point(m.need("from"));
  const Value tv = m.need("to");
  s.to = slot_point(tv);
  if (!((s.to - s.from).norm() > 0)) tv.fail("'from' and 'to' must differ (the slot's width)");
  if (dim_ == 3) {
    const Value dv = m.need("depth");
    const auto items = dv.sequence();
    if (items.size() != 2) dv.fail("expected [z0, z1], got " + std::to_string(items.size()) + " numbers");
    s.depth = {items[0].number(), items[1].number()};
    if (!(s.depth[1] > s.depth[0])) dv.fail("z1 must be greater than z0");
  } else if (auto dv = m.get("depth")) {
    dv->fail("'depth' is for 3-D slots only (a 2-D slot is the segment from..to)");
  }
  const Value dirv = m.need("direction");
  s.direction = dirv.vec(dim_);
  if (!(s.direction.norm() > 0)) dirv.fail("must not be zero");
  s.direction.normalize();
  {  // Not parallel to the slot.
    const Vec3 es = (s.to - s.from).normalized();
    const Vec3 n = dim_ == 2 ? Vec3(-es.y(), es.x(), 0.0) : es.cross(Vec3::UnitZ());
    if (std::abs(n.dot(s.direction)) < 1e-6) dirv.fail("the inflow direction lies in the slot (it must cross it)");
  }
  const Value spv = m.need("speed");
  {
    const Map sm = spv.map();
    const Value times = sm.need("times"), values = sm.need("values");
    for (const auto& x : times.sequence()) s.speed.times.push_back(x.number());
    for (const auto& x : values.sequence()) s.speed.values.push_back(non_negative(x));
    if (s.speed.times.empty()) times.fail("needs at least one knot");
    if (s.speed.times.size() != s.speed.values.size())
      values.fail("needs as many values as times (" + std::to_string(s.speed.times.size()) + "), got " +
                  std::to_string(s.speed.values.size()));
    for (std::size_t k = 1; k < s.speed.times.size(); ++k)
      if (!(s.speed.times[k] > s.speed.times[k - 1]))
        times.fail("times must be strictly increasing (knot " + std::to_string(k) + ": " + std::to_string(s.speed.times[k]) +
                   " after " + std::to_string(s.speed.times[k - 1]) + ")");
    sm.done();
  }
  const Value pf = m.need("packing_fraction");
  s.packing_fraction = positive(pf);
  if (s.packing_fraction >= 1) pf.fail("must be below 1, got " + pf.node().Scalar());
  if (auto nv = m.get("noise")) {
    const Map nm = nv->map();
    if (auto x = nm.get("along_sd")) s.along_sd = non_negative(*x);
    if (auto x = nm.get("along_truncate")) s.along_truncate = positive(*x);
    if (auto x = nm.get("across_max")) s.across_max = non_negative(*x);
    nm.done();
  }
  if (auto pv = m.get("profile")) {
    const Map pm = pv->map();
    s.profile = pm.need("kind").choice({"flat", "power"});
    const auto ex = pm.get("exponent");
    const auto pk = pm.get("peaking");
    pm.done();  // a misspelt key is named before a missing one is asked for
    if (s.profile == "flat" && (ex || pk)) pv->fail("'exponent' and 'peaking' belong to kind: power, not flat");
    if (s.profile == "power") {
      // `peaking` = 1/n runs continuously from the flat profile (0) to sharper ones: a diagnosis parameter.
      if (ex && pk) pv->fail("give one of 'exponent' (n > 0) and 'peaking' (1/n >= 0), not both");
      if (!ex && !pk) pv->fail("a power profile needs 'exponent' (n > 0) or 'peaking' (1/n >= 0; 0 is flat)");
      if (ex) {
        s.profile_exponent = positive(*ex);
      } else if (const double q = non_negative(*pk); q == 0) {
        s.profile = "flat";
      } else {
        s.profile_exponent = 1.0 / q;
      }
    }
  }
  if (auto st = m.get("start")) s.start = non_negative(*st);
  const auto ev = m.get("end");
  const auto cv = m.get("count");
  if (!ev && !cv) v.fail("give 'end' (s) or 'count' (or both): when the slot stops injecting");
  if (ev) {
    s.end = positive(*ev);
    if (!(s.end > s.start)) ev->fail("end must be after start");
  }
  if (cv) s.count = static_cast<std::size_t>(positive_long(*cv));
  // The injection layer (one radius inside the slot, along the inflow) must lie in the domain.
  const double r = s.max_radius();
  std::vector<Vec3> corners;
  for (const Vec3& p : {s.from, s.to}) {
    if (dim_ == 2) corners.push_back(p + r * s.direction);
    else
      for (double z : s.depth) corners.push_back(Vec3(p.x(), p.y(), z) + r * s.direction);
  }
  for (const Vec3& x : corners)
    for (int k = 0; k < used_axes(dim_); ++k)
      if (!cfg.domain.periodic[static_cast<std::size_t>(k)] && (x[k] < cfg.domain.lo[k] || x[k] > cfg.domain.hi[k]))
        tv.fail(std::string("the slot's injection layer reaches outside the domain on ") + axis_name(k));
}

std::vector<RegionConfig> CaseParser::regions(const Value& v, const CaseConfig& cfg) {
  std::vector<RegionConfig> out;
  const Map m = v.map();
  for (const auto& entry : m.entries()) {
    const Value& rv = entry.second;
    RegionConfig r;
    r.name = entry.first;
    // A region with a mistake still defines its name: the events naming it are checked.
    src_.attempt([&] {
      plain_name(rv, r.name);
      std::optional<Value> hv;
      static_cast<BoxXY&>(r) = box_xy(rv, &hv);
      for (int k = 0; k < 2; ++k)
        if (r.lo[static_cast<std::size_t>(k)] < cfg.domain.lo[k] - 1e-12 || r.hi[static_cast<std::size_t>(k)] > cfg.domain.hi[k] + 1e-12)
          hv->fail(std::string("the region reaches outside the domain on ") + axis_name(k));
    });
    out.push_back(r);
  }
  m.done();
  return out;
}

FillingConfig CaseParser::filling(const Value& v, const ProbesConfig& p) {
  const Map m = v.map();
  FillingConfig f;
  f.enabled = true;
  if (auto s = m.get("sample_every")) f.sample_every = positive(*s);
  f.packing_reference = positive(m.need("packing_reference"));
  if (auto s = m.get("robust_fraction")) f.robust_fraction = positive(*s);
  if (auto s = m.get("robust_hold")) f.robust_hold = non_negative(*s);
  std::vector<std::string> region_names;
  for (const auto& r : p.regions) region_names.push_back(r.name);
  if (auto ev = m.get("events")) {
    const Map em = ev->map();
    for (const auto& entry : em.entries()) {
      const std::string& name = entry.first;
      const Value& e = entry.second;
      FillEventConfig c;
      c.name = name;
      // An event with a mistake still defines its name: the front and stop entries naming it are checked.
      src_.attempt([&] {
      plain_name(e, name);
      if (name.size() > 7 && name.compare(name.size() - 7, 7, "_robust") == 0)
        e.fail("event names must not end in '_robust' (that suffix names an event's robust variant)");
      // Event times are written under their names beside the run's other observables.
      for (const char* taken : {"particles", "lost", "kinetic_energy", "time", "kinetic_energy_per_particle", "at_rest_time",
                                "h_p", "pile_profile", "pile_bin_width", "mass_in_box", "mass_outside", "particles_in_box",
                                "particles_outside", "particles_removed", "max_overlap_ratio", "max_overlap_time", "particles_injected"})
        if (name == taken) e.fail("'" + name + "' is already an observable's name in observables.json");
      if (name.rfind("fill_", 0) == 0 || name.rfind("front_", 0) == 0 || name.rfind("injected_", 0) == 0)
        e.fail("event names must not start with 'fill_', 'front_' or 'injected_' (names of other observables)");
      const Map q = e.map();
      const Value rv = q.need("region");
      c.region = rv.string();
      if (!p.region(c.region)) rv.fail("unknown region '" + c.region + "' (" + known_list(region_names) + " under probes.regions)");
      if (auto t = q.get("fill_fraction")) c.fill_fraction = positive(*t);
      q.done();
      });
      f.events.push_back(c);
    }
    em.done();
  }
  m.done();
  return f;
}

FlowFrontConfig CaseParser::flow_front(const Value& v, const ProbesConfig& p, const CaseConfig& cfg) {
  const Map m = v.map();
  FlowFrontConfig f;
  f.enabled = true;
  f.x_range = {cfg.domain.lo.x(), cfg.domain.hi.x()};
  f.floor = cfg.domain.lo.y();
  f.top = cfg.domain.hi.y();
  std::vector<std::string> event_names;
  for (const auto& e : p.filling.events) event_names.push_back(e.name), event_names.push_back(e.name + "_robust");
  const Value av = m.need("at");
  const auto items = av.sequence();
  if (items.empty()) av.fail("give at least one event name or time");
  for (const auto& item : items) {
    FrontAtConfig a;
    a.label = item.string();
    double t = 0;
    const auto [end, ec] = std::from_chars(a.label.data(), a.label.data() + a.label.size(), t);
    if (ec == std::errc() && end == a.label.data() + a.label.size()) {
      a.time = non_negative(item);
    } else {
      if (p.event_index(a.label) < 0)
        item.fail("unknown event '" + a.label + "' (" + known_list(event_names) + " under probes.filling.events)");
      a.event = a.label;
    }
    for (const auto& other : f.at)
      if (other.label == a.label) item.fail("duplicate entry '" + a.label + "'");
    f.at.push_back(a);
  }
  if (auto r = m.get("x_range")) f.x_range = range2(*r, "x");
  if (auto w = m.get("bin_width")) f.bin_width = positive(*w);
  if (auto h = m.get("cell_height")) f.cell_height = positive(*h);
  if (auto s = m.get("solid_fraction")) f.solid_fraction = positive(*s);
  if (auto s = m.get("max_speed")) f.max_speed = positive(*s);
  if (auto fl = m.get("floor")) {
    f.floor = fl->number();
    require(f.floor >= cfg.domain.lo.y() && f.floor < cfg.domain.hi.y(), *fl, "must lie in the domain's y range");
  }
  m.done();
  return f;
}

ProbesConfig CaseParser::probes(const Value& v, const CaseConfig& cfg) {
  const Map m = v.map();
  ProbesConfig p;
  src_.attempt([&] {
    if (auto rv = m.get("regions")) p.regions = regions(*rv, cfg);
  });
  src_.attempt([&] {
    if (auto fv = m.get("filling")) p.filling = filling(*fv, p);
  });
  src_.attempt([&] {
    if (auto fv = m.get("flow_front")) p.flow_front = flow_front(*fv, p, cfg);
  });
  src_.attempt([&] { pile(m, p); });
  m.done();
  return p;
}

void CaseParser::pile(const Map& m, ProbesConfig& p) {
  if (auto pv = m.get("pile")) {
    const Map q = pv->map();
    PileProbeConfig& c = p.pile;
    c.enabled = true;
    std::tie(c.box_lo, c.box_hi) = read_box(q.need("box"), dim_);
    if (auto t = q.get("count_top")) {
      c.count_top = t->number();
      require(c.count_top > c.box_hi.y(), *t, "must be above the rim (box.hi y = " + std::to_string(c.box_hi.y()) + ")");
    }
    if (auto w = q.get("bin_width")) c.bin_width = positive(*w);
    if (auto r = q.get("profile_range")) {
      const auto items = r->sequence();
      if (items.size() != 2) r->fail("expected [x_min, x_max], got " + std::to_string(items.size()) + " numbers");
      const std::array<double, 2> range{items[0].number(), items[1].number()};
      require(range[1] > range[0], *r, "x_max must exceed x_min");
      c.profile_range = range;
    }
    if (auto r = q.get("rest_speed")) c.rest_speed = positive(*r);
    if (auto o = q.get("overlap_every")) c.overlap_every = non_negative_long(*o);
    if (auto h = q.get("hang_up_fraction")) {
      c.hang_up_fraction = h->number();
      require(c.hang_up_fraction >= 0 && c.hang_up_fraction < 1, *h, "must be in [0, 1)");
    }
    q.done();
  }
}

// `stop:` (cases): early-stop criteria.
// probes_ok: the probes parsed, so an event name can be checked against them.
StopConfig CaseParser::stop(const Value& v, const CaseConfig& cfg, bool probes_ok) {
  const Map m = v.map();
  StopConfig s;
  src_.attempt([&] { after_event(m, s, cfg, probes_ok); });
  src_.attempt([&] {
    if (auto o = m.get("max_overlap")) s.max_overlap = positive(*o);
  });
  src_.attempt([&] { at_rest(m, s); });
  m.done();
  return s;
}

void CaseParser::after_event(const Map& m, StopConfig& s, const CaseConfig& cfg, bool probes_ok) {
  if (auto av = m.get("after_event")) {
    const Map a = av->map();
    AfterEventConfig& c = s.after_event;
    c.enabled = true;
    const Value ev = a.need("event");
    c.event = ev.string();
    if (probes_ok && cfg.probes.event_index(c.event) < 0) {
      std::vector<std::string> names;
      for (const auto& e : cfg.probes.filling.events) names.push_back(e.name), names.push_back(e.name + "_robust");
      ev.fail("unknown event '" + c.event + "' (" + known_list(names) + " under probes.filling.events)");
    }
    if (auto d = a.get("delay")) c.delay = non_negative(*d);
    a.done();
  }
}

void CaseParser::at_rest(const Map& m, StopConfig& s) {
  if (auto av = m.get("at_rest")) {
    const Map a = av->map();
    AtRestConfig& c = s.at_rest;
    c.enabled = true;
    if (auto t = a.get("after")) c.after = non_negative(*t);
    c.energy_per_particle = positive(a.need("energy_per_particle"));
    if (auto e = a.get("energy")) c.translational_only = e->choice({"total", "translational"}) == "translational";
    if (auto h = a.get("hold")) c.hold = non_negative(*h);
    if (auto e = a.get("every")) c.every = positive_long(*e);
    a.done();
  }
}

}  // namespace sandshot::io::case_reader
