// The diagnosis statistics on synthetic numbers with known answers (no simulations).
#include <sandshot/diagnose/analysis.hpp>
#include <sandshot/diagnose/observations.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>

using namespace sandshot::diagnose;

namespace {
std::vector<Component> scalar_components(const std::vector<double>& y, const std::vector<double>& u) {
  std::vector<Component> c;
  for (std::size_t i = 0; i < y.size(); ++i) {
    Component k;
    k.label = k.observation = k.observable = "o" + std::to_string(i);
    k.value = y[i];
    k.uncertainty = u[i];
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
}  // namespace

TEST(DiagnoseStats, ChiSquareSurvivalMatchesTables) {
  // Reference points of the chi-square distribution (Abramowitz & Stegun Table 26.8).
  EXPECT_NEAR(chi2_survival(3.841459, 1), 0.05, 1e-6);
  EXPECT_NEAR(chi2_survival(6.634897, 1), 0.01, 1e-6);
  EXPECT_NEAR(chi2_survival(23.209251, 10), 0.01, 1e-6);
  EXPECT_NEAR(chi2_survival(124.342113, 100), 0.05, 1e-6);
  for (double x : {0.5, 2.0, 7.0, 30.0}) EXPECT_NEAR(chi2_survival(x, 2), std::exp(-x / 2), 1e-12);
  EXPECT_EQ(chi2_survival(0.0, 5), 1.0);
}

TEST(DiagnoseStats, EnsembleStatsSkipMissingValues) {
  const double nan = std::nan("");
  const auto s = ensemble_stats({{1.0, nan, 5.0}, {3.0, nan, nan}, {5.0, 2.0, nan}});
  EXPECT_DOUBLE_EQ(s.mean[0], 3.0);
  EXPECT_DOUBLE_EQ(s.sd[0], 2.0);
  EXPECT_EQ(s.n[1], 1);
  EXPECT_DOUBLE_EQ(s.mean[1], 2.0);
  EXPECT_DOUBLE_EQ(s.sd[1], 0.0);
  EXPECT_EQ(s.n[2], 1);
}

TEST(DiagnoseStats, GapsNormaliseByCombinedUncertainty) {
  const auto comps = scalar_components({1.0, 2.0}, {0.3, 0.4});
  EnsembleStats sim;
  sim.mean = {1.5, 2.0};
  sim.sd = {0.8, 0.0};
  sim.n = {4, 4};
  const auto g = gaps(comps, sim, {0.0, 0.0});
  // sigma^2 = u^2 + sd^2 / n = 0.09 + 0.16 = 0.25
  EXPECT_NEAR(g[0].sigma, 0.5, 1e-12);
  EXPECT_NEAR(g[0].z, 1.0, 1e-12);
  EXPECT_NEAR(g[1].z, 0.0, 1e-12);
  EXPECT_NEAR(chi2_of(g, {}), 1.0, 1e-12);
}

TEST(DiagnoseStats, ResponseSurfaceRecoversAQuadratic) {
  // Noise-free runs of m(theta) = 2 - 3 theta + 0.5 theta^2 on [0, 4].
  std::vector<DesignPoint> pts;
  for (double th : {0.0, 1.0, 2.5, 4.0}) {
    DesignPoint p;
    p.theta = th;
    p.runs = {{2 - 3 * th + 0.5 * th * th}, {2 - 3 * th + 0.5 * th * th}};
    pts.push_back(p);
  }
  const auto rs = fit_response_surface(pts, 0.0, 4.0, 1);
  ASSERT_TRUE(rs.usable[0]);
  for (double th : {0.3, 1.7, 3.9}) EXPECT_NEAR(rs.mean(0, th), 2 - 3 * th + 0.5 * th * th, 1e-10);
  EXPECT_NEAR(rs.noise_sd[0], 0.0, 1e-12);
}

TEST(DiagnoseStats, FitRecoversTheParameterWithHonestUncertainty) {
  // Ten observables respond linearly (with different slopes) to theta in [0, 10]; the "data" are made
  // at theta_true with measurement noise; the simulator has run noise. Over 200 trials the fitted
  // theta must lie within 2 sigma of the truth in at least 88 % of them (95 % expected for a Gaussian).
  std::mt19937_64 gen(42);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const int n_obs = 10, trials = 200;
  int within = 0;
  double sigma_sum = 0;
  for (int t = 0; t < trials; ++t) {
    std::vector<double> a(n_obs), b(n_obs), y(n_obs), u(n_obs, 0.05);
    const double truth = 1 + 8 * u01(gen);
    const double run_sd = 0.05;
    for (int i = 0; i < n_obs; ++i) {
      a[static_cast<std::size_t>(i)] = u01(gen);
      b[static_cast<std::size_t>(i)] = (i % 2 ? 1 : -1) * (0.02 + 0.05 * u01(gen));
      y[static_cast<std::size_t>(i)] = a[static_cast<std::size_t>(i)] + b[static_cast<std::size_t>(i)] * truth + 0.05 * n01(gen);
    }
    std::vector<DesignPoint> pts;
    const std::vector<double> thetas = {0.0, 10.0 / 3, 20.0 / 3, 10.0};
    for (std::size_t p = 0; p < thetas.size(); ++p) {
      DesignPoint d;
      d.theta = thetas[p];
      for (int k = 0; k < (p == 0 ? 4 : 2); ++k) {
        std::vector<double> run(n_obs);
        for (int i = 0; i < n_obs; ++i)
          run[static_cast<std::size_t>(i)] = a[static_cast<std::size_t>(i)] + b[static_cast<std::size_t>(i)] * thetas[p] + run_sd * n01(gen);
        d.runs.push_back(run);
      }
      pts.push_back(d);
    }
    const auto comps = scalar_components(y, u);
    const auto rs = fit_response_surface(pts, 0.0, 10.0, comps.size());
    const auto cal = calibration_mask(comps, {});
    const auto f = fit_effect(rs, comps, cal, {});
    ASSERT_GT(f.sigma, 0.0);
    if (std::abs(f.theta - truth) <= 2 * f.sigma) ++within;
    sigma_sum += f.sigma;
  }
  EXPECT_GE(within, static_cast<int>(0.88 * trials)) << within << " of " << trials;
  // ... and the uncertainty is informative: the Fisher estimate for 5 calibration observables with
  // slopes ~0.045 and sigma ~0.055 is ~0.6 (an inflated sigma would pass the coverage trivially).
  EXPECT_LT(sigma_sum / trials, 1.2);
  std::printf("coverage %d/%d, mean sigma %.3f\n", within, trials, sigma_sum / trials);
}

TEST(DiagnoseStats, CalibrationAlternatesScalarsAndHalvesEachSeries) {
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
  const auto comps = components(obs);
  ASSERT_EQ(comps.size(), 5u);
  const auto m = calibration_mask(comps, {});
  // o0 (first scalar) calibrates, o2 (second) is held out; the series o1 calibrates with its first two
  // of three points and holds out the last.
  EXPECT_EQ(std::vector<char>(m.begin(), m.end()), (std::vector<char>{1, 1, 1, 0, 0}));
  const auto named = calibration_mask(comps, {"o1"});
  EXPECT_EQ(std::vector<char>(named.begin(), named.end()), (std::vector<char>{0, 1, 1, 1, 0}));
  EXPECT_EQ(comps[1].label, "o1@t=0.1");
  EXPECT_EQ(comps[2].window, "t=0.20-0.30 s");
}

TEST(DiagnoseStats, VerdictNamesTheEffectOnlyWhenItBringsTheGapWithinNoise) {
  // Null: chi2 20 over 20 components is noise.
  EXPECT_EQ(decide(20, 20, 10, {}).kind, "no significant gap");
  const std::vector<Candidate> c = {{"drag", 1, 9, 11, 10, 10}, {"psd", 1, 30, 60, 10, 10}, {"drag+psd", 2, 8, 10, 10, 10}};
  const auto v = decide(150, 20, 80, c);
  EXPECT_EQ(v.kind, "explained");
  EXPECT_EQ(v.effect, "drag");  // the single beats the pair (parsimony)
  // Nothing reaches the noise: not explained, the best partial named.
  const std::vector<Candidate> bad = {{"drag", 1, 40, 50, 10, 10}, {"psd", 1, 60, 70, 10, 10}};
  const auto w = decide(150, 20, 80, bad);
  EXPECT_EQ(w.kind, "not explained by the catalogue");
  EXPECT_EQ(w.effect, "drag");
  // A pair is named when no single explains.
  const std::vector<Candidate> pair = {{"a", 1, 40, 50, 10, 10}, {"b", 1, 60, 70, 10, 10}, {"a+b", 2, 9, 10, 10, 10}};
  EXPECT_EQ(decide(150, 20, 80, pair).effect, "a+b");
  // One observation, no held-out data: one closing effect is named but not validated; two cannot be told apart.
  const std::vector<Candidate> one = {{"a", 1, 0.1, 0, 1, 0}, {"b", 1, 30, 0, 1, 0}};
  EXPECT_EQ(decide(40, 1, 0, one).kind, "explained, not validated");
  const std::vector<Candidate> two = {{"a", 1, 0.1, 0, 1, 0}, {"b", 1, 0.5, 0, 1, 0}};
  EXPECT_EQ(decide(40, 1, 0, two).kind, "under-determined");
  // A fit at an end of its prior is never named, however well it scores: the next candidate is.
  std::vector<Candidate> edge = c;
  edge[0].at_prior_edge = true;
  EXPECT_EQ(decide(150, 20, 80, edge).effect, "drag+psd");
  edge[2].at_prior_edge = true;
  EXPECT_EQ(decide(150, 20, 80, edge).kind, "not explained by the catalogue");
  // Nor is a fit within 2 sigma of off (the calibration data do not see the effect).
  std::vector<Candidate> faint = c;
  faint[0].consistent_with_off = consistent_with_off(0.18, 0.14, 0.0);
  EXPECT_TRUE(faint[0].consistent_with_off);
  EXPECT_FALSE(consistent_with_off(0.39, 0.13, 0.0));
  EXPECT_FALSE(consistent_with_off(0.1, 0.04, 0.5));  // off need not be the prior's low end
  EXPECT_EQ(decide(150, 20, 80, faint).effect, "drag+psd");
}

TEST(DiagnoseStats, ChiSquareCriticalInvertsTheSurvival) {
  EXPECT_NEAR(chi2_critical(0.01, 1), 6.6349, 1e-3);   // tables
  EXPECT_NEAR(chi2_critical(0.01, 17), 33.4087, 1e-3);
  EXPECT_NEAR(chi2_critical(0.05, 10), 18.3070, 1e-3);
}

TEST(DiagnoseStats, DetectionLimitIsWhereTheMeanShiftReachesTheCriticalChiSquare) {
  // One component, sigma 1, mean linear in theta: 2 theta over the prior [0, 10]. Detected (alpha 0.01,
  // one dof) when 1 + (2 theta)^2 >= 6.635: theta = sqrt(5.635) / 2 = 1.187 (to the 0.025 search step).
  std::vector<DesignPoint> pts;
  for (double t : {0.0, 5.0, 10.0}) pts.push_back(DesignPoint{t, {{2 * t}, {2 * t}}});
  const ResponseSurface rs = fit_response_surface(pts, 0, 10, 1);
  std::vector<Gap> before(1);
  before[0].valid = true, before[0].sigma = 1.0;
  EXPECT_NEAR(detection_limit(rs, 0, before, 0.01), std::sqrt(chi2_critical(0.01, 1) - 1) / 2, 0.026);
  // Ten times the noise: 2 theta / 10 reaches only 2 at the far end; never detected.
  before[0].sigma = 10.0;
  EXPECT_TRUE(std::isnan(detection_limit(rs, 0, before, 0.01)));
  // Noisy design points and no effect at all: the surface's own noise must not look like one. Over
  // 200 flat surfaces (runs N(0, 1), 2 per point) fewer than 10 % may report a limit inside the prior.
  std::mt19937_64 gen(7);
  std::normal_distribution<double> n01(0.0, 1.0);
  int spurious = 0;
  before[0].sigma = 1.0 / std::sqrt(2.0);  // data averaged over two runs
  for (int t = 0; t < 200; ++t) {
    std::vector<DesignPoint> flat;
    for (double th : {0.0, 2.5, 5.0, 7.5, 10.0}) flat.push_back(DesignPoint{th, {{n01(gen)}, {n01(gen)}}});
    spurious += std::isfinite(detection_limit(fit_response_surface(flat, 0, 10, 1), 0, before, 0.01)) ? 1 : 0;
  }
  EXPECT_LT(spurious, 20) << spurious << " of 200 flat surfaces looked detectable";
}

TEST(DiagnoseStats, NoiseFloorRaisesEachEnsembleToThePooledSd) {
  // Two runs with sd 1 against a pooled sd of 3: the mean's variance becomes 3^2 / 2 = 1^2/2 + floor^2.
  const EnsembleStats st = ensemble_stats({{1.0, 5.0}, {1.0 + std::sqrt(2.0), 5.0 + 4 * std::sqrt(2.0)}});
  ASSERT_NEAR(st.sd[0], 1.0, 1e-12);
  ASSERT_NEAR(st.sd[1], 4.0, 1e-12);
  const auto f = noise_floor({3.0, 3.0}, st);
  EXPECT_NEAR(f[0] * f[0] + st.sd[0] * st.sd[0] / 2, 9.0 / 2, 1e-12);
  EXPECT_EQ(f[1], 0.0);  // its own sd is larger than the pooled one: no floor
}

TEST(DiagnoseStats, ProcessScatterAddsTheModelsRunVariancePerRealization) {
  // A floor of 0.3 and a pooled run sd of 0.8: one realization gives sqrt(0.09 + 0.64), the mean of
  // four sqrt(0.09 + 0.16).
  auto comps = scalar_components({1.0, 1.0}, {0.1, 0.1});
  comps[1].realizations = 4;
  const auto f = with_process_scatter({0.3, 0.3}, {0.8, 0.8}, comps);
  EXPECT_NEAR(f[0], std::sqrt(0.09 + 0.64), 1e-12);
  EXPECT_NEAR(f[1], std::sqrt(0.09 + 0.16), 1e-12);
  // So a single shot 2 run-sds from the model's mean (u small, 6 runs) is a z of ~1.85, not ~5.
  EnsembleStats st;
  st.mean = {1.0 + 1.6, 1.0};
  st.sd = {0.8, 0.8};
  st.n = {6, 6};
  const auto g = gaps(comps, st, with_process_scatter({0.0, 0.0}, {0.8, 0.8}, comps));
  EXPECT_NEAR(g[0].z, 1.6 / std::sqrt(0.01 + 0.64 / 6 + 0.64), 1e-12);
}

TEST(DiagnoseObservations, LoadsProfilesSeriesAndRejectsBadInput) {
  const auto good = write_temp("sandshot_obs_good.yaml", R"(format: sandshot-observations/1
observables:
  t2: {value: 0.21, unit: s, uncertainty: 0.01, region: corner1}
  front_t2: {x: [0.01, 0.03], value: [0.10, 0.12], unit: m, uncertainty: [0.01, 0.02]}
  fill_cavity1: {t: [0.1, 0.2], value: [0.1, 0.5], unit: "1", uncertainty: 0.05, realizations: 3}
)");
  const auto obs = load_observations(good);
  ASSERT_EQ(obs.items.size(), 3u);
  EXPECT_EQ(obs.items[1].kind, Kind::profile);
  EXPECT_EQ(obs.items[2].kind, Kind::series);
  EXPECT_DOUBLE_EQ(obs.items[2].uncertainties[1], 0.05);
  EXPECT_EQ(obs.items[0].region, "corner1");
  EXPECT_EQ(obs.items[0].realizations, 1);
  EXPECT_EQ(obs.items[2].realizations, 3);
  EXPECT_EQ(components(obs).back().realizations, 3);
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
