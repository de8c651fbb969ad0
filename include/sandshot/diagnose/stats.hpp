#pragma once
// Distributions the diagnosis needs (pure functions, unit-tested against tables): the chi-square and its
// noncentral form, the normal, and the beta-binomial predictive of a count. The special functions (the
// regularised incomplete gamma and beta functions, the inverse complementary error function) are Boost.Math's.
namespace sandshot::diagnose {

// Upper tail of the chi-square distribution with `dof` degrees of freedom: P(X >= chi2). `dof` may be
// fractional (the Satterthwaite approximation of a sum of correlated squares).
double chi2_survival(double chi2, double dof);
inline double chi2_survival(double chi2, int dof) { return chi2_survival(chi2, static_cast<double>(dof)); }
// The value exceeded with probability alpha (the inverse of chi2_survival).
double chi2_critical(double alpha, double dof);
inline double chi2_critical(double alpha, int dof) { return chi2_critical(alpha, static_cast<double>(dof)); }

double normal_cdf(double x);
double normal_quantile(double p);  // inverse of normal_cdf, p in (0, 1)

// Student's t with `dof` degrees of freedom: P(T <= t) (dof may be fractional: Welch-Satterthwaite).
double student_t_cdf(double t, double dof);
// The standard normal quantile of the same tail probability as Student's t: a z whose sd rests on an
// estimated variance with `dof` degrees of freedom, made comparable with an exact one.
double normal_equivalent(double t, double dof);

// A count k of r observed against a model that showed the outcome in k_model of n_model runs: the
// predictive of k is beta-binomial with the Jeffreys posterior Beta(k_model + 1/2, n_model - k_model + 1/2)
// of the model's probability (so 0 of 6 runs is not a probability of 0). Returns the chi-square(1) value
// of the same tail probability as k (mid-p: the outcomes less probable than k, and half of those as
// probable), which the diagnosis adds to a chi-square like one Gaussian component's z^2; 0 at the mode.
// k_model and n_model may be fractional (interpolated between design points).
double count_chi2(int k, int r, double k_model, double n_model);
// The model's predictive probability of the outcome: (k_model + 1/2) / (n_model + 1).
double count_probability(double k_model, double n_model);

}  // namespace sandshot::diagnose
