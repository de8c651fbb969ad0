#include <sandshot/diagnose/stats.hpp>

#include <boost/math/distributions/chi_squared.hpp>
#include <boost/math/special_functions/beta.hpp>
#include <boost/math/special_functions/erf.hpp>
#include <boost/math/special_functions/gamma.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace sandshot::diagnose {

namespace {
// Boost.Math reports a domain error (a NaN argument) as a NaN result instead of an exception: the
// diagnosis reads NaN as "not measured".
using Policy = boost::math::policies::policy<boost::math::policies::domain_error<boost::math::policies::ignore_error>,
                                             boost::math::policies::overflow_error<boost::math::policies::ignore_error>,
                                             boost::math::policies::evaluation_error<boost::math::policies::ignore_error>>;

double log_beta(double a, double b) { return std::lgamma(a) + std::lgamma(b) - std::lgamma(a + b); }

double beta_binomial_log_pmf(int k, int r, double a, double b) {
  return std::lgamma(r + 1.0) - std::lgamma(k + 1.0) - std::lgamma(r - k + 1.0) + log_beta(k + a, r - k + b) - log_beta(a, b);
}
}  // namespace

double chi2_survival(double chi2, double dof) {
  if (!(dof > 0)) return 1.0;
  if (std::isnan(chi2)) return chi2;
  if (chi2 <= 0) return 1.0;
  if (std::isinf(chi2)) return 0.0;
  return boost::math::gamma_q(0.5 * dof, 0.5 * chi2, Policy());  // the regularised upper incomplete gamma
}

double chi2_critical(double alpha, double dof) {
  if (std::isnan(alpha)) return alpha;
  if (!(dof > 0) || alpha >= 1) return 0.0;
  if (!(alpha > 0)) return std::numeric_limits<double>::infinity();
  return boost::math::quantile(boost::math::complement(boost::math::chi_squared_distribution<double, Policy>(dof), alpha));
}

namespace {
// I_x(a, b), the regularised incomplete beta function.
double incomplete_beta(double a, double b, double x) {
  if (std::isnan(x)) return x;
  if (x <= 0) return 0;
  if (x >= 1) return 1;
  return boost::math::ibeta(a, b, x, Policy());
}
}  // namespace

double student_t_cdf(double t, double dof) {
  if (!(dof > 0)) return 0.5;
  if (!std::isfinite(dof) || dof > 1e7) return normal_cdf(t);
  const double x = dof / (dof + t * t);
  const double tail = 0.5 * incomplete_beta(0.5 * dof, 0.5, x);
  return t > 0 ? 1 - tail : tail;
}

double normal_equivalent(double t, double dof) {
  if (!std::isfinite(t)) return t;
  if (!(dof > 0) || dof > 1e6) return t;
  // Work in the upper tail of |t| (precise for large t), then restore the sign.
  const double x = dof / (dof + t * t);
  const double tail = 0.5 * incomplete_beta(0.5 * dof, 0.5, x);
  const double z = -normal_quantile(std::max(tail, 1e-300));
  return t < 0 ? -z : z;
}

double normal_cdf(double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); }

double normal_quantile(double p) {
  if (!(p > 0)) return -std::numeric_limits<double>::infinity();
  if (!(p < 1)) return std::numeric_limits<double>::infinity();
  return -std::sqrt(2.0) * boost::math::erfc_inv(2 * p, Policy());
}

double count_probability(double k_model, double n_model) { return (k_model + 0.5) / (n_model + 1.0); }

double count_chi2(int k, int r, double k_model, double n_model) {
  if (r <= 0) return 0.0;
  const double a = k_model + 0.5, b = std::max(0.0, n_model - k_model) + 0.5;
  std::vector<double> p(static_cast<std::size_t>(r) + 1);
  for (int j = 0; j <= r; ++j) p[static_cast<std::size_t>(j)] = std::exp(beta_binomial_log_pmf(j, r, a, b));
  const double pk = p[static_cast<std::size_t>(std::clamp(k, 0, r))];
  double tail = 0;
  for (double q : p) {
    if (q < pk * (1 - 1e-12)) tail += q;
    else if (q <= pk * (1 + 1e-12)) tail += 0.5 * q;
  }
  double top = 0;
  for (double q : p) top = std::max(top, q);
  if (pk >= top * (1 - 1e-12)) return 0.0;  // the most probable outcome is no gap
  return tail >= 1 ? 0.0 : chi2_critical(std::max(tail, 1e-300), 1);
}

}  // namespace sandshot::diagnose
