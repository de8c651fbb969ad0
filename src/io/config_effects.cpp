// The `effects:` keys: air drag and its gas field (effects/air_drag.hpp, effects/darcy.hpp). Part of the
// case reader (config_parser.hpp).
#include "config_parser.hpp"

#include <cmath>
#include <limits>

namespace sandshot::io::case_reader {

EffectsConfig CaseParser::effects(const Value& v) {
  const Map m = v.map();
  EffectsConfig e;
  if (auto a = m.get("air_drag")) e.air_drag = air_drag(*a);
  m.done();
  return e;
}

AirDragConfig CaseParser::air_drag(const Value& v) {
  const Map m = v.map();
  AirDragConfig a;
  a.enabled = m.boolean("enabled", true);
  const Map gas = m.need("gas").map();
  a.gas_density = positive(gas.need("density"));
  a.gas_viscosity = positive(gas.need("viscosity"));
  gas.done();
  if (auto l = m.get("law")) a.law = l->choice({"di_felice"});
  a.field = gas_field(m.need("field"));
  if (auto p = m.get("porosity")) {
    const bool local = p->is_scalar() && p->node().Scalar() == "local";
    if (a.field.kind == "darcy") {
      if (!local) p->fail("a darcy field uses its cells' porosity: give 'local' or leave the key out");
    } else {
      if (local) p->fail("'local' voidage needs field kind darcy (uniform and jet fields take a constant in (0, 1])");
      a.porosity = p->number();
      require(a.porosity > 0 && a.porosity <= 1.0, *p, "must be in (0, 1], got " + p->node().Scalar());
    }
  }
  m.done();
  return a;
}

GasFieldConfig CaseParser::gas_field(const Value& v) {
  const Map m = v.map();
  GasFieldConfig f;
  f.kind = m.need("kind").choice({"uniform", "jet", "darcy"});
  if (f.kind == "uniform") {
    f.velocity = m.need("velocity").vec(dim_);
  } else if (f.kind == "darcy") {
    f.speed = non_negative(m.need("speed"));
    f.darcy = darcy_field(m);
  } else {
    f.slot_center = m.need("slot_center").vec(dim_);
    f.slot_width = positive(m.need("slot_width"));
    if (auto d = m.get("direction")) {
      f.direction = d->vec(dim_);
      require(f.direction.norm() > 0, *d, "must not be the zero vector");
      require(dim_ == 2 || f.direction.z() == 0.0, *d, "the jet lies in the x-y plane: z must be 0");
      f.direction.normalize();
    }
    f.speed = non_negative(m.need("speed"));
    if (auto s = m.get("spread")) {
      f.spread = non_negative(*s);
      require(f.spread < 90.0, *s, "must be in [0, 90) degrees, got " + s->node().Scalar());
    }
    if (auto p = m.get("profile")) f.profile = p->choice({"top_hat", "gaussian"});
    if (auto l = m.get("length")) f.length = positive(*l);
    if (auto b = m.get("vent_band")) {
      f.vent_band = non_negative(*b);
      require(std::isfinite(f.length), *b, "needs length (the axial distance from the slot to the floor)");
      require(f.vent_band <= f.length, *b, "must not exceed length");
    }
  }
  if (auto s = m.get("start")) f.start = non_negative(*s);
  if (auto r = m.get("ramp")) f.ramp = non_negative(*r);
  if (auto e = m.get("end")) {
    f.end = positive(*e);
    require(f.end > f.start, *e, "must be after start");
  }
  m.done();
  return f;
}

DarcyFieldConfig CaseParser::darcy_field(const Map& m) {
  DarcyFieldConfig d;
  const Value gv = m.need("grid");
  d.grid = box_xy(gv);
  const Value cv = m.need("cell");
  d.cell = positive(cv);
  for (int k = 0; k < 2; ++k) {
    const double n = (d.grid.hi[static_cast<std::size_t>(k)] - d.grid.lo[static_cast<std::size_t>(k)]) / d.cell;
    require(std::abs(n - std::round(n)) < 1e-6 * std::max(1.0, n) && std::round(n) >= 1.0, cv,
            "the grid's sides must be whole multiples of the cell (" + std::string(k == 0 ? "x" : "y") + ": " + std::to_string(n) + " cells)");
  }
  d.inlet = box_xy(m.need("inlet"));
  const Value vv = m.need("vents");
  for (const auto& v : vv.sequence()) d.vents.push_back(box_xy(v));
  require(!d.vents.empty(), vv, "needs at least one vent (where the gas leaves)");
  if (auto s = m.get("solids"))
    for (const auto& v : s->sequence()) d.solids.push_back(box_xy(v));
  if (auto u = m.get("update_interval")) d.update_interval = positive(*u);
  return d;
}

}  // namespace sandshot::io::case_reader
