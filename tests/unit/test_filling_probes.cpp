// Filling probes (src/cases/filling.cpp) without a simulation: the solid fraction of known lattices
// (analytic pi/4 and pi/6), the flow-front height of a synthetic deposit with a dilute jet above it (and of a dense
// falling stream left out by `max_speed`),
// and the `probes.regions` / `probes.filling` / `probes.flow_front` / `stop.after_event` keys with
// their errors (each naming the key).
#include <sandshot/cases/filling.hpp>
#include <sandshot/io/config.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

namespace sandshot::cases {
namespace {

constexpr double kPi = 3.14159265358979323846;

engine::ParticleState disc(double x, double y, double r, double z = 0) {
  engine::ParticleState p;
  p.x = Vec3(x, y, z);
  p.radius = r;
  return p;
}

// Square lattice of radius-r particles at spacing 2r, centres (2i+1) r from `lo`, n per axis (2-D: nz = 1).
std::vector<engine::ParticleState> lattice(double r, int nx, int ny, int nz, double x0 = 0, double y0 = 0) {
  std::vector<engine::ParticleState> out;
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < ny; ++j)
      for (int k = 0; k < nz; ++k)
        out.push_back(disc(x0 + (2 * i + 1) * r, y0 + (2 * j + 1) * r, r, (2 * k + 1) * r));
  return out;
}

io::RegionConfig region(double x0, double y0, double x1, double y1) {
  io::RegionConfig r;
  r.name = "box";
  r.lo = {x0, y0};
  r.hi = {x1, y1};
  return r;
}

TEST(FillingProbes, SolidFractionOfSquareLattice2D) {
  const double R = 0.001;
  const auto all = lattice(R, 10, 10, 1);  // fills [0, 0.02)^2 exactly
  EXPECT_NEAR(solid_fraction(all, region(0, 0, 0.02, 0.02), 2, 0.1), kPi / 4, 1e-12);
  // A region of half the lattice (by centres: 5 of 10 columns).
  EXPECT_NEAR(solid_fraction(all, region(0, 0, 0.01, 0.02), 2, 0.1), kPi / 4, 1e-12);
  // Counted by centre: a region holding no centre is empty even where discs reach into it.
  EXPECT_EQ(solid_fraction(all, region(0.0, 0.0, 0.0009, 0.02), 2, 0.1), 0.0);
  // Twice the area, the same particles: half the fraction.
  EXPECT_NEAR(solid_fraction(all, region(0, 0, 0.04, 0.02), 2, 0.1), kPi / 8, 1e-12);
  // Half-open: a centre on hi is outside, on lo inside.
  EXPECT_TRUE(inside(region(0.001, 0.001, 0.003, 0.003), Vec3(0.001, 0.001, 5)));
  EXPECT_FALSE(inside(region(0.001, 0.001, 0.003, 0.003), Vec3(0.003, 0.002, 0)));
}

TEST(FillingProbes, SolidFractionOfCubicLattice3D) {
  const double R = 0.001;
  const auto all = lattice(R, 10, 10, 10);  // fills [0, 0.02)^3; the domain's z extent is 0.02
  EXPECT_NEAR(solid_fraction(all, region(0, 0, 0.02, 0.02), 3, 0.02), kPi / 6, 1e-12);
  // The region spans the whole z extent: a domain twice as deep halves the fraction.
  EXPECT_NEAR(solid_fraction(all, region(0, 0, 0.02, 0.02), 3, 0.04), kPi / 12, 1e-12);
  EXPECT_NEAR(region_measure(region(0, 0, 0.02, 0.01), 3, 0.5), 1e-4, 1e-18);
  EXPECT_NEAR(particle_measure(R, 3), 4.0 / 3.0 * kPi * 1e-9, 1e-22);
  EXPECT_NEAR(particle_measure(R, 2), kPi * 1e-6, 1e-19);
}

io::FlowFrontConfig front_config() {
  io::FlowFrontConfig c;
  c.enabled = true;
  c.x_range = {0.0, 0.1};
  c.bin_width = 0.02;
  c.cell_height = 0.01;
  c.solid_fraction = 0.3;
  c.floor = 0.0;
  c.top = 0.2;
  return c;
}

// A dense rectangle (pi/4) of height `top`, with a dilute jet of particles above it at x = 0.05.
std::vector<engine::ParticleState> deposit(double top) {
  const double R = 0.001;
  auto all = lattice(R, 50, static_cast<int>(std::lround(top / (2 * R))), 1);
  for (double y = top + 0.006; y < 0.19; y += 0.005) all.push_back(disc(0.05, y, R));
  // Flying grains high up.
  all.push_back(disc(0.01, 0.15, R));
  all.push_back(disc(0.09, 0.17, R));
  return all;
}

TEST(FillingProbes, FlowFrontOfSyntheticDeposit) {
  const auto c = front_config();
  for (double top : {0.040, 0.044, 0.046, 0.050}) {
    SCOPED_TRACE("rectangle top " + std::to_string(top));
    const auto f = flow_front(deposit(top), c, 2, 0.1);
    ASSERT_EQ(f.x.size(), 5u);
    ASSERT_EQ(f.height.size(), 5u);
    for (std::size_t b = 0; b < 5; ++b) {
      EXPECT_NEAR(f.x[b], 0.01 + 0.02 * static_cast<double>(b), 1e-15);
      EXPECT_LE(std::abs(f.height[b] - top), c.cell_height + 1e-12) << "column " << b;
      // On a cell boundary the front is exactly the rectangle top.
      if (top == 0.040 || top == 0.050) {
        EXPECT_NEAR(f.height[b], top, 1e-12) << "column " << b;
      }
    }
  }
  // An empty column: the front is the floor; a column full to the top: the top.
  auto c2 = front_config();
  c2.top = 0.02;
  const auto f = flow_front(lattice(0.001, 10, 10, 1), c2, 2, 0.1);  // fills x [0, 0.02) to y 0.02
  EXPECT_NEAR(f.height[0], 0.02, 1e-15);
  EXPECT_NEAR(f.height[1], 0.0, 1e-15);
}

// The stream under the slot is as dense as the deposit (the inlet's packing), so by solid fraction alone its
// column reads full to the top; `max_speed` leaves the falling grains out and finds the deposit under it.
TEST(FlowFront, MaxSpeedLeavesOutADenseFallingStream) {
  const double R = 0.001, top = 0.04;
  auto all = lattice(R, 50, 20, 1);                           // deposit, x [0, 0.1) to y 0.04, at rest
  for (auto& p : lattice(R, 10, 80, 1, 0.04, top)) {          // stream, x [0.04, 0.06) from 0.04 to 0.2
    p.v = Vec3(0.5, -8.0, 0);                                 // falling at the inlet speed, drifting sideways
    all.push_back(p);
  }
  auto c = front_config();
  const auto all_grains = flow_front(all, c, 2, 0.1);
  EXPECT_NEAR(all_grains.height[2], c.top, 1e-12);           // the stream's column counts as full
  c.max_speed = 4.0;
  const auto deposit_only = flow_front(all, c, 2, 0.1);
  for (std::size_t b = 0; b < 5; ++b) EXPECT_NEAR(deposit_only.height[b], top, 1e-12) << "column " << b;
  c.max_speed = 8.1;                                          // above the stream's speed |(0.5, -8)| = 8.016
  EXPECT_NEAR(flow_front(all, c, 2, 0.1).height[2], c.top, 1e-12);
  c.max_speed = 8.0;                                          // below it: the speed, not only its y part, counts
  EXPECT_NEAR(flow_front(all, c, 2, 0.1).height[2], top, 1e-12);
}

// ---- configuration -------------------------------------------------------------------------------

const std::string kBase = R"(dimension: 2
domain: {lo: [0, 0], hi: [0.48, 0.5]}
time: {steps: 10, dt: 1.0e-6}
materials:
  sand: {youngs_modulus: 1.0e8, poisson_ratio: 0.3, density: 2500}
interactions:
  - {materials: [sand, sand], restitution: 0.5, friction: 0.5}
particles:
  - {type: list, material: sand, radius: 0.001, positions: [[0.01, 0.01]]}
probes:
  regions:
    cavity1: {lo: [0.40, 0.00], hi: [0.48, 0.11]}
    corner1: {lo: [0.39, 0.11], hi: [0.40, 0.12]}
    top_band: {lo: [0.0, 0.45], hi: [0.48, 0.50]}
  filling:
    sample_every: 0.005
    packing_reference: 0.82
    robust_fraction: 0.10
    events:
      t1: {region: cavity1}
      t2: {region: corner1}
      t8: {region: top_band, fill_fraction: 0.9}
  flow_front:
    at: [t2, t8_robust, 0.30]
    x_range: [0.0, 0.48]
    bin_width: 0.02
    cell_height: 0.01
    solid_fraction: 0.3
    floor: 0.0
stop:
  after_event: {event: t8, delay: 0.02}
)";

std::string edit(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << "test setup: '" << from << "' not in the case";
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

std::string error_of(const std::string& text) {
  try {
    io::parse_case(text, "case.yaml");
  } catch (const io::ConfigError& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected a ConfigError";
  return "";
}

void expect_error(const std::string& text, const std::string& key, const std::string& reason) {
  const std::string msg = error_of(text);
  EXPECT_NE(msg.find("case.yaml: key '" + key + "'"), std::string::npos) << msg;
  EXPECT_NE(msg.find(reason), std::string::npos) << msg;
}

TEST(FillingProbes, ConfigParses) {
  const auto c = io::parse_case(kBase, "case.yaml");
  ASSERT_EQ(c.probes.regions.size(), 3u);
  EXPECT_EQ(c.probes.regions[1].name, "corner1");
  EXPECT_DOUBLE_EQ(c.probes.regions[1].lo[0], 0.39);
  EXPECT_DOUBLE_EQ(c.probes.regions[1].hi[1], 0.12);
  const auto& f = c.probes.filling;
  EXPECT_TRUE(f.enabled);
  EXPECT_DOUBLE_EQ(f.packing_reference, 0.82);
  EXPECT_DOUBLE_EQ(f.robust_hold, 0.01);  // default
  ASSERT_EQ(f.events.size(), 3u);
  EXPECT_EQ(f.events[0].name, "t1");
  EXPECT_FALSE(f.events[0].fill_fraction.has_value());
  EXPECT_EQ(f.events[2].region, "top_band");
  EXPECT_DOUBLE_EQ(*f.events[2].fill_fraction, 0.9);
  const auto& ff = c.probes.flow_front;
  ASSERT_EQ(ff.at.size(), 3u);
  EXPECT_EQ(ff.at[0].event, "t2");
  EXPECT_EQ(ff.at[1].event, "t8_robust");
  EXPECT_EQ(ff.at[2].event, "");
  EXPECT_EQ(ff.at[2].label, "0.30");
  EXPECT_DOUBLE_EQ(ff.at[2].time, 0.30);
  EXPECT_DOUBLE_EQ(ff.top, 0.5);
  EXPECT_TRUE(c.stop.after_event.enabled);
  EXPECT_EQ(c.stop.after_event.event, "t8");
  EXPECT_DOUBLE_EQ(c.stop.after_event.delay, 0.02);
  bool robust = false;
  EXPECT_EQ(c.probes.event_index("t8_robust", &robust), 2);
  EXPECT_TRUE(robust);
  // Defaults of flow_front: the domain's x range and floor.
  const auto d = io::parse_case(edit(edit(kBase, "    x_range: [0.0, 0.48]\n", ""), "    floor: 0.0\n", ""), "case.yaml");
  EXPECT_DOUBLE_EQ(d.probes.flow_front.x_range[1], 0.48);
  EXPECT_DOUBLE_EQ(d.probes.flow_front.floor, 0.0);
  EXPECT_TRUE(std::isinf(d.probes.flow_front.max_speed));  // default: every grain counts
  EXPECT_DOUBLE_EQ(io::parse_case(edit(kBase, "    floor: 0.0\n", "    floor: 0.0\n    max_speed: 4\n"), "case.yaml")
                       .probes.flow_front.max_speed,
                   4.0);
}

TEST(FillingProbes, ConfigErrorsNameTheKey) {
  expect_error(edit(kBase, "t2: {region: corner1}", "t2: {region: corner9}"), "probes.filling.events.t2.region",
               "unknown region 'corner9' (defined: cavity1, corner1, top_band under probes.regions)");
  expect_error(edit(kBase, "sample_every: 0.005", "sample_evry: 0.005"), "probes.filling.sample_evry",
               "unknown key (did you mean 'probes.filling.sample_every'?)");
  expect_error(edit(kBase, "t2: {region: corner1}", "t2: {region: corner1, when: 1}"), "probes.filling.events.t2.when",
               "unknown key");
  expect_error(edit(kBase, "bin_width: 0.02", "bin_widht: 0.02"), "probes.flow_front.bin_widht", "unknown key");
  expect_error(edit(kBase, "at: [t2, t8_robust, 0.30]", "at: [t2, t5]"), "probes.flow_front.at.1", "unknown event 't5'");
  expect_error(edit(kBase, "at: [t2, t8_robust, 0.30]", "at: [t2, t2]"), "probes.flow_front.at.1", "duplicate entry 't2'");
  expect_error(edit(kBase, "at: [t2, t8_robust, 0.30]", "at: [-0.1]"), "probes.flow_front.at.0", "must not be negative");
  expect_error(edit(kBase, "{event: t8, delay: 0.02}", "{event: t9, delay: 0.02}"), "stop.after_event.event",
               "unknown event 't9'");
  expect_error(edit(kBase, "{event: t8, delay: 0.02}", "{event: t8, delay: 0.02, hold: 1}"), "stop.after_event.hold",
               "unknown key");
  expect_error(edit(kBase, "hi: [0.48, 0.11]", "hi: [0.49, 0.11]"), "probes.regions.cavity1.hi",
               "outside the domain on x");
  expect_error(edit(kBase, "hi: [0.48, 0.11]", "hi: [0.30, 0.11]"), "probes.regions.cavity1.hi",
               "hi must be greater than lo on x");
  expect_error(edit(kBase, "hi: [0.48, 0.11]", "hi: [0.48, 0.11, 0.1]"), "probes.regions.cavity1.hi", "expected 2 numbers");
  expect_error(edit(kBase, "      t1: {region: cavity1}", "      t1_robust: {region: cavity1}"),
               "probes.filling.events.t1_robust", "must not end in '_robust'");
  expect_error(edit(kBase, "      t1: {region: cavity1}", "      time: {region: cavity1}"), "probes.filling.events.time",
               "already an observable's name");
  expect_error(edit(kBase, "      t1: {region: cavity1}", "      fill_x: {region: cavity1}"), "probes.filling.events.fill_x",
               "must not start with 'fill_'");
  expect_error(edit(kBase, "    corner1:", "    corner-1:"), "probes.regions.corner-1", "not a plain name");
  expect_error(edit(kBase, "    packing_reference: 0.82\n", ""), "probes.filling.packing_reference", "missing required key");
  expect_error(edit(kBase, "fill_fraction: 0.9", "fill_fraction: 0"), "probes.filling.events.t8.fill_fraction",
               "must be positive");
  expect_error(edit(kBase, "solid_fraction: 0.3", "solid_fraction: -1"), "probes.flow_front.solid_fraction",
               "must be positive");
  expect_error(edit(kBase, "    floor: 0.0\n", "    floor: 0.0\n    max_speed: 0\n"), "probes.flow_front.max_speed",
               "must be positive");
  expect_error(edit(kBase, "x_range: [0.0, 0.48]", "x_range: [0.2, 0.1]"), "probes.flow_front.x_range",
               "x_max must exceed x_min");
}

}  // namespace
}  // namespace sandshot::cases
