#include "study.hpp"

#include <sandshot/diagnose/plan.hpp>
#include <sandshot/io/config.hpp>
#include <sandshot/parallel/collectives.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <map>
#include <set>
#include <stdexcept>

namespace fs = std::filesystem;

namespace sandshot::diagnose {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

int comm_rank(MPI_Comm c) { return parallel::rank_of(c); }

void say(MPI_Comm comm, const std::string& line) {
  if (comm_rank(comm) == 0) {
    std::printf("[diagnose] %s\n", line.c_str());
    std::fflush(stdout);
  }
}

std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.4g", v);
  return b;
}

// The --case a name refers to: the same path, the same file, or the same file name (when unique).
int match_case(const std::vector<std::string>& cases, const std::string& name) {
  for (std::size_t k = 0; k < cases.size(); ++k)
    if (cases[k] == name) return static_cast<int>(k);
  std::error_code ec;
  const auto canon = fs::weakly_canonical(name, ec);
  for (std::size_t k = 0; k < cases.size(); ++k) {
    std::error_code e2;
    if (!ec && fs::weakly_canonical(cases[k], e2) == canon && !e2) return static_cast<int>(k);
  }
  int found = -1;
  for (std::size_t k = 0; k < cases.size(); ++k)
    if (fs::path(cases[k]).filename() == fs::path(name).filename()) {
      if (found >= 0) return -1;
      found = static_cast<int>(k);
    }
  return found;
}

// One logical run of the repeat: as many physical runs as conditions.
struct LogicalRun {
  std::string dir;                 // under runs_root/s<seed base>/
  std::vector<std::string> sets;   // the entry's assignments
  int seed = 0;                    // member index
  std::string label;
};

class Runner {
 public:
  Runner(const StudySetup& s, long seed_base, MPI_Comm comm, RepeatResult& stats) : s_(s), base_(seed_base), comm_(comm), stats_(stats) {}

  // An observation the case never produces would read as a gap of counts (or as none): refused by name
  // after one logical run, before the rest of the study (the run is kept: the batch finds it done).
  void check_produced(const LogicalRun& l) {
    std::vector<double> seconds;
    const auto results = run_requests(s_.options.case_files[0], requests_of({l}), comm_, s_.options.ranks_per_run, &seconds);
    for (double t : seconds)
      if (t > 0) stats_.runs_made += 1, stats_.run_seconds += t;  // counted as runs by the batch that reuses them
    for (std::size_t i = 0; i < s_.comps.size(); ++i) {
      const auto& res = results[s_.condition_of[i]];
      if (res.count(s_.comps[i].observable)) continue;
      std::string have;
      for (const auto& [name, series] : res)
        if (have.size() < 400) have += (have.empty() ? "" : ", ") + name;
      const auto f = s_.file_of.find(s_.comps[i].observation);
      throw std::runtime_error((f != s_.file_of.end() ? f->second : std::string("--observed")) + ": observables." +
                               s_.comps[i].observation + ": the case never produces '" + s_.comps[i].observable +
                               "' (its observables.json holds: " + have + ")");
    }
  }

  std::vector<RunRecord> run(const std::vector<LogicalRun>& runs) {
    const std::size_t nc = s_.conditions.size();
    std::vector<double> seconds;
    const auto results = run_requests(s_.options.case_files[0], requests_of(runs), comm_, s_.options.ranks_per_run, &seconds);
    for (double t : seconds) {
      stats_.runs += 1;
      if (t > 0) stats_.runs_made += 1, stats_.run_seconds += t;
    }
    std::vector<RunRecord> out;
    for (std::size_t l = 0; l < runs.size(); ++l) {
      std::vector<std::vector<double>> per(nc);
      std::vector<char> cflag(nc, 0);
      for (std::size_t c = 0; c < nc; ++c) {
        const auto& res = results[l * nc + c];
        per[c] = simulated_components(s_.comps, res);
        for (const auto& f : s_.outcome_flags) {
          const auto it = res.find(f);
          if (it != res.end() && !it->second.values.empty() && it->second.values[0] > 0.5) cflag[c] = 1;
        }
        stats_.flagged_runs += cflag[c];
      }
      RunRecord rec;
      rec.values.resize(s_.comps.size());
      rec.flagged.resize(s_.comps.size());
      for (std::size_t i = 0; i < s_.comps.size(); ++i) {
        rec.values[i] = per[s_.condition_of[i]][i];
        rec.flagged[i] = cflag[s_.condition_of[i]];
      }
      out.push_back(std::move(rec));
    }
    return out;
  }

 private:
  std::vector<RunRequest> requests_of(const std::vector<LogicalRun>& runs) const {
    const std::size_t nc = s_.conditions.size();
    std::vector<RunRequest> requests;
    for (const auto& l : runs)
      for (std::size_t c = 0; c < nc; ++c) {
        const auto& cond = s_.conditions[c];
        RunRequest r;
        r.case_file = s_.options.case_files[static_cast<std::size_t>(cond.case_index)];
        r.dir = s_.runs_root + "/s" + std::to_string(base_) + "/" + l.dir + (nc > 1 ? "/c" + std::to_string(c) : "");
        r.sets = s_.options.sets;
        r.sets.insert(r.sets.end(), cond.sets.begin(), cond.sets.end());
        r.sets.insert(r.sets.end(), l.sets.begin(), l.sets.end());
        for (const auto& x : seed_sets(s_.seed_keys[static_cast<std::size_t>(cond.case_index)], base_, l.seed)) r.sets.push_back(x);
        r.label = l.label + (nc > 1 ? " condition " + std::to_string(c) : "");
        requests.push_back(r);
      }
    return requests;
  }

  const StudySetup& s_;
  long base_;
  MPI_Comm comm_;
  RepeatResult& stats_;
};

std::vector<Replicates> replicates_of(const std::vector<DesignPoint>& pts, std::size_t i, const Response& r, bool skip_first) {
  std::vector<Replicates> out;
  for (std::size_t p = skip_first ? 1 : 0; p < pts.size(); ++p) {
    Replicates x;
    x.t = r.t_of(pts[p].theta);
    for (const auto& run : pts[p].runs)
      if (!run.flagged_at(i) && std::isfinite(run.values[i])) x.values.push_back(run.values[i]);
    out.push_back(x);
  }
  return out;
}

// Standardised residuals of every run about its design point's mean (for the component correlation);
// sd(i, theta) is the noise model's sd there.
template <class Sd>
void add_residuals(const std::vector<DesignPoint>& pts, std::size_t n, Sd sd, std::vector<std::vector<double>>& out) {
  std::map<double, std::vector<const RunRecord*>> merged;
  for (const auto& p : pts)
    for (const auto& run : p.runs) merged[p.theta].push_back(&run);
  for (const auto& [theta, runs] : merged) {
    std::vector<double> mean(n, 0.0), count(n, 0.0);
    for (const auto* run : runs)
      for (std::size_t i = 0; i < n; ++i)
        if (!run->flagged_at(i) && std::isfinite(run->values[i])) mean[i] += run->values[i], count[i] += 1;
    for (std::size_t i = 0; i < n; ++i) mean[i] = count[i] > 0 ? mean[i] / count[i] : kNaN;
    for (const auto* run : runs) {
      std::vector<double> res(n, kNaN);
      for (std::size_t i = 0; i < n; ++i) {
        const double s = sd(i, theta);
        if (count[i] < 2 || run->flagged_at(i) || !std::isfinite(run->values[i]) || !(s > 0)) continue;
        res[i] = (run->values[i] - mean[i]) / s * std::sqrt(count[i] / (count[i] - 1));
      }
      out.push_back(res);
    }
  }
}
}  // namespace

StudySetup make_setup(const DiagnoseOptions& o, const Catalogue& cat, const std::vector<Observations>& files, MPI_Comm comm) {
  StudySetup s;
  s.options = o;
  s.outcome_flags = cat.outcome_flags;
  // One list of observations; each names its case.
  Observations all;
  std::map<std::string, std::string> from;
  std::map<std::string, int> case_of;
  for (const auto& f : files) {
    for (const auto& ob : f.items) {
      if (from.count(ob.name))
        throw std::runtime_error(f.file + ": observables." + ob.name + ": also in " + from[ob.name] + " (names must differ across --observed files)");
      from[ob.name] = f.file;
      const std::string named = !ob.case_file.empty() ? ob.case_file : f.case_file;
      int idx = 0;
      if (o.case_files.size() > 1) {
        if (named.empty()) idx = 0;
        else if ((idx = match_case(o.case_files, named)) < 0) {
          std::string list;
          for (const auto& c : o.case_files) list += (list.empty() ? "" : ", ") + c;
          throw std::runtime_error(f.file + ": observables." + ob.name + ".case: '" + named + "' is not one of the --case files (" + list + ")");
        }
      } else if (!named.empty() && match_case(o.case_files, named) < 0) {
        say(comm, "note: " + f.file + ": " + ob.name + " names case " + named + "; compared with --case " + o.case_files[0]);
      }
      case_of[ob.name] = idx;
      all.items.push_back(ob);
    }
  }
  s.comps = components(all);
  if (s.comps.empty()) throw std::runtime_error("--observed: no observation with a value");
  const std::set<std::string> flags(cat.outcome_flags.begin(), cat.outcome_flags.end());
  s.flag_component.assign(s.comps.size(), 0);
  for (std::size_t i = 0; i < s.comps.size(); ++i) {
    s.comps[i].case_index = case_of[s.comps[i].observation];
    s.comps[i].flag = flags.count(s.comps[i].observable) > 0;
    s.flag_component[i] = s.comps[i].flag ? 1 : 0;
  }
  int cal_case = -1;
  if (!o.calibration_case.empty()) {
    cal_case = match_case(o.case_files, o.calibration_case);
    if (cal_case < 0) throw std::runtime_error("--calibration-case: '" + o.calibration_case + "' is not one of the --case files");
  }
  s.cal = calibration_mask(s.comps, o.calibration, cal_case);
  s.held.resize(s.cal.size());
  for (std::size_t i = 0; i < s.cal.size(); ++i) s.held[i] = s.cal[i] ? 0 : 1;
  // Conditions: the distinct (case, set) of the observations; every logical run is one physical run per condition.
  s.condition_of.resize(s.comps.size());
  for (std::size_t i = 0; i < s.comps.size(); ++i) {
    StudySetup::Condition c;
    c.case_index = s.comps[i].case_index;
    c.sets = all.find(s.comps[i].observation)->set;
    std::size_t k = 0;
    while (k < s.conditions.size() && !(s.conditions[k].case_index == c.case_index && s.conditions[k].sets == c.sets)) ++k;
    if (k == s.conditions.size()) s.conditions.push_back(c);
    s.condition_of[i] = k;
  }
  for (const auto& c : o.case_files) s.seed_keys.push_back(cat.seed_keys.empty() ? default_seed_keys(c, o.sets) : cat.seed_keys);
  s.runs_root = o.runs_dir.empty() ? o.out_dir + "/runs" : o.runs_dir;
  s.file_of = from;
  return s;
}

namespace {
// One repeat, phase by phase (the numbered steps of cases/README.md "Diagnosis"); the phases share the
// repeat's runs and statistics through the members.
class RepeatStudy {
 public:
  RepeatStudy(const StudySetup& s, int repeat, MPI_Comm comm)
      : s_(s), o_(s.options), comps_(s.comps), comm_(comm), R_(make_result(s, repeat)), runner_(s, R_.seed_base, comm, R_),
        tag_("repeat " + std::to_string(repeat + 1) + " (seed base " + std::to_string(R_.seed_base) + "): ") {}

  RepeatResult run() {
    run_initial_design();
    build_responses();
    rebuild_base();
    say(comm_, tag_ + "base model: chi2 " + num(R_.before_test.q) + " over " + std::to_string(R_.before_test.parts) + " parts (p = " +
                   num(R_.before_test.p) + "; " + std::to_string(R_.flagged_runs) + " flagged runs)");
    for (auto& x : R_.effects) fit_one(x);
    gap_significant_ = R_.before_test.p < o_.alpha;
    for (int round = 0; round < o_.refine && gap_significant_; ++round)
      if (!refine(round)) break;
    report_effects();
    score_variants();
    if (o_.pairs > 0 && R_.effects.size() >= 2) {
      screen_pairs();
      if (gap_significant_ || R_.gap_from_pairs) fit_joint_pairs();
    }
    decide_verdict();
    return std::move(R_);
  }

 private:
  static RepeatResult make_result(const StudySetup& s, int repeat) {
    RepeatResult r;
    r.repeat = repeat;
    r.seed_base = repeat_seed_base(s.options.seed_base, repeat);
    return r;
  }
  // The base members split in two: the first `paired_` share their seeds with the design runs (common
  // random numbers: seeds 0..repeats-1) and anchor the surfaces at off; the others share no seed with any
  // design run and are the held-out test's independent reference (seeds of other runs start at 1000).
  int member_seed(int k) const { return k < paired_ ? k : 1000 + k; }

  // 1. The base ensemble, each continuous effect's initial design and each discrete variant, in one batch.
  void run_initial_design() {
    paired_ = std::clamp(std::max((o_.ensemble + 1) / 2, o_.repeats), 1, std::max(1, o_.ensemble - 1));
    std::vector<LogicalRun> batch;
    for (int k = 0; k < o_.ensemble; ++k) batch.push_back({"base/seed" + std::to_string(k), {}, k, "base seed " + std::to_string(k)});
    struct Planned {
      std::size_t entry;
      double theta;
      std::string variant;
    };
    std::vector<Planned> planned;  // one per logical run after the base
    for (std::size_t e = 0; e < s_.effects.size(); ++e) {
      const EffectSpec& spec = *s_.effects[e];
      if (spec.discrete()) {
        for (const auto& [name, sets] : spec.choices) {
          if (name == spec.baseline_choice) continue;
          for (int k = 0; k < o_.ensemble; ++k) {
            const int seed = member_seed(k);
            batch.push_back({spec.name + "/" + name + "_seed" + std::to_string(seed), sets, seed, spec.name + "=" + name + " seed " + std::to_string(seed)});
            planned.push_back({e, 0, name});
          }
        }
        continue;
      }
      for (double v : initial_design(spec.lo, spec.hi, spec.off, o_.design))
        for (int k = 0; k < o_.repeats; ++k) {
          batch.push_back({spec.name + "/v" + value_label(v) + "_seed" + std::to_string(k), effect_sets(spec, v), k,
                           spec.name + " " + spec.parameter + "=" + value_label(v) + " seed " + std::to_string(k)});
          planned.push_back({e, v, ""});
        }
    }
    say(comm_, tag_ + std::to_string(batch.size()) + " logical runs (" + std::to_string(s_.conditions.size()) + " condition(s) each): base " +
                   std::to_string(o_.ensemble) + ", " + std::to_string(o_.design) + " values x " + std::to_string(o_.repeats) +
                   " seeds per effect, " + std::to_string(o_.ensemble) + " seeds per variant");
    if (R_.repeat == 0) runner_.check_produced(batch.front());
    const auto rec = runner_.run(batch);
    base_point_.runs.assign(rec.begin(), rec.begin() + o_.ensemble);
    paired_point_.runs.assign(rec.begin(), rec.begin() + paired_);
    reference_point_.runs.assign(rec.begin() + paired_, rec.begin() + o_.ensemble);
    // Design points per effect (the base at off first), variants' runs.
    for (std::size_t j = 0; j < planned.size(); ++j) {
      const auto& p = planned[j];
      const RunRecord& r = rec[static_cast<std::size_t>(o_.ensemble) + j];
      if (!p.variant.empty()) {
        variant_runs_[{p.entry, p.variant}].push_back(r);
        continue;
      }
      auto& pts = points_[p.entry];
      if (pts.empty()) pts.push_back(DesignPoint{s_.effects[p.entry]->off, paired_point_.runs});
      if (pts.back().theta != p.theta || pts.size() == 1) pts.push_back(DesignPoint{p.theta, {}});
      pts.back().runs.push_back(r);
    }
  }

  // 2. Responses of every effect and variant.
  void build_responses() {
    for (std::size_t e = 0; e < s_.effects.size(); ++e) {
      const EffectSpec& spec = *s_.effects[e];
      if (spec.discrete()) {
        for (const auto& [name, sets] : spec.choices) {
          if (name == spec.baseline_choice) continue;
          VariantResult v;
          v.spec = &spec, v.variant = name, v.sets = sets;
          v.points = {DesignPoint{0, paired_point_.runs}, DesignPoint{1, variant_runs_[{e, name}]}};
          v.response = build_response(v.points, 0, 1, 0, comps_, s_.flag_component);
          R_.variants.push_back(std::move(v));
        }
        continue;
      }
      EffectResult x;
      x.spec = &spec;
      x.points = points_[e];
      x.response = build_response(x.points, spec.lo, spec.hi, spec.off, comps_, s_.flag_component);
      R_.effects.push_back(std::move(x));
    }
  }

  // The base model with its pooled noise, the component correlation, the gap before.
  void rebuild_base() {
    // The base model's noise is pooled with every design point whose entry leaves the noise unchanged.
    std::vector<std::vector<Replicates>> pooled(comps_.size());
    for (const auto& x : R_.effects)
      for (std::size_t i = 0; i < comps_.size(); ++i)
        if (!x.response.comps[i].noise.slope)
          for (auto& rep : replicates_of(x.points, i, x.response, true)) pooled[i].push_back(rep);
    for (const auto& v : R_.variants)
      for (std::size_t i = 0; i < comps_.size(); ++i)
        if (!v.response.comps[i].noise.slope)
          for (auto& rep : replicates_of(v.points, i, v.response, true)) pooled[i].push_back(rep);
    R_.base = build_base(base_point_, pooled, comps_, s_.flag_component);
    std::vector<std::vector<double>> residuals;
    add_residuals({base_point_}, comps_.size(), [&](std::size_t i, double) { return std::sqrt(R_.base.noise_variance[i]); }, residuals);
    for (const auto& x : R_.effects)
      add_residuals(std::vector<DesignPoint>(x.points.begin() + 1, x.points.end()), comps_.size(),
                    [&](std::size_t i, double theta) { return x.response.comps[i].noise.sd(x.response.t_of(theta)); }, residuals);
    for (const auto& v : R_.variants)
      add_residuals({v.points[1]}, comps_.size(), [&](std::size_t i, double) { return v.response.comps[i].noise.sd(1); }, residuals);
    R_.correlation = residual_correlation(residuals, comps_.size());
    R_.before = base_gaps(comps_, R_.base);
    R_.reference = base_gaps(comps_, build_base(reference_point_, pooled, comps_, s_.flag_component));
    R_.before_test = chi2_test(R_.before, {}, comps_, R_.correlation);
    R_.before_held = chi2_test(R_.before, s_.held, comps_, R_.correlation);
    R_.objective_base_cal = objective_of(R_.before, s_.cal);
  }

  void fit_one(EffectResult& x) const {
    x.fit = fit_effect(x.response, comps_, R_.reference, s_.cal, R_.correlation, o_.alpha);
    x.improvement_cal = R_.objective_base_cal - x.fit.objective_cal;
    x.noise_slopes = x.outlier_points = x.dropped_values = 0;
    for (const auto& c : x.response.comps) {
      x.noise_slopes += c.noise.slope ? 1 : 0;
      x.dropped_values += c.noise.dropped_count;
      for (double w : c.noise.ordinary) x.outlier_points += w < 0.5 ? 1 : 0;
    }
  }

  // 3. One round of the sequential design: more seeds or a halved interval where the fit's sd is mostly the
  //    surrogate's (or its held-out test is within one unit of the critical value), for the best few effects.
  //    False when nothing was added.
  bool refine(int round) {
    const double crit = normal_quantile(1 - o_.alpha);
    std::vector<std::size_t> order;
    for (std::size_t e = 0; e < R_.effects.size(); ++e)
      if (R_.effects[e].improvement_cal >= 1) order.push_back(e);
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return R_.effects[a].improvement_cal > R_.effects[b].improvement_cal; });
    if (order.size() > 3) order.resize(3);
    std::vector<LogicalRun> more;
    std::vector<std::pair<std::size_t, double>> where;
    for (std::size_t e : order) {
      auto& x = R_.effects[e];
      const bool uncertain = x.fit.surrogate_share() > 0.5 || std::abs(x.fit.held.z - crit) < 1.0;
      if (!uncertain) continue;
      std::vector<double> values;
      for (std::size_t p = 1; p < x.points.size(); ++p) values.push_back(x.points[p].theta);
      const Refinement ref = refinement(values, x.spec->off, x.fit.theta);
      if (!ref.new_value && ref.value == x.spec->off) continue;  // more base seeds: --ensemble's business
      int have = 0;
      for (const auto& p : x.points)
        if (p.theta == ref.value) have += static_cast<int>(p.runs.size());
      for (int k = have; k < have + o_.repeats; ++k) {
        const int seed = k < o_.repeats ? k : 1000 + k;  // beyond the paired seeds: none of the reference's
        more.push_back({x.spec->name + "/v" + value_label(ref.value) + "_seed" + std::to_string(seed), effect_sets(*x.spec, ref.value), seed,
                        x.spec->name + " " + x.spec->parameter + "=" + value_label(ref.value) + " seed " + std::to_string(seed)});
        where.emplace_back(e, ref.value);
      }
      x.refinements.push_back((ref.new_value ? "value " : "seeds at ") + value_label(ref.value) + " (fit " + num(x.fit.theta) + " +- " +
                              num(x.fit.sigma) + ", surrogate share " + num(x.fit.surrogate_share()) + ")");
    }
    if (more.empty()) return false;
    say(comm_, tag_ + "sequential design round " + std::to_string(round + 1) + ": " + std::to_string(more.size()) + " logical runs");
    const auto got = runner_.run(more);
    std::set<std::size_t> touched;
    for (std::size_t j = 0; j < got.size(); ++j) {
      auto& x = R_.effects[where[j].first];
      auto it = std::find_if(x.points.begin() + 1, x.points.end(), [&](const DesignPoint& p) { return p.theta == where[j].second; });
      if (it == x.points.end()) it = x.points.insert(x.points.end(), DesignPoint{where[j].second, {}});
      it->runs.push_back(got[j]);
      touched.insert(where[j].first);
    }
    for (std::size_t e : touched) {
      auto& x = R_.effects[e];
      x.response = build_response(x.points, x.spec->lo, x.spec->hi, x.spec->off, comps_, s_.flag_component);
      fit_one(x);
    }
    return true;
  }

  // Each effect's fit said, and its detection limits on all, calibration, held-out and per-observation data.
  void report_effects() {
    std::vector<std::string> names;
    for (const auto& c : comps_)
      if (std::find(names.begin(), names.end(), c.observation) == names.end()) names.push_back(c.observation);
    for (auto& x : R_.effects) {
      say(comm_, tag_ + x.spec->name + ": " + x.spec->parameter + " = " + num(x.fit.theta) + " +- " + num(x.fit.sigma) + " " + x.spec->unit +
                     " (surrogate share " + num(x.fit.surrogate_share()) + "), held-out Z " + num(x.fit.held.z) + " power " +
                     num(x.fit.held.power) + ", held-out p after " + num(x.fit.held_after.p));
      x.limits.push_back({"all", detection_limit(x.response, R_.before, {}, comps_, R_.correlation, o_.alpha)});
      x.limits.push_back({"calibration", detection_limit(x.response, R_.before, s_.cal, comps_, R_.correlation, o_.alpha)});
      x.limits.push_back({"held-out", detection_limit(x.response, R_.before, s_.held, comps_, R_.correlation, o_.alpha)});
      if (names.size() > 1)
        for (const auto& name : names) {
          std::vector<char> m(comps_.size());
          for (std::size_t i = 0; i < comps_.size(); ++i) m[i] = comps_[i].observation == name ? 1 : 0;
          x.limits.push_back({name, detection_limit(x.response, R_.before, m, comps_, R_.correlation, o_.alpha)});
        }
    }
  }

  // Variants: scored on calibration; the entry's best is its candidate.
  void score_variants() {
    std::map<const EffectSpec*, int> variants_per_entry;
    for (const auto& v : R_.variants) variants_per_entry[v.spec] += 1;
    for (auto& v : R_.variants) {
      v.fit = score_variant(v.response, comps_, R_.reference, s_.cal, R_.correlation, o_.alpha, variants_per_entry[v.spec], R_.objective_base_cal);
      v.improvement_cal = R_.objective_base_cal - v.fit.objective_cal;
      std::vector<double> shift(comps_.size(), kNaN), var(comps_.size(), kNaN);
      for (std::size_t i = 0; i < comps_.size(); ++i)
        if (v.response.comps[i].usable && std::isfinite(R_.base.mean[i])) {
          shift[i] = v.response.mean(i, 1) - R_.base.mean[i];
          var[i] = v.response.difference_variance(i, 1, 0);
        }
      v.power = gap_power(shift, var, R_.before, {}, comps_, R_.correlation, o_.alpha);
    }
    for (auto& v : R_.variants) {
      bool best = true;
      for (const auto& w : R_.variants)
        if (w.spec == v.spec && w.fit.objective_cal < v.fit.objective_cal) best = false;
      v.selected = best;
      if (best)
        say(comm_, tag_ + v.spec->name + ": best variant " + v.variant + " (calibration -2 ln L down by " + num(v.improvement_cal) +
                       "), held-out Z " + num(v.fit.held.z) + " power " + num(v.fit.held.power));
    }
  }

  // 4a. The additive screen over every pair of continuous effects (a pair whose effects cancel may hide from
  //     the base chi-square).
  void screen_pairs() {
    int screened = 0;
    for (std::size_t a = 0; a < R_.effects.size(); ++a)
      for (std::size_t b = a + 1; b < R_.effects.size(); ++b) ++screened;
    const double pair_alpha = o_.alpha / std::max(1, screened);
    for (std::size_t a = 0; a < R_.effects.size(); ++a)
      for (std::size_t b = a + 1; b < R_.effects.size(); ++b) {
        PairResult p;
        p.a = a, p.b = b;
        const auto pr = build_pair(R_.effects[a].response, R_.effects[b].response, {}, comps_, R_.base);
        p.fit = fit_pair(pr, comps_, R_.reference, R_.base, s_.cal, R_.correlation, pair_alpha, 25);
        p.improvement_over_single = std::min(R_.effects[a].fit.objective_cal, R_.effects[b].fit.objective_cal) - p.fit.objective_cal;
        if (!gap_significant_ && p.fit.held.significant && !p.fit.at_prior_edge && !p.fit.consistent_with_off && p.fit.held_after.p >= o_.alpha)
          R_.gap_from_pairs = true;
        R_.screened.push_back(p);
      }
  }

  // The pairs of the best singles and the best screened pair, for the joint designs.
  std::set<std::pair<std::size_t, std::size_t>> chosen_pairs() const {
    std::vector<std::size_t> order(R_.effects.size());
    for (std::size_t e = 0; e < order.size(); ++e) order[e] = e;
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return R_.effects[a].improvement_cal > R_.effects[b].improvement_cal; });
    order.resize(std::min<std::size_t>(order.size(), static_cast<std::size_t>(o_.pairs)));
    std::set<std::pair<std::size_t, std::size_t>> chosen;
    for (std::size_t i = 0; i < order.size(); ++i)
      for (std::size_t j = i + 1; j < order.size(); ++j) chosen.insert({std::min(order[i], order[j]), std::max(order[i], order[j])});
    const PairResult* best_screen = nullptr;
    for (const auto& p : R_.screened)
      if (!chosen.count({p.a, p.b}) && p.improvement_over_single >= 4 && (!best_screen || p.fit.objective_cal < best_screen->fit.objective_cal))
        best_screen = &p;
    if (best_screen) chosen.insert({best_screen->a, best_screen->b});
    return chosen;
  }

  // 4b. Joint 2-D designs of the chosen pairs, run and fitted.
  void fit_joint_pairs() {
    const auto chosen = chosen_pairs();
    std::vector<LogicalRun> joint_runs;
    struct JointPlan {
      std::size_t a, b;
      double va, vb;
    };
    std::vector<JointPlan> plans;
    for (const auto& [a, b] : chosen) {
      const auto& A = R_.effects[a];
      const auto& B = R_.effects[b];
      for (double va : joint_values(A.spec->lo, A.spec->hi, A.spec->off, A.fit.theta))
        for (double vb : joint_values(B.spec->lo, B.spec->hi, B.spec->off, B.fit.theta))
          for (int k = 0; k < o_.repeats; ++k) {
            auto sets = effect_sets(*A.spec, va);
            for (const auto& x : effect_sets(*B.spec, vb)) sets.push_back(x);
            joint_runs.push_back({A.spec->name + "+" + B.spec->name + "/v" + value_label(va) + "_" + value_label(vb) + "_seed" + std::to_string(k),
                                  sets, k, A.spec->name + "+" + B.spec->name + " " + value_label(va) + ", " + value_label(vb) + " seed " + std::to_string(k)});
            plans.push_back({a, b, va, vb});
          }
    }
    if (!joint_runs.empty()) say(comm_, tag_ + "joint designs of " + std::to_string(chosen.size()) + " pair(s): " + std::to_string(joint_runs.size()) + " logical runs");
    const auto got = joint_runs.empty() ? std::vector<RunRecord>{} : runner_.run(joint_runs);
    for (const auto& [a, b] : chosen) {
      std::vector<JointPoint> jp;
      for (std::size_t j = 0; j < plans.size(); ++j) {
        if (plans[j].a != a || plans[j].b != b) continue;
        auto it = std::find_if(jp.begin(), jp.end(), [&](const JointPoint& q) { return q.theta_a == plans[j].va && q.theta_b == plans[j].vb; });
        if (it == jp.end()) it = jp.insert(jp.end(), JointPoint{plans[j].va, plans[j].vb, {}});
        it->runs.push_back(got[j]);
      }
      PairResult p;
      p.a = a, p.b = b, p.joint = true;
      const auto pr = build_pair(R_.effects[a].response, R_.effects[b].response, jp, comps_, R_.base);
      p.fit = fit_pair(pr, comps_, R_.reference, R_.base, s_.cal, R_.correlation, o_.alpha);
      p.improvement_over_single = std::min(R_.effects[a].fit.objective_cal, R_.effects[b].fit.objective_cal) - p.fit.objective_cal;
      say(comm_, tag_ + "pair " + R_.effects[a].spec->name + "+" + R_.effects[b].spec->name + ": " + num(p.fit.theta_a) + " +- " + num(p.fit.sigma_a) +
                     ", " + num(p.fit.theta_b) + " +- " + num(p.fit.sigma_b) + "; held-out Z " + num(p.fit.held.z) + ", p after " +
                     num(p.fit.held_after.p));
      R_.pairs.push_back(p);
    }
  }

  // 5. Candidates (every effect, each entry's best variant, the joint pairs) and the verdict.
  void decide_verdict() {
    const bool has_held = std::any_of(s_.held.begin(), s_.held.end(), [](char h) { return h != 0; });
    const auto add = [&](std::string name, std::string entry, int parameters, bool at_edge, bool consistent_with_off, const auto& fit) {
      Candidate c;
      c.name = std::move(name), c.entry = std::move(entry);
      c.parameters = parameters;
      c.at_prior_edge = at_edge;
      c.sees = !consistent_with_off;
      c.held = fit.held, c.held_after = fit.held_after, c.cal_after = fit.cal_after;
      c.has_held = has_held;
      R_.candidates.push_back(c);
    };
    for (const auto& x : R_.effects) add(x.spec->name, x.spec->name, 1, x.fit.at_prior_edge, x.fit.consistent_with_off, x.fit);
    for (const auto& v : R_.variants)
      if (v.selected) add(v.spec->name + "=" + v.variant, v.spec->name, 0, false, v.fit.consistent_with_off, v.fit);
    for (const auto& p : R_.pairs) {
      const std::string name = R_.effects[p.a].spec->name + "+" + R_.effects[p.b].spec->name;
      add(name, name, 2, p.fit.at_prior_edge, p.fit.consistent_with_off, p.fit);
    }
    R_.verdict = decide(R_.before_test, R_.candidates, o_.alpha, R_.gap_from_pairs);
    say(comm_, tag_ + "verdict: " + R_.verdict.kind + (R_.verdict.effect.empty() ? "" : " (" + R_.verdict.effect + ")") + ": " + R_.verdict.reason);
  }

  const StudySetup& s_;
  const DiagnoseOptions& o_;
  const std::vector<Component>& comps_;
  MPI_Comm comm_;
  RepeatResult R_;
  Runner runner_;
  const std::string tag_;
  int paired_ = 1;
  bool gap_significant_ = false;
  DesignPoint base_point_, paired_point_, reference_point_;
  std::map<std::size_t, std::vector<DesignPoint>> points_;
  std::map<std::pair<std::size_t, std::string>, std::vector<RunRecord>> variant_runs_;
};
}  // namespace

RepeatResult run_repeat(const StudySetup& s, int repeat, MPI_Comm comm) { return RepeatStudy(s, repeat, comm).run(); }

}  // namespace sandshot::diagnose
