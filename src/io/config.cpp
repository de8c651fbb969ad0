// The case-file reader. Parsing and validation live here only; every key is documented in
// cases/README.md. A small "consumed keys" reader wraps yaml-cpp: each map records the keys the
// parser asked for, so any key never asked for is reported afterwards as unknown (with the closest
// known key as a suggestion) instead of being silently ignored.
#include <sandshot/geometry/stl.hpp>
#include <sandshot/io/checked_yaml.hpp>
#include <sandshot/io/config.hpp>

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <functional>
#include <memory>
#include <set>
#include <sstream>
#include <utility>

namespace sandshot::io {

int CaseConfig::material_index(const std::string& name) const {
  for (std::size_t i = 0; i < materials.size(); ++i)
    if (materials[i].name == name) return static_cast<int>(i);
  return -1;
}

const InteractionConfig* CaseConfig::interaction(const std::string& a, const std::string& b) const {
  for (const auto& it : interactions)
    if ((it.a == a && it.b == b) || (it.a == b && it.b == a)) return &it;
  return nullptr;
}

namespace {

namespace fs = std::filesystem;

using checked::describe;
using checked::join;
using checked::Map;
using checked::non_negative;
using checked::non_negative_long;
using checked::positive;
using checked::positive_long;
using checked::require;
using checked::Value;
using Source = checked::File;

int used_axes(int dimension) { return dimension == 2 ? 2 : 3; }
const char* axis_name(int k) { return k == 0 ? "x" : k == 1 ? "y" : "z"; }

// hi > lo on every axis the run uses.
void check_box(const Value& hi_value, const Vec3& lo, const Vec3& hi, int dimension) {
  for (int k = 0; k < used_axes(dimension); ++k)
    if (!(hi[k] > lo[k]))
      hi_value.fail(std::string("hi must be greater than lo on ") + axis_name(k) + " (lo " + std::to_string(lo[k]) + ", hi " +
                    std::to_string(hi[k]) + ")");
}

class Parser {
 public:
  explicit Parser(Source& src) : src_(src) {}

  // Each section, and each entry of a list or of named entries, is read on its own: a mistake abandons
  // that entry only, so that one run reports every mistake of the file (File::finish). Sections that are
  // checked against others (walls, particles, sources... against the domain and the materials) are read
  // only when those parsed; the checks across sections run only on a case without other errors, as their
  // inputs may be missing otherwise.
  CaseConfig parse(const YAML::Node& root_node) {
    CaseConfig cfg;
    cfg.file = src_.name();
    if (!root_node.IsMap()) {
      src_.record_message(src_.name() + ": the case file must be a YAML map of sections, got " + describe(root_node));
      return cfg;
    }
    const Map root = src_.root(root_node).map();
    const auto section = [&](auto&& read) { return src_.attempt(read); };

    bool base_ok = section([&] {
      if (auto v = root.get("dimension")) {
        const long long d = v->integer();
        if (d != 2 && d != 3) v->fail("must be 2 or 3, got " + v->node().Scalar());
        cfg.dimension = static_cast<int>(d);
      }
    });
    dim_ = cfg.dimension;
    base_ok = section([&] { cfg.domain = domain(root.need("domain")); }) && base_ok;
    section([&] { cfg.time = time(root.need("time")); });
    section([&] {
      if (auto v = root.get("gravity")) cfg.gravity = v->vec(dim_);
    });
    section([&] {
      if (auto v = root.get("seed")) {
        const long long s = v->integer();
        require(s >= 0, *v, "must not be negative, got " + v->node().Scalar());
        cfg.seed = static_cast<std::uint64_t>(s);
      }
    });
    section([&] { cfg.deterministic = root.boolean("deterministic", false); });
    section([&] {
      if (auto v = root.get("pair_kernel"))
        cfg.pair_kernel = v->choice({"simd", "scalar"}) == "simd" ? CaseConfig::PairKernel::simd : CaseConfig::PairKernel::scalar;
    });
    section([&] {
      if (auto v = root.get("two_d_body")) {
        if (dim_ != 2) v->fail("applies to dimension: 2 only");
        cfg.two_d_body = v->choice({"cylinder", "sphere"}) == "cylinder" ? sandshot::TwoDBody::cylinder : sandshot::TwoDBody::sphere;
      }
    });
    base_ok = section([&] { cfg.materials = materials(root.need("materials")); }) && base_ok;
    section([&] {
      if (auto v = root.get("contact")) cfg.model = model(*v);
    });
    section([&] {
      if (auto v = root.get("neighbor")) {
        const Map m = v->map();
        section([&] {
          if (auto s = m.get("skin")) cfg.neighbor.skin = non_negative(*s);
        });
        section([&] {
          if (auto s = m.get("max_radius")) cfg.neighbor.max_radius = non_negative(*s);
        });
        section([&] {
          if (auto s = m.get("min_radius")) cfg.neighbor.min_radius = non_negative(*s);
        });
        m.done();
      }
    });
    section([&] {
      if (auto v = root.get("balance")) {
        const Map m = v->map();
        section([&] {
          if (auto s = m.get("method")) cfg.balance.method = s->choice({"metis", "slab", "none"});
        });
        section([&] {
          if (auto s = m.get("check_every")) cfg.balance.check_every = positive_long(*s);
        });
        section([&] {
          if (auto s = m.get("threshold")) cfg.balance.threshold = positive(*s);
        });
        m.done();
      }
    });
    section([&] {
      if (auto v = root.get("output")) cfg.output = output(*v);
    });
    section([&] {
      if (auto v = root.get("effects")) cfg.effects = effects(*v);
    });
    // Each entry of a list on its own.
    const auto each = [&](const char* key, auto&& read) {
      section([&] {
        if (auto v = root.get(key)) {
          const auto items = v->sequence();
          for (std::size_t i = 0; i < items.size(); ++i) section([&] { read(items[i], i); });
        }
      });
    };
    std::optional<Value> inter;
    if (base_ok) {
      each("walls", [&](const Value& item, std::size_t) { cfg.walls.push_back(wall(item, cfg)); });
      each("particles", [&](const Value& item, std::size_t) { cfg.particles.push_back(particle_block(item, cfg)); });
      section([&] { inter = root.get("interactions"); });
      each("interactions", [&](const Value& item, std::size_t) { cfg.interactions.push_back(interaction(item, cfg)); });
      each("sources", [&](const Value& item, std::size_t i) { cfg.sources.push_back(source(item, i, cfg)); });
      const std::size_t errors_before = src_.error_count();
      const bool probes_ok = section([&] {
        if (auto v = root.get("probes")) cfg.probes = probes(*v, cfg);
      }) && src_.error_count() == errors_before;
      section([&] {
        if (auto v = root.get("stop")) cfg.stop = stop(*v, cfg, probes_ok);
      });
    } else {
      for (const char* key : {"walls", "particles", "interactions", "sources", "probes", "stop"}) root.get(key);
    }
    root.done();
    if (!src_.failed()) {
      section([&] { check_pairs(cfg, inter, root); });
      section([&] { check_list_particles(cfg); });
    }
    return cfg;
  }

 private:
  Source& src_;
  int dim_ = 3;
  std::vector<Value> block_values_;  // particles.N, kept for messages of the cross-block checks
  std::vector<Value> wall_values_;

  DomainConfig domain(const Value& v) {
    const Map m = v.map();
    DomainConfig d;
    d.lo = m.need("lo").vec(dim_, true);
    const Value hi = m.need("hi");
    d.hi = hi.vec(dim_, true);
    if (auto p = m.get("periodic")) {
      const auto items = p->sequence();
      if (!(items.size() == 3 || (dim_ == 2 && items.size() == 2)))
        p->fail("expected " + std::string(dim_ == 2 ? "2 or 3" : "3") + " booleans, got " + std::to_string(items.size()));
      for (std::size_t k = 0; k < items.size(); ++k) d.periodic[k] = items[k].boolean();
      if (dim_ == 2 && d.periodic[2]) items[2].fail("a 2-D run cannot be periodic in z");
    }
    m.done();
    check_box(hi, d.lo, d.hi, dim_);
    return d;
  }

  TimeConfig time(const Value& v) {
    const Map m = v.map();
    TimeConfig t;
    const auto end = m.get("end");
    const auto steps = m.get("steps");
    if (end) t.end = positive(*end);
    if (steps) t.steps = positive_long(*steps);
    if (auto dt = m.get("dt")) {
      if (!(dt->is_scalar() && dt->node().Scalar() == "auto")) {
        if (!dt->is_scalar() || !std::isdigit(static_cast<unsigned char>(dt->node().Scalar().back())))
          dt->fail("expected 'auto' or a number, got " + describe(dt->node()));
        t.dt = positive(*dt);
      }
    }
    if (auto f = m.get("dt_fraction")) {
      t.dt_fraction_rayleigh = positive(*f);
      require(t.dt_fraction_rayleigh <= 1.0, *f, "must be in (0, 1], got " + f->node().Scalar());
    }
    if (auto c = m.get("collision_steps")) t.collision_steps = positive(*c);
    if (auto s = m.get("max_impact_speed")) t.max_impact_speed = positive(*s);
    t.force_dt = m.boolean("force_dt", false);
    m.done();
    if (end && steps) steps->fail("give either time.end or time.steps, not both");
    if (!end && !steps) src_.fail(join(m.path(), "end"), v.node().Mark(), "missing required key (give time.end or time.steps)");
    return t;
  }

  std::vector<MaterialConfig> materials(const Value& v) {
    const Map m = v.map();
    std::vector<MaterialConfig> out;
    for (const auto& [name, value] : m.entries()) {
      MaterialConfig mat;
      mat.name = name;
      // A material with a mistake still defines its name: the pairs and walls naming it are checked.
      src_.attempt([&] {
        const Map p = value.map();
        mat.material.youngs_modulus = positive(p.need("youngs_modulus"));
        const Value nu = p.need("poisson_ratio");
        mat.material.poisson_ratio = nu.number();
        require(mat.material.poisson_ratio > -1.0 && mat.material.poisson_ratio < 0.5, nu,
                "must be in (-1, 0.5), got " + nu.node().Scalar());
        mat.material.density = positive(p.need("density"));
        p.done();
      });
      out.push_back(mat);
    }
    m.done();
    if (out.empty()) v.fail("at least one material is required");
    return out;
  }

  contact::ModelOptions model(const Value& v) {
    const Map m = v.map();
    contact::ModelOptions o;
    // A preset sets every model-form option at once; keys given beside it override its values.
    if (auto pr = m.get("preset")) o = contact::model_preset(pr->choice(contact::model_preset_names()));
    if (auto lf = m.get("limit_force")) {
      const std::string s = lf->choice({"repulsive", "hertz", "net", "hertz_pulloff"});
      o.limit_force = s == "repulsive" ? contact::LimitForce::repulsive
                      : s == "hertz" ? contact::LimitForce::hertz
                      : s == "net" ? contact::LimitForce::net
                                   : contact::LimitForce::hertz_pulloff;
    }
    if (auto t = m.get("tension"))
      o.tension = t->choice({"clipped", "allowed"}) == "clipped" ? contact::Tension::clipped : contact::Tension::allowed;
    if (auto d = m.get("damping"))
      o.damping = d->choice({"exact", "tool"}) == "exact" ? contact::DampingRule::exact : contact::DampingRule::tool;
    if (auto r = m.get("rolling_model"))
      o.rolling_model = r->choice({"elastic", "constant_torque"}) == "elastic" ? contact::RollingModel::elastic
                                                                             : contact::RollingModel::constant_torque;
    if (auto r = m.get("rolling_limiter")) {
      o.rolling_limiter = non_negative(*r);
      require(o.rolling_limiter <= 1.0, *r, "must be in [0, 1] (a fraction of the moment that stops the rolling in one step), got " +
                                                r->node().Scalar());
    }
    if (o.rolling_limiter > 0.0 && o.rolling_model != contact::RollingModel::constant_torque)
      m.fail("rolling_limiter applies to rolling_model: constant_torque only (the elastic model cannot chatter)");
    if (auto r = m.get("rolling_radius"))
      o.rolling_radius = r->choice({"reduced", "harmonic"}) == "reduced" ? contact::RollingRadius::reduced
                                                                        : contact::RollingRadius::harmonic;
    if (auto r = m.get("pulloff_radius"))
      o.pulloff_radius = r->choice({"min", "reduced"}) == "min" ? contact::PulloffRadius::min : contact::PulloffRadius::reduced;
    m.done();
    return o;
  }

  std::string material_name(const Value& v, const CaseConfig& cfg) {
    const std::string name = v.string();
    if (cfg.material_index(name) < 0) {
      std::string list;
      for (const auto& mat : cfg.materials) list += (list.empty() ? "" : ", ") + mat.name;
      v.fail("unknown material '" + name + "' (defined: " + list + ")");
    }
    return name;
  }

  InteractionConfig interaction(const Value& v, const CaseConfig& cfg) {
    const Map m = v.map();
    InteractionConfig it;
    const Value names = m.need("materials");
    const auto items = names.sequence();
    if (items.size() != 2) names.fail("expected two material names [a, b], got " + std::to_string(items.size()));
    it.a = material_name(items[0], cfg);
    it.b = material_name(items[1], cfg);
    const Value e = m.need("restitution");
    it.input.restitution = e.number();
    require(it.input.restitution > 0 && it.input.restitution <= 1.0, e, "must be in (0, 1], got " + e.node().Scalar());
    it.input.friction = non_negative(m.need("friction"));
    if (auto r = m.get("rolling_friction")) it.input.rolling_friction = non_negative(*r);
    if (auto w = m.get("cohesion_energy")) it.input.cohesion_energy = non_negative(*w);
    if (auto z = m.get("rolling_damping_ratio")) it.input.rolling_damping_ratio = non_negative(*z);
    if (auto b = m.get("bridge_range")) {
      it.input.bridge_range = non_negative(*b);
      require(it.input.bridge_range <= 1.0, *b, "must be in [0, 1] (rupture gap / R_eq), got " + b->node().Scalar());
      require(it.input.bridge_range == 0.0 || it.input.cohesion_energy > 0.0, *b,
              "a liquid bridge needs cohesion_energy > 0 (its force starts at the pull-off 1.5 pi R_min W)");
    }
    it.input.tangential_damping = m.boolean("tangential_damping", true);
    m.done();
    for (const auto& other : cfg.interactions)
      if ((other.a == it.a && other.b == it.b) || (other.a == it.b && other.b == it.a))
        names.fail("the pair (" + it.a + ", " + it.b + ") is defined twice");
    return it;
  }

  EffectsConfig effects(const Value& v) {
    const Map m = v.map();
    EffectsConfig e;
    if (auto a = m.get("air_drag")) e.air_drag = air_drag(*a);
    m.done();
    return e;
  }

  AirDragConfig air_drag(const Value& v) {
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

  GasFieldConfig gas_field(const Value& v) {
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

  // An x-y box {lo: [x, y], hi: [x, y]} (in 3-D it spans the whole depth); hi_value, if given, receives
  // the hi entry for later messages about the box.
  static BoxXY box_xy(const Value& v, std::optional<Value>* hi_value = nullptr) {
    const Map b = v.map();
    const auto xy = [](const Value& c) {
      const auto items = c.sequence();
      if (items.size() != 2) c.fail("expected 2 numbers [x, y] (the box spans the whole z range), got " + std::to_string(items.size()));
      return Vec3(items[0].number(), items[1].number(), 0.0);
    };
    const Vec3 lo = xy(b.need("lo"));
    const Value hv = b.need("hi");
    const Vec3 hi = xy(hv);
    b.done();
    check_box(hv, lo, hi, 2);
    if (hi_value) hi_value->emplace(hv);
    BoxXY box;
    box.lo = {lo.x(), lo.y()};
    box.hi = {hi.x(), hi.y()};
    return box;
  }

  DarcyFieldConfig darcy_field(const Map& m) {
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

  fs::path resolve(const std::string& file) const {
    const fs::path p(file);
    return (p.is_absolute() ? p : src_.base_dir() / p).lexically_normal();
  }

  WallConfig wall(const Value& v, const CaseConfig& cfg) {
    const std::size_t index = wall_values_.size();
    wall_values_.push_back(v);
    const Map m = v.map();
    WallConfig w;
    const Value type = m.need("type");
    w.source = type.choice({"plane", "box", "polyline", "polygon", "stl"});
    const auto only_in = [&](int d) {
      if (dim_ != d) type.fail("a '" + w.source + "' wall is for " + std::to_string(d) + "-D cases only");
    };
    w.wall.name = w.source + std::to_string(index);
    if (auto n = m.get("name")) w.wall.name = n->string();
    w.wall.material = cfg.material_index(material_name(m.need("material"), cfg));
    if (auto vel = m.get("velocity")) w.wall.velocity = vel->vec(dim_);
    if (auto r = m.get("remove_at")) w.wall.remove_at = non_negative(*r);
    // std::invalid_argument from the geometry builders becomes a message on the wall's key.
    const auto build = [&](const Value& at, auto&& make) {
      try {
        make();
      } catch (const std::invalid_argument& e) {
        at.fail(e.what());
      }
    };
    if (w.source == "plane") {
      const Vec3 point = m.need("point").vec(dim_);
      const Value nv = m.need("normal");
      Vec3 normal = nv.vec(dim_);
      if (normal.norm() == 0.0) nv.fail("the normal must not be the zero vector");
      normal.normalize();
      build(nv, [&] { w.wall.primitives.push_back(geometry::make_plane(point, normal)); });
    } else if (w.source == "box") {
      const Vec3 lo = m.need("lo").vec(dim_);
      const Value hv = m.need("hi");
      const Vec3 hi = hv.vec(dim_);
      check_box(hv, lo, hi, dim_);
      const bool inside = m.boolean("inside", true);
      build(hv, [&] { w.wall.primitives = geometry::make_box(lo, hi, inside, dim_); });
    } else if (w.source == "polyline") {
      only_in(2);
      const Value pv = m.need("points");
      const std::vector<Vec3> points = pv.vec_list(dim_);
      if (points.size() < 2) pv.fail("a polyline needs at least 2 points, got " + std::to_string(points.size()));
      const bool closed = m.boolean("closed", false);
      const std::size_t n = closed ? points.size() : points.size() - 1;
      for (std::size_t i = 0; i < n; ++i) {
        const Vec3& a = points[i];
        const Vec3& b = points[(i + 1) % points.size()];
        if ((b - a).norm() == 0.0) pv.fail("segment " + std::to_string(i) + " has zero length (repeated point)");
        build(pv, [&] { w.wall.primitives.push_back(geometry::make_segment(a, b)); });
      }
    } else if (w.source == "polygon") {
      only_in(3);
      const Value pv = m.need("vertices");
      const std::vector<Vec3> vertices = pv.vec_list(dim_);
      if (vertices.size() < 3) pv.fail("a polygon needs at least 3 vertices, got " + std::to_string(vertices.size()));
      build(pv, [&] { w.wall.primitives.push_back(geometry::make_polygon(vertices)); });
    } else {  // stl
      only_in(3);
      const Value fv = m.need("file");
      const std::string path = resolve(fv.string()).string();
      w.path = path;
      geometry::StlTransform tr;
      if (auto s = m.get("scale")) tr.scale = positive(*s);
      if (auto t = m.get("translate")) tr.translate = t->vec(dim_);
      try {
        w.wall.primitives = geometry::read_stl(path, tr);
      } catch (const std::exception& e) {
        const std::string msg = e.what();
        fv.fail(msg.find(path) == std::string::npos ? "'" + path + "': " + msg : msg);
      }
      if (w.wall.primitives.empty()) fv.fail("'" + path + "' holds no triangles");
    }
    m.done();
    return w;
  }

  // Region lo/hi of a generator, inside the domain on non-periodic axes.
  void region(const Map& block, ParticleBlockConfig& b, const CaseConfig& cfg) {
    const Value rv = block.need("region");
    const Map r = rv.map();
    b.region_lo = r.need("lo").vec(dim_);
    const Value hv = r.need("hi");
    b.region_hi = hv.vec(dim_);
    r.done();
    check_box(hv, b.region_lo, b.region_hi, dim_);
    const double tol = 1e-12 * (cfg.domain.hi - cfg.domain.lo).norm();
    for (int k = 0; k < used_axes(dim_); ++k)
      if (!cfg.domain.periodic[static_cast<std::size_t>(k)] &&
          (b.region_lo[k] < cfg.domain.lo[k] - tol || b.region_hi[k] > cfg.domain.hi[k] + tol))
        rv.fail(std::string("the region reaches outside the domain on ") + axis_name(k));
  }

  ParticleBlockConfig particle_block(const Value& v, const CaseConfig& cfg) {
    block_values_.push_back(v);
    const Map m = v.map();
    ParticleBlockConfig b;
    const Value type = m.need("type");
    b.kind = type.choice({"list", "lattice", "random_fill", "lammps_data"});
    b.material = material_name(m.need("material"), cfg);
    if (b.kind == "list") {
      const Value pv = m.need("positions");
      b.positions = pv.vec_list(dim_);
      if (b.positions.empty()) pv.fail("at least one position is required");
      if (auto vv = m.get("velocities")) {
        b.velocities = vv->vec_list(dim_);
        if (b.velocities.size() != b.positions.size())
          vv->fail("expected one velocity per position (" + std::to_string(b.positions.size()) + "), got " +
                   std::to_string(b.velocities.size()));
      }
      const auto radius = m.get("radius");
      const auto radii = m.get("radii");
      if (radius && radii) radii->fail("give either radius or radii, not both");
      if (!radius && !radii) src_.fail(join(m.path(), "radius"), v.node().Mark(), "missing required key (give radius or radii)");
      if (radius) {
        b.radius = positive(*radius);
        b.radii.assign(b.positions.size(), b.radius);
      } else {
        const auto items = radii->sequence();
        if (items.size() != b.positions.size())
          radii->fail("expected one radius per position (" + std::to_string(b.positions.size()) + "), got " +
                      std::to_string(items.size()));
        for (const auto& item : items) b.radii.push_back(positive(item));
        b.radius = *std::max_element(b.radii.begin(), b.radii.end());
      }
    } else if (b.kind == "lattice" || b.kind == "random_fill") {
      // Exactly one of `radius` and `radius_distribution` (then `radius` is the distribution's largest).
      const auto rv = m.get("radius");
      const auto dv = m.get("radius_distribution");
      if (rv && dv) dv->fail("give either 'radius' or 'radius_distribution', not both");
      if (!rv && !dv) m.need("radius");  // fails: missing required key
      if (rv) {
        b.radius = positive(*rv);
      } else {
        b.radius_distribution = radius_distribution(*dv);
        b.radius = b.radius_distribution.max;
      }
      region(m, b, cfg);
      if (b.kind == "lattice") {
        const Value sv = m.need("spacing");
        b.spacing = positive(sv);
        require(b.spacing >= 2.0 * b.radius, sv, "must be at least the " + std::string(dv ? "largest " : "") + "diameter " +
                std::to_string(2.0 * b.radius) + " (particles would overlap)");
        if (auto j = m.get("jitter")) b.jitter = non_negative(*j);
      } else {
        const Value cv = m.need("count");
        b.count = static_cast<std::size_t>(positive_long(cv));
        // Random sequential addition of equal particles jams at a solid fraction of about 0.547 (discs) or
        // 0.38 (spheres): a larger count can never be placed, and the attempts would run for ever. A size
        // distribution packs denser, so it is bounded by its smallest grains at the densest packing.
        const bool sized = b.radius_distribution.kind != "none";
        const double jam = sized ? (dim_ == 2 ? 0.9069 : 0.7405) : (dim_ == 2 ? 0.547 : 0.382);
        const double r = sized ? b.radius_distribution.min : b.radius;
        double space = 1;
        for (int k = 0; k < used_axes(dim_); ++k) space *= b.region_hi[k] - b.region_lo[k];
        const double each = dim_ == 2 ? M_PI * r * r : 4.0 / 3.0 * M_PI * std::pow(r, 3);
        const double most = std::min(5e7, std::floor(jam * space / each));
        if (static_cast<double>(b.count) > most)
          cv.fail("cannot place " + cv.node().Scalar() + " particles of " + (sized ? "smallest " : "") + "radius " +
                  std::to_string(r) + " m without overlap in the region: at most " +
                  std::to_string(static_cast<long long>(most)) +
                  (most >= 5e7 ? std::string(" (the limit of random_fill)")
                               : std::string(sized ? " (the densest packing, at " : " (random sequential addition jams at ") +
                                     "a solid fraction of " + (dim_ == 2 ? (sized ? "0.907" : "0.547") : (sized ? "0.741" : "0.382")) + ")") +
                  "; lower count or enlarge the region");
      }
      if (auto s = m.get("seed")) {
        const long long seed = s->integer();
        require(seed >= 0, *s, "must not be negative, got " + s->node().Scalar());
        b.seed = static_cast<std::uint64_t>(seed);
      }
      if (auto vel = m.get("velocity")) b.velocity = vel->vec(dim_);
    } else {  // lammps_data
      const Value fv = m.need("file");
      const fs::path path = resolve(fv.string());
      std::error_code ec;
      if (!fs::exists(path, ec)) fv.fail("cannot open '" + path.string() + "': no such file");
      if (!fs::is_regular_file(path, ec)) fv.fail("'" + path.string() + "' is not a regular file");
      b.path = path.string();
    }
    m.done();
    return b;
  }

  OutputConfig output(const Value& v) {
    const Map m = v.map();
    OutputConfig o;
    if (auto t = m.get("thermo_every")) o.thermo_every = positive_long(*t);
    if (auto s = m.get("snapshot_every")) o.snapshot_every = non_negative_long(*s);
    if (auto c = m.get("contacts")) {
      o.contacts = c->boolean();
      if (o.contacts && o.snapshot_every == 0) c->fail("the contact network is written with the snapshots: set output.snapshot_every > 0");
    }
    if (auto tv = m.get("track")) {
      const Map t = tv->map();
      if (auto ids = t.get("ids"))
        for (const auto& id : ids->sequence()) o.track_ids.push_back(non_negative_long(id));
      if (auto e = t.get("every")) o.track_every = positive_long(*e);
      t.done();
    }
    o.final_state = m.boolean("final_state", true);
    if (auto t = m.get("timed_from_step")) o.timed_from_step = non_negative_long(*t);
    if (auto c = m.get("checkpoint_every")) o.checkpoint_every = non_negative_long(*c);
    if (auto c = m.get("checkpoint_every_seconds")) o.checkpoint_every_seconds = non_negative(*c);
    if (auto c = m.get("checkpoint_wall_minutes")) o.checkpoint_wall_minutes = non_negative(*c);
    if (auto c = m.get("keep_checkpoints")) o.keep_checkpoints = positive_long(*c);
    m.done();
    return o;
  }

  // `sources:` (cases): a typed entry per source.
  SourceConfig source(const Value& v, std::size_t index, const CaseConfig& cfg) {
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

  // `radius_distribution: {kind: uniform, min, max}`, `{kind: lognormal, median, sigma, min, max}` or
  // `{kind: sieve, classes: [edges], mass_fractions: [...]}`.
  RadiusDistribution radius_distribution(const Value& v) {
    const Map m = v.map();
    RadiusDistribution d;
    d.kind = m.need("kind").choice({"uniform", "lognormal", "sieve"});
    if (d.kind == "sieve") {
      sieve_table(m, d);
      m.done();
      return d;
    }
    d.min = positive(m.need("min"));
    const Value maxv = m.need("max");
    d.max = positive(maxv);
    if (!(d.max > d.min)) maxv.fail("max must be greater than min");
    if (d.kind == "lognormal") {
      d.median = positive(m.need("median"));
      const Value sv = m.need("sigma");
      // sigma 0 is every particle at the median: the monodisperse end of a size-distribution effect.
      d.sigma = non_negative(sv);
      if (d.sigma == 0) {
        if (d.median < d.min || d.median > d.max) sv.fail("sigma 0 puts every radius at the median, which must lie in [min, max]");
      } else {
        // The truncation interval must hold a fair share of the distribution (draws resample outside it).
        const auto Phi = [](double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); };
        const double p = Phi(std::log(d.max / d.median) / d.sigma) - Phi(std::log(d.min / d.median) / d.sigma);
        if (!(p >= 1e-3))
          maxv.fail("[min, max] holds only " + std::to_string(p) + " of the lognormal's probability (at least 0.001 needed)");
      }
    }
    m.done();
    return d;
  }

  // A sieve analysis: K + 1 class edges (radii, m, strictly increasing) and K mass fractions (>= 0, sum 1
  // within 1e-6); min and max are the outer edges of the classes that hold mass (they size dt and the cutoff).
  void sieve_table(const Map& m, RadiusDistribution& d) {
    for (const char* key : {"min", "max", "median", "sigma"})
      if (auto extra = m.get(key)) extra->fail("a sieve distribution takes its range from 'classes'; remove this key");
    const Value cv = m.need("classes");
    const Value fv = m.need("mass_fractions");
    const auto edges = cv.sequence();
    const auto fractions = fv.sequence();
    if (edges.size() < 2) cv.fail("expected at least 2 class edges (radii, increasing), got " + std::to_string(edges.size()));
    if (fractions.size() + 1 != edges.size())
      fv.fail("expected one mass fraction per class: " + std::to_string(edges.size() - 1) + " for " + std::to_string(edges.size()) +
              " class edges, got " + std::to_string(fractions.size()));
    for (std::size_t k = 0; k < edges.size(); ++k) {
      d.classes.push_back(positive(edges[k]));
      if (k > 0 && !(d.classes[k] > d.classes[k - 1]))
        edges[k].fail("class edges must increase: " + std::to_string(d.classes[k]) + " after " + std::to_string(d.classes[k - 1]));
    }
    double sum = 0;
    for (const auto& f : fractions) {
      d.mass_fractions.push_back(non_negative(f));
      sum += d.mass_fractions.back();
    }
    if (!(std::abs(sum - 1.0) <= 1e-6)) {
      char buf[64];
      std::snprintf(buf, sizeof buf, "%.9g", sum);
      fv.fail(std::string("mass fractions must sum to 1 (within 1e-6), they sum to ") + buf);
    }
    std::size_t first = 0, last = d.mass_fractions.size() - 1;
    while (d.mass_fractions[first] == 0.0) ++first;
    while (d.mass_fractions[last] == 0.0) --last;
    d.min = d.classes[first];
    d.max = d.classes[last + 1];
  }

  void line_source(const Map& m, const Value& v, SourceConfig& s) {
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
  Vec3 slot_point(const Value& v) {
    if (dim_ == 2) return v.vec(2);
    const auto items = v.sequence();
    if (items.size() != 2) v.fail("in 3-D give the slot end as [x, y]; its z-extent is 'depth'");
    return Vec3(items[0].number(), items[1].number(), 0.0);
  }

  void slot_source(const Map& m, const Value& v, SourceConfig& s, const CaseConfig& cfg) {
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

  // `probes:` (cases): a map of probe kinds.
  // A plain name (letters, digits, '_', starting with a letter or '_'): used in output names.
  static std::string plain_name(const Value& where, const std::string& name) {
    bool ok = !name.empty() && (std::isalpha(static_cast<unsigned char>(name[0])) || name[0] == '_');
    for (char ch : name) ok = ok && (std::isalnum(static_cast<unsigned char>(ch)) || ch == '_');
    if (!ok) where.fail("'" + name + "' is not a plain name (letters, digits and '_', not starting with a digit)");
    return name;
  }
  // A pair [a, b] with b > a.
  static std::array<double, 2> range2(const Value& r, const std::string& what) {
    const auto items = r.sequence();
    if (items.size() != 2) r.fail("expected [" + what + "_min, " + what + "_max], got " + std::to_string(items.size()) + " numbers");
    const std::array<double, 2> out{items[0].number(), items[1].number()};
    require(out[1] > out[0], r, what + "_max must exceed " + what + "_min");
    return out;
  }
  static std::string known_list(const std::vector<std::string>& names) {
    std::string s;
    for (const auto& n : names) s += (s.empty() ? "" : ", ") + n;
    return s.empty() ? "none defined" : "defined: " + s;
  }

  std::vector<RegionConfig> regions(const Value& v, const CaseConfig& cfg) {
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

  FillingConfig filling(const Value& v, const ProbesConfig& p) {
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

  FlowFrontConfig flow_front(const Value& v, const ProbesConfig& p, const CaseConfig& cfg) {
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

  ProbesConfig probes(const Value& v, const CaseConfig& cfg) {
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

  void pile(const Map& m, ProbesConfig& p) {
    if (auto pv = m.get("pile")) {
      const Map q = pv->map();
      PileProbeConfig& c = p.pile;
      c.enabled = true;
      const Value bv = q.need("box");
      const Map b = bv.map();
      c.box_lo = b.need("lo").vec(dim_);
      const Value hv = b.need("hi");
      c.box_hi = hv.vec(dim_);
      b.done();
      check_box(hv, c.box_lo, c.box_hi, dim_);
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
  StopConfig stop(const Value& v, const CaseConfig& cfg, bool probes_ok) {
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

  void after_event(const Map& m, StopConfig& s, const CaseConfig& cfg, bool probes_ok) {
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

  void at_rest(const Map& m, StopConfig& s) {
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

  // Every pair of materials that can meet needs an interaction: particle-particle for all
  // particle materials, particle-wall for each particle material with each wall material.
  void check_pairs(const CaseConfig& cfg, const std::optional<Value>& inter, const Map& root) const {
    std::vector<std::string> particle_mats, wall_mats;
    const auto add = [](std::vector<std::string>& list, const std::string& name) {
      if (std::find(list.begin(), list.end(), name) == list.end()) list.push_back(name);
    };
    for (const auto& b : cfg.particles) add(particle_mats, b.material);
    for (const auto& w : cfg.walls) add(wall_mats, cfg.materials[static_cast<std::size_t>(w.wall.material)].name);
    const auto missing = [&](const std::string& a, const std::string& b, const std::string& what) {
      const std::string reason = "no interaction for the pair (" + a + ", " + b + "): " + what + " can meet";
      if (inter) inter->fail(reason);
      src_.fail(join(root.path(), "interactions"), YAML::Mark::null_mark(), "missing required key: " + reason);
    };
    for (std::size_t i = 0; i < particle_mats.size(); ++i)
      for (std::size_t j = i; j < particle_mats.size(); ++j)
        if (!cfg.interaction(particle_mats[i], particle_mats[j]))
          missing(particle_mats[i], particle_mats[j], "particles of these materials");
    for (const auto& p : particle_mats)
      for (const auto& w : wall_mats)
        if (!cfg.interaction(p, w)) missing(p, w, "particles of '" + p + "' and walls of '" + w + "'");
  }

  // Explicit particles must lie inside the domain (non-periodic axes) and must not overlap.
  void check_list_particles(const CaseConfig& cfg) const {
    struct Item {
      Vec3 x;
      double r;
      std::size_t block, index;
    };
    std::vector<Item> items;
    for (std::size_t bi = 0; bi < cfg.particles.size(); ++bi) {
      const auto& b = cfg.particles[bi];
      if (b.kind != "list") continue;
      for (std::size_t i = 0; i < b.positions.size(); ++i) items.push_back({b.positions[i], b.radii[i], bi, i});
    }
    const auto name = [&](const Item& it) {
      return join(block_values_[it.block].path(), "positions." + std::to_string(it.index));
    };
    const auto position_value = [&](const Item& it) {
      const YAML::Node positions = block_values_[it.block].node()["positions"];
      return Value(&src_, positions[it.index], name(it));
    };
    for (const auto& it : items)
      for (int k = 0; k < used_axes(dim_); ++k) {
        if (cfg.domain.periodic[static_cast<std::size_t>(k)]) continue;
        if (it.x[k] - it.r < cfg.domain.lo[k] || it.x[k] + it.r > cfg.domain.hi[k])
          position_value(it).fail(std::string("the particle (radius ") + std::to_string(it.r) + ") reaches outside the domain on " +
                                  axis_name(k));
      }
    // Sweep along x so that only particles whose x-extents overlap are compared.
    std::sort(items.begin(), items.end(), [](const Item& a, const Item& b) { return a.x.x() - a.r < b.x.x() - b.r; });
    for (std::size_t i = 0; i < items.size(); ++i)
      for (std::size_t j = i + 1; j < items.size() && items[j].x.x() - items[j].r < items[i].x.x() + items[i].r; ++j) {
        const double reach = items[i].r + items[j].r;
        // Touching (distance equal to the sum of radii, up to rounding) is allowed.
        if ((items[i].x - items[j].x).norm() < reach * (1.0 - 1e-12)) {
          const Item& a = (items[i].block < items[j].block || (items[i].block == items[j].block && items[i].index < items[j].index))
                              ? items[i]
                              : items[j];
          const Item& b = &a == &items[i] ? items[j] : items[i];
          position_value(b).fail("overlaps " + name(a) + " (distance " + std::to_string((a.x - b.x).norm()) +
                                 " < sum of radii " + std::to_string(reach) + ")");
        }
      }
  }
};

// Put each override into the tree: map keys (created when missing) or sequence indices.
void apply_override(YAML::Node& root, const Override& o, Source& src) {
  const std::string assignment = o.path + "=" + o.value;
  const auto bad = [&](const std::string& reason) {
    src.record_message(src.name() + ": --set " + assignment + ": " + reason, -1);
    throw checked::Skip{};
  };
  std::vector<std::string> segments;
  std::stringstream ss(o.path);
  for (std::string seg; std::getline(ss, seg, '.');) {
    if (seg.empty()) bad("empty path segment");
    segments.push_back(seg);
  }
  if (segments.empty() || o.path.back() == '.') bad("empty key path segment");
  YAML::Node value;
  try {
    value = YAML::Load(o.value);
  } catch (const YAML::Exception& e) {
    bad("the value is not valid YAML: " + e.msg);
  }
  // Messages about anything at or below the first node this override made name the --set, not a line.
  bool recorded = false;
  const auto record = [&](const std::string& p) {
    if (!recorded) src.created_by_override(p, assignment);
    recorded = true;
  };
  YAML::Node cur;
  cur.reset(root);  // reset, not assignment: assigning a yaml-cpp node overwrites what it refers to
  std::string path;
  for (std::size_t i = 0; i < segments.size(); ++i) {
    const std::string& seg = segments[i];
    const bool last = i + 1 == segments.size();
    YAML::Node next;
    if (cur.IsSequence() && seg == "+") {
      // "walls.+={...}" appends: an effect can add a wall or an interaction without knowing how many exist.
      if (!last) bad("'+' (append) must be the last segment of the path");
      path = join(path, std::to_string(cur.size()));
      record(path);
      cur.push_back(value);
      return;
    }
    if (cur.IsSequence()) {
      std::size_t idx = 0;
      const auto [end, ec] = std::from_chars(seg.data(), seg.data() + seg.size(), idx);
      if (ec != std::errc() || end != seg.data() + seg.size()) bad("'" + path + "' is a sequence: expected an index, got '" + seg + "'");
      if (idx >= cur.size()) bad("index " + seg + " is out of range ('" + path + "' has " + std::to_string(cur.size()) + " entries)");
      path = join(path, std::to_string(idx));
      if (last) {
        record(path);
        cur[idx] = value;
        return;
      }
      next.reset(cur[idx]);
    } else {
      if (cur.IsScalar()) bad("'" + path + "' is a value, not a map");
      if (!cur.IsMap()) cur = YAML::Node(YAML::NodeType::Map);  // an empty section ("neighbor:") becomes a map
      path = join(path, seg);
      if (last && value.IsNull()) {
        // "key=~" removes the key (an effect replacing `radius` by `radius_distribution`).
        if (!cur[seg].IsDefined()) bad("'" + path + "' is not in the case: nothing to remove");
        cur.remove(seg);
        return;
      }
      if (last) {
        record(path);
        cur[seg] = value;
        return;
      }
      if (!cur[seg].IsDefined() || cur[seg].IsNull()) {
        record(path);
        cur[seg] = YAML::Node(YAML::NodeType::Map);
      }
      next.reset(cur[seg]);
    }
    cur.reset(next);
  }
}

// Rewrite file paths as absolute, so the resolved text reads the same from anywhere.
void absolutise_paths(YAML::Node& root, const CaseConfig& cfg) {
  for (std::size_t i = 0; i < cfg.walls.size(); ++i)
    if (cfg.walls[i].source == "stl") {
      YAML::Node w = root["walls"][i];
      w["file"] = cfg.walls[i].path;
    }
  for (std::size_t i = 0; i < cfg.particles.size(); ++i)
    if (cfg.particles[i].kind == "lammps_data") {
      YAML::Node b = root["particles"][i];
      b["file"] = cfg.particles[i].path;
    }
}

CaseConfig parse_tree(YAML::Node root, Source& src, const std::vector<Override>& overrides) {
  for (const auto& o : overrides) src.attempt([&] { apply_override(root, o, src); });
  Parser parser(src);
  CaseConfig cfg;
  src.attempt([&] { cfg = parser.parse(root); });
  src.finish();  // throws every mistake found
  absolutise_paths(root, cfg);
  YAML::Emitter out;
  out << root;
  cfg.text = std::string(out.c_str()) + "\n";
  return cfg;
}

CaseConfig parse_with(const std::string& file, const std::function<YAML::Node()>& load, const std::vector<Override>& overrides) {
  std::error_code ec;
  const fs::path parent = fs::path(file).parent_path();
  Source src(file, fs::absolute(parent.empty() ? fs::path(".") : parent, ec).lexically_normal());
  YAML::Node root;
  try {
    root = load();
  } catch (const YAML::BadFile&) {
    throw ConfigError(file + ": cannot open the case file");
  } catch (const YAML::ParserException& e) {
    throw ConfigError(file + " (line " + std::to_string(e.mark.line + 1) + "): YAML syntax error: " + e.msg);
  }
  return parse_tree(root, src, overrides);
}

}  // namespace

CaseConfig load_case(const std::string& path, const std::vector<Override>& overrides) {
  return parse_with(path, [&] { return YAML::LoadFile(path); }, overrides);
}

CaseConfig parse_case(const std::string& yaml_text, const std::string& name, const std::vector<Override>& overrides) {
  return parse_with(name, [&] { return YAML::Load(yaml_text); }, overrides);
}

Override parse_override(const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0)
    throw ConfigError("--set " + assignment + ": expected KEY.PATH=VALUE (e.g. time.end=0.5)");
  return Override{assignment.substr(0, eq), assignment.substr(eq + 1)};
}

std::vector<Override> parse_overrides(const std::vector<std::string>& assignments) {
  std::vector<Override> out;
  for (const auto& a : assignments) out.push_back(parse_override(a));
  return out;
}

}  // namespace sandshot::io
