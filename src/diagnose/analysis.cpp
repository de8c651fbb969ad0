#include <sandshot/diagnose/analysis.hpp>
#include <sandshot/core/random.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <set>

namespace sandshot::diagnose {

double huber(double z) {
  const double a = std::abs(z);
  return a <= kHuber ? z * z : 2 * kHuber * a - kHuber * kHuber;
}

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The Delta = 1 half-width of a sampled objective around its minimum index (an edge stops the search).
double half_width(const std::vector<double>& theta, const std::vector<double>& obj, std::size_t best) {
  const double target = obj[best] + 1.0;
  const auto cross = [&](long step) {
    long j = static_cast<long>(best);
    while (j + step >= 0 && j + step < static_cast<long>(theta.size()) && obj[static_cast<std::size_t>(j)] < target) j += step;
    const auto ju = static_cast<std::size_t>(j);
    if (obj[ju] < target || ju == best) return theta[ju];  // the prior's edge
    const auto jp = static_cast<std::size_t>(j - step);
    const double w = (target - obj[jp]) / (obj[ju] - obj[jp]);
    return theta[jp] + w * (theta[ju] - theta[jp]);
  };
  return 0.5 * (cross(+1) - cross(-1));
}

std::size_t argmin(const std::vector<double>& v) {
  std::size_t b = 0;
  for (std::size_t k = 1; k < v.size(); ++k)
    if (v[k] < v[b]) b = k;
  return b;
}

// The count a component's observation shows: for a flag the flagged realizations, else those with a value.
int observed_count(const Component& c) {
  if (c.flag) return std::clamp(static_cast<int>(std::lround(c.value * c.realizations)), 0, c.realizations);
  return std::clamp(c.present, 0, c.realizations);
}

// One component's outcome counts at a design point: flags count flagged runs among all; other components
// count runs with a value among the unflagged ones.
void count_point(const std::vector<RunRecord>& runs, std::size_t i, bool flag, double& k, double& n) {
  k = n = 0;
  for (const auto& r : runs) {
    const double v = r.values[i];
    if (flag) {
      if (!std::isfinite(v)) continue;
      n += 1;
      k += v > 0.5 ? 1 : 0;
    } else {
      if (r.flagged_at(i)) continue;
      n += 1;
      k += std::isfinite(v) ? 1 : 0;
    }
  }
}

std::vector<double> unflagged_values(const std::vector<RunRecord>& runs, std::size_t i) {
  std::vector<double> v;
  for (const auto& r : runs)
    if (!r.flagged_at(i)) v.push_back(r.values[i]);
  return v;
}

double objective_part(const Gap& g) { return g.valid ? huber(g.z) + std::log(g.sigma * g.sigma) : 0.0; }

// The held-out chi-square after a fit whose parameters are uncertain (covariance C): the residuals'
// covariance grows by J C J^T, so each variance by its diagonal and their correlation by the rest (a
// rank-p term that the run-to-run correlation lacks); then the chi-square test.
ChiSquareTest adequacy(const std::vector<Gap>& after, const Eigen::MatrixXd& J, const Eigen::MatrixXd& C, const std::vector<char>& mask,
                       const std::vector<Component>& comps, const Eigen::MatrixXd& correlation) {
  if (C.rows() == 0) return chi2_test(after, mask, comps, correlation);
  const auto n = static_cast<Eigen::Index>(after.size());
  Eigen::MatrixXd cov = z_correlation(after, comps, correlation);  // still in units of the old sigmas
  std::vector<Gap> g = after;
  std::vector<char> used(after.size(), 0);
  for (Eigen::Index a = 0; a < n; ++a) {
    const auto ia = static_cast<std::size_t>(a);
    used[ia] = g[ia].valid && (mask.empty() || mask[ia]) && J.row(a).allFinite();
    for (Eigen::Index b = 0; b < n; ++b) cov(a, b) *= after[ia].sigma * after[static_cast<std::size_t>(b)].sigma;
  }
  Eigen::MatrixXd Ju = J;
  for (Eigen::Index a = 0; a < n; ++a)
    if (!used[static_cast<std::size_t>(a)]) Ju.row(a).setZero();
  cov += Ju * C * Ju.transpose();
  Eigen::MatrixXd Rz = Eigen::MatrixXd::Identity(n, n);
  for (Eigen::Index a = 0; a < n; ++a) {
    const auto ia = static_cast<std::size_t>(a);
    if (!used[ia] || !(cov(a, a) > 0)) continue;
    g[ia].z *= after[ia].sigma / std::sqrt(cov(a, a));
    g[ia].sigma = std::sqrt(cov(a, a));
  }
  for (Eigen::Index a = 0; a < n; ++a)
    for (Eigen::Index b = 0; b < n; ++b)
      if (a != b && cov(a, a) > 0 && cov(b, b) > 0) Rz(a, b) = cov(a, b) / std::sqrt(cov(a, a) * cov(b, b));
  return chi2_test_rz(g, mask, Rz);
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

void Response::counts(std::size_t i, double theta, double& k, double& n) const {
  const auto& c = comps[i];
  k = n = 0;
  if (c.t.empty()) return;
  const double t = t_of(theta);
  std::size_t j = 0;
  while (j + 1 < c.t.size() && c.t[j + 1] <= t) ++j;
  if (j + 1 >= c.t.size() || t <= c.t[j]) {
    k = c.k[j], n = c.n[j];
    return;
  }
  const double w = (t - c.t[j]) / (c.t[j + 1] - c.t[j]);
  // Interpolate the probability and the count of runs behind it.
  const double pa = c.n[j] > 0 ? c.k[j] / c.n[j] : 0, pb = c.n[j + 1] > 0 ? c.k[j + 1] / c.n[j + 1] : 0;
  n = (1 - w) * c.n[j] + w * c.n[j + 1];
  k = ((1 - w) * pa + w * pb) * n;
}

Response build_response(const std::vector<DesignPoint>& in, double lo, double hi, double off, const std::vector<Component>& comps,
                        const std::vector<char>& flag_component, bool allow_slope) {
  Response r;
  r.lo = lo, r.hi = hi, r.off = off;
  // Points at one value (seeds added there by the sequential design) are one point.
  std::map<double, std::vector<RunRecord>> merged;
  for (const auto& p : in)
    for (const auto& run : p.runs) merged[p.theta].push_back(run);
  r.comps.resize(comps.size());
  for (std::size_t i = 0; i < comps.size(); ++i) {
    auto& c = r.comps[i];
    const bool flag = i < flag_component.size() && flag_component[i];
    std::vector<Replicates> reps;
    bool missing_somewhere = false;
    for (const auto& [theta, runs] : merged) {
      double k = 0, n = 0;
      count_point(runs, i, flag, k, n);
      c.t.push_back(r.t_of(theta));
      c.k.push_back(k);
      c.n.push_back(n);
      if (k < n) missing_somewhere = true;
      if (flag) continue;
      Replicates x;
      x.t = r.t_of(theta);
      for (double v : unflagged_values(runs, i))
        if (std::isfinite(v)) x.values.push_back(v);
      reps.push_back(x);
    }
    c.count_part = flag || missing_somewhere || comps[i].present < comps[i].realizations;
    if (flag) continue;
    c.noise = fit_noise(reps, allow_slope);
    std::vector<SurrogatePoint> pts;
    for (std::size_t g = 0; g < reps.size(); ++g) {
      double s = 0;
      int n = 0;
      for (std::size_t j = 0; j < reps[g].values.size(); ++j)
        if (!c.noise.dropped[g][j]) s += reps[g].values[j], ++n;
      if (n == 0) continue;
      pts.push_back({reps[g].t, s / n, c.noise.mean_variance(g, reps[g].t, n)});
    }
    if (!c.noise.valid()) continue;
    c.surface = Surrogate1D::fit(pts);
    c.usable = c.surface.usable();
  }
  return r;
}

BaseModel build_base(const DesignPoint& base, const std::vector<std::vector<Replicates>>& pooled, const std::vector<Component>& comps,
                     const std::vector<char>& flag_component) {
  BaseModel b;
  const std::size_t n = comps.size();
  b.mean.assign(n, kNaN);
  b.noise_variance.assign(n, 0.0);
  b.noise_dof.assign(n, 0.0);
  b.k.assign(n, 0.0);
  b.n.assign(n, 0.0);
  b.runs.assign(n, 0);
  b.count_part.assign(n, 0);
  b.dropped.assign(n, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    const bool flag = i < flag_component.size() && flag_component[i];
    count_point(base.runs, i, flag, b.k[i], b.n[i]);
    b.count_part[i] = flag || b.k[i] < b.n[i] || comps[i].present < comps[i].realizations;
    if (flag) continue;
    // The base point first, then the pooled design points (the same physics' noise, more runs).
    std::vector<Replicates> reps;
    Replicates x;
    x.t = 0;
    for (double v : unflagged_values(base.runs, i))
      if (std::isfinite(v)) x.values.push_back(v);
    reps.push_back(x);
    if (i < pooled.size())
      for (const auto& p : pooled[i]) reps.push_back(p);
    const NoiseModel m = fit_noise(reps, false);
    b.noise_variance[i] = m.variance(0);
    b.noise_dof[i] = m.dof;
    double s = 0;
    int k = 0;
    for (std::size_t j = 0; j < x.values.size(); ++j) {
      if (m.dropped[0][j]) {
        b.dropped[i] += 1;
        continue;
      }
      s += x.values[j], ++k;
    }
    b.runs[i] = k;
    if (k > 0 && m.valid()) b.mean[i] = s / k;
  }
  return b;
}

double Gap::z_count() const {
  if (!count_valid) return kNaN;
  return probability >= observed_fraction ? std::sqrt(count_chi2) : -std::sqrt(count_chi2);
}

Gap make_gap(const Component& c, double m, double mean_variance, double noise_variance, double noise_dof, bool count_part, double k_model,
             double n_model) {
  Gap g;
  g.simulated = m;
  if (!c.flag) {
    const double estimated = std::max(0.0, noise_variance) / std::max(1, c.realizations) + std::max(0.0, mean_variance);
    const double s2 = c.uncertainty * c.uncertainty + estimated;
    g.sigma = std::sqrt(s2);
    g.valid = std::isfinite(m) && std::isfinite(c.value) && std::isfinite(s2) && g.sigma > 0;
    // A value that most runs do not have is a particle's presence, not a measurement (a bin at a wall):
    // then only its count is compared.
    if (count_part && n_model > 0 && k_model < 0.5 * n_model) g.valid = false;
    const double dof = estimated > 0 ? s2 * s2 / (estimated * estimated) * std::max(noise_dof, 1e-6) : 1e9;
    g.z = g.valid ? normal_equivalent((m - c.value) / g.sigma, dof) : kNaN;
  } else {
    g.z = kNaN;
  }
  if (count_part && n_model > 0) {
    g.count_valid = true;
    const int k = observed_count(c);
    g.count_chi2 = count_chi2(k, c.realizations, k_model, n_model);
    g.probability = count_probability(k_model, n_model);
    g.observed_fraction = static_cast<double>(k) / std::max(1, c.realizations);
  }
  return g;
}

std::vector<Gap> base_gaps(const std::vector<Component>& comps, const BaseModel& base) {
  std::vector<Gap> out;
  for (std::size_t i = 0; i < comps.size(); ++i) {
    const double m = comps[i].flag ? kNaN : base.mean[i];
    const double v = base.runs[i] > 0 ? base.noise_variance[i] / base.runs[i] : kNaN;
    out.push_back(make_gap(comps[i], m, v, base.noise_variance[i], base.noise_dof[i], base.count_part[i], base.k[i], base.n[i]));
  }
  return out;
}

std::vector<Gap> response_gaps(const std::vector<Component>& comps, const Response& r, double theta) {
  std::vector<Gap> out;
  for (std::size_t i = 0; i < comps.size(); ++i) {
    const auto& c = r.comps[i];
    double k = 0, n = 0;
    r.counts(i, theta, k, n);
    const bool gauss = c.usable && !comps[i].flag;
    out.push_back(make_gap(comps[i], gauss ? r.mean(i, theta) : kNaN, gauss ? r.surface_variance(i, theta) : kNaN,
                           gauss ? r.noise_variance(i, theta) : kNaN, c.noise.dof, c.count_part, k, n));
  }
  return out;
}

double chi2_of(const std::vector<Gap>& g, const std::vector<char>& mask, int* parts) {
  double chi2 = 0;
  int n = 0;
  for (std::size_t i = 0; i < g.size(); ++i) {
    if (!(mask.empty() || mask[i])) continue;
    if (g[i].valid) chi2 += g[i].z * g[i].z, ++n;
    if (g[i].count_valid) chi2 += g[i].count_chi2, ++n;
  }
  if (parts) *parts = n;
  return chi2;
}

double rms_z(const std::vector<Gap>& g, const std::vector<char>& mask) {
  int n = 0;
  const double chi2 = chi2_of(g, mask, &n);
  return n > 0 ? std::sqrt(chi2 / n) : kNaN;
}

double objective_of(const std::vector<Gap>& g, const std::vector<char>& mask) {
  double s = 0;
  for (std::size_t i = 0; i < g.size(); ++i) {
    if (!(mask.empty() || mask[i])) continue;
    s += objective_part(g[i]);
    if (g[i].count_valid) s += std::min(g[i].count_chi2, kHuber * kHuber);
  }
  return s;
}

Eigen::MatrixXd z_correlation(const std::vector<Gap>& g, const std::vector<Component>& comps, const Eigen::MatrixXd& correlation) {
  const auto n = static_cast<Eigen::Index>(g.size());
  Eigen::MatrixXd Rz = Eigen::MatrixXd::Identity(n, n);
  std::vector<double> w(g.size(), 0.0);
  for (std::size_t i = 0; i < g.size(); ++i)
    if (g[i].valid) w[i] = std::sqrt(std::max(0.0, 1.0 - comps[i].uncertainty * comps[i].uncertainty / (g[i].sigma * g[i].sigma)));
  if (correlation.rows() != n) return Rz;
  for (Eigen::Index a = 0; a < n; ++a)
    for (Eigen::Index b = 0; b < n; ++b)
      if (a != b) Rz(a, b) = correlation(a, b) * w[static_cast<std::size_t>(a)] * w[static_cast<std::size_t>(b)];
  return Rz;
}

ChiSquareTest chi2_test(const std::vector<Gap>& g, const std::vector<char>& mask, const std::vector<Component>& comps,
                        const Eigen::MatrixXd& correlation) {
  return chi2_test_rz(g, mask, z_correlation(g, comps, correlation));
}

ChiSquareTest chi2_test_rz(const std::vector<Gap>& g, const std::vector<char>& mask, const Eigen::MatrixXd& Rz) {
  ChiSquareTest t;
  std::vector<Eigen::Index> gauss;
  int counts = 0;
  for (std::size_t i = 0; i < g.size(); ++i) {
    if (!(mask.empty() || mask[i])) continue;
    if (g[i].valid) t.q += g[i].z * g[i].z, gauss.push_back(static_cast<Eigen::Index>(i));
    if (g[i].count_valid) t.q += g[i].count_chi2, ++counts;
  }
  double tr2 = 0;
  for (auto a : gauss)
    for (auto b : gauss) tr2 += Rz(a, b) * Rz(a, b);
  t.parts = static_cast<int>(gauss.size()) + counts;
  t.mean = static_cast<double>(gauss.size()) + counts;
  t.variance = 2 * tr2 + 2.0 * counts;
  t.p = t.parts > 0 ? chi2_survival(t.q / t.scale(), t.dof()) : 1.0;
  return t;
}

HeldOutTest held_out_test(const std::vector<Gap>& before, const std::vector<double>& shift, const std::vector<double>& shift_variance,
                          const std::vector<char>& held, const std::vector<Component>& comps, const Eigen::MatrixXd& correlation,
                          double alpha) {
  HeldOutTest h;
  const Eigen::MatrixXd Rz = z_correlation(before, comps, correlation);
  Eigen::VectorXd delta = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(before.size()));
  double num = 0;
  for (std::size_t i = 0; i < before.size(); ++i) {
    if (!held[i] || !before[i].valid || !std::isfinite(shift[i])) continue;
    const double d = -shift[i] / before[i].sigma;
    delta(static_cast<Eigen::Index>(i)) = d;
    const double sv = i < shift_variance.size() && std::isfinite(shift_variance[i]) ? shift_variance[i] : 0.0;
    h.lambda += d * d - sv / (before[i].sigma * before[i].sigma);  // unbiased for the true shift's sum of squares
    num += before[i].z * d;
    ++h.parts;
  }
  h.lambda = std::max(0.0, h.lambda);
  const double crit = normal_quantile(1 - alpha);
  const double den2 = delta.dot(Rz * delta);
  if (!(den2 > 0)) {
    h.power = alpha;
    return h;
  }
  const double den = std::sqrt(den2);
  h.z = num / den;
  h.power = normal_cdf(h.lambda / den - crit);
  h.significant = h.z > crit;
  return h;
}

std::vector<char> calibration_mask(const std::vector<Component>& comps, const std::vector<std::string>& calibration_names,
                                   int calibration_case) {
  std::vector<char> mask(comps.size(), 0);
  if (calibration_case >= 0) {
    for (std::size_t i = 0; i < comps.size(); ++i) mask[i] = comps[i].case_index == calibration_case ? 1 : 0;
    return mask;
  }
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

double EffectFit::surrogate_share() const { return sigma > 0 ? std::max(0.0, 1.0 - (sigma_data * sigma_data) / (sigma * sigma)) : 0.0; }

namespace {
constexpr int kDraws = 100;
constexpr std::uint64_t kDrawSeed = 20261222;  // fixed: a diagnosis repeats exactly

// Minimum of a sampled objective, refined by a parabola through its neighbours.
double refined_min(const std::vector<double>& grid, const std::vector<double>& obj, std::size_t* at = nullptr) {
  const std::size_t best = argmin(obj);
  if (at) *at = best;
  double x = grid[best];
  if (best > 0 && best + 1 < grid.size()) {
    const double a = obj[best - 1], b = obj[best], c = obj[best + 1], h = grid[best] - grid[best - 1];
    const double den = a - 2 * b + c;
    if (den > 0) x += 0.5 * h * (a - c) / den;
  }
  return x;
}

// The half-width of the central 68 % of draws (the sd of a normal; robust to a few at an edge).
double spread68(std::vector<double> v) {
  if (v.size() < 2) return 0;
  std::sort(v.begin(), v.end());
  const auto q = [&](double p) {
    const double x = p * static_cast<double>(v.size() - 1);
    const auto k = static_cast<std::size_t>(x);
    const double w = x - static_cast<double>(k);
    return k + 1 < v.size() ? (1 - w) * v[k] + w * v[k + 1] : v[k];
  };
  return 0.5 * (q(0.8413) - q(0.1587));
}

// Data variance of a Gaussian part without the surrogate's: u^2 + sd^2(theta) / r.
double data_variance(const Component& c, double noise_variance) {
  return c.uncertainty * c.uncertainty + std::max(0.0, noise_variance) / std::max(1, c.realizations);
}
}  // namespace


namespace {
// The held-out test of a fit at theta: the base model's held-out gaps projected on the shifts the response
// predicts from off to theta, with their variances.
HeldOutTest held_out_at(const Response& r, double theta, const std::vector<Gap>& reference, const std::vector<char>& held,
                        const std::vector<Component>& comps, const Eigen::MatrixXd& correlation, double alpha) {
  std::vector<double> shift(comps.size(), kNaN), shift_var(comps.size(), kNaN);
  for (std::size_t i = 0; i < comps.size(); ++i)
    if (r.comps[i].usable) {
      shift[i] = r.mean(i, theta) - r.mean(i, r.off);
      shift_var[i] = r.difference_variance(i, theta, r.off);
    }
  return held_out_test(reference, shift, shift_var, held, comps, correlation, alpha);
}
}  // namespace

EffectFit fit_effect(const Response& r, const std::vector<Component>& comps, const std::vector<Gap>& reference,
                     const std::vector<char>& cal, const Eigen::MatrixXd& correlation, double alpha) {
  // The parameter is fitted with the surrogate's mean (-2 ln L of the data's own noise, which may depend
  // on the parameter), and the surrogate's uncertainty is carried into its sd by refitting to joint draws
  // of the surrogate (a pointwise surrogate variance in the objective would pull the fit towards the
  // design points, where it is smallest).
  constexpr int kGrid = 51;  // 2 % of the prior, refined by a parabola
  EffectFit f;
  f.grid.resize(kGrid);
  std::vector<double> tgrid(kGrid);
  for (int k = 0; k < kGrid; ++k) {
    f.grid[static_cast<std::size_t>(k)] = r.lo + (r.hi - r.lo) * k / (kGrid - 1);
    tgrid[static_cast<std::size_t>(k)] = r.t_of(f.grid[static_cast<std::size_t>(k)]);
  }
  std::vector<std::size_t> gauss;
  for (std::size_t i = 0; i < comps.size(); ++i)
    if (cal[i] && r.comps[i].usable && !comps[i].flag && std::isfinite(comps[i].value)) gauss.push_back(i);
  std::vector<std::vector<double>> mean(gauss.size(), std::vector<double>(kGrid)), dvar(gauss.size(), std::vector<double>(kGrid));
  std::vector<double> counts(kGrid, 0.0);
  for (int k = 0; k < kGrid; ++k) {
    const auto ku = static_cast<std::size_t>(k);
    for (std::size_t g = 0; g < gauss.size(); ++g) {
      mean[g][ku] = r.mean(gauss[g], f.grid[ku]);
      dvar[g][ku] = data_variance(comps[gauss[g]], r.noise_variance(gauss[g], f.grid[ku]));
    }
    for (std::size_t i = 0; i < comps.size(); ++i) {
      if (!cal[i] || !r.comps[i].count_part) continue;
      double km = 0, nm = 0;
      r.counts(i, f.grid[ku], km, nm);
      if (nm > 0) counts[ku] += std::min(make_gap(comps[i], kNaN, kNaN, kNaN, 0, true, km, nm).count_chi2, kHuber * kHuber);
    }
  }
  const auto objective = [&](const std::vector<std::vector<double>>& m) {
    std::vector<double> obj(kGrid);
    for (std::size_t k = 0; k < static_cast<std::size_t>(kGrid); ++k) {
      double s = counts[k];
      for (std::size_t g = 0; g < gauss.size(); ++g) {
        const double d = m[g][k] - comps[gauss[g]].value;
        if (dvar[g][k] > 0) s += huber(d / std::sqrt(dvar[g][k])) + std::log(dvar[g][k]);
      }
      obj[k] = s;
    }
    return obj;
  };
  f.profile = objective(mean);
  std::size_t best = 0;
  f.theta = refined_min(f.grid, f.profile, &best);
  f.at_prior_edge = best == 0 || best + 1 == f.grid.size();
  f.after = response_gaps(comps, r, f.theta);
  f.objective_cal = objective_of(f.after, cal);
  f.cal_after = chi2_test(f.after, cal, comps, correlation);
  // The PDG scale factor sqrt(chi2 / dof) when the fit is poor.
  const double scale = std::max(1.0, std::sqrt(f.cal_after.q / std::max(1.0, f.cal_after.mean - 1)));
  f.sigma_data = half_width(f.grid, f.profile, best);
  std::vector<double> drawn;
  if (!gauss.empty()) {
    SplitMix64 gen{kDrawSeed};
    std::vector<Surrogate1D::Sampler> samplers;
    for (std::size_t i : gauss) samplers.push_back(r.comps[i].surface.sampler(tgrid));
    std::vector<std::vector<double>> m(gauss.size(), std::vector<double>(kGrid));
    for (int d = 0; d < kDraws; ++d) {
      for (std::size_t g = 0; g < gauss.size(); ++g) {
        const Eigen::VectorXd x = samplers[g].draw(gen);
        for (int k = 0; k < kGrid; ++k) m[g][static_cast<std::size_t>(k)] = x(k);
      }
      drawn.push_back(refined_min(f.grid, objective(m)));
    }
  }
  const double surr = spread68(drawn);
  f.sigma_data *= scale;
  f.sigma = std::sqrt(f.sigma_data * f.sigma_data + surr * surr * scale * scale);
  f.consistent_with_off = consistent_with_off(f.theta, f.sigma, r.off);
  std::vector<char> held(cal.size());
  for (std::size_t i = 0; i < held.size(); ++i) held[i] = cal[i] ? 0 : 1;
  // Held-out chi-square after, with the parameter's own uncertainty.
  const double h = (r.hi - r.lo) / 400;
  Eigen::MatrixXd J(static_cast<Eigen::Index>(comps.size()), 1);
  for (std::size_t i = 0; i < comps.size(); ++i) {
    const double lo = std::max(r.lo, f.theta - h), hi = std::min(r.hi, f.theta + h);
    J(static_cast<Eigen::Index>(i), 0) = r.comps[i].usable ? (r.mean(i, hi) - r.mean(i, lo)) / (hi - lo) : 0.0;
    if (held[i] && f.after[i].valid) f.slope_held_sq += std::pow(J(static_cast<Eigen::Index>(i), 0) / f.after[i].sigma, 2);
  }
  Eigen::MatrixXd C(1, 1);
  C(0, 0) = f.sigma * f.sigma;
  f.held_after = adequacy(f.after, J, C, held, comps, correlation);
  f.held = held_out_at(r, f.theta, reference, held, comps, correlation, alpha);
  return f;
}

EffectFit score_variant(const Response& r, const std::vector<Component>& comps, const std::vector<Gap>& reference,
                        const std::vector<char>& cal, const Eigen::MatrixXd& correlation, double alpha, int variants,
                        double objective_base_cal) {
  EffectFit f;
  f.theta = r.hi;
  f.after = response_gaps(comps, r, f.theta);
  f.objective_cal = objective_of(f.after, cal);
  f.cal_after = chi2_test(f.after, cal, comps, correlation);
  const double needed = chi2_critical(0.0455 / std::max(1, variants), 1);
  f.consistent_with_off = !(objective_base_cal - f.objective_cal >= needed);
  std::vector<char> held(cal.size());
  for (std::size_t i = 0; i < held.size(); ++i) held[i] = cal[i] ? 0 : 1;
  f.held_after = chi2_test(f.after, held, comps, correlation);
  f.held = held_out_at(r, f.theta, reference, held, comps, correlation, alpha);
  return f;
}

double gap_power(const std::vector<double>& shift, const std::vector<double>& shift_variance, const std::vector<Gap>& before,
                 const std::vector<char>& mask, const std::vector<Component>& comps, const Eigen::MatrixXd& correlation, double alpha) {
  const ChiSquareTest null = chi2_test(before, mask, comps, correlation);
  if (null.parts == 0) return 0.0;
  const Eigen::MatrixXd Rz = z_correlation(before, comps, correlation);
  Eigen::VectorXd mu = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(before.size()));
  double lambda = 0, raw = 0;
  for (std::size_t i = 0; i < before.size(); ++i) {
    if (!(mask.empty() || mask[i]) || !before[i].valid || !std::isfinite(shift[i])) continue;
    const double m = shift[i] / before[i].sigma;
    const double sv = std::isfinite(shift_variance[i]) ? shift_variance[i] / (before[i].sigma * before[i].sigma) : 0.0;
    mu(static_cast<Eigen::Index>(i)) = m;
    raw += m * m;
    lambda += m * m - sv;  // unbiased for the true shift's sum of squares
  }
  lambda = std::max(0.0, lambda);
  if (raw > 0) mu *= std::sqrt(lambda / raw);  // the shift less its surrogate noise
  // Patnaik: the gap's chi-square under the effect as a scaled chi-square with its mean and variance.
  const double q_crit = null.scale() * chi2_critical(alpha, null.dof());
  const double mean = null.mean + lambda, var = null.variance + 4 * mu.dot(Rz * mu);
  const double scale = var / (2 * mean), dof = mean / scale;
  return chi2_survival(q_crit / scale, dof);
}

double detection_limit(const Response& r, const std::vector<Gap>& before, const std::vector<char>& mask, const std::vector<Component>& comps,
                       const Eigen::MatrixXd& correlation, double alpha, double power) {
  const double far = std::abs(r.hi - r.off) >= std::abs(r.off - r.lo) ? r.hi : r.lo;
  const auto power_at = [&](double theta) {
    std::vector<double> shift(comps.size(), kNaN), var(comps.size(), kNaN);
    for (std::size_t i = 0; i < comps.size(); ++i)
      if (r.comps[i].usable && !comps[i].flag) {
        shift[i] = r.mean(i, theta) - r.mean(i, r.off);
        var[i] = r.difference_variance(i, theta, r.off);
      }
    return gap_power(shift, var, before, mask, comps, correlation, alpha);
  };
  constexpr int kSteps = 100;
  double prev = r.off;
  for (int k = 1; k <= kSteps; ++k) {
    const double theta = r.off + (far - r.off) * k / kSteps;
    if (power_at(theta) >= power) {
      double a = prev, b = theta;  // bisect between the last value below and the first above
      for (int it = 0; it < 30; ++it) {
        const double m = 0.5 * (a + b);
        (power_at(m) >= power ? b : a) = m;
      }
      return b;
    }
    prev = theta;
  }
  return kNaN;
}

double PairResponse::mean(std::size_t i, double ta, double tb) const {
  const double xa = a->t_of(ta) - a->t_of(a->off), xb = b->t_of(tb) - b->t_of(b->off);
  return a->mean(i, ta) + b->mean(i, tb) - b->mean(i, b->off) + (joint ? c[i] * xa * xb : 0.0);
}

double PairResponse::variance(std::size_t i, double ta, double tb) const {
  const double xa = a->t_of(ta) - a->t_of(a->off), xb = b->t_of(tb) - b->t_of(b->off);
  return a->surface_variance(i, ta) + b->difference_variance(i, tb, b->off) + (joint ? c_variance[i] * xa * xa * xb * xb : 0.0);
}

double PairResponse::noise_variance(std::size_t i, double ta, double tb, double base_noise) const {
  const double va = a->noise_variance(i, ta), vb = b->noise_variance(i, tb);
  // ln variance additive in the two parameters.
  return base_noise > 0 ? va * vb / base_noise : std::max(va, vb);
}

PairResponse build_pair(const Response& a, const Response& b, const std::vector<JointPoint>& joint, const std::vector<Component>& comps,
                        const BaseModel& base) {
  PairResponse p;
  p.a = &a, p.b = &b;
  p.c.assign(comps.size(), 0.0);
  p.c_variance.assign(comps.size(), 0.0);
  p.joint = !joint.empty();
  if (!p.joint) return p;
  for (std::size_t i = 0; i < comps.size(); ++i) {
    if (!a.comps[i].usable || !b.comps[i].usable) continue;
    double sxx = 0, sxe = 0;
    std::vector<double> x, e, w;
    for (const auto& j : joint) {
      double s = 0;
      int n = 0;
      for (const auto& r : j.runs)
        if (!r.flagged_at(i) && std::isfinite(r.values[i])) s += r.values[i], ++n;
      if (n == 0) continue;
      const double xa = a.t_of(j.theta_a) - a.t_of(a.off), xb = b.t_of(j.theta_b) - b.t_of(b.off);
      PairResponse additive = p;
      additive.joint = false;
      const double var = additive.noise_variance(i, j.theta_a, j.theta_b, base.noise_variance[i]) / n + additive.variance(i, j.theta_a, j.theta_b);
      if (!(var > 0)) continue;
      x.push_back(xa * xb), e.push_back(s / n - additive.mean(i, j.theta_a, j.theta_b)), w.push_back(1 / var);
      sxx += x.back() * x.back() * w.back(), sxe += x.back() * e.back() * w.back();
    }
    if (!(sxx > 0)) continue;
    p.c[i] = sxe / sxx;
    double lack = 0;
    for (std::size_t k = 0; k < x.size(); ++k) lack += w[k] * std::pow(e[k] - p.c[i] * x[k], 2);
    const double inflate = x.size() > 1 ? std::max(1.0, lack / static_cast<double>(x.size() - 1)) : 1.0;
    p.c_variance[i] = inflate / sxx;
  }
  return p;
}

PairFit fit_pair(const PairResponse& p, const std::vector<Component>& comps, const std::vector<Gap>& reference, const BaseModel& base,
                 const std::vector<char>& cal, const Eigen::MatrixXd& correlation, double alpha, int grid) {
  // As fit_effect, on a grid x grid design over both priors: the surrogates' means fit, their joint
  // draws (independent for the two effects) give the surrogate's share of each sd.
  const Response& A = *p.a;
  const Response& B = *p.b;
  const std::size_t G = static_cast<std::size_t>(std::max(3, grid)), n = comps.size();
  std::vector<double> ta(G), tb(G), ua(G), ub(G);
  for (std::size_t k = 0; k < G; ++k) {
    ta[k] = A.lo + (A.hi - A.lo) * static_cast<double>(k) / static_cast<double>(G - 1);
    tb[k] = B.lo + (B.hi - B.lo) * static_cast<double>(k) / static_cast<double>(G - 1);
    ua[k] = A.t_of(ta[k]), ub[k] = B.t_of(tb[k]);
  }
  const auto counts_at = [&](std::size_t i, double x, double y, double& k, double& nn) {
    double ka = 0, na = 0, kb = 0, nb = 0;
    A.counts(i, x, ka, na);
    B.counts(i, y, kb, nb);
    // Probabilities added around the base's.
    const double p0 = base.n[i] > 0 ? base.k[i] / base.n[i] : 0.0;
    const double pa = na > 0 ? ka / na : p0, pb = nb > 0 ? kb / nb : p0;
    nn = std::min(na, nb);
    k = std::clamp(pa + pb - p0, 0.0, 1.0) * nn;
  };
  const auto gaps_at = [&](double x, double y) {
    std::vector<Gap> g;
    for (std::size_t i = 0; i < n; ++i) {
      const bool gauss = A.comps[i].usable && B.comps[i].usable && !comps[i].flag;
      double k = 0, nn = 0;
      counts_at(i, x, y, k, nn);
      g.push_back(make_gap(comps[i], gauss ? p.mean(i, x, y) : kNaN, gauss ? p.variance(i, x, y) : kNaN,
                           gauss ? p.noise_variance(i, x, y, base.noise_variance[i]) : kNaN,
                           std::min(A.comps[i].noise.dof, B.comps[i].noise.dof), A.comps[i].count_part || B.comps[i].count_part, k, nn));
    }
    return g;
  };
  std::vector<std::size_t> gauss;
  for (std::size_t i = 0; i < n; ++i)
    if (cal[i] && A.comps[i].usable && B.comps[i].usable && !comps[i].flag && std::isfinite(comps[i].value)) gauss.push_back(i);
  // Per Gaussian part: each effect's surrogate along its axis, the interaction, the data variance.
  std::vector<std::vector<double>> fa(gauss.size(), std::vector<double>(G)), fb = fa;
  std::vector<std::vector<std::vector<double>>> dvar(gauss.size(), std::vector<std::vector<double>>(G, std::vector<double>(G)));
  std::vector<std::vector<double>> counts(G, std::vector<double>(G, 0.0));
  for (std::size_t g = 0; g < gauss.size(); ++g) {
    const std::size_t i = gauss[g];
    for (std::size_t k = 0; k < G; ++k) fa[g][k] = A.mean(i, ta[k]), fb[g][k] = B.mean(i, tb[k]);
    for (std::size_t x = 0; x < G; ++x)
      for (std::size_t y = 0; y < G; ++y) dvar[g][x][y] = data_variance(comps[i], p.noise_variance(i, ta[x], tb[y], base.noise_variance[i]));
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (!cal[i] || !(A.comps[i].count_part || B.comps[i].count_part)) continue;
    for (std::size_t x = 0; x < G; ++x)
      for (std::size_t y = 0; y < G; ++y) {
        double k = 0, nn = 0;
        counts_at(i, ta[x], tb[y], k, nn);
        if (nn > 0) counts[x][y] += std::min(make_gap(comps[i], kNaN, kNaN, kNaN, 0, true, k, nn).count_chi2, kHuber * kHuber);
      }
  }
  const double off_ta = A.t_of(A.off), off_tb = B.t_of(B.off);
  const auto objective = [&](const std::vector<std::vector<double>>& xa, const std::vector<std::vector<double>>& xb, std::size_t& ba,
                             std::size_t& bb) {
    std::vector<std::vector<double>> obj(G, std::vector<double>(G));
    ba = bb = 0;
    for (std::size_t x = 0; x < G; ++x)
      for (std::size_t y = 0; y < G; ++y) {
        double s = counts[x][y];
        for (std::size_t g = 0; g < gauss.size(); ++g) {
          const std::size_t i = gauss[g];
          const double inter = p.joint ? p.c[i] * (ua[x] - off_ta) * (ub[y] - off_tb) : 0.0;
          const double m = xa[g][x] + xb[g][y] - B.mean(i, B.off) + inter;
          const double d = m - comps[i].value;
          if (dvar[g][x][y] > 0) s += huber(d / std::sqrt(dvar[g][x][y])) + std::log(dvar[g][x][y]);
        }
        obj[x][y] = s;
        if (s < obj[ba][bb]) ba = x, bb = y;
      }
    return obj;
  };
  std::size_t ba = 0, bb = 0;
  const auto obj = objective(fa, fb, ba, bb);
  PairFit f;
  f.theta_a = ta[ba], f.theta_b = tb[bb];
  f.at_prior_edge = ba == 0 || ba + 1 == G || bb == 0 || bb + 1 == G;
  // Profile half-widths: along each parameter, the other minimised.
  std::vector<double> pa(G), pb(G);
  for (std::size_t k = 0; k < G; ++k) {
    pa[k] = *std::min_element(obj[k].begin(), obj[k].end());
    pb[k] = obj[0][k];
    for (std::size_t i = 0; i < G; ++i) pb[k] = std::min(pb[k], obj[i][k]);
  }
  f.after = gaps_at(f.theta_a, f.theta_b);
  f.objective_cal = objective_of(f.after, cal);
  f.cal_after = chi2_test(f.after, cal, comps, correlation);
  const double scale = std::max(1.0, std::sqrt(f.cal_after.q / std::max(1.0, f.cal_after.mean - 2)));
  std::vector<double> da, db;
  if (!gauss.empty()) {
    SplitMix64 gen{kDrawSeed};
    std::vector<Surrogate1D::Sampler> sa, sb;
    for (std::size_t i : gauss) sa.push_back(A.comps[i].surface.sampler(ua)), sb.push_back(B.comps[i].surface.sampler(ub));
    auto xa = fa, xb = fb;
    for (int d = 0; d < kDraws; ++d) {
      for (std::size_t g = 0; g < gauss.size(); ++g) {
        const Eigen::VectorXd u = sa[g].draw(gen), v = sb[g].draw(gen);
        for (std::size_t k = 0; k < G; ++k) xa[g][k] = u(static_cast<Eigen::Index>(k)), xb[g][k] = v(static_cast<Eigen::Index>(k));
      }
      std::size_t x = 0, y = 0;
      objective(xa, xb, x, y);
      da.push_back(ta[x]), db.push_back(tb[y]);
    }
  }
  f.sigma_a = std::sqrt(std::pow(half_width(ta, pa, ba), 2) + std::pow(spread68(da), 2)) * scale;
  f.sigma_b = std::sqrt(std::pow(half_width(tb, pb, bb), 2) + std::pow(spread68(db), 2)) * scale;
  f.consistent_with_off = consistent_with_off(f.theta_a, f.sigma_a, A.off) || consistent_with_off(f.theta_b, f.sigma_b, B.off);
  std::vector<char> held(cal.size());
  for (std::size_t i = 0; i < held.size(); ++i) held[i] = cal[i] ? 0 : 1;
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(n), 2);
  const double ha = (A.hi - A.lo) / 400, hb = (B.hi - B.lo) / 400;
  for (std::size_t i = 0; i < n; ++i) {
    if (!A.comps[i].usable || !B.comps[i].usable) continue;
    const double a0 = std::max(A.lo, f.theta_a - ha), a1 = std::min(A.hi, f.theta_a + ha);
    const double b0 = std::max(B.lo, f.theta_b - hb), b1 = std::min(B.hi, f.theta_b + hb);
    J(static_cast<Eigen::Index>(i), 0) = (p.mean(i, a1, f.theta_b) - p.mean(i, a0, f.theta_b)) / (a1 - a0);
    J(static_cast<Eigen::Index>(i), 1) = (p.mean(i, f.theta_a, b1) - p.mean(i, f.theta_a, b0)) / (b1 - b0);
  }
  Eigen::MatrixXd C = Eigen::MatrixXd::Zero(2, 2);
  C(0, 0) = f.sigma_a * f.sigma_a, C(1, 1) = f.sigma_b * f.sigma_b;
  f.held_after = adequacy(f.after, J, C, held, comps, correlation);
  std::vector<double> shift(n, kNaN), shift_var(n, kNaN);
  const double xa = A.t_of(f.theta_a) - A.t_of(A.off), xb = B.t_of(f.theta_b) - B.t_of(B.off);
  for (std::size_t i = 0; i < n; ++i)
    if (A.comps[i].usable && B.comps[i].usable) {
      shift[i] = p.mean(i, f.theta_a, f.theta_b) - p.mean(i, A.off, B.off);
      shift_var[i] = A.difference_variance(i, f.theta_a, A.off) + B.difference_variance(i, f.theta_b, B.off) +
                     (p.joint ? p.c_variance[i] * xa * xa * xb * xb : 0.0);
    }
  f.held = held_out_test(reference, shift, shift_var, held, comps, correlation, alpha);
  return f;
}

bool consistent_with_off(double theta, double sigma, double off) { return std::abs(theta - off) < 2 * sigma; }

Verdict decide(const ChiSquareTest& before, const std::vector<Candidate>& candidates, double alpha, bool gap_from_pairs, double power_needed) {
  Verdict v;
  v.p_before = before.p;
  const auto fmt = [](double x) {
    char b[32];
    std::snprintf(b, sizeof b, "%.3g", x);
    return std::string(b);
  };
  if (!(before.p < alpha) && !gap_from_pairs) {
    v.kind = "no significant gap";
    v.p_after = before.p;
    v.reason = "the base model's gap is within the combined measurement and simulation noise (p = " + fmt(before.p) + " >= " + fmt(alpha) + ")";
    return v;
  }
  const auto total = [](const Candidate& c) { return c.cal_after.q + c.held_after.q; };
  const bool no_held = std::none_of(candidates.begin(), candidates.end(), [](const Candidate& c) { return c.has_held; });
  if (no_held) {
    // No held-out observations (e.g. a single measured number): nothing can validate a fit. Name the
    // candidates whose calibration fit closes the gap; more than one means the data cannot tell them apart.
    std::vector<const Candidate*> closing;
    for (const auto& c : candidates)
      if (c.parameters <= 1 && !c.at_prior_edge && c.sees && c.cal_after.p >= alpha) closing.push_back(&c);
    std::string names;
    for (const auto* c : closing) names += (names.empty() ? "" : ", ") + c->name;
    if (closing.size() == 1) {
      v.kind = "explained, not validated";
      v.effect = closing[0]->name;
      v.p_after = closing[0]->cal_after.p;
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
  const auto passes = [&](const Candidate& c) { return !c.at_prior_edge && c.sees && c.held.significant && c.held_after.p >= alpha; };
  for (int tier : {1, 2}) {
    std::vector<const Candidate*> ok;
    for (const auto& c : candidates)
      if ((tier == 1 ? c.parameters <= 1 : c.parameters == 2) && passes(c)) ok.push_back(&c);
    if (ok.empty()) continue;
    std::sort(ok.begin(), ok.end(), [&](const Candidate* a, const Candidate* b) { return total(*a) < total(*b); });
    const Candidate& best = *ok[0];
    std::string rivals;
    for (std::size_t k = 1; k < ok.size(); ++k)
      if (ok[k]->entry != best.entry && total(*ok[k]) - total(best) < 4.0) rivals += ", " + ok[k]->name;
    v.effect = best.name + rivals;
    v.p_after = chi2_survival(total(best), std::max(1.0, best.cal_after.dof() + best.held_after.dof() - best.parameters));
    v.power = best.held.power;
    v.held_z = best.held.z;
    if (!rivals.empty()) {
      v.kind = "under-determined";
      v.reason = "each of " + v.effect + " passes the held-out test and fits within noise, and their chi-squares after differ by less than 4";
    } else {
      v.kind = "explained";
      v.reason = "adding " + best.name + " passes the held-out test (Z = " + fmt(best.held.z) + ", power " + fmt(best.held.power) +
                 ") and leaves the held-out gap within noise (p = " + fmt(best.held_after.p) + ")";
    }
    return v;
  }
  // No candidate qualifies: the best partial one, among those that see an effect inside the prior.
  const Candidate* best = nullptr;
  for (const auto& c : candidates)
    if (!c.at_prior_edge && c.sees && (!best || c.held_after.q < best->held_after.q)) best = &c;
  if (best && !best->held.significant && best->held.power < power_needed && best->cal_after.p >= alpha) {
    v.kind = "cannot tell";
    v.effect = best->name;
    v.power = best->held.power;
    v.held_z = best->held.z;
    v.p_after = best->held_after.p;
    v.reason = "the gap is significant and " + best->name + " fits the calibration data, but the held-out observables have only " +
               fmt(best->held.power) + " power to confirm it (Z = " + fmt(best->held.z) + "; needed " + fmt(power_needed) + ")";
    return v;
  }
  v.kind = "not explained by the catalogue";
  // Without a candidate that sees an effect inside its prior, none is named (one fitted at off is the base
  // model, one at the far end asks for more than its prior allows).
  if (best) {
    v.effect = best->name;
    v.p_after = best->held_after.p;
    v.power = best->held.power;
    v.held_z = best->held.z;
  }
  v.reason = "no effect, variant or pair of the catalogue passes the held-out test and brings the held-out gap within noise at a value "
             "inside its prior and 2 sigma away from off" +
             (best ? " (best: " + best->name + ", held-out Z " + fmt(best->held.z) + ", power " + fmt(best->held.power) +
                         ", held-out p after " + fmt(best->held_after.p) + ")"
                   : std::string(" (every candidate is fitted at an end of its prior or within 2 sd of off)"));
  return v;
}

Agreement combine_repeats(const std::vector<Verdict>& repeats) {
  Agreement a;
  a.repeats = static_cast<int>(repeats.size());
  std::map<std::pair<std::string, std::string>, int> votes;
  for (const auto& v : repeats) ++votes[{v.kind, v.effect}];
  for (const auto& [k, n] : votes)
    if (n > a.agreeing) a.agreeing = n, a.kind = k.first, a.effect = k.second;
  a.agreed = a.repeats > 0 && (a.agreeing == a.repeats || (a.repeats >= 3 && a.agreeing == a.repeats - 1));
  if (!a.agreed) {
    a.kind = "undetermined, more runs needed";
    a.effect.clear();
  }
  return a;
}

}  // namespace sandshot::diagnose
