// The case-file reader: the file as a whole, the --set overrides, the core sections (domain, time,
// materials, contact, interactions, neighbor, balance, output) and the checks across sections. Each
// module's own keys are read in config_<module>.cpp (config_parser.hpp); every key is documented in
// cases/README.md. The checked reader (io/checked_yaml.hpp) reports every mistake of the file at once.
#include "config_parser.hpp"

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

}  // namespace sandshot::io

namespace sandshot::io::case_reader {

int used_axes(int dimension) { return dimension == 2 ? 2 : 3; }
const char* axis_name(int k) { return k == 0 ? "x" : k == 1 ? "y" : "z"; }

void check_box(const Value& hi_value, const Vec3& lo, const Vec3& hi, int dimension) {
  for (int k = 0; k < used_axes(dimension); ++k)
    if (!(hi[k] > lo[k]))
      hi_value.fail(std::string("hi must be greater than lo on ") + axis_name(k) + " (lo " + std::to_string(lo[k]) + ", hi " +
                    std::to_string(hi[k]) + ")");
}

std::pair<Vec3, Vec3> read_box(const Value& v, int dimension) {
  const Map m = v.map();
  const Vec3 lo = m.need("lo").vec(dimension);
  const Value hv = m.need("hi");
  const Vec3 hi = hv.vec(dimension);
  m.done();
  check_box(hv, lo, hi, dimension);
  return {lo, hi};
}

// Each section, and each entry of a list or of named entries, is read on its own: a mistake abandons
// that entry only, so that one run reports every mistake of the file (File::finish). Sections that are
// checked against others (walls, particles, sources... against the domain and the materials) are read
// only when those parsed; the checks across sections run only on a case without other errors, as their
// inputs may be missing otherwise.
CaseConfig CaseParser::parse(const YAML::Node& root_node) {
  CaseConfig cfg;
  cfg.file = src_.name();
  if (!root_node.IsMap()) {
    src_.record_message(src_.name() + ": the case file must be a YAML map of sections, got " + describe(root_node));
    return cfg;
  }
  const Map root = src_.root(root_node).map();
  const bool base_ok = base_sections(root, cfg);
  tuning_sections(root, cfg);
  std::optional<Value> inter;
  if (base_ok) {
    dependent_sections(root, cfg, inter);
  } else {
    for (const char* key : {"walls", "particles", "interactions", "sources", "probes", "stop"}) root.get(key);
  }
  root.done();
  if (!src_.failed()) {
    src_.attempt([&] { check_pairs(cfg, inter, root); });
    src_.attempt([&] { check_list_particles(cfg); });
  }
  return cfg;
}

// The sections every other is checked against (dimension, domain, materials; true when they parsed) and
// the other top-level values.
bool CaseParser::base_sections(const Map& root, CaseConfig& cfg) {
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
  return base_ok;
}

// The sections that depend on no other: neighbor and balance key by key, output, effects.
void CaseParser::tuning_sections(const Map& root, CaseConfig& cfg) {
  const auto section = [&](auto&& read) { return src_.attempt(read); };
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
}

// The sections checked against the base ones, each entry of a list on its own.
void CaseParser::dependent_sections(const Map& root, CaseConfig& cfg, std::optional<Value>& inter) {
  const auto section = [&](auto&& read) { return src_.attempt(read); };
  const auto each = [&](const char* key, auto&& read) {
    section([&] {
      if (auto v = root.get(key)) {
        const auto items = v->sequence();
        for (std::size_t i = 0; i < items.size(); ++i) section([&] { read(items[i], i); });
      }
    });
  };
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
}

DomainConfig CaseParser::domain(const Value& v) {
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

TimeConfig CaseParser::time(const Value& v) {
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

std::vector<MaterialConfig> CaseParser::materials(const Value& v) {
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

contact::ModelOptions CaseParser::model(const Value& v) {
  const Map m = v.map();
  contact::ModelOptions o;
  // A preset sets every model-form option at once; keys given beside it override its values.
  if (auto pr = m.get("preset")) {
    contact_preset_ = pr->choice(contact::model_preset_names());
    o = contact::model_preset(contact_preset_);
  }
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

std::string CaseParser::material_name(const Value& v, const CaseConfig& cfg) {
  const std::string name = v.string();
  if (cfg.material_index(name) < 0) {
    std::string list;
    for (const auto& mat : cfg.materials) list += (list.empty() ? "" : ", ") + mat.name;
    v.fail("unknown material '" + name + "' (defined: " + list + ")");
  }
  return name;
}

InteractionConfig CaseParser::interaction(const Value& v, const CaseConfig& cfg) {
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

// An x-y box {lo: [x, y], hi: [x, y]} (in 3-D it spans the whole depth); hi_value, if given, receives
// the hi entry for later messages about the box.
BoxXY CaseParser::box_xy(const Value& v, std::optional<Value>* hi_value) {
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

fs::path CaseParser::resolve(const std::string& file) const {
  const fs::path p(file);
  return (p.is_absolute() ? p : src_.base_dir() / p).lexically_normal();
}

OutputConfig CaseParser::output(const Value& v) {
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

// `probes:` (cases): a map of probe kinds.
// A plain name (letters, digits, '_', starting with a letter or '_'): used in output names.
std::string CaseParser::plain_name(const Value& where, const std::string& name) {
  bool ok = !name.empty() && (std::isalpha(static_cast<unsigned char>(name[0])) || name[0] == '_');
  for (char ch : name) ok = ok && (std::isalnum(static_cast<unsigned char>(ch)) || ch == '_');
  if (!ok) where.fail("'" + name + "' is not a plain name (letters, digits and '_', not starting with a digit)");
  return name;
}

// A pair [a, b] with b > a.
std::array<double, 2> CaseParser::range2(const Value& r, const std::string& what) {
  const auto items = r.sequence();
  if (items.size() != 2) r.fail("expected [" + what + "_min, " + what + "_max], got " + std::to_string(items.size()) + " numbers");
  const std::array<double, 2> out{items[0].number(), items[1].number()};
  require(out[1] > out[0], r, what + "_max must exceed " + what + "_min");
  return out;
}

std::string CaseParser::known_list(const std::vector<std::string>& names) {
  std::string s;
  for (const auto& n : names) s += (s.empty() ? "" : ", ") + n;
  return s.empty() ? "none defined" : "defined: " + s;
}

// Every pair of materials that can meet needs an interaction: particle-particle for all
// particle materials, particle-wall for each particle material with each wall material.
void CaseParser::check_pairs(const CaseConfig& cfg, const std::optional<Value>& inter, const Map& root) const {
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
void CaseParser::check_list_particles(const CaseConfig& cfg) const {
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

}  // namespace sandshot::io::case_reader

namespace sandshot::io {

namespace {

using case_reader::CaseParser;
using checked::join;
using Source = checked::File;
namespace fs = std::filesystem;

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
  CaseParser parser(src);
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
