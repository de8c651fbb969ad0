#include "study.hpp"

#include <sandshot/io/json.hpp>
#include <sandshot/parallel/collectives.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>

namespace fs = std::filesystem;

namespace sandshot::diagnose {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Six digits in diagnosis.json and report.md: the statistics are not known better.
io::Json num(double v) { return io::json_number(v, 6); }
// Tables of report.md: three significant digits for fits, tests and limits, four for values.
std::string text(double v, int significant_digits) {
  if (!std::isfinite(v)) return "null";
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.*g", significant_digits, v);
  return buf;
}
std::string n3(double v) { return text(v, 3); }
std::string n4(double v) { return text(v, 4); }

io::Json gaps_json(const std::vector<Component>& comps, const std::vector<Gap>& g, const std::vector<char>& cal) {
  io::Json a = io::Json::array();
  for (std::size_t i = 0; i < comps.size(); ++i) {
    io::Json c = {{"component", comps[i].label},   {"observation", comps[i].observation},
                  {"case", comps[i].case_index},   {"region", comps[i].region},
                  {"window", comps[i].window},     {"set", cal[i] ? "calibration" : "held-out"},
                  {"observed", num(comps[i].value)}, {"uncertainty", num(comps[i].uncertainty)},
                  {"simulated", num(g[i].simulated)}, {"sigma", num(g[i].sigma)},
                  {"z", num(g[i].valid ? g[i].z : kNaN)}};
    if (g[i].count_valid)
      c["count"] = {{"observed", num(g[i].observed_fraction)}, {"model", num(g[i].probability)},
                    {"chi2", num(g[i].count_chi2)}, {"z", num(g[i].z_count())}};
    a.push_back(std::move(c));
  }
  return a;
}

io::Json test_json(const ChiSquareTest& t) {
  return {{"chi2", num(t.q)}, {"parts", t.parts}, {"dof_effective", num(t.dof())}, {"scale", num(t.scale())}, {"p", num(t.p)}};
}
io::Json held_json(const HeldOutTest& h) {
  return {{"z", num(h.z)}, {"power", num(h.power)}, {"lambda", num(h.lambda)}, {"parts", h.parts}, {"significant", h.significant}};
}
io::Json verdict_json(const Verdict& v) {
  return {{"kind", v.kind},   {"effect", v.effect}, {"p_before", num(v.p_before)}, {"p_after", num(v.p_after)},
          {"power", num(v.power)}, {"held_z", num(v.held_z)}, {"reason", v.reason}};
}
double shrink(const std::vector<Gap>& after, const std::vector<Gap>& before, const std::vector<char>& mask) {
  return 1 - rms_z(after, mask) / rms_z(before, mask);
}
std::string limit_text(double v) { return std::isfinite(v) ? n3(v) : std::string("beyond the prior"); }
std::string pair_name(const RepeatResult& r, const PairResult& p) { return r.effects[p.a].spec->name + "+" + r.effects[p.b].spec->name; }
// The base model's gaps of repeat 1 pooled by region, by window and by both (rms z over the components).
struct GapTables {
  std::map<std::string, std::pair<double, int>> by_region, by_window;  // sum of z^2, components
  std::map<std::pair<std::string, std::string>, std::pair<double, int>> cells;
  std::vector<std::pair<double, std::string>> ranked;  // regions, largest rms z first
};

GapTables gap_tables(const std::vector<Component>& comps, const std::vector<Gap>& before) {
  GapTables t;
  for (std::size_t i = 0; i < comps.size(); ++i) {
    double z2 = 0;
    if (before[i].valid) z2 += before[i].z * before[i].z;
    if (before[i].count_valid) z2 += before[i].count_chi2;
    if (!before[i].valid && !before[i].count_valid) continue;
    auto& a = t.by_region[comps[i].region];
    a.first += z2, ++a.second;
    auto& w = t.by_window[comps[i].window];
    w.first += z2, ++w.second;
    auto& c = t.cells[{comps[i].region, comps[i].window}];
    c.first += z2, ++c.second;
  }
  for (const auto& [k, v] : t.by_region) t.ranked.emplace_back(std::sqrt(v.first / v.second), k);
  std::sort(t.ranked.rbegin(), t.ranked.rend());
  return t;
}

// The final verdict's reason, and the cost of another repeat: its runs and their measured time (the
// mean of the repeats so far).
struct Closing {
  std::string reason;
  double cost_runs = 0, cost_seconds = 0;
};

Closing closing(const std::vector<RepeatResult>& reps, const Agreement& agreement) {
  Closing c;
  for (const auto& r : reps) c.cost_runs += r.runs, c.cost_seconds += r.run_seconds;
  c.cost_runs /= static_cast<double>(reps.size());
  c.cost_seconds /= static_cast<double>(reps.size());
  if (agreement.agreed) {
    for (const auto& r : reps)
      if (r.verdict.kind == agreement.kind && r.verdict.effect == agreement.effect) {
        c.reason = r.verdict.reason;
        break;
      }
  } else {
    c.reason = "the repeats with independent seed bases disagree; resolving it needs more repeats: about " + text(c.cost_runs, 6) +
               " runs and " + text(c.cost_seconds / 60, 6) + " core-minutes each (measured), e.g. --max-seed-bases " +
               std::to_string(reps.size() + 2) + " (the runs made so far are reused)";
  }
  return c;
}

// One repeat's verdict and each candidate's numbers.
io::Json repeat_json(const RepeatResult& x) {
  io::Json effects = io::Json::array(), variants = io::Json::array(), pairs = io::Json::array();
  for (const auto& e : x.effects) {
    const auto& f = e.fit;
    effects.push_back({{"name", e.spec->name}, {"fitted", num(f.theta)}, {"sigma", num(f.sigma)}, {"sigma_data", num(f.sigma_data)},
                       {"at_prior_edge", f.at_prior_edge}, {"consistent_with_off", f.consistent_with_off},
                       {"held_test", held_json(f.held)}, {"p_held_after", num(f.held_after.p)},
                       {"detection_limit", num(e.limits.empty() ? kNaN : e.limits[0].value)}});
  }
  for (const auto& v : x.variants)
    variants.push_back({{"name", v.spec->name + "=" + v.variant}, {"selected", v.selected}, {"improvement_cal", num(v.improvement_cal)},
                        {"sees", !v.fit.consistent_with_off}, {"held_test", held_json(v.fit.held)},
                        {"p_held_after", num(v.fit.held_after.p)}, {"gap_power", num(v.power)}});
  for (const auto& p : x.pairs)
    pairs.push_back({{"name", pair_name(x, p)}, {"fitted", io::Json::array({num(p.fit.theta_a), num(p.fit.theta_b)})},
                     {"sigma", io::Json::array({num(p.fit.sigma_a), num(p.fit.sigma_b)})}, {"held_test", held_json(p.fit.held)},
                     {"p_held_after", num(p.fit.held_after.p)}});
  return {{"seed_base", x.seed_base}, {"runs", x.runs},           {"runs_made", x.runs_made},
          {"run_seconds", num(x.run_seconds)}, {"flagged_runs", x.flagged_runs}, {"verdict", verdict_json(x.verdict)},
          {"before", test_json(x.before_test)}, {"gap_from_pairs", x.gap_from_pairs}, {"effects", effects},
          {"variants", variants},          {"pairs", pairs}};
}

// Repeat 1's fit of one effect in full.
io::Json effect_json(const StudySetup& s, const RepeatResult& R, const EffectResult& x) {
  const auto& f = x.fit;
  io::Json design = io::Json::array(), refinements = io::Json::array(), limits = io::Json::array(), profile = io::Json::array();
  for (std::size_t p = 1; p < x.points.size(); ++p) design.push_back({{"value", num(x.points[p].theta)}, {"runs", x.points[p].runs.size()}});
  for (const auto& r : x.refinements) refinements.push_back(r);
  for (const auto& l : x.limits) limits.push_back({{"set", l.set}, {"value", num(l.value)}});
  for (std::size_t k = 0; k < f.grid.size(); k += 10) profile.push_back(io::Json::array({num(f.grid[k]), num(f.profile[k])}));
  return {{"name", x.spec->name},
          {"parameter", x.spec->parameter},
          {"unit", x.spec->unit},
          {"prior", io::Json::array({num(x.spec->lo), num(x.spec->hi)})},
          {"off", num(x.spec->off)},
          {"design", design},
          {"refinements", refinements},
          {"fitted", num(f.theta)},
          {"sigma", num(f.sigma)},
          {"sigma_data", num(f.sigma_data)},
          {"surrogate_share", num(f.surrogate_share())},
          {"at_prior_edge", f.at_prior_edge},
          {"consistent_with_off", f.consistent_with_off},
          {"improvement_cal", num(x.improvement_cal)},
          {"detection_limit", num(x.limits.empty() ? kNaN : x.limits[0].value)},
          {"detection_limits", limits},
          {"held_test", held_json(f.held)},
          {"cal_after", test_json(f.cal_after)},
          {"held_after", test_json(f.held_after)},
          {"chi2_cal", num(f.cal_after.q)},
          {"chi2_held", num(f.held_after.q)},
          {"dof_held", f.held_after.parts},
          {"p_held", num(f.held_after.p)},
          {"shrink_held", num(shrink(f.after, R.before, s.held))},
          {"shrink_total", num(shrink(f.after, R.before, {}))},
          {"noise", {{"components_with_slope", x.noise_slopes}, {"outlier_points", x.outlier_points}, {"dropped_values", x.dropped_values}}},
          {"profile", profile},
          {"components", gaps_json(s.comps, f.after, s.cal)}};
}

io::Json variant_json(const StudySetup& s, const RepeatResult& R, const VariantResult& v) {
  io::Json sets = io::Json::array();
  for (const auto& k : v.sets) sets.push_back(k);
  return {{"entry", v.spec->name},
          {"variant", v.variant},
          {"name", v.spec->name + "=" + v.variant},
          {"set", sets},
          {"selected", v.selected},
          {"improvement_cal", num(v.improvement_cal)},
          {"sees", !v.fit.consistent_with_off},
          {"gap_power", num(v.power)},
          {"held_test", held_json(v.fit.held)},
          {"held_after", test_json(v.fit.held_after)},
          {"p_held", num(v.fit.held_after.p)},
          {"shrink_held", num(shrink(v.fit.after, R.before, s.held))},
          {"components", gaps_json(s.comps, v.fit.after, s.cal)}};
}

io::Json pair_json(const StudySetup& s, const RepeatResult& R, const PairResult& p) {
  return {{"name", pair_name(R, p)},
          {"joint", p.joint},
          {"fitted", io::Json::array({num(p.fit.theta_a), num(p.fit.theta_b)})},
          {"sigma", io::Json::array({num(p.fit.sigma_a), num(p.fit.sigma_b)})},
          {"at_prior_edge", p.fit.at_prior_edge},
          {"consistent_with_off", p.fit.consistent_with_off},
          {"held_test", held_json(p.fit.held)},
          {"p_held", num(p.fit.held_after.p)},
          {"shrink_held", num(shrink(p.fit.after, R.before, s.held))}};
}

io::Json gaps_by_json(const GapTables& t) {
  io::Json by_region = io::Json::array(), by_window = io::Json::array(), map = io::Json::array();
  for (const auto& [z, region] : t.ranked)
    by_region.push_back({{"region", region}, {"rms_z", num(z)}, {"components", t.by_region.at(region).second}});
  for (const auto& [k, v] : t.by_window) by_window.push_back({{"window", k}, {"rms_z", num(std::sqrt(v.first / v.second))}, {"components", v.second}});
  for (const auto& [k, v] : t.cells) map.push_back({{"region", k.first}, {"window", k.second}, {"rms_z", num(std::sqrt(v.first / v.second))}});
  return {{"gap_by_region", by_region}, {"gap_by_window", by_window}, {"gap_map", map}};
}

io::Json diagnosis_json(const StudySetup& s, const std::vector<RepeatResult>& reps, const Agreement& agreement, double wall,
                        const Closing& c, const GapTables& t) {
  const DiagnoseOptions& o = s.options;
  const RepeatResult& R = reps[0];
  io::Json d;
  d["format"] = "sandshot-diagnosis/2";
  d["cases"] = o.case_files;
  d["case"] = o.case_files[0];
  d["observed"] = o.observed_files;
  d["catalogue"] = s.catalogue_file;
  d["settings"] = {{"ensemble", o.ensemble},   {"design", o.design},
                   {"repeats", o.repeats},     {"refine", o.refine},
                   {"pairs", o.pairs},         {"alpha", num(o.alpha)},
                   {"seed_base", o.seed_base}, {"seed_bases", o.seed_bases},
                   {"max_seed_bases", o.max_seed_bases}, {"calibration_case", o.calibration_case},
                   {"wall_seconds", num(wall)}};
  d["verdict"] = {{"kind", agreement.kind},     {"effect", agreement.effect},
                  {"agreeing", agreement.agreeing}, {"repeats", agreement.repeats},
                  {"p_before", num(R.verdict.p_before)}, {"reason", c.reason},
                  {"cost_per_repeat", {{"runs", num(c.cost_runs)}, {"core_seconds", num(c.cost_seconds)}}}};
  d["repeats"] = io::Json::array();
  for (const auto& x : reps) d["repeats"].push_back(repeat_json(x));
  d["before"] = {{"chi2", num(R.before_test.q)},       {"dof", R.before_test.parts},
                 {"p", num(R.before_test.p)},          {"test", test_json(R.before_test)},
                 {"chi2_held", num(R.before_held.q)},  {"dof_held", R.before_held.parts},
                 {"rms_z", num(rms_z(R.before, {}))},  {"components", gaps_json(s.comps, R.before, s.cal)}};
  d.update(gaps_by_json(t));
  d["effects"] = io::Json::array();
  for (const auto& x : R.effects) d["effects"].push_back(effect_json(s, R, x));
  d["variants"] = io::Json::array();
  for (const auto& v : R.variants) d["variants"].push_back(variant_json(s, R, v));
  d["pairs"] = io::Json::array();
  for (const auto& p : R.pairs) d["pairs"].push_back(pair_json(s, R, p));
  d["screened_pairs"] = io::Json::array();
  for (const auto& p : R.screened)
    d["screened_pairs"].push_back({{"name", pair_name(R, p)}, {"fitted", io::Json::array({num(p.fit.theta_a), num(p.fit.theta_b)})},
                                   {"improvement_over_single", num(p.improvement_over_single)}, {"held_z", num(p.fit.held.z)}});
  return d;
}
// report.md: the verdict and the repeats.
void markdown_verdict(std::ostringstream& md, const StudySetup& s, const std::vector<RepeatResult>& reps, const Agreement& agreement,
                      double wall, const Closing& c) {
  const DiagnoseOptions& o = s.options;
  md << "# Sim-to-real gap diagnosis\n\nCases";
  for (const auto& f : o.case_files) md << " `" << f << "`";
  md << ", observations";
  for (const auto& f : o.observed_files) md << " `" << f << "`";
  md << ", catalogue `" << s.catalogue_file << "`.\nBase ensemble " << o.ensemble << " seeds; per effect " << o.design << " values x " << o.repeats
     << " seeds (common random numbers with the base), " << o.refine << " round(s) of sequential design; per variant " << o.ensemble
     << " seeds; joint designs for the pairs of the " << o.pairs << " best singles; test size alpha = " << n3(o.alpha) << "; " << reps.size()
     << " repeat(s) with independent seed bases; " << n3(wall / 60) << " min wall.\n\n";
  md << "## Verdict\n\n**" << agreement.kind << "**" << (agreement.effect.empty() ? "" : ": `" + agreement.effect + "`") << " (" << agreement.agreeing
     << " of " << agreement.repeats << " repeats agree). "
     << (c.reason.empty() ? std::string() : std::string(1, static_cast<char>(std::toupper(static_cast<unsigned char>(c.reason[0])))) + c.reason.substr(1))
     << ".\n\n";
  md << "| repeat | seed base | verdict | named | held-out Z | power | base p | runs (made) | run time |\n|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& x : reps)
    md << "| " << x.repeat + 1 << " | " << x.seed_base << " | " << x.verdict.kind << " | " << x.verdict.effect << " | " << n3(x.verdict.held_z)
       << " | " << n3(x.verdict.power) << " | " << n3(x.verdict.p_before) << " | " << x.runs << " (" << x.runs_made << ") | "
       << n3(x.run_seconds / 60) << " min |\n";
}

// report.md: where the base model's gap lies (repeat 1).
void markdown_gaps(std::ostringstream& md, const RepeatResult& R, const GapTables& t) {
  md << "\n## Where the gap lies (base model, repeat 1)\n\nTotal chi2 " << n3(R.before_test.q) << " over " << R.before_test.parts
     << " parts (correlated: effective dof " << n3(R.before_test.dof()) << ", scale " << n3(R.before_test.scale()) << "; p = " << n3(R.before_test.p)
     << "), rms z " << n3(rms_z(R.before, {})) << "; " << R.flagged_runs << " runs of this repeat had an outcome flag set.\n\n"
     << "| region | rms z | components |\n|---|---|---|\n";
  for (const auto& [z, name] : t.ranked) md << "| " << name << " | " << n3(z) << " | " << t.by_region.at(name).second << " |\n";
  md << "\n| window | rms z | components |\n|---|---|---|\n";
  for (const auto& [k, v] : t.by_window) md << "| " << k << " | " << n3(std::sqrt(v.first / v.second)) << " | " << v.second << " |\n";
}

// report.md: each effect's fit per repeat, and the detection limits (repeat 1).
void markdown_effects(std::ostringstream& md, const StudySetup& s, const std::vector<RepeatResult>& reps) {
  const DiagnoseOptions& o = s.options;
  const RepeatResult& R = reps[0];
  md << "\n![gap map](gap_map.png)\n\n## Effects\n\nFitted value ± sd per repeat (the sd includes the response surface's own "
        "uncertainty; its share in repeat 1 in brackets). Held-out test: Z of the base model's held-out gaps projected on the gaps "
        "the fit predicts, significant above " << n3(normal_quantile(1 - o.alpha)) << "; power = its probability to be significant were the fit true.\n\n"
     << "| effect | parameter |";
  for (const auto& x : reps) md << " repeat " << x.repeat + 1 << " |";
  md << " held-out Z | power | held-out p after | held-out shrink | noise slopes / outlier points |\n|---|---|";
  for (std::size_t r = 0; r < reps.size(); ++r) md << "---|";
  md << "---|---|---|---|---|\n";
  for (std::size_t e = 0; e < R.effects.size(); ++e) {
    const auto& x = R.effects[e];
    md << "| " << x.spec->name << " | " << x.spec->parameter << " (" << x.spec->unit << ") |";
    for (const auto& rr : reps) {
      const auto& f = rr.effects[e].fit;
      md << " " << n3(f.theta) << " ± " << n3(f.sigma) << (rr.repeat == 0 ? " [" + n3(f.surrogate_share()) + "]" : "")
         << (f.at_prior_edge ? " (prior edge)" : f.consistent_with_off ? " (within 2 sd of off)" : "") << " |";
    }
    md << " " << n3(x.fit.held.z) << " | " << n3(x.fit.held.power) << " | " << n3(x.fit.held_after.p) << " | "
       << n3(shrink(x.fit.after, R.before, s.held)) << " | " << x.noise_slopes << " / " << x.outlier_points << " |\n";
  }
  if (!R.effects.empty()) {
    md << "\n### Detection limits (repeat 1)\n\nThe value nearest off at which data made with the effect would show a significant gap with "
          "probability 1/2, on each set of observables (below it the effect is invisible to them: \"no significant gap\" is the right "
          "verdict).\n\n| effect |";
    for (const auto& l : R.effects[0].limits) md << " " << l.set << " |";
    md << "\n|---|";
    for (std::size_t k = 0; k < R.effects[0].limits.size(); ++k) md << "---|";
    md << "\n";
    for (const auto& x : R.effects) {
      md << "| " << x.spec->name << " |";
      for (const auto& l : x.limits) md << " " << limit_text(l.value) << " |";
      md << "\n";
    }
  }
}

// report.md: the discrete variants and the pairs (repeat 1).
void markdown_variants_and_pairs(std::ostringstream& md, const StudySetup& s, const RepeatResult& R) {
  if (!R.variants.empty()) {
    md << "\n## Discrete variants (repeat 1)\n\n| variant | calibration -2 ln L drop | selected | held-out Z | power | held-out p after | "
          "held-out shrink | power of the gap test were it true |\n|---|---|---|---|---|---|---|---|\n";
    for (const auto& v : R.variants)
      md << "| " << v.spec->name << "=" << v.variant << " | " << n3(v.improvement_cal) << (v.fit.consistent_with_off ? " (not seen)" : "") << " | "
         << (v.selected ? "yes" : "") << " | " << n3(v.fit.held.z) << " | " << n3(v.fit.held.power) << " | " << n3(v.fit.held_after.p) << " | "
         << n3(shrink(v.fit.after, R.before, s.held)) << " | " << n3(v.power) << " |\n";
  }
  if (!R.pairs.empty() || !R.screened.empty()) {
    md << "\n## Pairs (repeat 1)\n\n| pair | design | fitted | held-out Z | power | held-out p after |\n|---|---|---|---|---|---|\n";
    for (const auto& p : R.pairs)
      md << "| " << R.effects[p.a].spec->name << "+" << R.effects[p.b].spec->name << " | joint 2x2 | " << n3(p.fit.theta_a) << " ± "
         << n3(p.fit.sigma_a) << ", " << n3(p.fit.theta_b) << " ± " << n3(p.fit.sigma_b) << " | " << n3(p.fit.held.z) << " | "
         << n3(p.fit.held.power) << " | " << n3(p.fit.held_after.p) << " |\n";
    for (const auto& p : R.screened)
      md << "| " << R.effects[p.a].spec->name << "+" << R.effects[p.b].spec->name << " | additive screen | " << n3(p.fit.theta_a) << ", "
         << n3(p.fit.theta_b) << " | " << n3(p.fit.held.z) << " | " << n3(p.fit.held.power) << " | " << n3(p.fit.held_after.p) << " |\n";
  }
}

// report.md: every component of the base model (repeat 1).
void markdown_components(std::ostringstream& md, const StudySetup& s, const RepeatResult& R) {
  md << "\n![observables before and after](observables.png)\n\n## Components (base model, repeat 1)\n\n"
        "| component | set | region | observed | simulated | sigma | z | count: observed / model (z) |\n|---|---|---|---|---|---|---|---|\n";
  for (std::size_t i = 0; i < s.comps.size(); ++i)
    md << "| " << s.comps[i].label << " | " << (s.cal[i] ? "calibration" : "held-out") << " | " << s.comps[i].region << " | " << n4(s.comps[i].value)
       << " | " << n4(R.before[i].simulated) << " | " << n4(R.before[i].sigma) << " | " << n3(R.before[i].valid ? R.before[i].z : kNaN) << " | "
       << (R.before[i].count_valid ? n3(R.before[i].observed_fraction) + " / " + n3(R.before[i].probability) + " (" + n3(R.before[i].z_count()) + ")"
                                   : std::string("")) << " |\n";
  md << "\nMethod: cases/README.md, \"Diagnosis\".\n";
}

}  // namespace

void write_file(const std::filesystem::path& p, const std::string& text) {
  const std::filesystem::path tmp = p.string() + ".tmp";
  {
    std::ofstream f(tmp);
    if (!f) throw std::runtime_error(p.string() + ": cannot write");
    f << text;
    if (!f) throw std::runtime_error(p.string() + ": write failed");
  }
  std::filesystem::rename(tmp, p);
}

void write_report(const StudySetup& s, const std::vector<RepeatResult>& reps, const Agreement& agreement, double wall) {
  if (parallel::rank_of(MPI_COMM_WORLD) != 0 || reps.empty()) return;
  const RepeatResult& R = reps[0];
  const Closing c = closing(reps, agreement);
  const GapTables t = gap_tables(s.comps, R.before);
  write_file(fs::path(s.options.out_dir) / "diagnosis.json", io::json_text(diagnosis_json(s, reps, agreement, wall, c, t), 2));
  std::ostringstream md;
  markdown_verdict(md, s, reps, agreement, wall, c);
  markdown_gaps(md, R, t);
  markdown_effects(md, s, reps);
  markdown_variants_and_pairs(md, s, R);
  markdown_components(md, s, R);
  write_file(fs::path(s.options.out_dir) / "report.md", md.str());
}

}  // namespace sandshot::diagnose
