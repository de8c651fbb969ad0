// Case-file reader: a full case parses to the expected values; each kind of mistake gives a
// ConfigError naming the file, the key path (and line) and the reason; overrides; resolved text.
#include <sandshot/io/config.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <iterator>
#include <string>

namespace sandshot::io {
namespace {

namespace fs = std::filesystem;

// Line numbers matter: the unknown-key tests check them.
const std::string kCase = R"(dimension: 3
domain:
  lo: [0, 0, 0]
  hi: [0.1, 0.1, 0.1]
  periodic: [true, false, false]
time:
  end: 0.5
  dt: auto
  dt_fraction: 0.2
  collision_steps: 40
  max_impact_speed: 2.0
gravity: [0, -9.81, 0]
seed: 7
deterministic: true
materials:
  sand: {youngs_modulus: 1.7e10, poisson_ratio: 0.3, density: 1720}
  steel: {youngs_modulus: 2.0e11, poisson_ratio: 0.25, density: 7500}
contact: {limit_force: net, tension: allowed}
interactions:
  - materials: [sand, sand]
    restitution: 0.1
    friction: 0.5
    rolling_friction: 0.3
    cohesion_energy: 0.5
  - {materials: [sand, steel], restitution: 0.5, friction: 0.4, tangential_damping: false}
walls:
  - {type: plane, name: floor, point: [0, 0, 0], normal: [0, 2, 0], material: steel}
  - {type: box, lo: [0, 0, 0], hi: [0.1, 0.1, 0.1], material: steel, velocity: [0, 0.1, 0], remove_at: 0.2}
  - {type: polygon, vertices: [[0, 0.05, 0], [0.1, 0.05, 0], [0.1, 0.05, 0.1], [0, 0.05, 0.1]], material: steel}
particles:
  - {type: list, material: sand, radius: 0.001, positions: [[0.01, 0.01, 0.01], [0.02, 0.01, 0.01]], velocities: [[0, 0, 0], [1, 0, 0]]}
  - {type: lattice, material: sand, radius: 0.001, region: {lo: [0.03, 0.03, 0.03], hi: [0.06, 0.06, 0.06]}, spacing: 0.0022, jitter: 0.0001, seed: 3}
  - {type: random_fill, material: sand, radius: 0.001, region: {lo: [0.03, 0.07, 0.03], hi: [0.06, 0.09, 0.06]}, count: 100, seed: 2, velocity: [0, -1, 0]}
neighbor: {skin: 0.0002}
output: {thermo_every: 500, snapshot_every: 0, track: {ids: [0, 1], every: 10}, final_state: false, timed_from_step: 100}
)";

const std::string k2d = R"(dimension: 2
domain: {lo: [0, 0], hi: [0.1, 0.1]}
time: {steps: 1000, dt: 1.0e-6}
materials:
  sand: {youngs_modulus: 1.0e8, poisson_ratio: 0.3, density: 2500}
interactions:
  - {materials: [sand, sand], restitution: 0.5, friction: 0.5}
walls:
  - {type: plane, point: [0, 0], normal: [0, 1], material: sand}
  - {type: polyline, points: [[0, 0], [0.1, 0], [0.1, 0.05]], material: sand}
  - {type: polyline, points: [[0, 0], [0.1, 0], [0.1, 0.05]], closed: true, material: sand}
particles:
  - {type: list, material: sand, radii: [0.001, 0.002], positions: [[0.01, 0.01], [0.05, 0.01, 0]]}
)";

// Replace the one occurrence of `from` (the test fails if it is absent).
std::string edit(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << "test setup: '" << from << "' not in the case";
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

// The message of the ConfigError that parsing throws ("" and a failure if none is thrown).
std::string error_of(const std::string& text, const std::vector<Override>& overrides = {}) {
  try {
    parse_case(text, "case.yaml", overrides);
  } catch (const ConfigError& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected a ConfigError";
  return "";
}

void expect_contains(const std::string& message, std::initializer_list<std::string> parts) {
  for (const auto& p : parts) EXPECT_NE(message.find(p), std::string::npos) << "'" << p << "' missing from: " << message;
}

// Every error names the file, then the key path, then the reason.
void expect_error(const std::string& text, const std::string& key, std::initializer_list<std::string> reason,
                  const std::vector<Override>& overrides = {}) {
  const std::string msg = error_of(text, overrides);
  EXPECT_EQ(msg.rfind("case.yaml: ", 0), 0u) << msg;
  expect_contains(msg, {"key '" + key + "'"});
  expect_contains(msg, reason);
}

struct TempDir {
  fs::path path;
  TempDir() {
    path = fs::temp_directory_path() / ("sandshot_test_config_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  fs::path write(const std::string& name, const std::string& text) const {
    std::ofstream(path / name) << text;
    return path / name;
  }
};

const std::string kTriangleStl = R"(solid tri
facet normal 0 0 1
  outer loop
    vertex 0 0 0
    vertex 1 0 0
    vertex 0 1 0
  endloop
endfacet
facet normal 0 0 1
  outer loop
    vertex 1 0 0
    vertex 1 1 0
    vertex 0 1 0
  endloop
endfacet
endsolid tri
)";

TEST(ConfigParse, FullCaseHasTheExpectedValues) {
  const CaseConfig c = parse_case(kCase, "case.yaml");
  EXPECT_EQ(c.file, "case.yaml");
  EXPECT_EQ(c.dimension, 3);
  EXPECT_EQ(c.domain.hi, Vec3(0.1, 0.1, 0.1));
  EXPECT_TRUE(c.domain.periodic[0]);
  EXPECT_FALSE(c.domain.periodic[1]);
  EXPECT_DOUBLE_EQ(c.time.end, 0.5);
  EXPECT_FALSE(c.time.steps.has_value());
  EXPECT_FALSE(c.time.dt.has_value());
  EXPECT_DOUBLE_EQ(c.time.dt_fraction_rayleigh, 0.2);
  EXPECT_DOUBLE_EQ(c.time.collision_steps, 40);
  EXPECT_DOUBLE_EQ(c.time.max_impact_speed, 2.0);
  EXPECT_FALSE(c.time.force_dt);
  EXPECT_EQ(c.gravity, Vec3(0, -9.81, 0));
  EXPECT_EQ(c.seed, 7u);
  EXPECT_TRUE(c.deterministic);

  ASSERT_EQ(c.materials.size(), 2u);
  EXPECT_EQ(c.materials[0].name, "sand");  // document order gives the index
  EXPECT_EQ(c.materials[1].name, "steel");
  EXPECT_DOUBLE_EQ(c.materials[0].material.youngs_modulus, 1.7e10);
  EXPECT_DOUBLE_EQ(c.materials[1].material.poisson_ratio, 0.25);
  EXPECT_DOUBLE_EQ(c.materials[1].material.density, 7500);
  EXPECT_EQ(c.material_index("steel"), 1);
  EXPECT_EQ(c.material_index("glass"), -1);
  EXPECT_EQ(c.model.limit_force, contact::LimitForce::net);
  EXPECT_EQ(c.model.tension, contact::Tension::allowed);

  ASSERT_EQ(c.interactions.size(), 2u);
  const auto& ss = c.interactions[0].input;
  EXPECT_DOUBLE_EQ(ss.restitution, 0.1);
  EXPECT_DOUBLE_EQ(ss.friction, 0.5);
  EXPECT_DOUBLE_EQ(ss.rolling_friction, 0.3);
  EXPECT_DOUBLE_EQ(ss.cohesion_energy, 0.5);
  EXPECT_DOUBLE_EQ(ss.rolling_damping_ratio, 1.0);  // default
  EXPECT_TRUE(ss.tangential_damping);                // default
  ASSERT_NE(c.interaction("steel", "sand"), nullptr);  // either order
  EXPECT_FALSE(c.interaction("steel", "sand")->input.tangential_damping);
  EXPECT_DOUBLE_EQ(c.interaction("steel", "sand")->input.rolling_friction, 0.0);
  EXPECT_EQ(c.interaction("steel", "steel"), nullptr);

  ASSERT_EQ(c.walls.size(), 3u);
  const auto& floor = c.walls[0];
  EXPECT_EQ(floor.source, "plane");
  EXPECT_EQ(floor.wall.name, "floor");
  EXPECT_EQ(floor.wall.material, 1);
  ASSERT_EQ(floor.wall.primitives.size(), 1u);
  EXPECT_NEAR((floor.wall.primitives[0].normal - Vec3(0, 1, 0)).norm(), 0.0, 1e-15);  // normalised
  EXPECT_TRUE(std::isinf(floor.wall.remove_at));
  EXPECT_EQ(c.walls[1].wall.name, "box1");  // default name: type and index
  EXPECT_EQ(c.walls[1].wall.primitives.size(), 6u);
  EXPECT_EQ(c.walls[1].wall.velocity, Vec3(0, 0.1, 0));
  EXPECT_DOUBLE_EQ(c.walls[1].wall.remove_at, 0.2);
  EXPECT_EQ(c.walls[2].wall.name, "polygon2");
  EXPECT_EQ(c.walls[2].wall.primitives.size(), 1u);

  ASSERT_EQ(c.particles.size(), 3u);
  const auto& list = c.particles[0];
  EXPECT_EQ(list.kind, "list");
  EXPECT_EQ(list.material, "sand");
  ASSERT_EQ(list.positions.size(), 2u);
  EXPECT_EQ(list.positions[1], Vec3(0.02, 0.01, 0.01));
  EXPECT_EQ(list.velocities[1], Vec3(1, 0, 0));
  EXPECT_EQ(list.radii, (std::vector<double>{0.001, 0.001}));
  const auto& lattice = c.particles[1];
  EXPECT_EQ(lattice.kind, "lattice");
  EXPECT_DOUBLE_EQ(lattice.spacing, 0.0022);
  EXPECT_DOUBLE_EQ(lattice.jitter, 0.0001);
  EXPECT_EQ(lattice.seed, 3u);
  EXPECT_EQ(lattice.region_hi, Vec3(0.06, 0.06, 0.06));
  const auto& fill = c.particles[2];
  EXPECT_EQ(fill.count, 100u);
  EXPECT_EQ(fill.velocity, Vec3(0, -1, 0));
  EXPECT_DOUBLE_EQ(c.neighbor.skin, 0.0002);
  EXPECT_EQ(c.output.thermo_every, 500);
  EXPECT_EQ(c.output.snapshot_every, 0);
  EXPECT_EQ(c.output.track_ids, (std::vector<long>{0, 1}));
  EXPECT_EQ(c.output.track_every, 10);
  EXPECT_FALSE(c.output.final_state);
  EXPECT_EQ(c.output.timed_from_step, 100);
}

TEST(ConfigParse, TwoDimensionalCase) {
  const CaseConfig c = parse_case(k2d, "case.yaml");
  EXPECT_EQ(c.dimension, 2);
  EXPECT_EQ(c.domain.hi, Vec3(0.1, 0.1, 0));
  ASSERT_TRUE(c.time.steps.has_value());
  EXPECT_EQ(*c.time.steps, 1000);
  ASSERT_TRUE(c.time.dt.has_value());
  EXPECT_DOUBLE_EQ(*c.time.dt, 1.0e-6);
  EXPECT_EQ(c.walls[0].wall.primitives[0].normal, Vec3(0, 1, 0));
  ASSERT_EQ(c.walls[1].wall.primitives.size(), 2u);  // open polyline: n - 1 segments
  EXPECT_EQ(c.walls[1].wall.primitives[1].vertices[1], Vec3(0.1, 0.05, 0));
  EXPECT_EQ(c.walls[2].wall.primitives.size(), 3u);  // closed: n segments
  EXPECT_EQ(c.walls[1].wall.name, "polyline1");
  EXPECT_EQ(c.particles[0].radii, (std::vector<double>{0.001, 0.002}));
  EXPECT_EQ(c.particles[0].positions[1], Vec3(0.05, 0.01, 0));
  EXPECT_DOUBLE_EQ(c.particles[0].radius, 0.002);  // radii given: the largest
  EXPECT_EQ(c.gravity, Vec3(0, -9.81, 0));         // default
}

TEST(ConfigParse, ExampleCasesParse) {
  const std::string dir = std::string(SANDSHOT_SOURCE_DIR) + "/cases/examples/";
  const CaseConfig pile = load_case(dir + "pile_2d.yaml");
  EXPECT_EQ(pile.dimension, 2);
  EXPECT_EQ(pile.walls.size(), 1u);
  EXPECT_EQ(pile.walls[0].wall.primitives.size(), 4u);
  EXPECT_EQ(pile.particles.at(0).kind, "lattice");
  const CaseConfig sphere = load_case(dir + "sphere_on_plane_3d.yaml");
  EXPECT_EQ(sphere.dimension, 3);
  EXPECT_EQ(sphere.particles.at(0).positions.size(), 1u);
  EXPECT_EQ(sphere.walls.at(0).wall.name, "floor");
}

TEST(ConfigParse, ReadmeCompleteCaseParses) {
  std::ifstream in(std::string(SANDSHOT_SOURCE_DIR) + "/cases/README.md");
  const std::string readme((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string heading = "## A complete case\n\n```yaml\n";
  const auto start = readme.find(heading);
  ASSERT_NE(start, std::string::npos);
  const auto body = start + heading.size();
  const CaseConfig c = parse_case(readme.substr(body, readme.find("```", body) - body), "README.md");
  EXPECT_EQ(c.dimension, 2);
  EXPECT_EQ(c.walls.size(), 2u);
  EXPECT_EQ(c.particles.size(), 2u);
}

TEST(ConfigErrors, WrongTypes) {
  expect_error(edit(kCase, "end: 0.5", "end: abc"), "time.end", {"(line 7)", "expected a number, got 'abc'"});
  expect_error(edit(kCase, "seed: 7", "seed: 1.5"), "seed", {"expected an integer, got '1.5'"});
  expect_error(edit(kCase, "deterministic: true", "deterministic: maybe"), "deterministic", {"expected true or false"});
  expect_error(edit(kCase, "gravity: [0, -9.81, 0]", "gravity: 9.81"), "gravity", {"expected a vector"});
  expect_error(edit(kCase, "gravity: [0, -9.81, 0]", "gravity: [0, -9.81]"), "gravity", {"expected 3 numbers"});
  expect_error(kCase, "materials", {"expected a map, got a sequence"}, {{"materials", "[1, 2]"}});
  expect_error(kCase, "time.dt", {"expected 'auto' or a number, got 'Auto'"}, {{"time.dt", "Auto"}});
  expect_error(kCase, "time.dt", {"must be positive"}, {{"time.dt", "-1e-6"}});
}

TEST(ConfigErrors, OutOfRangeMaterialValues) {
  expect_error(kCase, "materials.sand.youngs_modulus", {"must be positive"}, {{"materials.sand.youngs_modulus", "0"}});
  expect_error(kCase, "materials.steel.density", {"must be positive"}, {{"materials.steel.density", "-7500"}});
  expect_error(kCase, "materials.sand.poisson_ratio", {"must be in (-1, 0.5)"}, {{"materials.sand.poisson_ratio", "0.5"}});
  expect_error(kCase, "materials.sand.poisson_ratio", {"must be in (-1, 0.5)"}, {{"materials.sand.poisson_ratio", "-1"}});
  EXPECT_NO_THROW(parse_case(kCase, "case.yaml", {{"materials.sand.poisson_ratio", "-0.5"}}));
}

TEST(ConfigErrors, OutOfRangeInteractionValues) {
  expect_error(edit(kCase, "restitution: 0.1", "restitution: 0"), "interactions.0.restitution", {"(line 21)", "must be in (0, 1]"});
  expect_error(kCase, "interactions.1.restitution", {"must be in (0, 1]"}, {{"interactions.1.restitution", "1.01"}});
  EXPECT_NO_THROW(parse_case(kCase, "case.yaml", {{"interactions.1.restitution", "1"}}));
  expect_error(edit(kCase, "friction: 0.5", "friction: -0.1"), "interactions.0.friction", {"must not be negative"});
  expect_error(kCase, "interactions.0.cohesion_energy", {"must not be negative"}, {{"interactions.0.cohesion_energy", "-1"}});
}

TEST(ConfigErrors, NonPositiveRadius) {
  expect_error(kCase, "particles.1.radius", {"must be positive"}, {{"particles.1.radius", "0"}});
  expect_error(kCase, "particles.0.radius", {"must be positive"}, {{"particles.0.radius", "-0.001"}});
  expect_error(edit(k2d, "radii: [0.001, 0.002]", "radii: [0.001, 0]"), "particles.0.radii.1", {"must be positive"});
}

TEST(ConfigErrors, UnknownMaterialNames) {
  expect_error(edit(kCase, "materials: [sand, steel]", "materials: [sand, stele]"), "interactions.1.materials.1",
               {"unknown material 'stele'", "sand, steel"});
  expect_error(kCase, "walls.0.material", {"unknown material 'iron'"}, {{"walls.0.material", "iron"}});
  expect_error(kCase, "particles.2.material", {"unknown material 'glass'"}, {{"particles.2.material", "glass"}});
}

TEST(ConfigErrors, UnknownEnumValuesListTheAllowedOnes) {
  expect_error(edit(kCase, "limit_force: net", "limit_force: coulomb"), "contact.limit_force",
               {"unknown value 'coulomb'", "allowed: repulsive, hertz, net, hertz_pulloff"});
  expect_error(kCase, "contact.tension", {"allowed: clipped, allowed"}, {{"contact.tension", "none"}});
  expect_error(kCase, "walls.2.type", {"unknown value 'sphere'", "plane, box, polyline, polygon, stl"}, {{"walls.2.type", "sphere"}});
  expect_error(kCase, "particles.0.type", {"list, lattice, random_fill, lammps_data"}, {{"particles.0.type", "grid"}});
}

// The model-form options of `contact` (cases/README.md, "contact"): each key, a preset with an explicit
// key beside it (the key wins), and the errors of each.
TEST(ConfigParse, ContactModelFormOptions) {
  const auto c = parse_case(edit(kCase, "contact: {limit_force: net, tension: allowed}",
                                 "contact: {preset: star_ccm, tension: allowed, rolling_limiter: 0.08, pulloff_radius: reduced}"),
                            "case.yaml");
  EXPECT_EQ(c.model.rolling_model, contact::RollingModel::constant_torque);  // from the preset
  EXPECT_EQ(c.model.rolling_radius, contact::RollingRadius::harmonic);
  EXPECT_EQ(c.model.damping, contact::DampingRule::tool);
  EXPECT_EQ(c.model.tension, contact::Tension::allowed);  // explicit beside the preset
  EXPECT_EQ(c.model.rolling_limiter, 0.08);
  EXPECT_EQ(c.model.pulloff_radius, contact::PulloffRadius::reduced);
  const auto d = parse_case(edit(kCase, "contact: {limit_force: net, tension: allowed}",
                                 "contact: {damping: tool, rolling_model: elastic, rolling_radius: reduced}"),
                            "case.yaml");
  EXPECT_EQ(d.model.damping, contact::DampingRule::tool);
  EXPECT_EQ(d.model.rolling_model, contact::RollingModel::elastic);
  EXPECT_EQ(d.model.pulloff_radius, contact::PulloffRadius::min);  // default
  expect_error(kCase, "contact.preset", {"unknown value 'edem'", "default, star_ccm, paper_calibrated"}, {{"contact.preset", "edem"}});
  expect_error(kCase, "contact.damping", {"allowed: exact, tool"}, {{"contact.damping", "linear"}});
  expect_error(kCase, "contact.rolling_model", {"allowed: elastic, constant_torque"}, {{"contact.rolling_model", "c"}});
  expect_error(kCase, "contact.rolling_radius", {"allowed: reduced, harmonic"}, {{"contact.rolling_radius", "mean"}});
  expect_error(kCase, "contact.pulloff_radius", {"allowed: min, reduced"}, {{"contact.pulloff_radius", "max"}});
  expect_error(kCase, "contact", {"rolling_limiter applies to rolling_model: constant_torque only"},
               {{"contact.rolling_limiter", "0.08"}});
  expect_error(kCase, "contact.rolling_limiter", {"must be in [0, 1]"},
               {{"contact.rolling_model", "constant_torque"}, {"contact.rolling_limiter", "2"}});
  expect_error(kCase, "contact.rolling_limit", {"unknown key", "did you mean 'contact.rolling_limiter'"},
               {{"contact.rolling_limit", "0.1"}});
  // two_d_body is a 2-D key.
  expect_error(kCase, "two_d_body", {"applies to dimension: 2 only"}, {{"two_d_body", "sphere"}});
  // A preset sets contact keys only: the 2-D body stays the case's; 3-D takes the preset as 2-D does.
  const auto pc = parse_case(k2d + "contact: {preset: paper_calibrated}\n", "case.yaml");
  EXPECT_EQ(pc.two_d_body, TwoDBody::cylinder);
  EXPECT_EQ(pc.model.rolling_radius, contact::RollingRadius::harmonic);
  EXPECT_EQ(pc.model.damping, contact::DampingRule::tool);
  EXPECT_EQ(parse_case(k2d + "contact: {preset: paper_calibrated}\ntwo_d_body: sphere\n", "case.yaml").two_d_body,
            TwoDBody::sphere);
  const auto pc3 = parse_case(edit(kCase, "contact: {limit_force: net, tension: allowed}", "contact: {preset: paper_calibrated}"),
                              "case.yaml");
  EXPECT_EQ(pc3.model.rolling_radius, contact::RollingRadius::harmonic);
  EXPECT_EQ(pc3.model.damping, contact::DampingRule::tool);
}

TEST(ConfigErrors, MissingRequiredKeys) {
  expect_error(edit(kCase, ", density: 7500}", "}"), "materials.steel.density", {"(line 17)", "missing required key"});
  expect_error(edit(kCase, "  end: 0.5\n", ""), "time.end", {"missing required key", "time.steps"});
  expect_error(edit(kCase, "    restitution: 0.1\n", ""), "interactions.0.restitution", {"missing required key"});
  expect_error(edit(kCase, "{type: plane, name: floor, point: [0, 0, 0], ", "{type: plane, name: floor, "), "walls.0.point",
               {"missing required key"});
  expect_error(edit(kCase, "  hi: [0.1, 0.1, 0.1]\n", ""), "domain.hi", {"missing required key"});
  expect_error(edit(kCase, "radius: 0.001, positions", "positions"), "particles.0.radius", {"missing required key", "radii"});
  expect_error(kCase, "time.steps", {"either time.end or time.steps"}, {{"time.steps", "100"}});
}

TEST(ConfigErrors, MissingInteractionNamesThePair) {
  // particle material with a wall material
  expect_error(edit(kCase, "  - {materials: [sand, steel], restitution: 0.5, friction: 0.4, tangential_damping: false}\n", ""),
               "interactions", {"(line 20)", "no interaction for the pair (sand, steel)", "walls"});
  // two particle materials
  const std::string glass = edit(kCase, "materials:\n", "materials:\n  glass: {youngs_modulus: 6e10, poisson_ratio: 0.2, density: 2500}\n");
  expect_error(glass, "interactions", {"(sand, glass)"}, {{"particles.2.material", "glass"}});
  // no interactions at all
  expect_error(edit(k2d, "interactions:\n  - {materials: [sand, sand], restitution: 0.5, friction: 0.5}\n", ""), "interactions",
               {"missing required key", "(sand, sand)"});
  // a material no particle uses needs nothing: steel-steel is absent from kCase and that is fine
  EXPECT_NO_THROW(parse_case(kCase, "case.yaml"));
  expect_error(kCase, "interactions.1.materials", {"defined twice"}, {{"interactions.1.materials", "[sand, sand]"}});
}

TEST(ConfigErrors, OverlappingListParticlesNameBoth) {
  expect_error(edit(kCase, "[0.02, 0.01, 0.01]], velocities", "[0.0115, 0.01, 0.01]], velocities"), "particles.0.positions.1",
               {"overlaps particles.0.positions.0"});
  // touching is allowed
  EXPECT_NO_THROW(parse_case(edit(kCase, "[0.02, 0.01, 0.01]], velocities", "[0.012, 0.01, 0.01]], velocities"), "case.yaml"));
  // across list blocks
  const std::string two = edit(kCase, "particles:\n", "particles:\n  - {type: list, material: sand, radius: 0.002, positions: [[0.02, 0.012, 0.01]]}\n");
  expect_error(two, "particles.1.positions.1", {"overlaps particles.0.positions.0"});
}

TEST(ConfigErrors, ListParticlesOutsideTheDomain) {
  expect_error(kCase, "particles.0.positions.0", {"outside the domain on y"}, {{"particles.0.positions.0", "[0.01, 0.0005, 0.01]"}});
  expect_error(kCase, "particles.0.positions.1", {"outside the domain on z"}, {{"particles.0.positions.1", "[0.02, 0.01, 0.2]"}});
  // x is periodic: no check there
  EXPECT_NO_THROW(parse_case(kCase, "case.yaml", {{"particles.0.positions.0", "[-0.0005, 0.01, 0.01]"}}));
  expect_error(kCase, "particles.1.region", {"outside the domain on z"}, {{"particles.1.region.hi", "[0.06, 0.06, 0.2]"}});
}

TEST(ConfigErrors, DimensionAndDomain) {
  expect_error(edit(kCase, "dimension: 3", "dimension: 4"), "dimension", {"(line 1)", "must be 2 or 3"});
  expect_error(edit(kCase, "hi: [0.1, 0.1, 0.1]\n  periodic", "hi: [0.1, 0, 0.1]\n  periodic"), "domain.hi",
               {"hi must be greater than lo on y"});
  expect_error(kCase, "domain.hi", {"on z"}, {{"domain.hi", "[0.1, 0.1, 0]"}});
  // in 2-D z is not used: equal lo and hi z is fine, periodic z is not
  expect_error(k2d, "domain.periodic.2", {"cannot be periodic in z"}, {{"domain.periodic", "[false, false, true]"}});
  EXPECT_NO_THROW(parse_case(k2d, "case.yaml", {{"domain.periodic", "[true, false, false]"}}));
}

TEST(ConfigErrors, WallGeometry) {
  expect_error(kCase, "walls.0.normal", {"zero vector"}, {{"walls.0.normal", "[0, 0, 0]"}});
  expect_error(k2d, "walls.0.normal", {"z component must be 0"}, {{"walls.0.normal", "[0, 1, 1]"}});
  expect_error(k2d, "walls.1.type", {"3-D cases only"}, {{"walls.1.type", "polygon"}});
  expect_error(kCase, "walls.1.hi", {"greater than lo"}, {{"walls.1.hi", "[0.1, 0.1, 0]"}});
  expect_error(k2d, "walls.1.points", {"at least 2 points"}, {{"walls.1.points", "[[0, 0]]"}});
}

TEST(ConfigErrors, ContactNetworkNeedsSnapshots) {
  expect_error(kCase, "output.contacts", {"snapshot_every"}, {{"output.contacts", "true"}});
  const auto c = parse_case(kCase, "case.yaml", {{"output.contacts", "true"}, {"output.snapshot_every", "50"}});
  EXPECT_TRUE(c.output.contacts);
  EXPECT_FALSE(parse_case(kCase, "case.yaml").output.contacts);
}

TEST(ConfigErrors, ParseErrorsNameTheFile) {
  const std::string msg = error_of("dimension: [3\n");
  expect_contains(msg, {"case.yaml", "YAML syntax error"});
  expect_contains(error_of("- 1\n- 2\n"), {"case.yaml", "map"});
  try {
    load_case("/nonexistent/dir/case.yaml");
    ADD_FAILURE() << "expected a ConfigError";
  } catch (const ConfigError& e) {
    expect_contains(e.what(), {"/nonexistent/dir/case.yaml", "cannot open"});
  }
}

// Every mistake of a file in one run, in file order, each with its line: a wrong type, a value out of
// range and a misspelt key in three sections. The material with the mistake still defines its name, so
// the interactions naming it give no second error.
TEST(ConfigErrors, EveryMistakeOfAFileAtOnce) {
  std::string text = edit(kCase, "seed: 7", "seed: seven");
  text = edit(text, "sand: {youngs_modulus: 1.7e10, poisson_ratio: 0.3,", "sand: {youngs_modulus: 1.7e10, poisson_ratio: 0.7,");
  text = edit(text, "output: {thermo_every: 500,", "output: {thermo_evry: 500,");
  EXPECT_EQ(error_of(text),
            "case.yaml: 3 errors:\n"
            "case.yaml: key 'seed' (line 13): expected an integer, got 'seven'\n"
            "case.yaml: key 'materials.sand.poisson_ratio' (line 16): must be in (-1, 0.5), got 0.7\n"
            "case.yaml: key 'output.thermo_evry' (line 35): unknown key (did you mean 'output.thermo_every'?)");
  // One mistake reads as before: the single message, no count.
  EXPECT_EQ(error_of(edit(kCase, "seed: 7", "seed: seven")), "case.yaml: key 'seed' (line 13): expected an integer, got 'seven'");
}

// Entries of a list are read one by one: a mistake in one wall does not hide one in the next, and a
// broken --set is reported beside the file's mistakes (first: it has no line).
TEST(ConfigErrors, EachEntryAndOverrideReportsItsOwn) {
  std::string text = edit(kCase, "normal: [0, 2, 0], material: steel}", "normal: [0, 2, 0], material: steal}");
  text = edit(text, "velocity: [0, 0.1, 0], remove_at: 0.2}", "velocity: [0, 0.1, 0], remove_at: -1}");
  const std::string msg = error_of(text, {parse_override("output.track.every=0")});
  EXPECT_EQ(msg,
            "case.yaml: 3 errors:\n"
            "case.yaml: key 'output.track.every' (--set output.track.every=0): must be a positive integer, got 0\n"
            "case.yaml: key 'walls.0.material' (line 27): unknown material 'steal' (defined: sand, steel)\n"
            "case.yaml: key 'walls.1.remove_at' (line 28): must not be negative, got -1");
}

// At most 20 errors are listed, the rest counted.
TEST(ConfigErrors, ListIsCappedWithACount) {
  std::string extra;
  for (int i = 0; i < 25; ++i) extra += "  colour" + std::to_string(i) + ": red\n";
  const std::string msg = error_of(edit(kCase, "  max_impact_speed: 2.0\n", "  max_impact_speed: 2.0\n" + extra));
  EXPECT_EQ(msg.rfind("case.yaml: 25 errors:\n", 0), 0u) << msg;
  EXPECT_EQ(std::count(msg.begin(), msg.end(), '\n'), 21) << msg;  // 20 errors and the count
  expect_contains(msg, {"key 'time.colour0' (line 12): unknown key", "key 'time.colour19' (line 31)", "\n... and 5 more"});
  EXPECT_EQ(msg.find("colour20"), std::string::npos) << msg;
}

TEST(ConfigUnknownKeys, ReportLineAndSuggestion) {
  const std::string msg = error_of(edit(kCase, "  end: 0.5", "  edn: 0.5"));
  EXPECT_EQ(msg, "case.yaml: key 'time.edn' (line 7): unknown key (did you mean 'time.end'?)");
  expect_error(edit(kCase, "gravity:", "gravty:"), "gravty", {"(line 12)", "did you mean 'gravity'?"});
  expect_error(edit(kCase, "    cohesion_energy: 0.5", "    cohesion_energy: 0.5\n    colour: red"), "interactions.0.colour",
               {"(line 25)", "unknown key"});
  // nothing close: no suggestion
  EXPECT_EQ(error_of(edit(kCase, "    cohesion_energy: 0.5", "    cohesion_energy: 0.5\n    colour: red")).find("did you mean"),
            std::string::npos);
  // a key of another wall type is unknown for this one
  expect_error(edit(kCase, "name: floor, ", "name: floor, inside: true, "), "walls.0.inside", {"(line 27)", "unknown key"});
}

TEST(ConfigOverrides, ParseOverride) {
  const Override o = parse_override("output.track.ids=[0, 1]");
  EXPECT_EQ(o.path, "output.track.ids");
  EXPECT_EQ(o.value, "[0, 1]");
  const Override eq = parse_override("a.b=c=d");  // split at the first '='
  EXPECT_EQ(eq.path, "a.b");
  EXPECT_EQ(eq.value, "c=d");
  EXPECT_THROW(parse_override("time.end"), ConfigError);
  EXPECT_THROW(parse_override("=1"), ConfigError);
  // A command line's --set list, in order, each parsed the same way.
  const std::vector<Override> list = parse_overrides({"time.end=0.5", "a.b=c=d"});
  ASSERT_EQ(list.size(), 2u);
  EXPECT_EQ(list[0].path, "time.end");
  EXPECT_EQ(list[1].value, "c=d");
  EXPECT_THROW(parse_overrides({"time.end=0.5", "seed"}), ConfigError);
}

TEST(ConfigOverrides, ScalarVectorAndSequenceIndex) {
  const CaseConfig c = parse_case(kCase, "case.yaml",
                                  {parse_override("time.end=1.5"), parse_override("gravity=[0, 0, -1]"),
                                   parse_override("interactions.0.friction=0.75"), parse_override("walls.0.normal=[0,0,3]"),
                                   parse_override("particles.0.positions.1=[0.03, 0.02, 0.01]")});
  EXPECT_DOUBLE_EQ(c.time.end, 1.5);
  EXPECT_EQ(c.gravity, Vec3(0, 0, -1));
  EXPECT_DOUBLE_EQ(c.interactions[0].input.friction, 0.75);
  EXPECT_DOUBLE_EQ(c.interactions[1].input.friction, 0.4);
  EXPECT_EQ(c.walls[0].wall.primitives[0].normal, Vec3(0, 0, 1));
  EXPECT_EQ(c.particles[0].positions[1], Vec3(0.03, 0.02, 0.01));
}

// "+" appends to a sequence (how a catalogue effect adds walls and an interaction); it must end the path,
// and the appended entry is validated like the file's own, its errors naming the --set.
TEST(ConfigOverrides, PlusAppendsToASequence) {
  const CaseConfig c = parse_case(kCase, "case.yaml",
                                  {parse_override("materials.glass={youngs_modulus: 6e10, poisson_ratio: 0.2, density: 2500}"),
                                   parse_override("interactions.+={materials: [sand, glass], restitution: 0.3, friction: 0.25}"),
                                   parse_override("walls.+={type: plane, name: front, point: [0, 0, 0], normal: [0, 0, 1], material: glass}"),
                                   parse_override("walls.+={type: plane, name: back, point: [0, 0, 0.1], normal: [0, 0, -1], material: glass}")});
  ASSERT_EQ(c.interactions.size(), 3u);
  EXPECT_DOUBLE_EQ(c.interactions[2].input.friction, 0.25);
  ASSERT_EQ(c.walls.size(), 5u);
  EXPECT_EQ(c.walls[3].wall.name, "front");
  EXPECT_EQ(c.walls[4].wall.name, "back");
  EXPECT_EQ(c.walls[4].wall.primitives[0].normal, Vec3(0, 0, -1));
  EXPECT_EQ(c.walls[4].wall.material, c.material_index("glass"));
  expect_contains(error_of(kCase, {{"walls.+.material", "steel"}}), {"--set walls.+.material", "must be the last segment"});
  expect_contains(error_of(kCase, {{"walls.+", "{type: plane, point: [0, 0, 0], normal: [0, 0, 1], material: glas}"}}),
                  {"--set walls.+", "glas"});
}

// "key=~" removes a key, so an override can swap one alternative for another (radius for a distribution).
TEST(ConfigOverrides, NullRemovesAKey) {
  const std::string with_radius = kCase + "sources:\n  - {type: slot, material: sand, radius: 0.001, from: [0, 0.09], to: [0.02, 0.09], "
                                          "depth: [0, 0.1], direction: [0, -1, 0], speed: {times: [0], values: [1]}, packing_fraction: 0.5, end: 0.1}\n";
  const CaseConfig c = parse_case(with_radius, "case.yaml",
                                  {parse_override("sources.0.radius=~"),
                                   parse_override("sources.0.radius_distribution={kind: lognormal, median: 0.001, sigma: 0, min: 0.0005, max: 0.002}")});
  EXPECT_EQ(c.sources[0].radius_distribution.kind, "lognormal");
  EXPECT_DOUBLE_EQ(c.sources[0].radius_distribution.sigma, 0.0);
  // without the removal both are given: the usual error
  expect_contains(error_of(with_radius, {parse_override("sources.0.radius_distribution={kind: uniform, min: 0.0005, max: 0.002}")}),
                  {"sources.0.radius_distribution", "not both"});
  expect_contains(error_of(kCase, {parse_override("time.stop=~")}), {"--set time.stop=~", "nothing to remove"});
  // sigma 0 needs the median inside [min, max]
  expect_contains(error_of(with_radius, {parse_override("sources.0.radius=~"),
                                         parse_override("sources.0.radius_distribution={kind: lognormal, median: 0.003, sigma: 0, min: 0.0005, max: 0.002}")}),
                  {"sources.0.radius_distribution.sigma", "median"});
}

TEST(ConfigOverrides, KnownKeysAbsentFromTheFile) {
  const std::string no_neighbor = edit(kCase, "neighbor: {skin: 0.0002}\n", "");
  const CaseConfig c = parse_case(no_neighbor, "case.yaml", {{"neighbor.skin", "0.001"}, {"time.force_dt", "true"}});
  EXPECT_DOUBLE_EQ(c.neighbor.skin, 0.001);
  EXPECT_TRUE(c.time.force_dt);
  // absent known keys must still pass validation, and the message names the --set
  expect_error(no_neighbor, "neighbor.skin", {"(--set neighbor.skin=-1)", "must not be negative"}, {{"neighbor.skin", "-1"}});
  expect_error(kCase, "time.end", {"--set time.end=abc", "expected a number, got 'abc'"}, {{"time.end", "abc"}});
}

TEST(ConfigOverrides, UnknownPathIsAnError) {
  const std::string msg = error_of(kCase, {parse_override("interactions.0.frction=0.75")});
  expect_contains(msg, {"case.yaml", "key 'interactions.0.frction'", "--set interactions.0.frction", "unknown key",
                        "did you mean 'interactions.0.friction'?"});
  expect_contains(error_of(kCase, {{"neighbour.skin", "1"}}), {"key 'neighbour'", "--set neighbour.skin=1", "unknown key"});
  expect_contains(error_of(kCase, {{"interactions.5.friction", "1"}}), {"case.yaml", "--set interactions.5.friction", "out of range"});
  expect_contains(error_of(kCase, {{"time.end.x", "1"}}), {"--set time.end.x", "not a map"});
  expect_contains(error_of(kCase, {{"interactions.first.friction", "1"}}), {"--set interactions.first.friction", "expected an index"});
}

void expect_same(const CaseConfig& a, const CaseConfig& b) {
  EXPECT_EQ(a.dimension, b.dimension);
  EXPECT_EQ(a.domain.lo, b.domain.lo);
  EXPECT_EQ(a.domain.hi, b.domain.hi);
  EXPECT_EQ(a.domain.periodic, b.domain.periodic);
  EXPECT_EQ(a.time.end, b.time.end);
  EXPECT_EQ(a.time.steps, b.time.steps);
  EXPECT_EQ(a.time.dt, b.time.dt);
  EXPECT_EQ(a.time.dt_fraction_rayleigh, b.time.dt_fraction_rayleigh);
  EXPECT_EQ(a.gravity, b.gravity);
  EXPECT_EQ(a.seed, b.seed);
  EXPECT_EQ(a.deterministic, b.deterministic);
  ASSERT_EQ(a.materials.size(), b.materials.size());
  for (std::size_t i = 0; i < a.materials.size(); ++i) {
    EXPECT_EQ(a.materials[i].name, b.materials[i].name);
    EXPECT_EQ(a.materials[i].material.youngs_modulus, b.materials[i].material.youngs_modulus);
    EXPECT_EQ(a.materials[i].material.poisson_ratio, b.materials[i].material.poisson_ratio);
    EXPECT_EQ(a.materials[i].material.density, b.materials[i].material.density);
  }
  EXPECT_EQ(a.model.limit_force, b.model.limit_force);
  EXPECT_EQ(a.model.tension, b.model.tension);
  ASSERT_EQ(a.interactions.size(), b.interactions.size());
  for (std::size_t i = 0; i < a.interactions.size(); ++i) {
    EXPECT_EQ(a.interactions[i].a, b.interactions[i].a);
    EXPECT_EQ(a.interactions[i].input.restitution, b.interactions[i].input.restitution);
    EXPECT_EQ(a.interactions[i].input.friction, b.interactions[i].input.friction);
    EXPECT_EQ(a.interactions[i].input.tangential_damping, b.interactions[i].input.tangential_damping);
  }
  ASSERT_EQ(a.walls.size(), b.walls.size());
  for (std::size_t i = 0; i < a.walls.size(); ++i) {
    EXPECT_EQ(a.walls[i].wall.name, b.walls[i].wall.name);
    EXPECT_EQ(a.walls[i].wall.material, b.walls[i].wall.material);
    EXPECT_EQ(a.walls[i].wall.primitives.size(), b.walls[i].wall.primitives.size());
    EXPECT_EQ(a.walls[i].path, b.walls[i].path);
  }
  ASSERT_EQ(a.particles.size(), b.particles.size());
  for (std::size_t i = 0; i < a.particles.size(); ++i) {
    EXPECT_EQ(a.particles[i].kind, b.particles[i].kind);
    EXPECT_EQ(a.particles[i].positions, b.particles[i].positions);
    EXPECT_EQ(a.particles[i].radii, b.particles[i].radii);
    EXPECT_EQ(a.particles[i].radius, b.particles[i].radius);
    EXPECT_EQ(a.particles[i].count, b.particles[i].count);
    EXPECT_EQ(a.particles[i].path, b.particles[i].path);
  }
  EXPECT_EQ(a.neighbor.skin, b.neighbor.skin);
  EXPECT_EQ(a.output.track_ids, b.output.track_ids);
  EXPECT_EQ(a.output.final_state, b.output.final_state);
}

TEST(ConfigText, ResolvedTextReparsesToTheSameConfig) {
  const CaseConfig a = parse_case(kCase, "case.yaml", {{"interactions.0.friction", "0.75"}, {"time.dt", "1e-6"}});
  EXPECT_NE(a.text.find("0.75"), std::string::npos) << a.text;  // the overrides are in the text
  const CaseConfig b = parse_case(a.text, "case.yaml");
  expect_same(a, b);
  EXPECT_DOUBLE_EQ(b.interactions[0].input.friction, 0.75);
  EXPECT_EQ(b.time.dt, 1e-6);
  expect_same(parse_case(k2d, "case.yaml"), parse_case(parse_case(k2d, "case.yaml").text, "other.yaml"));
}

TEST(ConfigStl, RelativePathScaleAndTranslate) {
  const TempDir dir;
  dir.write("mesh.stl", kTriangleStl);
  const fs::path file = dir.write("case.yaml", edit(kCase, "walls:\n", "walls:\n  - {type: stl, file: mesh.stl, scale: 0.1, translate: [0, 0.02, 0], material: steel}\n"));
  const CaseConfig c = load_case(file.string());
  ASSERT_EQ(c.walls.size(), 4u);
  const auto& stl = c.walls[0];
  EXPECT_EQ(stl.source, "stl");
  EXPECT_EQ(fs::path(stl.path), (dir.path / "mesh.stl").lexically_normal());
  ASSERT_EQ(stl.wall.primitives.size(), 2u);
  EXPECT_NEAR((stl.wall.primitives[0].vertices[1] - Vec3(0.1, 0.02, 0)).norm(), 0.0, 1e-12);  // scaled, then translated
  // The resolved text holds the absolute mesh path, so it reads the same from any folder.
  const CaseConfig again = parse_case(c.text, "elsewhere/case.yaml");
  EXPECT_EQ(again.walls[0].wall.primitives.size(), 2u);
}

TEST(ConfigStl, MissingFileNamesKeyAndFile) {
  const TempDir dir;
  const fs::path file = dir.write("case.yaml", edit(kCase, "walls:\n", "walls:\n  - {type: stl, file: missing.stl, material: steel}\n"));
  try {
    load_case(file.string());
    ADD_FAILURE() << "expected a ConfigError";
  } catch (const ConfigError& e) {
    const std::string msg = e.what();
    EXPECT_EQ(msg.rfind(file.string() + ": key 'walls.0.file' (line 27)", 0), 0u) << msg;
    expect_contains(msg, {"missing.stl"});
  }
  expect_error(k2d, "walls.1.type", {"3-D cases only"}, {{"walls.1", "{type: stl, file: mesh.stl, material: sand}"}});
}

TEST(ConfigLammpsData, PathIsRelativeToTheCaseFile) {
  const TempDir dir;
  dir.write("bed.data", "# LAMMPS data file\n");
  const std::string block = "particles:\n  - {type: lammps_data, file: bed.data, material: sand}\n";
  const CaseConfig c = load_case(dir.write("case.yaml", edit(kCase, "particles:\n", block)).string());
  EXPECT_EQ(fs::path(c.particles.at(0).path), (dir.path / "bed.data").lexically_normal());
  expect_error(edit(kCase, "particles:\n", "particles:\n  - {type: lammps_data, file: nowhere.data, material: sand}\n"),
               "particles.0.file", {"cannot open", "nowhere.data"});
}

}  // namespace
}  // namespace sandshot::io
