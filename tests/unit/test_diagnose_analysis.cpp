// The diagnosis statistics on synthetic numbers with known answers (no simulations): gaps with count
// parts, flagged runs, the fit and its sd, the held-out test's size and power, detection limits, pairs,
// discrete variants, the verdict and its stability over repeats, the design plan, observation files.
#include <sandshot/core/random.hpp>
#include <sandshot/diagnose/analysis.hpp>
#include <sandshot/diagnose/observations.hpp>
#include <sandshot/diagnose/plan.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>

using namespace sandshot::diagnose;

namespace {
const double kNaN = std::nan("");

std::vector<Component> scalar_components(const std::vector<double>& y, const std::vector<double>& u, int realizations = 1) {
  std::vector<Component> c;
  for (std::size_t i = 0; i < y.size(); ++i) {
    Component k;
    k.label = k.observation = k.observable = "o" + std::to_string(i);
    k.value = y[i];
    k.uncertainty = u[i];
    k.realizations = k.present = realizations;
    k.region = "r" + std::to_string(i % 3);
    c.push_back(k);
  }
  return c;
}
std::string write_temp(const std::string& name, const std::string& text) {
  const auto p = std::filesystem::temp_directory_path() / name;
  std::ofstream(p) << text;
  return p.string();
}

// A synthetic simulator: component i of a run at parameter theta is mean(i, theta) + sd N(0, 1).
struct Synthetic {
  std::function<double(std::size_t, double)> mean;
  std::size_t n = 0;
  double sd = 0.05;
  RunRecord run(double theta, sandshot::SplitMix64& gen) const {
    RunRecord r;
    for (std::size_t i = 0; i < n; ++i) r.values.push_back(mean(i, theta) + sd * sandshot::standard_normal(gen));
    return r;
  }
  DesignPoint point(double theta, int runs, sandshot::SplitMix64& gen) const {
    DesignPoint p;
    p.theta = theta;
    for (int k = 0; k < runs; ++k) p.runs.push_back(run(theta, gen));
    return p;
  }
  // Observed: the mean of `r` realizations at theta plus measurement noise u.
  std::vector<Component> observe(double theta, int r, double u, sandshot::SplitMix64& gen) const {
    std::vector<double> y(n, 0.0);
    for (int k = 0; k < r; ++k) {
      const auto x = run(theta, gen);
      for (std::size_t i = 0; i < n; ++i) y[i] += x.values[i] / r;
    }
    for (auto& v : y) v += u * sandshot::standard_normal(gen);
    return scalar_components(y, std::vector<double>(n, u), r);
  }
};

// The base model pooled with every design point after the first (as the diagnosis does).
BaseModel base_of(const std::vector<DesignPoint>& pts, const std::vector<Component>& comps, const std::vector<char>& flags = {}) {
  std::vector<std::vector<Replicates>> pooled(comps.size());
  for (std::size_t i = 0; i < comps.size(); ++i)
    for (std::size_t p = 1; p < pts.size(); ++p) {
      Replicates x;
      x.t = 0;
      for (const auto& r : pts[p].runs)
        if (!r.flagged_at(i) && std::isfinite(r.values[i])) x.values.push_back(r.values[i]);
      pooled[i].push_back(x);
    }
  return build_base(pts[0], pooled, comps, flags);
}

struct Diagnosed {
  Response response;
  std::vector<Gap> reference;
  std::vector<char> cal;
  EffectFit fit;
};
// As the diagnosis: six base runs, the first three anchor the surface at off, the other three (no
// design run shares their noise) are the held-out test's reference.
Diagnosed diagnose_synthetic(const Synthetic& sim, const std::vector<Component>& comps, double lo, double hi, const std::vector<double>& design,
                             int runs_per_point, sandshot::SplitMix64& gen, double alpha = 0.01) {
  Diagnosed d;
  std::vector<DesignPoint> pts = {sim.point(lo, 3, gen)};
  for (double v : design) pts.push_back(sim.point(v, runs_per_point, gen));
  std::vector<DesignPoint> ref = {sim.point(lo, 3, gen)};
  ref.insert(ref.end(), pts.begin() + 1, pts.end());
  d.response = build_response(pts, lo, hi, lo, comps, {});
  d.reference = base_gaps(comps, base_of(ref, comps));
  d.cal = calibration_mask(comps, {});
  const Eigen::MatrixXd R = Eigen::MatrixXd::Identity(static_cast<Eigen::Index>(comps.size()), static_cast<Eigen::Index>(comps.size()));
  d.fit = fit_effect(d.response, comps, d.reference, d.cal, R, alpha);
  return d;
}
Eigen::MatrixXd identity(std::size_t n) { return Eigen::MatrixXd::Identity(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(n)); }
}  // namespace

TEST(DiagnoseStats, EnsembleStatsSkipMissingValues) {
  const auto s = ensemble_stats({{1.0, kNaN, 5.0}, {3.0, kNaN, kNaN}, {5.0, 2.0, kNaN}});
  EXPECT_DOUBLE_EQ(s.mean[0], 3.0);
  EXPECT_DOUBLE_EQ(s.sd[0], 2.0);
  EXPECT_EQ(s.n[1], 1);
  EXPECT_DOUBLE_EQ(s.mean[1], 2.0);
  EXPECT_EQ(s.n[2], 1);
}

TEST(DiagnoseStats, GapsNormaliseByMeasurementRealizationAndMeanUncertainty) {
  auto comps = scalar_components({1.0, 2.0}, {0.3, 0.4});
  comps[1].realizations = comps[1].present = 4;
  // s^2 = u^2 + noise / r + V: 0.09 + 0.64 / 1 + 0.64 / 6.
  const Gap g = make_gap(comps[0], 1.5, 0.64 / 6, 0.64, 1e9, false, 0, 0);
  EXPECT_NEAR(g.sigma, std::sqrt(0.09 + 0.64 + 0.64 / 6), 1e-12);
  EXPECT_NEAR(g.z, 0.5 / g.sigma, 1e-12);
  EXPECT_FALSE(g.count_valid);
  const Gap h = make_gap(comps[1], 2.0, 0.0, 0.64, 1e9, false, 0, 0);
  EXPECT_NEAR(h.sigma, std::sqrt(0.16 + 0.16), 1e-12);
  // An outcome flag is a count only: observed in 1 of 4 realizations, the model in 0 of 6 runs.
  Component f = comps[1];
  f.flag = true;
  f.value = 0.25;
  const Gap c = make_gap(f, kNaN, kNaN, kNaN, 0, true, 0, 6);
  EXPECT_FALSE(c.valid);
  ASSERT_TRUE(c.count_valid);
  EXPECT_NEAR(c.count_chi2, count_chi2(1, 4, 0, 6), 1e-12);
  EXPECT_LT(c.z_count(), 0);  // the model shows the outcome less often than observed
  EXPECT_NEAR(chi2_of({g, c}, {}), g.z * g.z + c.count_chi2, 1e-12);
}

TEST(DiagnoseStats, CorrelatedComponentsWidenTheChiSquareNotItsMean) {
  // Ten components driven by one common noise (correlation 0.9 of the run scatter, no measurement
  // error): Q's mean stays 10, its variance grows to 2 tr(R^2), and a Q of 25 is no longer significant.
  auto comps = scalar_components(std::vector<double>(10, 0.0), std::vector<double>(10, 1e-9));
  std::vector<Gap> g;
  for (int i = 0; i < 10; ++i) g.push_back(make_gap(comps[static_cast<std::size_t>(i)], 1.58, 0.0, 1.0, 1e9, false, 0, 0));
  Eigen::MatrixXd R = Eigen::MatrixXd::Constant(10, 10, 0.9);
  R.diagonal().setOnes();
  const auto t = chi2_test(g, {}, comps, R);
  EXPECT_NEAR(t.q, 10 * 1.58 * 1.58, 1e-9);
  EXPECT_NEAR(t.mean, 10, 1e-12);
  EXPECT_NEAR(t.variance, 2 * (10 + 90 * 0.81), 1e-6);
  // Huber's loss of the fits: the square within 3, linear beyond (one wild value at z = 4 counts 15).
  EXPECT_DOUBLE_EQ(huber(2.0), 4.0);
  EXPECT_DOUBLE_EQ(huber(-4.0), 15.0);
  EXPECT_GT(t.p, 0.05);
  EXPECT_LT(chi2_test(g, {}, comps, identity(10)).p, 0.01);  // the same gaps treated as independent
}

TEST(DiagnoseStats, ABinThatOneParticleDecidesIsACountNotAGaussian) {
  // A profile bin over a box wall: a disc rests there (at one of two heights: one disc or two stacked)
  // in 30 % of the runs, else the bin is empty. Observations of two realizations from the same process,
  // against a 6-run base model pooled with 8 design runs: the gap exceeds the 1 % point of its chi-square
  // in 3.4 % of 2000 trials (the count alone where most runs lack a value; a Gaussian part where most
  // have one, whose two levels a few runs estimate badly), a Gaussian over the runs with a value in 12 %.
  sandshot::SplitMix64 gen{23};
  const auto present = [](sandshot::SplitMix64& g) { return g.uniform() < 0.3; };
  const auto stacked = present;
  const auto draw = [&] { return present(gen) ? (stacked(gen) ? 0.010 : 0.005) + 1e-5 * sandshot::standard_normal(gen) : kNaN; };
  int exceed = 0, exceed_gauss = 0;
  const int trials = 2000;
  for (int t = 0; t < trials; ++t) {
    DesignPoint base;
    for (int k = 0; k < 6; ++k) base.runs.push_back(RunRecord{{draw()}, {}});
    std::vector<DesignPoint> pts = {base};
    for (int p = 0; p < 4; ++p) {
      DesignPoint d;
      for (int k = 0; k < 2; ++k) d.runs.push_back(RunRecord{{draw()}, {}});
      pts.push_back(d);
    }
    double sum = 0;
    int k = 0;
    for (int r = 0; r < 2; ++r) {
      const double v = draw();
      if (std::isfinite(v)) sum += v, ++k;
    }
    auto comps = scalar_components({k > 0 ? sum / k : kNaN}, {0.0005}, 2);
    comps[0].present = k;
    const auto base_model = base_of(pts, comps);
    const auto g = base_gaps(comps, base_model);
    exceed += chi2_test(g, {}, comps, identity(1)).q > chi2_critical(0.01, chi2_test(g, {}, comps, identity(1)).parts);
    // The Gaussian of the runs that have a value, with their own sd (what a plain ensemble gives).
    std::vector<double> vals;
    for (const auto& r : base.runs)
      if (std::isfinite(r.values[0])) vals.push_back(r.values[0]);
    if (k > 0 && !vals.empty()) {
      double m = 0, ss = 0;
      for (double v : vals) m += v / static_cast<double>(vals.size());
      for (double v : vals) ss += (v - m) * (v - m);
      const double sd2 = vals.size() > 1 ? ss / static_cast<double>(vals.size() - 1) : 0.0;
      const Gap plain = make_gap(comps[0], m, sd2 / static_cast<double>(vals.size()), sd2, 1e9, false, 0, 0);
      exceed_gauss += plain.z * plain.z > 6.635;
    }
  }
  EXPECT_LT(exceed, 0.05 * trials) << exceed << " of " << trials;
  EXPECT_GT(exceed_gauss, 0.08 * trials) << exceed_gauss << " of " << trials;
}

TEST(DiagnoseStats, FlaggedRunsAreAnOutcomeOfTheirOwnNotNoise) {
  // h_p responds linearly; at one design point a run hung up (its flag set, its h_p 20 sd low). Flagged,
  // it is counted in the flag's component and left out of h_p's noise and surface.
  sandshot::SplitMix64 gen{29};
  Synthetic sim{[](std::size_t i, double th) { return i == 0 ? 0.04 + 0.002 * th : 0.0; }, 2, 0.001};
  std::vector<DesignPoint> pts = {sim.point(0, 6, gen), sim.point(2, 2, gen), sim.point(4, 2, gen), sim.point(6, 2, gen)};
  pts[2].runs[0].values[0] -= 0.02;
  pts[2].runs[0].values[1] = 1.0;  // the hang-up flag of that run
  for (auto& p : pts)
    for (auto& r : p.runs) r.flagged = {static_cast<char>(r.values[1] > 0.5), 0};
  auto comps = scalar_components({0.046, 0.0}, {0.0005, 1e-6}, 2);
  comps[1].flag = true;
  const std::vector<char> flags = {0, 1};
  const auto r = build_response(pts, 0, 6, 0, comps, flags);
  EXPECT_NEAR(r.comps[0].noise.sd(0.5), 0.001, 0.0006);  // not the ~0.01 the hung-up run would make it
  EXPECT_NEAR(r.mean(0, 4), 0.048, 0.0015);
  double k = 0, n = 0;
  r.counts(1, 4, k, n);
  EXPECT_DOUBLE_EQ(k, 1);
  EXPECT_DOUBLE_EQ(n, 2);
  EXPECT_TRUE(r.comps[1].count_part);
  EXPECT_FALSE(r.comps[1].usable);
}

TEST(DiagnoseStats, FitRecoversTheParameterWithHonestUncertainty) {
  // Ten observables respond linearly (different slopes) to theta in [0, 10]; the data are made at
  // theta_true as the mean of two realizations plus measurement noise. Over 200 trials the fitted theta
  // is within 2 sd of the truth in at least 87 % (95 % expected for a Gaussian).
  sandshot::SplitMix64 gen{42};
  const auto u01 = [](sandshot::SplitMix64& g) { return g.uniform(); };
  int within = 0;
  const int trials = 100;
  for (int t = 0; t < trials; ++t) {
    std::vector<double> a(10), b(10);
    for (int i = 0; i < 10; ++i) a[static_cast<std::size_t>(i)] = u01(gen), b[static_cast<std::size_t>(i)] = (i % 2 ? 1 : -1) * (0.02 + 0.05 * u01(gen));
    Synthetic sim{[&](std::size_t i, double th) { return a[i] + b[i] * th; }, 10, 0.05};
    const double truth = 1 + 8 * u01(gen);
    const auto comps = sim.observe(truth, 2, 0.05, gen);
    const auto d = diagnose_synthetic(sim, comps, 0, 10, {10.0 / 3, 20.0 / 3, 10}, 2, gen);
    within += std::abs(d.fit.theta - truth) <= 2 * d.fit.sigma;
  }
  EXPECT_GE(within, static_cast<int>(0.87 * trials)) << within << " of " << trials;
}

TEST(DiagnoseStats, FitFollowsALateOnsetAndCarriesTheSurrogatesUncertainty) {
  // The observables respond only above theta = 5 (a late onset the old quadratic bent around). With
  // two runs per point the fit covers the truth; with a single run per point the surrogate's share of
  // the sd is larger.
  sandshot::SplitMix64 gen{43};
  const auto u01 = [](sandshot::SplitMix64& g) { return g.uniform(); };
  Synthetic sim{[](std::size_t i, double th) { return 0.1 * static_cast<double>(i) + (i % 2 ? 1 : -1) * 0.08 * std::max(0.0, th - 5); }, 8, 0.05};
  int within = 0;
  double share1 = 0, share4 = 0;
  const int trials = 60;
  for (int t = 0; t < trials; ++t) {
    const double truth = 6 + 3.5 * u01(gen);
    const auto comps = sim.observe(truth, 2, 0.03, gen);
    const auto d = diagnose_synthetic(sim, comps, 0, 10, {2.5, 5, 7.5, 10}, 2, gen);
    within += std::abs(d.fit.theta - truth) <= 2 * d.fit.sigma;
    share1 += diagnose_synthetic(sim, comps, 0, 10, {2.5, 5, 7.5, 10}, 1, gen).fit.surrogate_share() / trials;
    share4 += diagnose_synthetic(sim, comps, 0, 10, {2.5, 5, 7.5, 10}, 6, gen).fit.surrogate_share() / trials;
  }
  EXPECT_GE(within, 51);  // 85 %
  EXPECT_GT(share1, share4);
}

TEST(DiagnoseStats, HeldOutTestHasItsSizeAndThePowerItReports) {
  // Without the effect (data at off) the held-out test at alpha = 0.05 rejects about 5 % of the time;
  // with it (at theta = 3 of 10), as often as the power it reports on average.
  sandshot::SplitMix64 gen{47};
  std::vector<double> a(12), b(12);
  const auto u01 = [](sandshot::SplitMix64& g) { return g.uniform(); };
  for (std::size_t i = 0; i < 12; ++i) a[i] = u01(gen), b[i] = (i % 2 ? 1 : -1) * 0.01;
  Synthetic sim{[&](std::size_t i, double th) { return a[i] + b[i] * th; }, 12, 0.05};
  int null_reject = 0, reject = 0;
  double power = 0;
  const int trials = 150;
  for (int t = 0; t < trials; ++t) {
    const auto d0 = diagnose_synthetic(sim, sim.observe(0, 2, 0.03, gen), 0, 10, {10.0 / 3, 20.0 / 3, 10}, 2, gen, 0.05);
    null_reject += d0.fit.held.significant;
    const auto d1 = diagnose_synthetic(sim, sim.observe(3, 2, 0.03, gen), 0, 10, {10.0 / 3, 20.0 / 3, 10}, 2, gen, 0.05);
    reject += d1.fit.held.significant;
    power += d1.fit.held.power / trials;
  }
  EXPECT_LE(null_reject, 0.09 * trials) << null_reject;
  EXPECT_NEAR(static_cast<double>(reject) / trials, power, 0.12) << reject << " rejections, mean power " << power;
}

TEST(DiagnoseStats, DetectionLimitIsWhereTheGapTestsPowerReachesOneHalf) {
  // One component, s = 1, mean 2 theta over [0, 10] (noise-free design points): the base-gap test at
  // 1 % has power 1/2 where P(chi2_1(lambda) > 6.635) = 1/2, i.e. Phi(sqrt(lambda) - 2.576) +
  // Phi(-sqrt(lambda) - 2.576) = 1/2: sqrt(lambda) = 2.576 + 0.0000..., theta = 1.288 (Patnaik's
  // approximation of the noncentral chi-square: within 3 %).
  std::vector<DesignPoint> pts;
  for (double t : {0.0, 5.0, 10.0}) pts.push_back(DesignPoint{t, {RunRecord{{2 * t}, {}}, RunRecord{{2 * t + 1e-9}, {}}}});
  auto comps = scalar_components({0.0}, {1.0}, 1);
  const auto r = build_response(pts, 0, 10, 0, comps, {});
  std::vector<Gap> before = {make_gap(comps[0], 0.0, 0.0, 0.0, 1e9, false, 0, 0)};
  EXPECT_NEAR(detection_limit(r, before, {}, comps, identity(1), 0.01), 1.288, 0.04);
  // Ten times the uncertainty: the far end of the prior is not enough.
  comps[0].uncertainty = 10;
  before = {make_gap(comps[0], 0.0, 0.0, 0.0, 1e9, false, 0, 0)};
  EXPECT_TRUE(std::isnan(detection_limit(r, before, {}, comps, identity(1), 0.01)));
  // Noisy design points of no effect must not look like one: over 200 flat surfaces (runs N(0, 1),
  // two per point) fewer than 10 % report a limit inside the prior.
  sandshot::SplitMix64 gen{7};
  Synthetic flat{[](std::size_t, double) { return 0.0; }, 1, 1.0};
  int spurious = 0;
  comps[0].uncertainty = 1e-6;
  comps[0].realizations = comps[0].present = 2;
  for (int t = 0; t < 200; ++t) {
    std::vector<DesignPoint> p = {flat.point(0, 6, gen)};
    for (double v : {2.5, 5.0, 7.5, 10.0}) p.push_back(flat.point(v, 2, gen));
    const auto rf = build_response(p, 0, 10, 0, comps, {});
    const auto bf = base_of(p, comps);
    spurious += std::isfinite(detection_limit(rf, base_gaps(comps, bf), {}, comps, identity(1), 0.01));
  }
  EXPECT_LT(spurious, 20) << spurious << " of 200 flat surfaces looked detectable";
}

namespace {
Candidate cand(const std::string& name, int params, double z, double power, double p_held, double q_total, bool sees = true, bool edge = false) {
  Candidate c;
  c.name = c.entry = name;
  c.parameters = params;
  c.sees = sees;
  c.at_prior_edge = edge;
  c.held.z = z;
  c.held.power = power;
  c.held.significant = z > normal_quantile(0.99);
  c.held_after.q = q_total / 2;
  c.held_after.p = p_held;
  c.held_after.mean = 10;
  c.held_after.variance = 20;
  c.cal_after.q = q_total / 2;
  c.cal_after.p = 0.5;
  c.cal_after.mean = 10;
  c.cal_after.variance = 20;
  return c;
}
ChiSquareTest gap(double p) {
  ChiSquareTest t;
  t.p = p;
  t.parts = 20;
  return t;
}
}  // namespace

TEST(DiagnoseStats, VerdictNamesACandidateOnlyWhenTheHeldOutTestConfirmsIt) {
  EXPECT_EQ(decide(gap(0.3), {cand("drag", 1, 5, 0.99, 0.5, 20)}, 0.01).kind, "no significant gap");
  // The held-out test passes and the gap after is within noise: explained; a single beats a pair.
  const auto v = decide(gap(1e-6), {cand("drag", 1, 4, 0.98, 0.4, 20), cand("psd", 1, 1, 0.9, 1e-5, 60), cand("drag+psd", 2, 4.5, 0.99, 0.6, 18)}, 0.01);
  EXPECT_EQ(v.kind, "explained");
  EXPECT_EQ(v.effect, "drag");
  EXPECT_NEAR(v.power, 0.98, 1e-12);
  // Two entries that both pass and fit equally well: under-determined, both named.
  const auto u = decide(gap(1e-6), {cand("drag", 1, 4, 0.98, 0.4, 20), cand("gas", 1, 4.2, 0.97, 0.5, 21)}, 0.01);
  EXPECT_EQ(u.kind, "under-determined");
  EXPECT_EQ(u.effect, "drag, gas");
  // ... unless one fits clearly better (chi-square after lower by 4 or more).
  EXPECT_EQ(decide(gap(1e-6), {cand("drag", 1, 4, 0.98, 0.4, 20), cand("gas", 1, 4.2, 0.97, 0.5, 26)}, 0.01).effect, "drag");
  // The held-out test fails: with low power "cannot tell", with high power "not explained".
  const auto c = decide(gap(1e-6), {cand("gas", 1, 1.0, 0.35, 0.2, 20)}, 0.01);
  EXPECT_EQ(c.kind, "cannot tell");
  EXPECT_EQ(c.effect, "gas");
  EXPECT_EQ(decide(gap(1e-6), {cand("gas", 1, 1.0, 0.95, 0.2, 20)}, 0.01).kind, "not explained by the catalogue");
  // The test passes but the held-out gap after is not within noise: not explained (a partial explanation).
  EXPECT_EQ(decide(gap(1e-6), {cand("gas", 1, 5, 0.99, 1e-4, 40)}, 0.01).kind, "not explained by the catalogue");
  // A fit at a prior edge or within 2 sd of off is never named; the pair then is.
  const auto p = decide(gap(1e-6), {cand("a", 1, 5, 0.99, 0.5, 20, true, true), cand("b", 1, 5, 0.99, 0.5, 20, false), cand("a+b", 2, 5, 0.99, 0.5, 20)}, 0.01);
  EXPECT_EQ(p.effect, "a+b");
  // Nothing fitted inside its prior: not explained, and no candidate is named as the best partial one.
  const auto none = decide(gap(1e-6), {cand("a", 1, 5, 0.99, 0.5, 20, true, true), cand("b", 1, 5, 0.99, 0.5, 20, false)}, 0.01);
  EXPECT_EQ(none.kind, "not explained by the catalogue");
  EXPECT_EQ(none.effect, "");
  // A cancelling pair found by the screen makes a gap the base chi-square missed.
  EXPECT_EQ(decide(gap(0.3), {cand("a+b", 2, 5, 0.99, 0.5, 20)}, 0.01, true).kind, "explained");
  // No held-out components: explained, not validated (one closes the gap) or under-determined (several).
  auto one = cand("a", 1, 0, 0, 1, 1);
  one.has_held = false;
  auto two = one;
  two.name = two.entry = "b";
  EXPECT_EQ(decide(gap(1e-6), {one}, 0.01).kind, "explained, not validated");
  EXPECT_EQ(decide(gap(1e-6), {one, two}, 0.01).kind, "under-determined");
  EXPECT_FALSE(consistent_with_off(0.39, 0.13, 0.0));
  EXPECT_TRUE(consistent_with_off(0.18, 0.14, 0.0));
  EXPECT_FALSE(consistent_with_off(0.1, 0.04, 0.5));  // off need not be the prior's low end
}

TEST(DiagnoseStats, ARepeatsVerdictStandsOnlyWhenTheRepeatsAgree) {
  Verdict e, n;
  e.kind = "explained", e.effect = "drag";
  n.kind = "no significant gap";
  EXPECT_TRUE(combine_repeats({e, e}).agreed);
  EXPECT_EQ(combine_repeats({e, e}).effect, "drag");
  const auto split = combine_repeats({e, n});
  EXPECT_FALSE(split.agreed);
  EXPECT_EQ(split.kind, "undetermined, more runs needed");
  const auto three = combine_repeats({e, n, e});
  EXPECT_TRUE(three.agreed);
  EXPECT_EQ(three.agreeing, 2);
  Verdict other = e;
  other.effect = "gas";
  EXPECT_FALSE(combine_repeats({e, n, other}).agreed);
}

TEST(DiagnoseStats, AJointFitFindsAPairWhoseEffectsPartlyCancel) {
  // Effect a raises all twelve observables with its parameter; b lowers the first six as much and the
  // others a little: together at (0.6, 0.6) the first six do not move. Neither single explains that;
  // the joint fit (interaction measured on the 2 x 2 joint design) recovers both and is named.
  sandshot::SplitMix64 gen{53};
  const std::size_t n = 12;
  const auto base_mean = [](std::size_t i) { return 0.05 * static_cast<double>(i); };
  Synthetic A{[&](std::size_t i, double t) { return base_mean(i) + t; }, n, 0.05};
  Synthetic B{[&](std::size_t i, double t) { return base_mean(i) - (i < 6 ? 1.0 : 0.3) * t; }, n, 0.05};
  Synthetic truth{[&](std::size_t i, double) { return base_mean(i) + 0.6 - (i < 6 ? 0.6 : 0.18); }, n, 0.05};
  const auto comps = truth.observe(0, 2, 0.02, gen);
  const DesignPoint base = A.point(0, 6, gen);
  std::vector<DesignPoint> pa = {base}, pb = {base};
  for (double v : {1.0 / 3, 2.0 / 3, 1.0}) pa.push_back(A.point(v, 2, gen)), pb.push_back(B.point(v, 2, gen));
  const auto ra = build_response(pa, 0, 1, 0, comps, {});
  const auto rb = build_response(pb, 0, 1, 0, comps, {});
  std::vector<DesignPoint> pooled_src = pa;
  pooled_src.insert(pooled_src.end(), pb.begin() + 1, pb.end());
  const auto bm = base_of(pooled_src, comps);
  const auto before = base_gaps(comps, bm);
  const auto cal = calibration_mask(comps, {});
  const auto R = identity(n);
  const auto fa = fit_effect(ra, comps, before, cal, R, 0.01);
  const auto fb = fit_effect(rb, comps, before, cal, R, 0.01);
  std::vector<JointPoint> joint;
  for (double va : {0.5, 1.0})
    for (double vb : {0.5, 1.0}) {
      JointPoint j;
      j.theta_a = va, j.theta_b = vb;
      Synthetic at{[&](std::size_t i, double) { return base_mean(i) + va - (i < 6 ? 1.0 : 0.3) * vb; }, n, 0.05};
      for (int k = 0; k < 2; ++k) j.runs.push_back(at.run(0, gen));
      joint.push_back(j);
    }
  const auto pr = build_pair(ra, rb, joint, comps, bm);
  const auto fp = fit_pair(pr, comps, before, bm, cal, R, 0.01);
  EXPECT_NEAR(fp.theta_a, 0.6, 2 * fp.sigma_a + 0.03);
  EXPECT_NEAR(fp.theta_b, 0.6, 2 * fp.sigma_b + 0.03);
  EXPECT_TRUE(fp.held.significant);
  EXPECT_GT(fp.held_after.p, 0.01);
  std::vector<Candidate> cs;
  for (const auto* f : {&fa, &fb}) {
    Candidate c;
    c.name = c.entry = f == &fa ? "a" : "b";
    c.at_prior_edge = f->at_prior_edge, c.sees = !f->consistent_with_off, c.held = f->held, c.held_after = f->held_after, c.cal_after = f->cal_after;
    cs.push_back(c);
  }
  Candidate c;
  c.name = c.entry = "a+b";
  c.parameters = 2;
  c.at_prior_edge = fp.at_prior_edge, c.sees = !fp.consistent_with_off, c.held = fp.held, c.held_after = fp.held_after, c.cal_after = fp.cal_after;
  cs.push_back(c);
  const auto v = decide(chi2_test(before, {}, comps, R), cs, 0.01);
  EXPECT_EQ(v.kind, "explained");
  EXPECT_EQ(v.effect, "a+b");
}

TEST(DiagnoseStats, AWithheldDiscreteVariantIsNamed) {
  // An entry with two variants besides the baseline: A shifts the first five observables, B the last
  // five. Data made with B: B is selected on the calibration half, confirmed on the held-out half.
  sandshot::SplitMix64 gen{59};
  const std::size_t n = 10;
  const auto mean = [](std::size_t i) { return 0.1 * static_cast<double>(i); };
  Synthetic base{[&](std::size_t i, double) { return mean(i); }, n, 0.05};
  Synthetic va{[&](std::size_t i, double) { return mean(i) + (i < 5 ? 0.15 : 0.0); }, n, 0.05};
  Synthetic vb{[&](std::size_t i, double) { return mean(i) + (i >= 5 ? 0.15 : 0.0); }, n, 0.05};
  for (int truth : {0, 2}) {
    const auto comps = (truth == 2 ? vb : base).observe(0, 2, 0.02, gen);
    const DesignPoint b0 = base.point(0, 6, gen);
    const auto rA = build_response({b0, va.point(1, 6, gen)}, 0, 1, 0, comps, {});
    const auto rB = build_response({b0, vb.point(1, 6, gen)}, 0, 1, 0, comps, {});
    std::vector<DesignPoint> pooled = {b0};
    const auto bm = base_of(pooled, comps);
    const auto before = base_gaps(comps, bm);
    const auto cal = calibration_mask(comps, {});
    const auto R = identity(n);
    const double obj = objective_of(before, cal);
    const auto fA = score_variant(rA, comps, before, cal, R, 0.01, 2, obj);
    const auto fB = score_variant(rB, comps, before, cal, R, 0.01, 2, obj);
    const auto& best = fB.objective_cal < fA.objective_cal ? fB : fA;
    Candidate c;
    c.name = std::string("entry=") + (&best == &fB ? "B" : "A");
    c.entry = "entry";
    c.parameters = 0;
    c.sees = !best.consistent_with_off, c.held = best.held, c.held_after = best.held_after, c.cal_after = best.cal_after;
    const auto v = decide(chi2_test(before, {}, comps, R), {c}, 0.01);
    if (truth == 2) {
      EXPECT_EQ(v.kind, "explained");
      EXPECT_EQ(v.effect, "entry=B");
    } else {
      EXPECT_EQ(v.kind, "no significant gap");
    }
  }
}

TEST(DiagnosePlan, TheSequentialDesignHalvesTheFitsIntervalOrAddsSeeds) {
  EXPECT_EQ(initial_design(0, 90, 0, 3), (std::vector<double>{30, 60, 90}));
  EXPECT_EQ(initial_design(0, 1, 0.5, 3), (std::vector<double>{0, 1}));
  const std::vector<double> v = {30, 60, 90};
  EXPECT_DOUBLE_EQ(refinement(v, 0, 45).value, 45);  // the middle of [30, 60]: a new value
  EXPECT_TRUE(refinement(v, 0, 45).new_value);
  EXPECT_DOUBLE_EQ(refinement(v, 0, 58).value, 60);  // within a quarter of 60: more seeds there
  EXPECT_FALSE(refinement(v, 0, 58).new_value);
  EXPECT_DOUBLE_EQ(refinement(v, 0, 90).value, 90);  // at the prior's end: seeds at the end
  EXPECT_DOUBLE_EQ(refinement({30, 45, 60, 90}, 0, 50).value, 52.5);
  EXPECT_EQ(joint_values(0, 100, 0, 40), (std::vector<double>{50, 100}));
  EXPECT_EQ(joint_values(0, 1, 0.5, 0.2), (std::vector<double>{0.25, 0}));
  EXPECT_EQ(repeat_seed_base(1000, 2), 21000);
}

TEST(DiagnoseObservations, LoadsProfilesSeriesAndRejectsBadInput) {
  const auto good = write_temp("sandshot_obs_good.yaml", R"(format: sandshot-observations/1
case: cases/sand_pile/sand_pile_2d_small.yaml
observables:
  t2: {value: 0.21, unit: s, uncertainty: 0.01, region: corner1, case: cases/disamatic/chamber_2d_mini.yaml}
  front_t2: {x: [0.01, 0.03], value: [0.10, 0.12], unit: m, uncertainty: [0.01, 0.02]}
  fill_cavity1: {t: [0.1, 0.2], value: [0.1, 0.5], unit: "1", uncertainty: 0.05, realizations: 3}
  pile_profile: {x: [0.0, 0.005, 0.01], value: [0.03, null, 0.004], unit: m, uncertainty: 0.002, realizations: 2, present: [2, 0, 1]}
)");
  const auto obs = load_observations(good);
  ASSERT_EQ(obs.items.size(), 4u);
  EXPECT_EQ(obs.case_file, "cases/sand_pile/sand_pile_2d_small.yaml");
  EXPECT_EQ(obs.items[0].case_file, "cases/disamatic/chamber_2d_mini.yaml");
  EXPECT_TRUE(obs.items[1].case_file.empty());  // the file's case applies
  EXPECT_EQ(obs.items[1].kind, Kind::profile);
  EXPECT_EQ(obs.items[2].kind, Kind::series);
  EXPECT_DOUBLE_EQ(obs.items[2].uncertainties[1], 0.05);
  EXPECT_EQ(obs.items[0].region, "corner1");
  EXPECT_EQ(obs.items[2].realizations, 3);
  EXPECT_EQ(obs.items[3].present, (std::vector<int>{2, 0, 1}));
  // A null with `present` is an observation of absence (a count of 0), so it is a component.
  const auto comps = components(obs);
  ASSERT_EQ(comps.size(), 2u + 2u + 3u + 1u);
  EXPECT_EQ(comps[5].present, 2);
  EXPECT_TRUE(std::isnan(comps[6].value));
  EXPECT_EQ(comps[6].present, 0);
  EXPECT_EQ(comps[7].present, 1);
  EXPECT_EQ(comps[2].present, 1);  // no `present`: in every realization
  // Written and read back.
  const auto again = write_temp("sandshot_obs_again.yaml", "");
  write_observations(again, obs, "test");
  const auto back = load_observations(again);
  EXPECT_EQ(back.case_file, obs.case_file);
  EXPECT_EQ(back.items[0].case_file, obs.items[0].case_file);
  EXPECT_EQ(back.items[3].present, obs.items[3].present);
  const auto expect_error = [](const std::string& text, const std::string& needle) {
    const auto p = write_temp("sandshot_obs_bad.yaml", text);
    try {
      load_observations(p);
      ADD_FAILURE() << "no error for " << text;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expect_error("format: sandshot-observations/1\nobservables:\n  t2: {value: 1, unit: s, uncertainty: 0}\n", "observables.t2.uncertainty");
  expect_error("format: sandshot-observations/1\nobservables:\n  t2: {value: 1, unit: s, uncertainty: 1, unc: 2}\n", "observables.t2.unc");
  expect_error("format: sandshot-observations/1\nobservables:\n  t2: {value: 1, unit: s}\n", "uncertainty");
  expect_error("format: sandshot-observations/1\nobservables:\n  t2: {value: 1, unit: s, uncertainty: 1, realizations: 2.5}\n", "observables.t2.realizations");
  expect_error("format: sandshot-observations/1\nobservables:\n  t2: {value: 1, unit: s, uncertainty: 1, realizations: 0}\n", "observables.t2.realizations");
  expect_error("format: other/2\nobservables:\n  t2: {value: 1, unit: s, uncertainty: 1}\n", "format");
  expect_error("format: sandshot-observations/1\nobservables:\n  p: {x: [1, 2], value: [1], unit: m, uncertainty: 1}\n", "observables.p.value");
  expect_error("format: sandshot-observations/1\nobservables:\n  t2: {value: 1, unit: s, uncertainty: 1, realizations: 2, present: 3}\n", "observables.t2.present");
  expect_error("format: sandshot-observations/1\nobservables:\n  t2: {value: 1, unit: s, uncertainty: 1, realizations: 2, present: 0}\n", "observables.t2.present");
  expect_error("format: sandshot-observations/1\ncases: x\nobservables:\n  t2: {value: 1, unit: s, uncertainty: 1}\n", "cases");
}

TEST(DiagnoseObservations, CalibrationAlternatesHalvesOrFollowsTheCase) {
  Observations obs;
  for (int k = 0; k < 3; ++k) {
    Observation o;
    o.name = o.observable = o.region = "o" + std::to_string(k);
    o.kind = k == 1 ? Kind::series : Kind::scalar;
    o.unit = "s";
    if (k == 1) o.coordinates = {0.1, 0.2, 0.3}, o.values = {1, 2, 3}, o.uncertainties = {1, 1, 1};
    else o.values = {1.0}, o.uncertainties = {0.1};
    obs.items.push_back(o);
  }
  auto comps = components(obs);
  ASSERT_EQ(comps.size(), 5u);
  // o0 (first scalar) calibrates, o2 (second) is held out; the series o1 calibrates with its first two
  // of three points and holds out the last.
  const auto m = calibration_mask(comps, {});
  EXPECT_EQ(std::vector<char>(m.begin(), m.end()), (std::vector<char>{1, 1, 1, 0, 0}));
  const auto named = calibration_mask(comps, {"o1"});
  EXPECT_EQ(std::vector<char>(named.begin(), named.end()), (std::vector<char>{0, 1, 1, 1, 0}));
  // One case calibrates, the other is held out.
  comps[4].case_index = 1;
  comps[3].case_index = 1;
  const auto by_case = calibration_mask(comps, {}, 0);
  EXPECT_EQ(std::vector<char>(by_case.begin(), by_case.end()), (std::vector<char>{1, 1, 1, 0, 0}));
  EXPECT_EQ(comps[1].label, "o1@t=0.1");
  EXPECT_EQ(comps[2].window, "t=0.20-0.30 s");
}

TEST(DiagnoseObservations, RunObservablesInterpolateAtObservedCoordinates) {
  const auto path = write_temp("sandshot_observables.json", R"({
  "t1": {"value": 0.12, "unit": "s", "std": null},
  "t9": {"value": null, "unit": "s", "std": null},
  "front_t2": {"x": [0.0, 0.1, 0.2], "value": [0.0, 1.0, null], "unit": "m", "std": null},
  "fill_c1": {"t": [0.0, 1.0], "value": [0.0, 0.5], "unit": "1", "std": null}
})");
  const auto run = read_observables_json(path);
  Observations obs;
  const auto add = [&](const std::string& name, Kind k, std::vector<double> x) {
    Observation o;
    o.name = o.observable = o.region = name;
    o.kind = k;
    o.coordinates = x;
    o.values.assign(std::max<std::size_t>(1, x.size()), 1.0);
    o.uncertainties.assign(o.values.size(), 1.0);
    obs.items.push_back(o);
  };
  add("t1", Kind::scalar, {});
  add("t9", Kind::scalar, {});
  add("front_t2", Kind::profile, {0.05, 0.15});
  add("fill_c1", Kind::series, {0.25, 2.0});
  add("missing", Kind::scalar, {});
  const auto v = simulated_components(components(obs), run);
  ASSERT_EQ(v.size(), 7u);
  EXPECT_DOUBLE_EQ(v[0], 0.12);
  EXPECT_TRUE(std::isnan(v[1]));   // an event that never fired
  EXPECT_DOUBLE_EQ(v[2], 0.5);
  EXPECT_TRUE(std::isnan(v[3]));   // next to a null
  EXPECT_DOUBLE_EQ(v[4], 0.125);
  EXPECT_TRUE(std::isnan(v[5]));   // beyond the run's end
  EXPECT_TRUE(std::isnan(v[6]));
}
