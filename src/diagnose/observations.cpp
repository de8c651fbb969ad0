#include <sandshot/diagnose/observations.hpp>
#include <sandshot/io/checked_yaml.hpp>
#include <sandshot/io/config.hpp>

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>
#include <stdexcept>

namespace sandshot::diagnose {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

[[noreturn]] void fail(const std::string& file, const std::string& key, const std::string& why) {
  throw std::runtime_error(file + ": " + key + ": " + why);
}

double number(const YAML::Node& n, const std::string& file, const std::string& key) {
  if (n.IsNull()) return kNaN;
  if (!n.IsScalar()) fail(file, key, "expected a number");
  const std::string& s = n.Scalar();
  if (s == "null" || s == "~") return kNaN;
  double v = 0;
  try {
    v = n.as<double>();
  } catch (const YAML::Exception&) {
    fail(file, key, "expected a number, got '" + s + "'");
  }
  // NaN and inf are written null (a missing value); a literal .nan or .inf is a mistake.
  if (!std::isfinite(v)) fail(file, key, "expected a finite number or null, got '" + s + "'");
  return v;
}

// A scalar as text, or an error naming the file and the key (never yaml-cpp's bare "bad conversion").
std::string text(const YAML::Node& n, const std::string& file, const std::string& key) {
  if (!n.IsScalar())
    fail(file, key,
         std::string("expected a text value, got ") + (n.IsSequence() ? "a sequence"
                                                       : n.IsMap()    ? "a map"
                                                                      : "nothing"));
  return n.Scalar();
}

std::vector<double> numbers(const YAML::Node& n, const std::string& file, const std::string& key) {
  if (!n.IsSequence()) fail(file, key, "expected a sequence of numbers");
  std::vector<double> v;
  for (std::size_t i = 0; i < n.size(); ++i) v.push_back(number(n[i], file, key + "[" + std::to_string(i) + "]"));
  return v;
}

std::string fmt(double v) {
  if (!std::isfinite(v)) return "null";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

std::string quoted(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}
}  // namespace

const char* kind_name(Kind k) {
  switch (k) {
    case Kind::scalar: return "scalar";
    case Kind::profile: return "profile";
    case Kind::series: return "series";
  }
  return "?";
}

const Observation* Observations::find(const std::string& name) const {
  for (const auto& o : items)
    if (o.name == name) return &o;
  return nullptr;
}

namespace {

using io::checked::Map;
using io::checked::Value;

// A number or null (a value not observed: NaN); .nan and .inf are mistakes.
double nullable_number(const Value& v) {
  if (v.is_null() || (v.is_scalar() && (v.node().Scalar() == "null" || v.node().Scalar() == "~"))) return kNaN;
  return v.number();
}

// A number (or null) for every coordinate, or one for all of them.
std::vector<double> nullable_numbers(const Value& v) {
  std::vector<double> out;
  for (const auto& item : v.sequence()) out.push_back(nullable_number(item));
  return out;
}


Observation observation(const std::string& name, const Value& v) {
  Observation o;
  o.name = name;
  if (!v.node().IsMap()) v.fail("expected a map with value, unit and uncertainty");
  const Map m = v.map();
  // Every key is asked for before any check, so that a misspelt key is named rather than only the
  // required one it leaves missing.
  const auto value = m.get_nullable("value");
  const auto uncertainty = m.get_nullable("uncertainty");
  const auto unit = m.get("unit");
  const auto x = m.get("x");
  const auto t = m.get("t");
  const auto observable = m.get("observable"), region = m.get("region"), case_file = m.get("case");
  const auto source = m.get("source"), note = m.get("note"), realizations = m.get("realizations");
  const auto set = m.get("set"), present = m.get("present");
  m.get("uncertainty_basis");  // free text
  m.done();
  if (!value) v.file().fail(io::checked::join(v.path(), "value"), v.node().Mark(), "missing required key");
  if (!unit) v.file().fail(io::checked::join(v.path(), "unit"), v.node().Mark(), "missing required key");
  if (!uncertainty)
    v.file().fail(io::checked::join(v.path(), "uncertainty"), v.node().Mark(), "missing required key (one standard uncertainty, same unit)");
  if (x && t) v.fail("give x (a profile) or t (a series), not both");
  o.unit = unit->string();
  o.observable = observable ? observable->string() : name;
  o.region = region ? region->string() : name;
  if (case_file) o.case_file = case_file->string();
  if (source) o.note = source->string();
  if (note) o.note = note->string();
  if (const auto& r = realizations) {
    const double n = r->number();
    if (!(n >= 1) || n != std::floor(n) || n > 1e6)
      r->fail("must be a whole number >= 1 (how many independent shots or runs the value averages)");
    o.realizations = static_cast<int>(n);
  }
  if (const auto& s = set) {
    if (!s->is_sequence()) s->fail("expected a sequence of key=value case overrides");
    for (const auto& item : s->sequence()) o.set.push_back(io::checked::assignment(item));
  }
  if (x || t) {
    o.kind = x ? Kind::profile : Kind::series;
    o.coordinates = nullable_numbers(x ? *x : *t);
    o.values = nullable_numbers(*value);
    if (o.values.size() != o.coordinates.size())
      value->fail("has " + std::to_string(o.values.size()) + " entries, the coordinates " + std::to_string(o.coordinates.size()));
    if (uncertainty->is_sequence()) {
      o.uncertainties = nullable_numbers(*uncertainty);
      if (o.uncertainties.size() != o.values.size()) uncertainty->fail("length differs from value");
    } else {
      o.uncertainties.assign(o.values.size(), nullable_number(*uncertainty));
    }
  } else {
    o.values = {nullable_number(*value)};
    o.uncertainties = {nullable_number(*uncertainty)};
  }
  for (std::size_t i = 0; i < o.values.size(); ++i)
    if (std::isfinite(o.values[i]) && !(o.uncertainties[i] > 0))
      uncertainty->fail("must be > 0 (a zero uncertainty makes every gap infinitely significant)");
  if (const auto& pv = present) {
    const auto p = pv->is_sequence() ? nullable_numbers(*pv) : std::vector<double>(o.values.size(), nullable_number(*pv));
    if (p.size() != o.values.size()) pv->fail("length differs from value");
    for (std::size_t i = 0; i < p.size(); ++i) {
      if (!(p[i] >= 0) || p[i] != std::floor(p[i]) || p[i] > o.realizations)
        pv->fail("each entry must be a whole number from 0 to realizations (" + std::to_string(o.realizations) + ")");
      if ((p[i] > 0) != std::isfinite(o.values[i]))
        pv->fail("entry " + std::to_string(i) + " is " + fmt(p[i]) + " but the value is " + fmt(o.values[i]) +
                 " (a value needs present > 0, a null present 0)");
      o.present.push_back(static_cast<int>(p[i]));
    }
  }
  return o;
}
}  // namespace

// Read through the checked reader (io/checked_yaml.hpp): every mistake of the file is reported at once,
// each with its key and line; an observable with a mistake reports its first.
Observations load_observations(const std::string& path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw io::ConfigError(path + ": cannot open the observations file");
  } catch (const YAML::ParserException& e) {
    throw io::ConfigError(path + " (line " + std::to_string(e.mark.line + 1) + "): not valid YAML: " + e.msg);
  }
  Observations obs;
  obs.file = path;
  io::checked::File file(path);
  file.attempt([&] {
    if (!root.IsMap()) file.fail("", root.Mark(), "expected a map with 'format' and 'observables'");
    const Map top = file.root(root).map();
    const auto format = top.get_nullable("format");
    if (!format || !format->is_scalar() || format->node().Scalar() != "sandshot-observations/1")
      file.record("format", format ? format->node().Mark() : root.Mark(), "must be 'sandshot-observations/1'");
    file.attempt([&] {
      if (auto s = top.get("source")) obs.source = s->string();
    });
    file.attempt([&] {
      if (auto s = top.get("case")) obs.case_file = s->string();
    });
    file.attempt([&] {  // how synthetic data were made: kept as text, never read
      if (auto p = top.get("provenance"); p && p->node().IsMap())
        for (const auto& [k, v] : p->map().entries()) obs.provenance[k] = YAML::Dump(v.node());
    });
    top.get("findings");  // free notes
    file.attempt([&] {
      const auto items = top.get("observables");
      if (!items || !items->node().IsMap() || items->node().size() == 0)
        file.fail("observables", items ? items->node().Mark() : root.Mark(), "expected a non-empty map of named observables");
      for (const auto& entry : items->map().entries()) {
        const std::string name = entry.first;
        const Value v = entry.second;
        file.attempt([&] { obs.items.push_back(observation(name, v)); });
      }
    });
    top.done();
  });
  file.finish();
  return obs;
}

void write_observations(const std::string& path, const Observations& obs, const std::string& header_comment) {
  std::ostringstream s;
  std::istringstream hc(header_comment);
  for (std::string line; std::getline(hc, line);) s << "# " << line << "\n";
  s << "format: sandshot-observations/1\n";
  s << "source: " << quoted(obs.source) << "\n";
  if (!obs.case_file.empty()) s << "case: " << quoted(obs.case_file) << "\n";
  if (!obs.provenance.empty()) {
    s << "provenance:   # how these data were made (never read by `sandshot diagnose`)\n";
    for (const auto& [k, v] : obs.provenance) s << "  " << k << ": " << quoted(v) << "\n";
  }
  s << "observables:\n";
  const auto list = [](const std::vector<double>& v) {
    std::string out = "[";
    for (std::size_t i = 0; i < v.size(); ++i) out += (i ? ", " : "") + fmt(v[i]);
    return out + "]";
  };
  for (const auto& o : obs.items) {
    s << "  " << o.name << ":\n";
    if (o.observable != o.name) s << "    observable: " << o.observable << "\n";
    s << "    unit: " << quoted(o.unit) << "\n";
    if (o.region != o.name) s << "    region: " << quoted(o.region) << "\n";
    if (o.kind == Kind::scalar) {
      s << "    value: " << fmt(o.values[0]) << "\n    uncertainty: " << fmt(o.uncertainties[0]) << "\n";
    } else {
      s << "    " << (o.kind == Kind::profile ? "x" : "t") << ": " << list(o.coordinates) << "\n";
      s << "    value: " << list(o.values) << "\n    uncertainty: " << list(o.uncertainties) << "\n";
    }
    if (o.realizations != 1) s << "    realizations: " << o.realizations << "\n";
    if (!o.present.empty()) {
      std::vector<double> p(o.present.begin(), o.present.end());
      s << "    present: " << (o.kind == Kind::scalar ? fmt(p[0]) : list(p)) << "\n";
    }
    if (!o.case_file.empty()) s << "    case: " << quoted(o.case_file) << "\n";
    if (!o.note.empty()) s << "    note: " << quoted(o.note) << "\n";
    if (!o.set.empty()) {
      s << "    set: [";
      for (std::size_t i = 0; i < o.set.size(); ++i) s << (i ? ", " : "") << quoted(o.set[i]);
      s << "]\n";
    }
  }
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp);
    if (!f) throw std::runtime_error(path + ": cannot write the observations file");
    f << s.str();
    if (!f) throw std::runtime_error(path + ": write failed");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) throw std::runtime_error(path + ": cannot rename " + tmp);
}

RunObservables read_observables_json(const std::string& path) {
  YAML::Node root;  // JSON is YAML 1.2 flow style: yaml-cpp reads observables.json directly
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw std::runtime_error(path + ": cannot open (did the run finish?)");
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(path + ": not valid JSON: " + e.msg);
  }
  RunObservables out;
  if (!root.IsMap()) throw std::runtime_error(path + ": expected a JSON object");
  for (const auto& kv : root) {
    const std::string name = text(kv.first, path, "(a key)");
    const YAML::Node& m = kv.second;
    if (!m.IsMap() || !m["value"]) continue;  // e.g. a "case" or "run" record
    Simulated s;
    if (m["unit"]) s.unit = text(m["unit"], path, name + ".unit");
    if (m["x"] || m["t"]) {
      s.kind = m["x"] ? Kind::profile : Kind::series;
      s.coordinates = numbers(m["x"] ? m["x"] : m["t"], path, name + (m["x"] ? ".x" : ".t"));
      s.values = numbers(m["value"], path, name + ".value");
      if (s.values.size() != s.coordinates.size()) throw std::runtime_error(path + ": " + name + ": value/coordinate lengths differ");
    } else if (m["value"].IsSequence()) {
      continue;  // not a format we compare
    } else {
      s.values = {number(m["value"], path, name + ".value")};
    }
    out[name] = std::move(s);
  }
  return out;
}

std::vector<Component> components(const Observations& obs, double window_width) {
  std::vector<Component> out;
  const auto window_of = [&](double t) {
    const double lo = std::floor(t / window_width) * window_width;
    char buf[64];
    std::snprintf(buf, sizeof buf, "t=%.2f-%.2f s", lo, lo + window_width);
    return std::string(buf);
  };
  for (const auto& o : obs.items) {
    for (std::size_t i = 0; i < o.values.size(); ++i) {
      // A null value is an observation that was not made, unless `present` says it was made and the
      // outcome was absent (a count of 0).
      if (!std::isfinite(o.values[i]) && o.present.empty()) continue;
      Component c;
      c.observation = o.name;
      c.observable = o.observable;
      c.kind = o.kind;
      c.value = o.values[i];
      c.uncertainty = o.uncertainties[i];
      c.realizations = o.realizations;
      c.present = o.present.empty() ? o.realizations : o.present[i];
      c.unit = o.unit;
      c.region = o.region;
      c.label = o.name;
      c.window = "end";
      if (o.kind != Kind::scalar) {
        c.coordinate = o.coordinates[i];
        char buf[64];
        std::snprintf(buf, sizeof buf, "@%s=%.4g", o.kind == Kind::profile ? "x" : "t", c.coordinate);
        c.label += buf;
      }
      if (o.kind == Kind::series) c.window = window_of(c.coordinate);
      else if (o.kind == Kind::scalar && o.unit == "s" && std::isfinite(c.value)) c.window = window_of(c.value);
      out.push_back(std::move(c));
    }
  }
  return out;
}

double interpolate(const std::vector<double>& x, const std::vector<double>& y, double at) {
  if (x.empty() || at < x.front() - 1e-12 * std::abs(x.front()) || at > x.back() + 1e-12 * std::abs(x.back())) return kNaN;
  const auto it = std::lower_bound(x.begin(), x.end(), at - 1e-12 * std::max(1.0, std::abs(at)));
  const std::size_t j = static_cast<std::size_t>(it - x.begin());
  if (j < x.size() && std::abs(x[j] - at) <= 1e-12 * std::max(1.0, std::abs(at))) return y[j];
  if (j == 0 || j >= x.size()) return kNaN;
  const double w = (at - x[j - 1]) / (x[j] - x[j - 1]);
  return (1 - w) * y[j - 1] + w * y[j];
}

std::vector<double> simulated_components(const std::vector<Component>& comps, const RunObservables& run) {
  std::vector<double> out;
  for (const auto& c : comps) {
    const auto it = run.find(c.observable);
    if (it == run.end()) {
      out.push_back(kNaN);
      continue;
    }
    const Simulated& s = it->second;
    if (c.kind == Kind::scalar) out.push_back(s.kind == Kind::scalar ? s.values[0] : kNaN);
    else out.push_back(s.kind == c.kind ? interpolate(s.coordinates, s.values, c.coordinate) : kNaN);
  }
  return out;
}

}  // namespace sandshot::diagnose
