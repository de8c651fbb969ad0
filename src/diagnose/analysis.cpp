#include <sandshot/diagnose/analysis.hpp>

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <set>

namespace sandshot::diagnose {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Regularised upper incomplete gamma Q(a, x) (series below a + 1, Lentz continued fraction above).
double gamma_q(double a, double x) {
  if (x <= 0) return 1.0;
  const double gln = std::lgamma(a);
  if (x < a + 1) {
    double sum = 1.0 / a, term = sum, ap = a;
    for (int n = 0; n < 1000; ++n) {
      ap += 1;
      term *= x / ap;
      sum += term;
      if (std::abs(term) < std::abs(sum) * 1e-15) break;
    }
    return 1.0 - sum * std::exp(-x + a * std::log(x) - gln);
  }
  const double tiny = 1e-300;
  double b = x + 1 - a, c = 1 / tiny, d = 1 / b, h = d;
  for (int i = 1; i < 1000; ++i) {
    const double an = -i * (i - a);
    b += 2;
    d = an * d + b;
    if (std::abs(d) < tiny) d = tiny;
    c = b + an / c;
    if (std::abs(c) < tiny) c = tiny;
    d = 1 / d;
    const double del = d * c;
    h *= del;
    if (std::abs(del - 1) < 1e-15) break;
  }
  return std::exp(-x + a * std::log(x) - gln) * h;
}

double floor_of(const std::vector<double>& f, std::size_t i) { return i < f.size() ? f[i] : 0.0; }

Gap make_gap(const Component& c, double sim, double sim_var, double floor) {
  Gap g;
  g.simulated = sim;
  g.sigma = std::sqrt(c.uncertainty * c.uncertainty + std::max(0.0, sim_var) + floor * floor);
  g.valid = std::isfinite(sim) && std::isfinite(c.value) && g.sigma > 0;
  g.z = g.valid ? (sim - c.value) / g.sigma : kNaN;
  return g;
}

// The Delta chi2 = 1 half-width of a sampled chi2 curve around its minimum index.
double half_width(const std::vector<double>& theta, const std::vector<double>& chi2, std::size_t best) {
  const double target = chi2[best] + 1.0;
  const auto cross = [&](long step) {
    long j = static_cast<long>(best);
    while (j + step >= 0 && j + step < static_cast<long>(theta.size()) && chi2[static_cast<std::size_t>(j)] < target) j += step;
    const auto ju = static_cast<std::size_t>(j);
    if (chi2[ju] < target) return theta[ju];  // the prior edge
    const auto jp = static_cast<std::size_t>(j - step);
    const double w = (target - chi2[jp]) / (chi2[ju] - chi2[jp]);
    return theta[jp] + w * (theta[ju] - theta[jp]);
  };
  return 0.5 * (cross(+1) - cross(-1));
}
}  // namespace

EnsembleStats ensemble_stats(const std::vector<std::vector<double>>& runs) {
  EnsembleStats s;
  const std::size_t n = runs.empty() ? 0 : runs[0].size();
  s.mean.assign(n, kNaN);
  s.sd.assign(n, kNaN);
  s.n.assign(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    double sum = 0;
    int k = 0;
    for (const auto& r : runs)
      if (std::isfinite(r[i])) sum += r[i], ++k;
    s.n[i] = k;
    if (k == 0) continue;
    s.mean[i] = sum / k;
    double ss = 0;
    for (const auto& r : runs)
      if (std::isfinite(r[i])) ss += (r[i] - s.mean[i]) * (r[i] - s.mean[i]);
    s.sd[i] = k > 1 ? std::sqrt(ss / (k - 1)) : 0.0;
  }
  return s;
}

double chi2_survival(double chi2, int dof) {
  if (dof <= 0) return 1.0;
  return gamma_q(0.5 * dof, 0.5 * chi2);
}

std::vector<Gap> gaps(const std::vector<Component>& comps, const EnsembleStats& sim, const std::vector<double>& sd_floor) {
  std::vector<Gap> out;
  for (std::size_t i = 0; i < comps.size(); ++i) {
    const double var = sim.n[i] > 0 ? sim.sd[i] * sim.sd[i] / sim.n[i] : 0.0;
    out.push_back(make_gap(comps[i], sim.mean[i], var, floor_of(sd_floor, i)));
  }
  return out;
}

double chi2_critical(double alpha, int dof) {
  double lo = 0, hi = std::max(10.0, 10.0 * dof);
  while (chi2_survival(hi, dof) > alpha) hi *= 2;
  for (int k = 0; k < 200 && hi - lo > 1e-10 * hi; ++k) {
    const double mid = 0.5 * (lo + hi);
    (chi2_survival(mid, dof) > alpha ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

double detection_limit(const ResponseSurface& rs, double off, const std::vector<Gap>& before, double alpha) {
  int dof = 0;
  for (std::size_t i = 0; i < before.size(); ++i) dof += before[i].valid ? 1 : 0;
  if (dof == 0) return kNaN;
  const double needed = chi2_critical(alpha, dof) - dof;
  const double far = std::abs(rs.hi - off) >= std::abs(off - rs.lo) ? rs.hi : rs.lo;
  constexpr int kSteps = 400;
  for (int k = 1; k <= kSteps; ++k) {
    const double theta = off + (far - off) * k / kSteps;
    double lambda = 0;
    for (std::size_t i = 0; i < before.size(); ++i) {
      if (!before[i].valid || i >= rs.usable.size() || !rs.usable[i]) continue;
      const double d = rs.mean(i, theta) - rs.mean(i, off);
      lambda += (d * d - rs.difference_variance(i, theta, off)) / (before[i].sigma * before[i].sigma);
    }
    if (lambda >= needed) return theta;
  }
  return kNaN;
}

std::vector<double> noise_floor(const std::vector<double>& pooled_sd, const EnsembleStats& sim) {
  std::vector<double> f(sim.sd.size(), 0.0);
  for (std::size_t i = 0; i < f.size(); ++i) {
    const double p = i < pooled_sd.size() ? pooled_sd[i] : 0.0, sd = std::isfinite(sim.sd[i]) ? sim.sd[i] : 0.0;
    if (p > sd) f[i] = std::sqrt((p * p - sd * sd) / std::max(1, sim.n[i]));
  }
  return f;
}

std::vector<double> with_process_scatter(const std::vector<double>& floor, const std::vector<double>& pooled_sd,
                                         const std::vector<Component>& comps) {
  std::vector<double> out(comps.size(), 0.0);
  for (std::size_t i = 0; i < comps.size(); ++i) {
    const double f = floor_of(floor, i), p = i < pooled_sd.size() && std::isfinite(pooled_sd[i]) ? pooled_sd[i] : 0.0;
    out[i] = std::sqrt(f * f + p * p / std::max(1, comps[i].realizations));
  }
  return out;
}

double chi2_of(const std::vector<Gap>& g, const std::vector<char>& mask, int* dof) {
  double chi2 = 0;
  int n = 0;
  for (std::size_t i = 0; i < g.size(); ++i)
    if (g[i].valid && (mask.empty() || mask[i])) chi2 += g[i].z * g[i].z, ++n;
  if (dof) *dof = n;
  return chi2;
}

double rms_z(const std::vector<Gap>& g, const std::vector<char>& mask) {
  int n = 0;
  const double chi2 = chi2_of(g, mask, &n);
  return n > 0 ? std::sqrt(chi2 / n) : kNaN;
}

double ResponseSurface::mean(std::size_t i, double theta) const {
  const double t = (theta - lo) / (hi - lo);
  const auto& c = coef[i];
  return c[0] + c[1] * t + c[2] * t * t;
}

double ResponseSurface::mean_variance(std::size_t i, double theta) const {
  const double t = (theta - lo) / (hi - lo);
  const double b[3] = {1, t, t * t};
  double v = 0;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) v += b[r] * cov[i][static_cast<std::size_t>(3 * r + c)] * b[c];
  return v;
}

double ResponseSurface::difference_variance(std::size_t i, double a, double b) const {
  const double ta = (a - lo) / (hi - lo), tb = (b - lo) / (hi - lo);
  const double d[3] = {0, ta - tb, ta * ta - tb * tb};
  double v = 0;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) v += d[r] * cov[i][static_cast<std::size_t>(3 * r + c)] * d[c];
  return v;
}

ResponseSurface fit_response_surface(const std::vector<DesignPoint>& points, double lo, double hi, std::size_t n_components) {
  ResponseSurface rs;
  rs.lo = lo;
  rs.hi = hi;
  rs.coef.assign(n_components, {kNaN, kNaN, kNaN});
  rs.cov.assign(n_components, {});
  rs.noise_sd.assign(n_components, 0.0);
  rs.usable.assign(n_components, 0);
  for (std::size_t i = 0; i < n_components; ++i) {
    std::vector<double> t, m, w;
    double ss = 0;
    int dof = 0;
    for (const auto& p : points) {
      std::vector<double> v;
      for (const auto& r : p.runs)
        if (std::isfinite(r[i])) v.push_back(r[i]);
      if (v.empty()) continue;
      double mean = 0;
      for (double x : v) mean += x;
      mean /= static_cast<double>(v.size());
      for (double x : v) ss += (x - mean) * (x - mean);
      dof += static_cast<int>(v.size()) - 1;
      t.push_back((p.theta - lo) / (hi - lo));
      m.push_back(mean);
      w.push_back(static_cast<double>(v.size()));
    }
    const std::size_t distinct = std::set<double>(t.begin(), t.end()).size();
    if (distinct < 2) continue;
    const int order = distinct >= 3 ? 3 : 2;  // quadratic where three thetas exist, else a line
    const double noise = dof > 0 ? std::sqrt(ss / dof) : 0.0;
    Eigen::MatrixXd X(static_cast<Eigen::Index>(t.size()), order);
    Eigen::VectorXd y(static_cast<Eigen::Index>(t.size())), W(static_cast<Eigen::Index>(t.size()));
    for (std::size_t k = 0; k < t.size(); ++k) {
      const auto r = static_cast<Eigen::Index>(k);
      for (int c = 0; c < order; ++c) X(r, c) = std::pow(t[k], c);
      y(r) = m[k];
      W(r) = w[k];
    }
    const Eigen::MatrixXd XtW = X.transpose() * W.asDiagonal();
    const Eigen::MatrixXd A = XtW * X;
    const Eigen::VectorXd beta = A.ldlt().solve(XtW * y);
    // Coefficient covariance: noise^2 (X^T N X)^-1; where the points' means scatter about the fit more
    // than the run noise explains (a shape the quadratic misses), that larger scatter is used.
    double lack = 0;
    const Eigen::VectorXd res = y - X * beta;
    for (Eigen::Index k = 0; k < res.size(); ++k) lack += W(k) * res(k) * res(k);
    const double lack_var = res.size() > order ? lack / static_cast<double>(res.size() - order) : 0.0;
    const double var = std::max(noise * noise, lack_var);
    const Eigen::MatrixXd C = A.inverse() * var;
    for (int c = 0; c < 3; ++c) rs.coef[i][static_cast<std::size_t>(c)] = c < order ? beta(c) : 0.0;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) rs.cov[i][static_cast<std::size_t>(3 * r + c)] = (r < order && c < order) ? C(r, c) : 0.0;
    rs.noise_sd[i] = noise;
    rs.usable[i] = 1;
  }
  return rs;
}

std::vector<char> calibration_mask(const std::vector<Component>& comps, const std::vector<std::string>& calibration_names) {
  std::vector<char> mask(comps.size(), 0);
  if (!calibration_names.empty()) {
    const std::set<std::string> names(calibration_names.begin(), calibration_names.end());
    for (std::size_t i = 0; i < comps.size(); ++i) mask[i] = names.count(comps[i].observation) ? 1 : 0;
    return mask;
  }
  std::map<std::string, std::size_t> points;  // per multi-point observation: its number of components
  for (const auto& c : comps)
    if (c.kind != Kind::scalar) ++points[c.observation];
  std::map<std::string, std::size_t> seen;
  std::size_t scalars = 0;
  for (std::size_t i = 0; i < comps.size(); ++i) {
    if (comps[i].kind == Kind::scalar) {
      mask[i] = scalars++ % 2 == 0 ? 1 : 0;
    } else {
      const std::size_t n = points[comps[i].observation], k = seen[comps[i].observation]++;
      mask[i] = 2 * k < n ? 1 : 0;  // the first ceil(n/2) points
    }
  }
  return mask;
}

EffectFit fit_effect(const ResponseSurface& rs, const std::vector<Component>& comps, const std::vector<char>& calibration,
                     const std::vector<double>& sd_floor) {
  const auto gaps_at = [&](double theta) {
    std::vector<Gap> g;
    for (std::size_t i = 0; i < comps.size(); ++i) {
      if (!rs.usable[i]) {
        g.push_back(Gap{});
        continue;
      }
      g.push_back(make_gap(comps[i], rs.mean(i, theta), rs.mean_variance(i, theta), floor_of(sd_floor, i)));
    }
    return g;
  };
  std::vector<char> held(calibration.size());
  for (std::size_t i = 0; i < held.size(); ++i) held[i] = calibration[i] ? 0 : 1;
  constexpr int kGrid = 401;
  std::vector<double> theta(kGrid), chi2(kGrid);
  std::size_t best = 0;
  for (int k = 0; k < kGrid; ++k) {
    const auto ku = static_cast<std::size_t>(k);
    theta[ku] = rs.lo + (rs.hi - rs.lo) * k / (kGrid - 1);
    chi2[ku] = chi2_of(gaps_at(theta[ku]), calibration);
    if (chi2[ku] < chi2[best]) best = ku;
  }
  EffectFit f;
  f.theta = theta[best];
  f.after = gaps_at(f.theta);
  f.chi2_cal = chi2_of(f.after, calibration, &f.dof_cal);
  f.chi2_held = chi2_of(f.after, held, &f.dof_held);
  // The Delta chi2 = 1 half-width, inflated by sqrt(chi2/dof) when the fit is poor (the PDG scale factor).
  const int dof = std::max(1, f.dof_cal - 1);
  const double scale = std::max(1.0, std::sqrt(f.chi2_cal / dof));
  f.sigma = half_width(theta, chi2, best) * scale;
  f.at_prior_edge = best == 0 || best + 1 == theta.size();
  return f;
}

PairFit fit_pair(const ResponseSurface& a, double off_a, const ResponseSurface& b, double off_b, const EnsembleStats& base,
                 const std::vector<Component>& comps, const std::vector<char>& calibration, const std::vector<double>& sd_floor) {
  const auto gaps_at = [&](double ta, double tb) {
    std::vector<Gap> g;
    for (std::size_t i = 0; i < comps.size(); ++i) {
      if (!a.usable[i] || !b.usable[i] || base.n[i] == 0) {
        g.push_back(Gap{});
        continue;
      }
      const double m = base.mean[i] + (a.mean(i, ta) - a.mean(i, off_a)) + (b.mean(i, tb) - b.mean(i, off_b));
      const double v = base.sd[i] * base.sd[i] / base.n[i] + a.mean_variance(i, ta) + b.mean_variance(i, tb);
      g.push_back(make_gap(comps[i], m, v, floor_of(sd_floor, i)));
    }
    return g;
  };
  std::vector<char> held(calibration.size());
  for (std::size_t i = 0; i < held.size(); ++i) held[i] = calibration[i] ? 0 : 1;
  constexpr int kGrid = 81;
  PairFit f;
  double best = std::numeric_limits<double>::infinity();
  std::vector<std::vector<double>> chi2(kGrid, std::vector<double>(kGrid));
  int ba = 0, bb = 0;
  for (int i = 0; i < kGrid; ++i)
    for (int j = 0; j < kGrid; ++j) {
      const double ta = a.lo + (a.hi - a.lo) * i / (kGrid - 1), tb = b.lo + (b.hi - b.lo) * j / (kGrid - 1);
      const double c = chi2_of(gaps_at(ta, tb), calibration);
      chi2[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)] = c;
      if (c < best) best = c, ba = i, bb = j;
    }
  f.theta_a = a.lo + (a.hi - a.lo) * ba / (kGrid - 1);
  f.theta_b = b.lo + (b.hi - b.lo) * bb / (kGrid - 1);
  f.at_prior_edge = ba == 0 || ba == kGrid - 1 || bb == 0 || bb == kGrid - 1;
  f.after = gaps_at(f.theta_a, f.theta_b);
  f.chi2_cal = chi2_of(f.after, calibration, &f.dof_cal);
  f.chi2_held = chi2_of(f.after, held, &f.dof_held);
  // Profile half-widths along each axis through the minimum (conditional, not marginal: a lower bound).
  std::vector<double> ta(kGrid), tb(kGrid), ca(kGrid), cb(kGrid);
  for (int k = 0; k < kGrid; ++k) {
    const auto ku = static_cast<std::size_t>(k);
    ta[ku] = a.lo + (a.hi - a.lo) * k / (kGrid - 1);
    tb[ku] = b.lo + (b.hi - b.lo) * k / (kGrid - 1);
    ca[ku] = chi2[ku][static_cast<std::size_t>(bb)];
    cb[ku] = chi2[static_cast<std::size_t>(ba)][ku];
  }
  f.sigma_a = half_width(ta, ca, static_cast<std::size_t>(ba));
  f.sigma_b = half_width(tb, cb, static_cast<std::size_t>(bb));
  return f;
}

bool consistent_with_off(double theta, double sigma, double off) { return std::abs(theta - off) < 2 * sigma; }

Verdict decide(double chi2_before, int dof_before, double chi2_held_before, const std::vector<Candidate>& candidates,
               double alpha, double min_improvement) {
  Verdict v;
  v.p_before = chi2_survival(chi2_before, dof_before);
  const auto p_total = [](const Candidate& c) {
    return chi2_survival(c.chi2_cal + c.chi2_held, std::max(1, c.dof_cal + c.dof_held - c.parameters));
  };
  const Candidate* best_partial = nullptr;
  for (const auto& c : candidates)
    if (!best_partial || c.chi2_held < best_partial->chi2_held) best_partial = &c;
  if (v.p_before >= alpha) {
    v.kind = "no significant gap";
    v.p_after = v.p_before;
    v.reason = "the base model's gap is within the combined measurement and simulation noise (p = " +
               std::to_string(v.p_before) + " >= " + std::to_string(alpha) + ")";
    return v;
  }
  // No held-out observations (e.g. a single measured number): nothing can validate a fit. Name the
  // effects whose calibration fit closes the gap; more than one means the data cannot tell them apart.
  const bool no_held = std::all_of(candidates.begin(), candidates.end(), [](const Candidate& c) { return c.dof_held == 0; });
  if (no_held) {
    std::vector<const Candidate*> closing;
    for (const auto& c : candidates)
      if (c.parameters == 1 && !c.at_prior_edge && !c.consistent_with_off && chi2_before - c.chi2_cal >= min_improvement &&
          chi2_survival(c.chi2_cal, std::max(1, c.dof_cal)) >= alpha)
        closing.push_back(&c);
    std::string names;
    for (const auto* c : closing) names += (names.empty() ? "" : ", ") + c->name;
    if (closing.size() == 1) {
      v.kind = "explained, not validated";
      v.effect = closing[0]->name;
      v.p_after = chi2_survival(closing[0]->chi2_cal, std::max(1, closing[0]->dof_cal));
      v.reason = "only " + names + " closes the gap, but there are no held-out observations to test it on";
    } else if (closing.size() > 1) {
      v.kind = "under-determined";
      v.effect = names;
      v.reason = "each of " + names + " closes the gap on its own; with no held-out observations the data cannot tell them apart";
    } else {
      v.kind = "not explained by the catalogue";
      v.reason = "no effect of the catalogue closes the gap within its prior (and there are no held-out observations)";
    }
    return v;
  }
  for (int parameters : {1, 2}) {
    const Candidate* best = nullptr;
    for (const auto& c : candidates) {
      if ((c.parameters == 1) != (parameters == 1) || c.at_prior_edge || c.consistent_with_off) continue;
      const bool improves = chi2_held_before - c.chi2_held >= min_improvement;
      // The held-out gap within noise decides; the calibration chi2 of a few re-runs is too noisy to veto
      // (it is reported as p_after).
      const bool within_noise = chi2_survival(c.chi2_held, std::max(1, c.dof_held)) >= alpha;
      if (improves && within_noise && (!best || c.chi2_held < best->chi2_held)) best = &c;
    }
    if (best) {
      v.kind = "explained";
      v.effect = best->name;
      v.p_after = p_total(*best);
      v.reason = "adding " + best->name + " brings the held-out gap within noise (held-out chi2 " +
                 std::to_string(chi2_held_before) + " -> " + std::to_string(best->chi2_held) + " over " +
                 std::to_string(best->dof_held) + " components)";
      return v;
    }
  }
  v.kind = "not explained by the catalogue";
  if (best_partial) {
    v.effect = best_partial->name;
    v.p_after = p_total(*best_partial);
  }
  v.reason = "no effect or pair of the catalogue brings the held-out gap within noise at a value inside its prior and "
             "2 sigma away from off" +
             (best_partial ? " (best: " + best_partial->name + ", held-out chi2 " + std::to_string(chi2_held_before) + " -> " +
                                 std::to_string(best_partial->chi2_held) + ")"
                           : std::string());
  return v;
}

}  // namespace sandshot::diagnose
