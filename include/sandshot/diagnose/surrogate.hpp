#pragma once
// Response surface of one component over one effect's scaled parameter t in [0, 1] (pure; cases/README.md
// "Diagnosis", step 4): a Gaussian process with a linear trend (universal kriging), fitted to the design
// points' means with their known noise variances, averaged over a grid of its two hyperparameters
// (length scale 0.15-1.2 of the prior, amplitude 0 and 0.1-10^6 times the mean noise variance) with
// weights from the restricted likelihood (REML). Amplitude 0 is a straight line: where the points do
// not ask for more, the average stays near it and the noise is not chased; a late onset or a
// saturation that the points show gets the short length scales' weight. The posterior variance (of
// the average, including the spread between its members) is the surrogate's own uncertainty, which
// the fit carries into the parameter's sd.
#include <sandshot/core/random.hpp>

#include <Eigen/Dense>

#include <vector>

namespace sandshot::diagnose {

struct SurrogatePoint {
  double t = 0;         // scaled parameter
  double mean = 0;      // the design point's mean response
  double variance = 0;  // the variance of that mean (noise model / runs)
};

class Surrogate1D {
 public:
  static Surrogate1D fit(const std::vector<SurrogatePoint>& points);
  bool usable() const { return !members_.empty(); }
  double mean(double t) const;
  double variance(double t) const;  // of the mean response at t
  double covariance(double a, double b) const;
  double difference_variance(double a, double b) const { return variance(a) + variance(b) - 2 * covariance(a, b); }
  // Joint draws of the response at fixed grid points (a member of the average is picked by its weight,
  // then a Gaussian draw from it; each member's square root is computed when first picked).
  class Sampler {
   public:
    Sampler(const Surrogate1D& s, std::vector<double> grid) : s_(&s), grid_(std::move(grid)) {}
    Eigen::VectorXd draw(SplitMix64& rng);

   private:
    const Surrogate1D* s_;
    std::vector<double> grid_;
    std::vector<Eigen::VectorXd> means_;
    std::vector<Eigen::MatrixXd> factors_;  // per member (empty until picked)
  };
  Sampler sampler(const std::vector<double>& grid) const { return Sampler(*this, grid); }
  // Weight of the straight line (amplitude 0) in the average: near 1 where the points are linear.
  double linear_weight() const;

 private:
  struct Member {
    double weight = 0, ell = 1, amp2 = 0;
    Eigen::VectorXd t, alpha;   // design points; K^-1 (y - H beta)
    Eigen::Vector2d beta;
    Eigen::MatrixXd kinv;       // K^-1
    Eigen::MatrixXd kinv_h;     // K^-1 H
    Eigen::Matrix2d a_inv;      // (H^T K^-1 H)^-1
  };
  double member_mean(const Member& m, double t) const;
  double member_cov(const Member& m, double a, double b) const;
  std::vector<Member> members_;
};

}  // namespace sandshot::diagnose
