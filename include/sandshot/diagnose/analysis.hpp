#pragma once
// The statistics of the diagnosis, as pure functions of numbers (unit-tested without simulations):
// ensemble noise, normalised gaps, per-effect response surfaces, the calibrate/held-out fit, and the
// verdict. Notation: component i has observed value y_i with standard uncertainty u_i; the simulator
// gives an ensemble of runs s_ik (seeds k). Gap z_i = (mean_k s_ik - y_i) / sigma_i with
// sigma_i^2 = u_i^2 + sd_i^2 / n_i (the uncertainty of the ensemble mean) + floor_i^2.
#include <sandshot/diagnose/observations.hpp>

#include <array>
#include <string>
#include <vector>

namespace sandshot::diagnose {

struct EnsembleStats {
  std::vector<double> mean, sd;  // per component; NaN where no run has a value
  std::vector<int> n;            // runs with a value
};
// runs[k][i]: component i of run k (NaN = missing).
EnsembleStats ensemble_stats(const std::vector<std::vector<double>>& runs);

// Upper tail of the chi-square distribution with `dof` degrees of freedom: P(X >= chi2).
double chi2_survival(double chi2, int dof);

struct Gap {
  double simulated = 0, sigma = 0, z = 0;
  bool valid = false;  // both sides have a value
};
// `sd_floor`: a per-component lower bound on the ensemble sd (the probe's resolution; an ensemble of
// a few seeds can agree by chance, which would make sigma too small).
std::vector<Gap> gaps(const std::vector<Component>& comps, const EnsembleStats& sim, const std::vector<double>& sd_floor);
// The floor that raises an ensemble's sd to the pooled run-to-run sd where it is smaller, expressed as
// the extra sigma of its mean: sqrt((pooled^2 - sd^2) / n), else 0. Every ensemble compared with another
// gets its own floor, so that both are judged with the same noise.
std::vector<double> noise_floor(const std::vector<double>& pooled_sd, const EnsembleStats& sim);
// The observed value is itself one realization (or the mean of `realizations`) of a stochastic process;
// if the model is right, that process scatters like the model's runs. Returns each floor raised by it:
// sqrt(floor^2 + pooled_sd^2 / realizations). (The pooled sd rests on every design run, so it is far
// better known than the scatter of the few runs or shots behind one observation.)
std::vector<double> with_process_scatter(const std::vector<double>& floor, const std::vector<double>& pooled_sd,
                                         const std::vector<Component>& comps);
double chi2_of(const std::vector<Gap>& g, const std::vector<char>& mask, int* dof = nullptr);

// A quadratic response surface per component over one effect parameter theta:
// mean_i(theta) = c0 + c1 t + c2 t^2 (t = theta scaled to [0, 1] over the prior), least squares over
// the design points weighted by their run counts; the within-point sd is pooled over the points.
struct DesignPoint {
  double theta = 0;
  std::vector<std::vector<double>> runs;  // runs[k][i]
};
struct ResponseSurface {
  double lo = 0, hi = 1;                 // prior (theta range)
  std::vector<std::array<double, 3>> coef;  // per component
  std::vector<std::array<double, 9>> cov;   // coefficient covariance (row-major 3x3) per component
  std::vector<double> noise_sd;          // pooled run-to-run sd per component
  std::vector<char> usable;              // enough points with values
  // Mean and variance (of the mean) of component i at theta.
  double mean(std::size_t i, double theta) const;
  double mean_variance(std::size_t i, double theta) const;
  // Variance of mean(i, a) - mean(i, b) (the two share the coefficients' covariance).
  double difference_variance(std::size_t i, double a, double b) const;
};
ResponseSurface fit_response_surface(const std::vector<DesignPoint>& points, double lo, double hi, std::size_t n_components);

// Fit of one effect's parameter on the calibration components, scored on the held-out ones.
struct EffectFit {
  double theta = 0, sigma = 0;          // best value and its standard uncertainty (Delta chi2 = 1 half-width)
  double chi2_cal = 0, chi2_held = 0;   // at the best value (surrogate)
  int dof_cal = 0, dof_held = 0;
  std::vector<Gap> after;               // every component at the best value (surrogate)
  bool at_prior_edge = false;
};
// `extra_sigma`: per-component floor (as for gaps). The parameter is searched over the prior only.
EffectFit fit_effect(const ResponseSurface& rs, const std::vector<Component>& comps, const std::vector<char>& calibration,
                     const std::vector<double>& sd_floor);

// The chi-square value exceeded with probability alpha at `dof` degrees of freedom (inverse of
// chi2_survival).
double chi2_critical(double alpha, int dof);
// Detection limit of an effect: the value nearest "off" (searched from off towards the far end of the
// prior) at which data made with the effect would, on average, show a significant gap against the base
// model: dof + lambda(theta) >= chi2_critical(alpha, dof), with the noncentrality lambda(theta) =
// sum_i ((mean_i(theta) - mean_i(off))^2 - var_i) / sigma_i^2 over the components the surface covers,
// the sigma_i of the base model's gaps (`before`) and var_i the surface's own variance of that
// difference (without it the noise of the design points would pass for an effect and make every
// effect look detectable). Below it the right verdict is "no significant gap" (a
// 50 % chance either way at the limit). NaN when even the far end of the prior is not detectable.
double detection_limit(const ResponseSurface& rs, double off, const std::vector<Gap>& before, double alpha);
// A pair of effects, assumed additive around the base: mean = base + (a(t1) - a(off1)) + (b(t2) - b(off2)).
struct PairFit {
  double theta_a = 0, theta_b = 0, sigma_a = 0, sigma_b = 0;
  double chi2_cal = 0, chi2_held = 0;
  int dof_cal = 0, dof_held = 0;
  std::vector<Gap> after;
  bool at_prior_edge = false;  // either parameter at an end of its prior (as EffectFit)
};
PairFit fit_pair(const ResponseSurface& a, double off_a, const ResponseSurface& b, double off_b, const EnsembleStats& base,
                 const std::vector<Component>& comps, const std::vector<char>& calibration, const std::vector<double>& sd_floor);

// Which components calibrate and which are held out: scalars alternate in file order (first, third, ...
// calibrate); a profile or series calibrates with its first half of points and holds out the rest (the
// later times, or the far side), so that every kind of observation is on both sides. Or
// `calibration_names` lists observation names, which then calibrate and all others are held out.
std::vector<char> calibration_mask(const std::vector<Component>& comps, const std::vector<std::string>& calibration_names);

// Shrink of a gap: 1 - rms(after) / rms(before) over the masked components (rms of z).
double rms_z(const std::vector<Gap>& g, const std::vector<char>& mask);

// The verdict from the numbers. A candidate is one effect or a pair, already fitted.
struct Candidate {
  std::string name;                 // "air_drag" or "air_drag+wall_cohesion"
  int parameters = 1;
  double chi2_cal = 0, chi2_held = 0;   // after the fit, from as many runs (the same seeds) as the base
  int dof_cal = 0, dof_held = 0;
  // Fitted at an end of a prior: at "off" it is the base model, at the far end the data ask for more
  // than the prior allows (which the prior calls unphysical). Such a candidate is never named.
  bool at_prior_edge = false;
  // The fitted value within 2 sigma of "off": the calibration data do not see the effect, so a held-out
  // improvement is chance. Never named either.
  bool consistent_with_off = false;
};
// |theta - off| < 2 sigma (Candidate::consistent_with_off).
bool consistent_with_off(double theta, double sigma, double off);
struct Verdict {
  // "no significant gap" | "explained" | "not explained by the catalogue"; without held-out observations
  // "explained, not validated" (one effect closes the gap) or "under-determined" (several do)
  std::string kind;
  std::string effect;               // the explaining candidate (kind == explained), else the best partial one
  double p_before = 1;              // chi-square p-value of all components before
  double p_after = 0;               // of all components after, with the named candidate
  std::string reason;               // one sentence
};
// alpha: the significance level (a p-value below it is a significant gap); min_improvement: the least
// drop of the held-out chi-square that counts (default 6.63, the 1 % point of chi-square with 1 dof).
// Singles are preferred to pairs (parsimony): a pair is named only when no single explains the gap.
Verdict decide(double chi2_before, int dof_before, double chi2_held_before, const std::vector<Candidate>& candidates,
               double alpha = 0.01, double min_improvement = 6.63);

}  // namespace sandshot::diagnose
