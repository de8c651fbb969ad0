#include <sandshot/diagnose/surrogate.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>
#include <utility>

namespace sandshot::diagnose {

namespace {
// Squared exponential (smooth responses) for ell > 0; Matern 3/2 (once differentiable: a kink, a late
// onset) for ell < 0, with length scale |ell|.
double kernel(double amp2, double ell, double a, double b) {
  if (ell > 0) {
    const double d = (a - b) / ell;
    return amp2 * std::exp(-0.5 * d * d);
  }
  const double d = std::sqrt(3.0) * std::abs(a - b) / -ell;
  return amp2 * (1 + d) * std::exp(-d);
}
}  // namespace

Surrogate1D Surrogate1D::fit(const std::vector<SurrogatePoint>& in) {
  Surrogate1D s;
  std::vector<SurrogatePoint> pts;
  for (const auto& p : in)
    if (std::isfinite(p.mean) && std::isfinite(p.variance)) pts.push_back(p);
  std::set<double> distinct;
  for (const auto& p : pts) distinct.insert(p.t);
  if (distinct.size() < 2) return s;
  const auto P = static_cast<Eigen::Index>(pts.size());
  Eigen::VectorXd t(P), y(P), v(P);
  double vbar = 0, ybar = 0;
  for (Eigen::Index k = 0; k < P; ++k) {
    const auto& p = pts[static_cast<std::size_t>(k)];
    t(k) = p.t, y(k) = p.mean, v(k) = p.variance;
    ybar += p.mean / static_cast<double>(P);
  }
  double spread = 0;
  for (Eigen::Index k = 0; k < P; ++k) spread += (y(k) - ybar) * (y(k) - ybar);
  // A nugget so that noise-free points (a constant component) keep K invertible.
  const double nugget = 1e-12 * std::max(spread / static_cast<double>(P), 1e-300) + 1e-300;
  for (Eigen::Index k = 0; k < P; ++k) {
    v(k) = std::max(v(k), nugget);
    vbar += v(k) / static_cast<double>(P);
  }
  Eigen::MatrixXd H(P, 2);
  for (Eigen::Index k = 0; k < P; ++k) H(k, 0) = 1, H(k, 1) = t(k);
  std::vector<double> amps = {0.0};
  for (int e = -2; e <= 12; ++e) amps.push_back(vbar * std::pow(10.0, 0.5 * e));
  const double ells[] = {0.15, 0.25, 0.4, 0.7, 1.2, -0.15, -0.25, -0.4, -0.7, -1.2};
  std::vector<double> logw;
  for (double amp2 : amps)
    for (double ell : ells) {
      if (amp2 == 0 && ell != ells[0]) continue;  // the straight line once
      Member m;
      m.ell = ell, m.amp2 = amp2, m.t = t;
      Eigen::MatrixXd K(P, P);
      for (Eigen::Index a = 0; a < P; ++a)
        for (Eigen::Index b = 0; b < P; ++b) K(a, b) = kernel(amp2, ell, t(a), t(b)) + (a == b ? v(a) : 0.0);
      Eigen::LLT<Eigen::MatrixXd> llt(K);
      if (llt.info() != Eigen::Success) continue;
      m.kinv = llt.solve(Eigen::MatrixXd::Identity(P, P));
      m.kinv_h = m.kinv * H;
      const Eigen::Matrix2d A = H.transpose() * m.kinv_h;
      if (std::abs(A.determinant()) < 1e-300) continue;
      m.a_inv = A.inverse();
      m.beta = m.a_inv * (m.kinv_h.transpose() * y);
      const Eigen::VectorXd r = y - H * m.beta;
      m.alpha = m.kinv * r;
      double logdet = 0;
      const Eigen::MatrixXd L = llt.matrixL();
      for (Eigen::Index k = 0; k < P; ++k) logdet += 2 * std::log(L(k, k));
      // Restricted likelihood: -1/2 (r^T K^-1 r + ln|K| + ln|H^T K^-1 H|); the amplitude 0 (the line) and
      // each other amplitude carry equal prior weight, split over the length scales.
      const double prior = amp2 == 0 ? std::log(static_cast<double>(std::size(ells))) : 0.0;
      logw.push_back(-0.5 * (r.dot(m.alpha) + logdet + std::log(A.determinant())) + prior);
      s.members_.push_back(std::move(m));
    }
  if (s.members_.empty()) return s;
  const double top = *std::max_element(logw.begin(), logw.end());
  double total = 0;
  for (std::size_t k = 0; k < logw.size(); ++k) total += (s.members_[k].weight = std::exp(logw[k] - top));
  for (auto& m : s.members_) m.weight /= total;
  // Keep the 24 heaviest members above 1e-3 (a cheaper evaluation; the rest change the mean and
  // variance by less than about 1e-3 of their spread).
  std::sort(s.members_.begin(), s.members_.end(), [](const Member& a, const Member& b) { return a.weight > b.weight; });
  std::vector<Member> kept;
  double kept_w = 0;
  for (auto& m : s.members_)
    if (m.weight > 1e-3 && kept.size() < 24) kept_w += m.weight, kept.push_back(std::move(m));
  for (auto& m : kept) m.weight /= kept_w;
  s.members_ = std::move(kept);
  return s;
}

double Surrogate1D::member_mean(const Member& m, double t) const {
  double k_alpha = 0;
  if (m.amp2 > 0)
    for (Eigen::Index a = 0; a < m.t.size(); ++a) k_alpha += kernel(m.amp2, m.ell, t, m.t(a)) * m.alpha(a);
  return m.beta(0) + m.beta(1) * t + k_alpha;
}

double Surrogate1D::member_cov(const Member& m, double a, double b) const {
  const auto P = m.t.size();
  Eigen::VectorXd ka(P), kb(P);
  for (Eigen::Index k = 0; k < P; ++k) ka(k) = kernel(m.amp2, m.ell, a, m.t(k)), kb(k) = kernel(m.amp2, m.ell, b, m.t(k));
  const Eigen::Vector2d ha(1, a), hb(1, b);
  const Eigen::Vector2d ua = ha - m.kinv_h.transpose() * ka, ub = hb - m.kinv_h.transpose() * kb;
  return kernel(m.amp2, m.ell, a, b) - ka.dot(m.kinv * kb) + ua.dot(m.a_inv * ub);
}

double Surrogate1D::mean(double t) const {
  double s = 0;
  for (const auto& m : members_) s += m.weight * member_mean(m, t);
  return members_.empty() ? std::numeric_limits<double>::quiet_NaN() : s;
}

double Surrogate1D::covariance(double a, double b) const {
  if (members_.empty()) return std::numeric_limits<double>::quiet_NaN();
  double s = 0, ma = 0, mb = 0;
  for (const auto& m : members_) {
    const double xa = member_mean(m, a), xb = member_mean(m, b);
    s += m.weight * (member_cov(m, a, b) + xa * xb);
    ma += m.weight * xa, mb += m.weight * xb;
  }
  return s - ma * mb;
}

double Surrogate1D::variance(double t) const { return std::max(0.0, covariance(t, t)); }

double Surrogate1D::linear_weight() const {
  double w = 0;
  for (const auto& m : members_)
    if (m.amp2 == 0) w += m.weight;
  return w;
}

Eigen::VectorXd Surrogate1D::Sampler::draw(SplitMix64& rng) {
  const auto& members = s_->members_;
  if (members.empty()) return {};
  if (factors_.empty()) factors_.resize(members.size()), means_.resize(members.size());
  const double u = rng.uniform_open();
  std::size_t k = 0;
  for (double cum = members[0].weight; k + 1 < members.size() && cum < u; cum += members[++k].weight) {
  }
  const auto G = static_cast<Eigen::Index>(grid_.size());
  if (factors_[k].size() == 0) {
    Eigen::VectorXd mu(G);
    Eigen::MatrixXd C(G, G);
    for (Eigen::Index a = 0; a < G; ++a) {
      mu(a) = s_->member_mean(members[k], grid_[static_cast<std::size_t>(a)]);
      for (Eigen::Index b = a; b < G; ++b)
        C(a, b) = C(b, a) = s_->member_cov(members[k], grid_[static_cast<std::size_t>(a)], grid_[static_cast<std::size_t>(b)]);
    }
    // Cholesky with a small jitter; where the grid is denser than the length scale the covariance is
    // singular beyond it, and a symmetric square root by eigen-decomposition takes over.
    means_[k] = mu;
    const double jitter = 1e-10 * std::max(C.trace() / static_cast<double>(G), 1e-300);
    Eigen::LLT<Eigen::MatrixXd> llt(C + jitter * Eigen::MatrixXd::Identity(G, G));
    if (llt.info() == Eigen::Success) {
      factors_[k] = llt.matrixL();
    } else {
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(C);
      factors_[k] = es.eigenvectors() * es.eigenvalues().cwiseMax(0.0).cwiseSqrt().asDiagonal();
    }
  }
  Eigen::VectorXd z(G);
  for (Eigen::Index i = 0; i < G; ++i) z(i) = standard_normal(rng);
  return means_[k] + factors_[k] * z;
}

}  // namespace sandshot::diagnose
