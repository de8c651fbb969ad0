// The diagnosis's distributions, noise model and response surface on synthetic numbers with known
// answers (no simulations): tables, closed forms, and frequencies over many synthetic trials.
#include <sandshot/diagnose/noise.hpp>
#include <sandshot/diagnose/stats.hpp>
#include <sandshot/diagnose/surrogate.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <random>

using namespace sandshot::diagnose;

TEST(DiagnoseDistributions, ChiSquareSurvivalMatchesTables) {
  // Reference points of the chi-square distribution (Abramowitz & Stegun Table 26.8).
  EXPECT_NEAR(chi2_survival(3.841459, 1), 0.05, 1e-6);
  EXPECT_NEAR(chi2_survival(6.634897, 1), 0.01, 1e-6);
  EXPECT_NEAR(chi2_survival(23.209251, 10), 0.01, 1e-6);
  EXPECT_NEAR(chi2_survival(124.342113, 100), 0.05, 1e-6);
  for (double x : {0.5, 2.0, 7.0, 30.0}) EXPECT_NEAR(chi2_survival(x, 2), std::exp(-x / 2), 1e-12);
  EXPECT_EQ(chi2_survival(0.0, 5), 1.0);
  // Fractional degrees of freedom (Satterthwaite): chi-square(1.5) at x = Gamma's closed form is smooth
  // between its neighbours.
  EXPECT_GT(chi2_survival(4.0, 1.5), chi2_survival(4.0, 1));
  EXPECT_LT(chi2_survival(4.0, 1.5), chi2_survival(4.0, 2));
}

TEST(DiagnoseDistributions, ChiSquareCriticalAndNormalQuantileInvert) {
  EXPECT_NEAR(chi2_critical(0.01, 1), 6.6349, 1e-3);  // tables
  EXPECT_NEAR(chi2_critical(0.01, 17), 33.4087, 1e-3);
  EXPECT_NEAR(chi2_critical(0.05, 10), 18.3070, 1e-3);
  EXPECT_NEAR(normal_quantile(0.975), 1.959964, 1e-6);
  EXPECT_NEAR(normal_quantile(0.99), 2.326348, 1e-6);
  EXPECT_NEAR(normal_quantile(1e-6), -4.753424, 1e-6);
  for (double x : {-3.0, -0.5, 0.0, 1.2, 4.0}) EXPECT_NEAR(normal_quantile(normal_cdf(x)), x, 1e-9);
}

TEST(DiagnoseDistributions, StudentTAndItsNormalEquivalent) {
  EXPECT_NEAR(student_t_cdf(2.228139, 10), 0.975, 1e-6);  // tables
  EXPECT_NEAR(student_t_cdf(-6.313752, 1), 0.05, 1e-6);
  EXPECT_NEAR(student_t_cdf(1.0, 1e8), normal_cdf(1.0), 1e-9);
  // A t of 12.7 with 1 dof is as likely as a z of 1.96; with many dof a t is a z.
  EXPECT_NEAR(normal_equivalent(12.7062, 1), 1.95996, 1e-3);
  EXPECT_NEAR(normal_equivalent(-12.7062, 1), -1.95996, 1e-3);
  EXPECT_NEAR(normal_equivalent(3.0, 1e7), 3.0, 1e-6);
  EXPECT_DOUBLE_EQ(normal_equivalent(0.0, 3), 0.0);
}

// The values of the former hand-written implementation (series and Lentz continued fractions, bisection
// for the chi-square quantile, Acklam's normal quantile with two Newton steps), printed with %.17g on this
// grid before Boost.Math replaced it. Boost.Math agrees to the stated relative tolerances (measured worst:
// survival 6e-14, quantile 5e-13, Student's t 7e-14, count chi2 4e-13); where the two differ beyond 1e-13
// the former one was the less precise (scipy.stats gives Boost.Math's digits).
namespace {
struct Point2 {
  double x, dof, value;
};
void expect_relative(double got, double want, double tol, const char* what, double x, double dof) {
  EXPECT_LE(std::abs(got - want), tol * std::abs(want)) << what << "(" << x << ", " << dof << "): " << got << " vs " << want;
}
}  // namespace

TEST(DiagnoseDistributions, LibraryAgreesWithTheFormerImplementation) {
  const Point2 survival[] = {  // {chi2, dof, P(X >= chi2)}
      {0.01, 0.5, 0.70691910527898039}, {0.5, 0.5, 0.25632205526853913}, {1, 0.5, 0.15351359580832258},
      {2, 0.5, 0.067921132010109186}, {5, 0.5, 0.0092137484795400144}, {10, 0.5, 0.00049202512444633994},
      {30, 0.5, 1.0571160092571014e-08}, {100, 0.5, 2.7881948481582575e-24}, {300, 0.5, 4.5943733156815326e-68},
      {0.01, 1, 0.92034432544594202}, {0.5, 1, 0.47950012218695337}, {1, 1, 0.31731050786291404},
      {2, 1, 0.15729920705028488}, {5, 1, 0.025347318677468218}, {10, 1, 0.001565402258002548},
      {30, 1, 4.3204630578274975e-08}, {100, 1, 1.5239706048320995e-23}, {300, 1, 3.2943623833139784e-67},
      {0.01, 2, 0.99501247919268232}, {0.5, 2, 0.77880078307140488}, {1, 2, 0.60653065971263342},
      {2, 2, 0.36787944117144222}, {5, 2, 0.0820849986238988}, {10, 2, 0.0067379469990854679},
      {30, 2, 3.0590232050182594e-07}, {100, 2, 1.9287498479639183e-22}, {300, 2, 7.1750959731644477e-66},
      {0.01, 3.7000000000000002, 0.99996846441062837}, {0.5, 3.7000000000000002, 0.96253394089996791}, {1, 3.7000000000000002, 0.88451400364747668},
      {2, 3.7000000000000002, 0.69201720534521161}, {5, 3.7000000000000002, 0.25063614713241966}, {10, 3.7000000000000002, 0.03262458704649273},
      {30, 3.7000000000000002, 3.414039313219692e-06}, {100, 3.7000000000000002, 5.7674981803512912e-21}, {300, 3.7000000000000002, 5.3981421278339468e-64},
      {0.01, 10, 0.99999999999997402}, {0.5, 10, 0.99999338828943896}, {1, 10, 0.99982788437004411},
      {2, 10, 0.99634015317265634}, {5, 10, 0.89117801891415127}, {10, 10, 0.44049328506521268},
      {30, 10, 0.00085664121077530086}, {100, 10, 5.4497019829205215e-17}, {300, 10, 1.5546747543803084e-58},
      {0.01, 50, 1}, {0.5, 50, 1}, {1, 50, 1},
      {2, 50, 1}, {5, 50, 1}, {10, 50, 0.9999999998400414},
      {30, 50, 0.98883521972844968}, {100, 50, 3.4549313829848939e-05}, {300, 50, 2.3141364165141025e-37},
      {0.01, 200, 1}, {0.5, 200, 1}, {1, 200, 1},
      {2, 200, 1}, {5, 200, 1}, {10, 200, 1},
      {30, 200, 1}, {100, 200, 0.99999999967999342}, {300, 200, 5.9245403354835771e-06},
  };
  for (const auto& p : survival) expect_relative(chi2_survival(p.x, p.dof), p.value, 1e-12, "chi2_survival", p.x, p.dof);
  const Point2 critical[] = {  // {alpha, dof, value}: the former bisection stopped at 1e-12 relative
      {0.5, 1, 0.45493642311967619}, {0.10000000000000001, 1, 2.7055434540955048}, {0.050000000000000003, 1, 3.84145882069447},
      {0.01, 1, 6.6348966010195909}, {0.001, 1, 10.827566170660248}, {9.9999999999999995e-07, 1, 23.928126976943531},
      {1.0000000000000001e-30, 1, 132.79989270504302}, {0.5, 2, 1.3862943611201217}, {0.10000000000000001, 2, 4.6051701859892091},
      {0.050000000000000003, 2, 5.9914645471076255}, {0.01, 2, 9.2103403719784183}, {0.001, 2, 13.815510557965354},
      {9.9999999999999995e-07, 2, 27.631021115930707}, {1.0000000000000001e-30, 2, 138.15510557960806}, {0.5, 3.7000000000000002, 3.0588893590412169},
      {0.10000000000000001, 3.7000000000000002, 7.3299359161769075}, {0.050000000000000003, 3.7000000000000002, 8.9971355676237863}, {0.01, 3.7000000000000002, 12.7124470743355},
      {0.001, 3.7000000000000002, 17.825651694603266}, {9.9999999999999995e-07, 3.7000000000000002, 32.588074029282097}, {1.0000000000000001e-30, 3.7000000000000002, 145.57899795787489},
      {0.5, 10, 9.3418177655934187}, {0.10000000000000001, 10, 15.987179172105925}, {0.050000000000000003, 10, 18.307038053279712},
      {0.01, 10, 23.209251158948518}, {0.001, 10, 29.588298445071359}, {9.9999999999999995e-07, 10, 46.863046846806355},
      {1.0000000000000001e-30, 10, 167.30934063057248}, {0.5, 50, 49.334936733984591}, {0.10000000000000001, 50, 63.167121005704985},
      {0.050000000000000003, 50, 67.504806549521845}, {0.01, 50, 76.153891248992522}, {0.001, 50, 86.660815190413132},
      {9.9999999999999995e-07, 50, 112.60809249895942}, {1.0000000000000001e-30, 50, 263.21599610253088},
  };
  for (const auto& p : critical) expect_relative(chi2_critical(p.x, p.dof), p.value, 1e-11, "chi2_critical", p.x, p.dof);
  const Point2 student[] = {  // {t, dof, P(T <= t)}
      {-5, 1, 0.062832958189001212}, {-1, 1, 0.25}, {0.29999999999999999, 1, 0.59277357907774231},
      {2, 1, 0.85241638234956674}, {8, 1, 0.96041657583943452}, {-5, 2.5, 0.01172559498543092},
      {-1, 2.5, 0.20203051363913688}, {0.29999999999999999, 2.5, 0.60632881425240126}, {2, 2.5, 0.92130425212101708},
      {8, 2.5, 0.99617167793447825}, {-5, 10, 0.00026866680137822634}, {-1, 10, 0.17044656615102982},
      {0.29999999999999999, 10, 0.61483969621710044}, {2, 10, 0.96330598261462985}, {8, 10, 0.99999411252860515},
      {-5, 100, 1.225086706751938e-06}, {-1, 100, 0.15986207789205104}, {0.29999999999999999, 100, 0.61760005984985544},
      {2, 100, 0.97589391063443243}, {8, 100, 0.99999999999886358},
  };
  for (const auto& p : student) expect_relative(student_t_cdf(p.x, p.dof), p.value, 1e-12, "student_t_cdf", p.x, p.dof);
  const Point2 equivalent[] = {  // {t, dof, z}
      {-4, 1, -1.4187968176454095}, {0.5, 1, 0.37880487807081298}, {2, 1, 1.0468533173349315},
      {12.706200000000001, 1, 1.9599638257524303}, {1000, 1, 3.4155131479263501}, {-4, 3, -2.1971679169946126},
      {0.5, 3, 0.45175156661643706}, {2, 3, 1.4783057154924486}, {12.706200000000001, 3, 3.2763626557920893},
      {1000, 3, 5.9819139580997573}, {-4, 30, -3.5523231261993535}, {0.5, 30, 0.49482592179452217},
      {2, 30, 1.921846741152724}, {12.706200000000001, 30, 7.4042102774593328}, {1000, 30, 17.609793283921508},
  };
  for (const auto& p : equivalent) expect_relative(normal_equivalent(p.x, p.dof), p.value, 1e-13, "normal_equivalent", p.x, p.dof);
  const double quantile[][2] = {  // {p, z}
      {1e-300, -37.047096299361201}, {1e-10, -6.3613409024040566}, {0.001, -3.0902323061678136},
      {0.02, -2.0537489106318234}, {0.29999999999999999, -0.52440051270804089}, {0.5, 0},
      {0.90000000000000002, 1.281551565544601}, {0.999, 3.0902323061678225}, {0.99999999999900002, 7.0344869026843035},
  };
  for (const auto& q : quantile) {
    if (q[0] < 0.9999) {
      expect_relative(normal_quantile(q[0]), q[1], 1e-13, "normal_quantile", q[0], 0);
    } else {
      // At 1 - 1e-12 the former Newton steps on erfc near 1 kept 9 digits (scipy.stats.norm.ppf: 7.0344869100478356).
      expect_relative(normal_quantile(q[0]), q[1], 2e-9, "normal_quantile", q[0], 0);
      EXPECT_NEAR(normal_quantile(q[0]), 7.0344869100478356, 1e-14);
    }
  }
  const double counts[][5] = {  // {k, r, k_model, n_model, chi2}
      {0, 2, 0, 6, 0}, {0, 2, 1.5, 6, 0},
      {0, 2, 4, 6, 3.1034826347479338}, {1, 2, 0, 6, 3.2498826512085088},
      {1, 2, 1.5, 6, 1.139706823453821}, {1, 2, 4, 6, 0.84791495380812876},
      {2, 2, 0, 6, 7.3526417831976687}, {2, 2, 1.5, 6, 3.7260034860958058},
      {2, 2, 4, 6, 0}, {0, 3, 0, 6, 0},
      {0, 3, 1.5, 6, 0}, {0, 3, 4, 6, 4.2581473871302933},
      {1, 3, 0, 6, 2.6236390965971168}, {1, 3, 1.5, 6, 0.69413370045850797},
      {1, 3, 4, 6, 1.6770830338697351}, {2, 3, 0, 6, 5.5739908952432415},
      {2, 3, 1.5, 6, 2.2124087435832962}, {2, 3, 4, 6, 0},
      {3, 3, 0, 6, 9.6826919087516217}, {3, 3, 1.5, 6, 5.1084542765261176},
      {3, 3, 4, 6, 0.51706067586181348}, {0, 10, 0, 6, 0},
      {0, 10, 1.5, 6, 1.179121245907595}, {0, 10, 4, 6, 9.7727102828366696},
      {3, 10, 0, 6, 3.4480070414758757}, {3, 10, 1.5, 6, 0.35095782532764019},
      {3, 10, 4, 6, 3.0672244769914414}, {6, 10, 0, 6, 7.9207488419592664},
      {6, 10, 1.5, 6, 2.8737481279506483}, {6, 10, 4, 6, 0.27800474339066739},
      {9, 10, 0, 6, 15.188875732160341}, {9, 10, 1.5, 6, 8.0719768733547426},
      {9, 10, 4, 6, 0.54951653864108607},
  };
  for (const auto& c : counts)
    expect_relative(count_chi2(static_cast<int>(c[0]), static_cast<int>(c[1]), c[2], c[3]), c[4], 1e-11, "count_chi2", c[0], c[1]);
}

TEST(DiagnoseDistributions, CountChiSquareIsZeroAtTheModeAndCalibrated) {
  EXPECT_DOUBLE_EQ(count_chi2(0, 2, 0, 6), 0.0);  // absent in the data and in every run
  // Present in both realizations, in none of 6 runs: surprising, but 6 runs cannot make a probability of
  // 0: finite (a Gaussian with the runs' sd of 0 would give an infinite z).
  const double d = count_chi2(2, 2, 0, 6);
  EXPECT_GT(d, 4.0);
  EXPECT_LT(d, 12.0);
  // More runs make the same observation more surprising.
  EXPECT_GT(count_chi2(2, 2, 0, 60), d);
  EXPECT_NEAR(count_probability(0, 6), 0.5 / 7, 1e-15);
  // Calibration: outcomes drawn from the model's own process (p = 0.3; 6 runs, 3 realizations) exceed
  // the 1 % point of chi-square(1) about 1 % of the time (mid-p; counts are discrete).
  std::mt19937_64 gen(3);
  std::bernoulli_distribution b(0.3);
  int exceed = 0;
  const int trials = 20000;
  for (int t = 0; t < trials; ++t) {
    int km = 0, k = 0;
    for (int j = 0; j < 6; ++j) km += b(gen);
    for (int j = 0; j < 3; ++j) k += b(gen);
    exceed += count_chi2(k, 3, km, 6) > 6.635;
  }
  EXPECT_LT(exceed, trials * 0.02);
}

namespace {
// Five design points t = 0, 1/4, ..., 1 (6 runs at 0, 2 elsewhere) of N(0, exp(slope t)).
std::vector<Replicates> scatter(std::mt19937_64& gen, double slope, double outlier) {
  std::normal_distribution<double> n01;
  std::vector<Replicates> r;
  for (double t : {0.0, 0.25, 0.5, 0.75, 1.0}) {
    Replicates x;
    x.t = t;
    for (int k = 0; k < (t == 0 ? 6 : 2); ++k) x.values.push_back(std::exp(0.5 * slope * t) * n01(gen));
    r.push_back(x);
  }
  r[2].values[0] += outlier;
  return r;
}
}  // namespace

TEST(DiagnoseNoise, TheSpreadMayDependOnTheParameterWhenTheRunsSaySo) {
  std::mt19937_64 gen(7);
  const int trials = 400;
  int false_slope = 0, found_slope = 0;
  double pooled = 0;
  for (int t = 0; t < trials; ++t) {
    const auto flat = fit_noise(scatter(gen, 0.0, 0.0));
    false_slope += flat.slope;
    pooled += flat.variance(0.5) / trials;
    found_slope += fit_noise(scatter(gen, 3.0, 0.0)).slope;  // the variance 20-fold across the prior
  }
  // The likelihood-ratio test at 5 %: few slopes in constant noise, about half found at 20-fold with
  // these 14 runs (measured 3.3 % and 51 % with this seed).
  EXPECT_LT(false_slope, 0.08 * trials);
  EXPECT_GT(found_slope, 0.40 * trials);
  EXPECT_NEAR(pooled, 1.0, 0.15);  // the pooled variance of unit noise
  // Without the slope allowed, the same runs give one variance.
  EXPECT_FALSE(fit_noise(scatter(gen, 3.0, 0.0), false).slope);
}

TEST(DiagnoseNoise, AnOutlyingDesignPointIsSetAsideNotPooled) {
  std::mt19937_64 gen(11);
  const int trials = 400;
  int flagged = 0, slope = 0;
  double var = 0;
  for (int t = 0; t < trials; ++t) {
    const auto m = fit_noise(scatter(gen, 0.0, 15.0));  // one run 15 sd off (a chance jam)
    flagged += m.ordinary[2] < 0.5;
    slope += m.slope;
    var += m.variance(0.5) / trials;
  }
  EXPECT_GT(flagged, 0.95 * trials);
  EXPECT_LT(slope, 0.08 * trials);  // the outlier is not explained as a rising spread
  EXPECT_NEAR(var, 1.0, 0.2);       // and does not inflate the pooled noise (it would: ~ +16)
  // The inflated point's mean counts with (nearly) the inflated variance.
  const auto m = fit_noise(scatter(gen, 0.0, 15.0));
  EXPECT_GT(m.mean_variance(2, 0.5, 2) / m.mean_variance(1, 0.25, 2), 0.7 * kOutlierVarianceFactor);
}

TEST(DiagnoseNoise, ASingleWildValueInTheBaseEnsembleIsDropped) {
  std::vector<Replicates> r = {{0.0, {0.1, -0.2, 0.05, 0.3, -0.1, 40.0}}, {1.0, {0.2, -0.1}}};
  const auto m = fit_noise(r);
  EXPECT_EQ(m.dropped_count, 1);
  EXPECT_TRUE(m.dropped[0][5]);
  EXPECT_LT(m.variance(0), 0.2);
}

TEST(DiagnoseNoise, ResidualCorrelationRecoversACommonMode) {
  // Two components driven by a shared noise (correlation 0.8) and a third independent one.
  std::mt19937_64 gen(5);
  std::normal_distribution<double> n01;
  std::vector<std::vector<double>> res;
  for (int k = 0; k < 400; ++k) {
    const double c = n01(gen);
    res.push_back({c, 0.8 * c + 0.6 * n01(gen), n01(gen)});
  }
  const auto R = residual_correlation(res, 3);
  EXPECT_NEAR(R(0, 1), 0.8, 0.06);
  EXPECT_NEAR(R(0, 2), 0.0, 0.1);
  EXPECT_NEAR(R(1, 1), 1.0, 1e-12);
  // Too few residual vectors: the identity.
  EXPECT_EQ(residual_correlation({{1, 2, 3}}, 3), Eigen::MatrixXd::Identity(3, 3));
}

namespace {
// Design-point means of f with noise sd at each point; two runs per point.
std::vector<SurrogatePoint> design(std::mt19937_64& gen, double (*f)(double), const std::vector<double>& ts, double sd) {
  std::normal_distribution<double> n01;
  std::vector<SurrogatePoint> p;
  for (double t : ts) p.push_back({t, f(t) + sd / std::sqrt(2.0) * n01(gen), sd * sd / 2});
  return p;
}
double late(double t) { return t < 0.5 ? 0 : 10 * (t - 0.5); }
double saturating(double t) { return 5 * std::tanh(6 * t); }
double flat(double) { return 0; }
double line(double t) { return 2 * t; }
// The least-squares quadratic through the same points (what the diagnosis used before), at t.
double quadratic(const std::vector<SurrogatePoint>& p, double t) {
  Eigen::MatrixXd X(static_cast<Eigen::Index>(p.size()), 3);
  Eigen::VectorXd y(static_cast<Eigen::Index>(p.size()));
  for (std::size_t k = 0; k < p.size(); ++k) {
    const auto r = static_cast<Eigen::Index>(k);
    X(r, 0) = 1, X(r, 1) = p[k].t, X(r, 2) = p[k].t * p[k].t, y(r) = p[k].mean;
  }
  const Eigen::Vector3d c = X.colPivHouseholderQr().solve(y);
  return c(0) + c(1) * t + c(2) * t * t;
}
}  // namespace

TEST(DiagnoseSurrogate, FollowsLateOnsetAndSaturationBetterThanAQuadratic) {
  std::mt19937_64 gen(13);
  const std::vector<double> ts = {0, 0.25, 0.5, 0.75, 1};
  for (auto f : {late, saturating}) {
    double err_gp = 0, err_q = 0;
    for (int trial = 0; trial < 100; ++trial) {
      const auto p = design(gen, f, ts, 0.3);
      const auto s = Surrogate1D::fit(p);
      ASSERT_TRUE(s.usable());
      for (double t = 0.05; t < 1; t += 0.1) {
        err_gp += std::pow(s.mean(t) - f(t), 2);
        err_q += std::pow(quadratic(p, t) - f(t), 2);
      }
    }
    EXPECT_LT(err_gp, 0.8 * err_q);  // measured 0.66 (the kink) and 0.25 (saturation) of the quadratic's
  }
}

TEST(DiagnoseSurrogate, DoesNotChaseNoiseAndItsVarianceIsHonest) {
  std::mt19937_64 gen(17);
  const std::vector<double> ts = {0, 1.0 / 3, 2.0 / 3, 1};
  std::uniform_real_distribution<double> u01(0, 1);
  for (auto f : {flat, line, late, saturating}) {
    int covered = 0, checked = 0;
    double excess = 0, point_noise = 0;
    for (int trial = 0; trial < 200; ++trial) {
      const auto p = design(gen, f, f == late || f == saturating ? std::vector<double>{0, 0.25, 0.5, 0.75, 1} : ts, 0.3);
      const auto s = Surrogate1D::fit(p);
      for (int k = 0; k < 5; ++k) {
        const double t = u01(gen);
        covered += std::abs(s.mean(t) - f(t)) < 2 * std::sqrt(s.variance(t));
        ++checked;
      }
      if (f == flat) {  // pure noise: the surface's wiggle stays below the points' own scatter
        for (double t = 0; t <= 1; t += 0.05) excess += s.mean(t) * s.mean(t);
        for (const auto& q : p) point_noise += q.mean * q.mean;
      }
    }
    EXPECT_GT(covered, 0.85 * checked) << "coverage of 2 sd";
    if (f == flat) {
      EXPECT_LT(excess / 21, point_noise / 4);
    }
  }
}

TEST(DiagnoseSurrogate, JointDrawsHaveTheSurrogatesMeanAndVariance) {
  std::mt19937_64 gen(19);
  const auto s = Surrogate1D::fit(design(gen, saturating, {0, 0.25, 0.5, 0.75, 1}, 0.3));
  const std::vector<double> grid = {0.1, 0.6};
  auto sampler = s.sampler(grid);
  sandshot::SplitMix64 stream{19};
  double m0 = 0, v0 = 0, c01 = 0, m1 = 0;
  const int n = 400000;
  for (int k = 0; k < n; ++k) {
    const auto x = sampler.draw(stream);
    m0 += x(0) / n, m1 += x(1) / n, v0 += x(0) * x(0) / n, c01 += x(0) * x(1) / n;
  }
  EXPECT_NEAR(m0, s.mean(0.1), 0.02);
  EXPECT_NEAR(v0 - m0 * m0, s.variance(0.1), 0.05 * s.variance(0.1) + 1e-3);
  EXPECT_NEAR(c01 - m0 * m1, s.covariance(0.1, 0.6), 0.03 * std::sqrt(s.variance(0.1) * s.variance(0.6)) + 1e-3);
}
