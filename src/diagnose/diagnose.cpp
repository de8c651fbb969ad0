#include "study.hpp"

#include <sandshot/core/random.hpp>
#include <sandshot/diagnose/diagnose.hpp>
#include <sandshot/engine/run.hpp>
#include <sandshot/io/checked_yaml.hpp>
#include <sandshot/io/config.hpp>
#include <sandshot/parallel/collectives.hpp>
#include <sandshot/parallel/errors.hpp>

#include <yaml-cpp/yaml.h>

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>

namespace fs = std::filesystem;

namespace sandshot::diagnose {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string read_file(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}


int comm_rank(MPI_Comm c) { return parallel::rank_of(c); }

void say(MPI_Comm comm, const std::string& line) {
  if (comm_rank(comm) == 0) {
    std::printf("[diagnose] %s\n", line.c_str());
    std::fflush(stdout);
  }
}

// Runs argv[0] with argv (no shell: nothing in a path is interpreted), stdout and stderr to `log`.
// Returns the exit status, or -1 when it could not be started or did not exit normally.
int run_program(const std::vector<std::string>& argv, const std::string& log) {
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  pid_t pid = 0;
  const int err = posix_spawn(&pid, args[0], &actions, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (err != 0) return -1;
  int status = 0;
  while (waitpid(pid, &status, 0) < 0)
    if (errno != EINTR) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// An effect's name becomes a folder name (OUT/runs/NAME/...): letters, digits, '_' and '-' only,
// starting with a letter, digit or '_', at most 64 characters (no path separator, no "..").
bool safe_folder_name(const std::string& name) {
  if (name.empty() || name.size() > 64 || name[0] == '-') return false;
  return std::all_of(name.begin(), name.end(),
                     [](char c) { return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '_' || c == '-'; });
}

std::string request_text(const std::string& case_file, const std::vector<std::string>& sets) {
  std::string t = "case: " + fs::absolute(case_file).string() + "\n";
  for (const auto& s : sets) t += "set: " + s + "\n";
  return t;
}

// The region an observable of this case belongs to, for the gap map.
std::string region_of(const std::string& name, const YAML::Node& case_root) {
  std::string base = name;
  const std::string robust = "_robust";
  if (base.size() > robust.size() && base.compare(base.size() - robust.size(), robust.size(), robust) == 0)
    base = base.substr(0, base.size() - robust.size());
  // Step by step: any use of a missing key's node but IsDefined() throws (a case without probes).
  const auto child = [](const YAML::Node& n, const std::string& key) {
    if (!n.IsDefined() || !n.IsMap()) return YAML::Node();
    const YAML::Node c = n[key];
    return c.IsDefined() ? c : YAML::Node();
  };
  const YAML::Node region = child(child(child(child(child(case_root, "probes"), "filling"), "events"), base), "region");
  if (region.IsDefined() && region.IsScalar()) return region.Scalar();
  if (base.rfind("fill_", 0) == 0) return base.substr(5);
  if (base.rfind("front_", 0) == 0) return "flow front";
  if (base == "h_p" || base.rfind("pile", 0) == 0) return "pile";
  return base;
}

bool default_selected(const std::string& name, const Simulated& s, const std::vector<std::string>& flags) {
  if (std::find(flags.begin(), flags.end(), name) != flags.end()) return true;
  if (name == "time") return false;  // the run's end: a setting (or at_rest_time), not an observable
  static const char* skip[] = {"injected_", "particles_", "inlet_", "mass_", "kinetic_", "max_overlap", "at_rest",
                               "pile_bin_width", "lost", "removed"};
  for (const char* p : skip)
    if (name.rfind(p, 0) == 0) return false;
  if (s.kind != Kind::scalar) return true;
  return s.unit == "s" || s.unit == "m";
}

// Measurement noise sd for a value of this unit: "s=0.005,m=0.002,1=0.02" (absolute per unit) and/or
// "rel=0.02" (relative); the larger applies.
struct NoiseSpec {
  std::map<std::string, double> absolute;
  double relative = 0;
  double sd(const std::string& unit, double value) const {
    const auto it = absolute.find(unit);
    const double a = it == absolute.end() ? 0.0 : it->second;
    return std::max(a, relative * std::abs(value));
  }
};
NoiseSpec parse_noise(const std::string& spec) {
  NoiseSpec n;
  std::stringstream ss(spec);
  for (std::string item; std::getline(ss, item, ',');) {
    const auto eq = item.find('=');
    if (eq == std::string::npos) throw std::runtime_error("--noise: '" + item + "' is not UNIT=SD or rel=FRACTION");
    const std::string key = item.substr(0, eq);
    double v = 0;
    try {
      v = std::stod(item.substr(eq + 1));
    } catch (const std::exception&) {
      throw std::runtime_error("--noise: '" + item + "': the value is not a number");
    }
    if (v < 0) throw std::runtime_error("--noise: '" + item + "': must be >= 0");
    if (key == "rel") n.relative = v;
    else n.absolute[key] = v;
  }
  return n;
}

}  // namespace

const EffectSpec* Catalogue::find(const std::string& name) const {
  for (const auto& e : effects)
    if (e.name == name) return &e;
  return nullptr;
}

// Read through the checked reader (io/checked_yaml.hpp): every mistake of the file is reported at once,
// each with its key and line; an entry with a mistake reports its first.
Catalogue load_catalogue(const std::string& path) {
  using io::checked::Map;
  using io::checked::Value;
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw io::ConfigError(path + ": cannot open the effects catalogue");
  } catch (const YAML::ParserException& e) {
    throw io::ConfigError(path + " (line " + std::to_string(e.mark.line + 1) + "): not valid YAML: " + e.msg);
  }
  io::checked::File file(path);
  const auto names = [](const Value& v, const std::string& what) {
    if (!v.is_sequence()) v.fail("expected a sequence of " + what);
    std::vector<std::string> out;
    for (const auto& item : v.sequence()) out.push_back(item.string());
    return out;
  };
  // Each kind asks for all of its keys before any check, so that a misspelt key is named rather than only
  // the required one it leaves missing.
  const auto discrete = [&](const Map& m, const Value& v, EffectSpec& e) {
    const auto d = m.get("description"), b = m.get("baseline");
    const Value ch = *m.get("choices");
    m.done();
    if (d) e.description = d->string();
    if (!ch.node().IsMap() || ch.node().size() < 2)
      ch.fail("expected a map of at least two named variants, each a sequence of key=value assignments");
    for (const auto& [vname, sv] : ch.map().entries()) {
      // A variant's name names its run folders too.
      if (!safe_folder_name(vname)) sv.fail("a variant's name names its run folders: use letters, digits, '_' and '-' only");
      if (!sv.is_sequence() || sv.node().size() == 0) sv.fail("expected a sequence of key=value assignments");
      std::vector<std::string> sets;
      for (const auto& item : sv.sequence()) sets.push_back(io::checked::assignment(item));
      e.choices.emplace_back(vname, sets);
    }
    if (!b) file.fail(io::checked::join(v.path(), "baseline"), v.node().Mark(), "missing required key: the variant of the base model");
    e.baseline_choice = b->string();
    if (std::none_of(e.choices.begin(), e.choices.end(), [&](const auto& c) { return c.first == e.baseline_choice; }))
      b->fail("'" + e.baseline_choice + "' is not one of the choices");
  };
  const auto continuous = [&](const Map& m, const Value& v, EffectSpec& e) {
    const auto d = m.get("description"), sv = m.get("set"), pv = m.get("parameter");
    m.done();
    if (d) e.description = d->string();
    if (!sv || !sv->is_sequence() || sv->node().size() == 0)
      file.fail(io::checked::join(v.path(), "set"), sv ? sv->node().Mark() : v.node().Mark(), "expected a sequence of key=value assignments");
    bool uses_value = false;
    for (const auto& item : sv->sequence()) {
      e.set.push_back(io::checked::assignment(item));
      uses_value = uses_value || e.set.back().find("{value}") != std::string::npos;
    }
    if (!uses_value) sv->fail("no assignment uses {value} (the parameter)");
    if (!pv || !pv->node().IsMap())
      file.fail(io::checked::join(v.path(), "parameter"), pv ? pv->node().Mark() : v.node().Mark(),
                "expected {name, unit, prior: [lo, hi], baseline}");
    const Map p = pv->map();
    const auto name = p.get("name"), prior = p.get("prior"), baseline = p.get("baseline");
    if (auto u = p.get("unit")) e.unit = u->string();
    p.done();
    if (!name || !prior || !baseline) pv->fail("needs name, prior and baseline");
    e.parameter = name->string();
    if (!prior->is_sequence() || prior->node().size() != 2) prior->fail("expected [lo, hi]");
    const auto range = prior->sequence();
    e.lo = range[0].number();
    e.hi = range[1].number();
    e.off = baseline->number();
    if (!(e.hi > e.lo)) prior->fail("hi must exceed lo");
    if (e.off < e.lo || e.off > e.hi) baseline->fail("must lie within the prior");
  };

  Catalogue c;
  c.file = path;
  file.attempt([&] {
    if (!root.IsMap()) file.fail("", root.Mark(), "expected a map");
    const Map top = file.root(root).map();
    const auto format = top.get_nullable("format");
    if (!format || !format->is_scalar() || format->node().Scalar() != "sandshot-effects/1")
      file.record("format", format ? format->node().Mark() : root.Mark(), "must be 'sandshot-effects/1'");
    top.get("note");  // free text
    file.attempt([&] {
      if (auto f = top.get("outcome_flags")) c.outcome_flags = names(*f, "observable names");
    });
    file.attempt([&] {
      if (auto k = top.get("seed_keys")) c.seed_keys = names(*k, "case keys");
    });
    file.attempt([&] {
      const auto effects = top.get("effects");
      if (!effects || !effects->node().IsMap() || effects->node().size() == 0)
        file.fail("effects", effects ? effects->node().Mark() : root.Mark(), "expected a non-empty map of named effects");
      for (const auto& entry : effects->map().entries()) {
        const Value v = entry.second;
        EffectSpec e;
        e.name = entry.first;
        if (!file.attempt([&] {
              if (!safe_folder_name(e.name))
                v.fail("an effect's name names its run folders: use letters, digits, '_' and '-' only (no '/', no '..'), "
                       "starting with a letter, digit or '_', at most 64 characters");
              if (!v.node().IsMap()) v.fail("expected a map with set and parameter");
              const Map m = v.map();
              if (m.get("choices")) discrete(m, v, e);  // a discrete entry: named variants instead of a parameter
              else continuous(m, v, e);
            }))
          continue;
        c.effects.push_back(std::move(e));
      }
    });
    top.done();
  });
  file.finish();
  return c;
}

std::vector<std::string> effect_sets(const EffectSpec& e, double value) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", value);
  std::vector<std::string> out;
  for (std::string s : e.set) {
    for (std::size_t pos; (pos = s.find("{value}")) != std::string::npos;) s.replace(pos, 7, buf);
    out.push_back(s);
  }
  return out;
}

std::vector<std::string> seed_sets(const std::vector<std::string>& keys, long base, int k) {
  std::vector<std::string> out;
  for (std::size_t j = 0; j < keys.size(); ++j)
    out.push_back(keys[j] + "=" + std::to_string(base + k + 100000L * static_cast<long>(j)));
  return out;
}

std::vector<std::string> default_seed_keys(const std::string& case_file, const std::vector<std::string>& sets) {
  const auto cfg = io::load_case(case_file, io::parse_overrides(sets));
  std::vector<std::string> keys = {"seed"};
  for (std::size_t i = 0; i < cfg.sources.size(); ++i) keys.push_back("sources." + std::to_string(i) + ".seed");
  // Random fills and jittered lattices draw from their own block seeds (the 3-D pile's fill).
  for (std::size_t i = 0; i < cfg.particles.size(); ++i)
    if (cfg.particles[i].kind == "random_fill" || cfg.particles[i].kind == "lattice") keys.push_back("particles." + std::to_string(i) + ".seed");
  return keys;
}

std::vector<RunObservables> run_requests(const std::string& default_case, const std::vector<RunRequest>& requests,
                                         MPI_Comm comm, int ranks_per_run, std::vector<double>* seconds) {
  const int rank = parallel::rank_of(comm), size = parallel::size_of(comm);
  const int per = std::max(1, std::min(ranks_per_run, size));
  const int groups = size / per;
  const int group = std::min(rank / per, groups - 1);  // leftover ranks join the last group
  const parallel::SubComm group_comm(comm, group, rank);
  const MPI_Comm gcomm = group_comm.get();
  const bool group_root = comm_rank(gcomm) == 0;
  std::vector<double> took(requests.size(), 0.0);
  // Progress over all groups: a run is finished when its folder holds its request.txt (written on success)
  // or an error.txt; the ETA is the time so far per run finished in this call, times the runs left.
  std::vector<std::string> wanted;
  for (const auto& r : requests) wanted.push_back(request_text(r.case_file.empty() ? default_case : r.case_file, r.sets));
  const auto finished_runs = [&] {
    std::size_t n = 0;
    for (std::size_t k = 0; k < requests.size(); ++k) {
      const fs::path d(requests[k].dir);
      n += fs::exists(d / "error.txt") || (fs::exists(d / "request.txt") && read_file(d / "request.txt") == wanted[k]);
    }
    return n;
  };
  const std::size_t finished_before = group_root ? finished_runs() : 0;
  parallel::barrier(comm);  // every group has looked before any starts
  const auto t_start = std::chrono::steady_clock::now();
  for (std::size_t j = 0; j < requests.size(); ++j) {
    if (static_cast<int>(j % static_cast<std::size_t>(groups)) != group) continue;
    const RunRequest& r = requests[j];
    const std::string& case_file = r.case_file.empty() ? default_case : r.case_file;
    const fs::path dir(r.dir);
    const std::string want = request_text(case_file, r.sets);
    if (fs::exists(dir / "observables.json") && fs::exists(dir / "request.txt") && read_file(dir / "request.txt") == want)
      continue;  // done before (a resumed diagnosis)
    if (group_root) {
      fs::create_directories(dir);
      fs::remove(dir / "request.txt");
      fs::remove(dir / "error.txt");
    }
    parallel::barrier(gcomm);
    const auto t0 = std::chrono::steady_clock::now();
    std::string error;
    try {
      const auto cfg = io::load_case(case_file, io::parse_overrides(r.sets));
      engine::RunOptions opt;
      opt.out_dir = r.dir;
      opt.quiet = true;
      opt.overwrite = true;  // this folder is the diagnosis's own: an unfinished earlier attempt is redone
      engine::run_case(cfg, opt, gcomm);
      // A run stopped early by a signal (SIGUSR1/SIGTERM: a checkpoint and observables_partial.json) is
      // not a finished run: recorded as failed, so the diagnosis ends naming it and a rerun redoes it.
      if (!fs::exists(dir / "observables.json"))
        error = "stopped before its end (a signal?): no observables.json, only a checkpoint; run the diagnosis again to redo it";
    } catch (const std::exception& e) {
      // A failed run is recorded when its whole group failed together; an error only some of a group's
      // ranks have would leave the others waiting: it ends the job (main aborts).
      if (parallel::size_of(gcomm) > 1 && !dynamic_cast<const parallel::CollectiveError*>(&e) &&
          !dynamic_cast<const io::ConfigError*>(&e))
        throw;
      error = e.what();
    }
    if (group_root) {
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      took[j] = s;
      if (error.empty()) write_file(dir / "request.txt", want);
      else write_file(dir / "error.txt", error + "\n");
      const std::size_t finished = finished_runs();
      const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
      const double eta = finished > finished_before
                             ? elapsed * static_cast<double>(requests.size() - finished) / static_cast<double>(finished - finished_before)
                             : std::numeric_limits<double>::quiet_NaN();
      std::printf("[diagnose] run %zu/%zu %s: %s in %.1f s; %zu/%zu runs done, ETA %.0f s\n", j + 1, requests.size(), r.label.c_str(),
                  error.empty() ? "done" : "FAILED", s, finished, requests.size(), eta);
      std::fflush(stdout);
    }
  }
  // Every rank learns each run's wall time (the group roots measured them; the others hold 0).
  parallel::all_reduce(took, parallel::Op::max, comm);
  if (seconds) *seconds = took;
  std::vector<RunObservables> out;
  for (const auto& r : requests) {
    const fs::path dir(r.dir);
    if (fs::exists(dir / "error.txt"))
      throw std::runtime_error("run " + r.label + " (" + r.dir + ") failed: " + read_file(dir / "error.txt"));
    out.push_back(read_observables_json((dir / "observables.json").string()));
  }
  return out;
}

void observe(const ObserveOptions& o, MPI_Comm comm) {
  const NoiseSpec noise = parse_noise(o.noise);
  if (o.seeds < 1) throw std::runtime_error("--seeds must be at least 1");
  const auto keys = o.seed_keys.empty() ? default_seed_keys(o.case_file, o.sets) : o.seed_keys;
  const std::string work = o.work_dir.empty() ? o.out_file + ".runs" : o.work_dir;
  std::vector<RunRequest> requests;
  for (int k = 0; k < o.seeds; ++k) {
    RunRequest r;
    r.dir = work + "/seed" + std::to_string(k);
    r.sets = o.sets;
    for (const auto& s : seed_sets(keys, o.seed_base, k)) r.sets.push_back(s);
    r.label = "observe seed " + std::to_string(k);
    requests.push_back(r);
  }
  const auto runs = run_requests(o.case_file, requests, comm, o.ranks_per_run);
  const auto cfg = io::load_case(o.case_file, io::parse_overrides(o.sets));
  const YAML::Node case_root = YAML::Load(cfg.text);
  // Runs whose outcome flag fired (a hung-up pile, an arch) are a discrete outcome of their own: the
  // flag is written as the fraction of runs, every other observable averages the unflagged runs only
  // (the diagnosis treats the model's runs the same way).
  const auto is_flag = [&](const std::string& name) {
    return std::find(o.outcome_flags.begin(), o.outcome_flags.end(), name) != o.outcome_flags.end();
  };
  std::vector<char> flagged(runs.size(), 0);
  for (std::size_t k = 0; k < runs.size(); ++k)
    for (const auto& f : o.outcome_flags) {
      const auto it = runs[k].find(f);
      if (it != runs[k].end() && !it->second.values.empty() && it->second.values[0] > 0.5) flagged[k] = 1;
    }
  const int n_flagged = static_cast<int>(std::count(flagged.begin(), flagged.end(), 1));
  // The observables to write: named, or the default selection from the first run.
  std::vector<std::string> names = o.observables;
  if (names.empty())
    for (const auto& [name, s] : runs[0])
      if (default_selected(name, s, o.outcome_flags)) names.push_back(name);
  if (names.empty())
    throw std::runtime_error(o.case_file + ": its runs write no time, length, profile, series or outcome flag to observe (the case has no "
                                           "probes: cases/README.md \"probes\"); name observables with --observables");
  Observations obs;
  obs.source = "synthetic: sandshot observe " + o.case_file;
  obs.case_file = o.case_file;
  obs.provenance["case"] = o.case_file;
  std::string truth;
  for (const auto& s : o.sets) truth += (truth.empty() ? "" : "; ") + s;
  obs.provenance["set"] = truth;
  obs.provenance["seeds"] = std::to_string(o.seeds) + " from " + std::to_string(o.seed_base) +
                            (n_flagged ? " (" + std::to_string(n_flagged) + " flagged by an outcome flag)" : "");
  obs.provenance["noise"] = o.noise + " (noise seed " + std::to_string(o.noise_seed) + ")";
  SplitMix64 noise_stream{o.noise_seed};
  for (const auto& name : names) {
    const auto it = runs[0].find(name);
    if (it == runs[0].end()) throw std::runtime_error("--observables: '" + name + "' is not in the case's observables.json");
    const Simulated& first = it->second;
    Observation ob;
    ob.name = ob.observable = name;
    ob.kind = first.kind;
    ob.unit = first.unit;
    ob.region = region_of(name, case_root);
    ob.coordinates = first.coordinates;
    const bool flag = is_flag(name) && first.kind == Kind::scalar;
    std::vector<std::vector<double>> member;
    for (std::size_t k = 0; k < runs.size(); ++k) {
      if (flagged[k] && !flag) continue;
      const auto jt = runs[k].find(name);
      std::vector<double> v(first.values.size(), kNaN);
      if (jt != runs[k].end()) {
        if (first.kind == Kind::scalar) v[0] = jt->second.values[0];
        else
          for (std::size_t i = 0; i < v.size(); ++i) v[i] = interpolate(jt->second.coordinates, jt->second.values, first.coordinates[i]);
      }
      member.push_back(v);
    }
    if (member.empty()) {
      if (comm_rank(comm) == 0) std::printf("[observe] %s: every run was flagged; not written\n", name.c_str());
      continue;
    }
    const EnsembleStats st = ensemble_stats(member);
    bool partial = false;
    for (std::size_t i = 0; i < first.values.size(); ++i) {
      const double draw = standard_normal(noise_stream);  // drawn for every value, so the stream does not depend on NaNs
      if (flag) {
        // A count: the fraction of realizations flagged, compared as a count (its uncertainty is not used).
        ob.values.push_back(st.mean[i]);
        ob.uncertainties.push_back(1e-6);
        continue;
      }
      const double sd = noise.sd(ob.unit, st.mean[i]);
      // The runs' own scatter is not in the uncertainty: `realizations` tells the diagnosis to add it
      // (from its pooled design runs; an sd from the few runs here could be near zero by chance).
      double u = sd;
      if (!(u > 0)) u = std::max(1e-9, 1e-6 * std::abs(st.mean[i]));  // never a zero uncertainty
      ob.values.push_back(std::isfinite(st.mean[i]) ? st.mean[i] + sd * draw : kNaN);
      ob.uncertainties.push_back(u);
      ob.present.push_back(st.n[i]);
      partial = partial || st.n[i] < static_cast<int>(member.size());
    }
    if (!partial) ob.present.clear();  // in every realization: the default
    ob.realizations = static_cast<int>(member.size());
    ob.note = flag ? "fraction of " + std::to_string(member.size()) + " runs with the flag set (a count)"
                   : "mean of " + std::to_string(member.size()) + " runs plus N(0, noise); uncertainty = the noise's sd";
    obs.items.push_back(std::move(ob));
  }
  if (comm_rank(comm) == 0)
    write_observations(o.out_file, obs,
                       "Synthetic observations written by `sandshot observe` (Sandshot " SANDSHOT_VERSION ").\n"
                       "The provenance block records the truth; `sandshot diagnose` never reads it.");
  parallel::barrier(comm);
}

namespace {

// The catalogue entries to try: --effects, or every entry of the catalogue.
std::vector<const EffectSpec*> selected_effects(const Catalogue& cat, const DiagnoseOptions& o, const std::string& catalogue_file) {
  std::vector<const EffectSpec*> effects;
  if (o.effects.empty())
    for (const auto& e : cat.effects) effects.push_back(&e);
  for (const auto& name : o.effects) {
    const EffectSpec* e = cat.find(name);
    if (!e) throw std::runtime_error("--effects: '" + name + "' is not in " + catalogue_file);
    effects.push_back(e);
  }
  return effects;
}

// The design's sizes and the test's level are usable (each error names its option).
void check_design_options(const DiagnoseOptions& o) {
  if (o.ensemble < 2) throw std::runtime_error("--ensemble must be at least 2 (the noise needs two runs)");
  if (o.design < 2) throw std::runtime_error("--design must be at least 2 (with 'off', a quadratic needs three values)");
  if (o.repeats < 1) throw std::runtime_error("--repeats must be at least 1");
  if (o.seed_bases < 1 || o.max_seed_bases < o.seed_bases)
    throw std::runtime_error("--seed-bases must be at least 1 and --max-seed-bases at least --seed-bases");
  if (!(std::isfinite(o.alpha) && o.alpha > 0 && o.alpha < 1)) {
    std::ostringstream got;
    got << o.alpha;
    throw std::runtime_error("--alpha must be a significance level in (0, 1), got " + got.str());
  }
  if (o.refine < 0 || o.pairs < 0) throw std::runtime_error("--refine and --pairs must be >= 0");
}

// The node at a dotted key path (a.0.b) of a resolved case, or an empty optional where the case does not
// set it.
std::optional<YAML::Node> node_at(const YAML::Node& root, const std::string& dotted) {
  YAML::Node n;
  n.reset(root);  // reset, not =: operator= on a yaml-cpp node writes into the node it refers to
  std::stringstream ss(dotted);
  for (std::string part; std::getline(ss, part, '.');) {
    if (!n || !(n.IsMap() || n.IsSequence())) return std::nullopt;
    YAML::Node next;
    if (n.IsSequence()) {
      if (part.empty() || part.find_first_not_of("0123456789") != std::string::npos || std::stoul(part) >= n.size()) return std::nullopt;
      next = n[std::stoul(part)];
    } else {
      if (!n[part]) return std::nullopt;
      next = n[part];
    }
    n.reset(next);
  }
  return n;
}

// A discrete entry's baseline must be the base model: each of its assignments must repeat the value the
// case (with --set) already has; a key the case leaves at its default is taken as the default.
void check_discrete_baselines(const std::vector<const EffectSpec*>& effects, const DiagnoseOptions& o, const std::string& catalogue_file) {
  for (const auto* e : effects) {
    if (!e->discrete()) continue;
    const auto& base_sets = std::find_if(e->choices.begin(), e->choices.end(), [&](const auto& v) { return v.first == e->baseline_choice; })->second;
    for (const auto& c : o.case_files) {
      const YAML::Node plain = YAML::Load(io::load_case(c, io::parse_overrides(o.sets)).text);
      for (const auto& a : base_sets) {
        const auto ov = io::parse_override(a);
        const auto n = node_at(plain, ov.path);
        if (n && YAML::Dump(*n) != YAML::Dump(YAML::Load(ov.value)))
          throw std::runtime_error(catalogue_file + ": effects." + e->name + ".baseline: the variant '" + e->baseline_choice + "' changes " + c +
                                   " (" + ov.path + " is " + YAML::Dump(*n) + " there; the baseline must be the base model's setting)");
      }
    }
  }
}

// The repeats with independent seed bases: at least --seed-bases, more (up to --max-seed-bases) while
// they disagree.
std::vector<RepeatResult> run_repeats(const StudySetup& setup, Agreement& agreement, MPI_Comm comm) {
  const DiagnoseOptions& o = setup.options;
  std::vector<RepeatResult> repeats;
  std::vector<Verdict> verdicts;
  for (int r = 0; r < o.max_seed_bases; ++r) {
    if (r >= o.seed_bases && agreement.agreed) break;
    repeats.push_back(run_repeat(setup, r, comm));
    verdicts.push_back(repeats.back().verdict);
    agreement = combine_repeats(verdicts);
    if (r + 1 >= o.seed_bases)
      say(comm, "repeats so far: " + std::to_string(agreement.agreeing) + " of " + std::to_string(agreement.repeats) + " agree" +
                    (agreement.agreed ? " (" + agreement.kind + ")" : ""));
  }
  say(comm, "verdict: " + agreement.kind + (agreement.effect.empty() ? "" : " (" + agreement.effect + ")") + "; " +
                std::to_string(agreement.agreeing) + " of " + std::to_string(agreement.repeats) + " repeats agree");
  return repeats;
}

// The plots of the report (rank 0; cases/tools/plot_diagnosis.py of the source tree, where there is one).
void render_plots(const DiagnoseOptions& o) {
#ifdef SANDSHOT_SOURCE_DIR
  const std::string script = std::string(SANDSHOT_SOURCE_DIR) + "/cases/tools/plot_diagnosis.py";
  if (fs::exists(script) && run_program({"/usr/bin/python3", script, o.out_dir}, o.out_dir + "/plot.log") != 0)
    std::fprintf(stderr, "[diagnose] plots failed (see %s/plot.log); diagnosis.json and report.md are complete\n", o.out_dir.c_str());
#else
  (void)o;
#endif
}

}  // namespace

std::string diagnose(const DiagnoseOptions& o, MPI_Comm comm) {
  const auto t_start = std::chrono::steady_clock::now();
  if (o.case_files.empty()) throw std::runtime_error("--case: at least one case file");
  if (o.observed_files.empty()) throw std::runtime_error("--observed: at least one observations file");
  std::vector<Observations> files;
  for (const auto& f : o.observed_files) files.push_back(load_observations(f));
  std::string observed_list;
  for (const auto& f : o.observed_files) observed_list += (observed_list.empty() ? "" : ", ") + f;
  const std::string catalogue_file =
      o.catalogue_file.empty() ? (fs::path(o.case_files[0]).parent_path() / "effects.yaml").string() : o.catalogue_file;
  const Catalogue cat = load_catalogue(catalogue_file);
  const std::vector<const EffectSpec*> effects = selected_effects(cat, o, catalogue_file);
  for (const auto& name : o.calibration)
    if (std::none_of(files.begin(), files.end(), [&](const Observations& f) { return f.find(name) != nullptr; }))
      throw std::runtime_error("--calibration: '" + name + "' is not an observation of " + observed_list);
  check_design_options(o);
  check_discrete_baselines(effects, o, catalogue_file);

  StudySetup setup = make_setup(o, cat, files, comm);
  setup.catalogue_file = catalogue_file;
  setup.effects = effects;
  if (comm_rank(comm) == 0) fs::create_directories(o.out_dir);
  parallel::barrier(comm);
  std::string keys;
  for (std::size_t c = 0; c < o.case_files.size(); ++c) {
    keys += (c ? "; " : "") + fs::path(o.case_files[c]).filename().string() + ":";
    for (const auto& k : setup.seed_keys[c]) keys += " " + k;
  }
  say(comm, std::to_string(setup.comps.size()) + " observed components from " + observed_list + "; " + std::to_string(effects.size()) +
                " catalogue entries; " + std::to_string(setup.conditions.size()) + " condition(s); seed keys " + keys);

  Agreement agreement;
  const std::vector<RepeatResult> repeats = run_repeats(setup, agreement, comm);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  write_report(setup, repeats, agreement, wall);
  if (comm_rank(comm) == 0) render_plots(o);
  parallel::barrier(comm);
  return agreement.kind;
}

}  // namespace sandshot::diagnose
