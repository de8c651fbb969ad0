#pragma once
// The case file: a typed, validated description of one simulation. Parsed from YAML in one place
// (src/io/config.cpp); every key is documented with unit and default in cases/README.md. Unknown or
// misspelt keys, wrong types and out-of-range values are errors naming file, key (and line) and reason.
#include <sandshot/contact/hertz_mindlin.hpp>
#include <sandshot/core/vec.hpp>
#include <sandshot/geometry/walls.hpp>

#include <array>
#include <limits>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace sandshot::io {

// Error in a case file: what() reads "FILE: key 'a.b.c' (line N): reason".
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct DomainConfig {
  Vec3 lo = Vec3::Zero();                 // m
  Vec3 hi = Vec3::Zero();                 // m
  std::array<bool, 3> periodic{false, false, false};
};

struct TimeConfig {
  double end = 0;                          // s, simulated end time (or give `steps`)
  std::optional<long> steps;               // number of steps instead of an end time (benchmarks)
  std::optional<double> dt;                // s; empty = auto
  double dt_fraction_rayleigh = 0.25;      // dt: auto uses this fraction of the Rayleigh time
  double collision_steps = 50;             // ... and at most the Hertz collision duration / this
  double max_impact_speed = 1.0;           // m/s, largest expected impact speed (for the collision duration)
  bool force_dt = false;                   // allow an explicit dt above the stability limit
};

struct MaterialConfig {
  std::string name;
  contact::Material material;
};

struct InteractionConfig {
  std::string a, b;                        // material names
  contact::PairInput input;
};

struct WallConfig {
  geometry::Wall wall;                     // primitives already built (STL files read)
  std::string source;                      // "plane", "box", "polyline", "polygon", "stl"
  std::string path;                        // stl: the mesh file, absolute
};

struct ParticleBlockConfig {               // one entry of `particles:`
  std::string kind;                        // "list", "lattice", "random_fill", "lammps_data"
  std::string material;
  double radius = 0;                       // m (lattice/random_fill)
  std::vector<Vec3> positions;             // list
  std::vector<Vec3> velocities;            // list (optional, same length)
  std::vector<double> radii;               // list (optional: per-particle radius)
  Vec3 region_lo = Vec3::Zero(), region_hi = Vec3::Zero();  // lattice/random_fill
  double spacing = 0;                      // lattice, m
  double jitter = 0;                       // lattice, m
  std::size_t count = 0;                   // random_fill
  std::uint64_t seed = 1;
  Vec3 velocity = Vec3::Zero();            // initial velocity of generated particles
  std::string path;                        // lammps_data
};

struct OutputConfig {
  long thermo_every = 1000;                // steps
  long snapshot_every = 0;                 // steps, 0 = none
  std::vector<long> track_ids;             // particle ids whose state is written every track_every steps
  long track_every = 1;
  bool final_state = true;
  long timed_from_step = 0;                // the "Loop time" line times steps after this one (benchmarks)
  long checkpoint_every = 0;               // steps, 0 = none: <out>/checkpoints/ckpt-<step>.h5
  double checkpoint_every_seconds = 0;     // s of simulated time, 0 = none
  double checkpoint_wall_minutes = 0;      // minutes of wall-clock time (rank 0's clock), 0 = none
  long keep_checkpoints = 3;               // keep the newest K checkpoints (older ones are deleted)
};

struct NeighborConfig {
  double skin = 0;                         // m; 0 = 0.1 * smallest diameter
  double max_radius = 0;                   // m; largest radius that may appear later (sources); 0 = from particles
  double min_radius = 0;                   // m; smallest radius that may appear later (time step); 0 = from particles
};

struct BalanceConfig {
  std::string method = "metis";            // "metis", "slab" (slabs along the longest block axis) or "none"
  long check_every = 20;                   // rebuilds between imbalance checks
  double threshold = 1.15;                 // rebalance when max/mean of the ranks' work (particles + contact entries) exceeds this
};

// `sources:` (cases/README.md): particles injected while the run goes (src/cases/sources.cpp).
struct SourceConfig {
  std::string kind = "line";               // "line": injection points evenly spaced on a segment
  std::string name;                        // for output and checkpoint state; default source<index>
  std::string material;
  double radius = 0;                       // m
  Vec3 from = Vec3::Zero(), to = Vec3::Zero();  // m, the segment's end points
  long points = 1;                         // number of injection points on the segment (ends included)
  double rate = 0;                         // particles/s (target mean rate)
  Vec3 velocity = Vec3::Zero();            // m/s, initial velocity of injected particles
  std::size_t count = 0;                   // total to inject
  double start = 0;                        // s, first injection round
  double interval = 0;                     // s between injection rounds; 0 = auto (2.2 R / |velocity|)
  std::uint64_t seed = 1;                  // random stream (choice of free points)
};

// `probes.pile`: pile height above the box rim, profile and masses by region (src/cases/probes.cpp).
struct PileProbeConfig {
  bool enabled = false;
  Vec3 box_lo = Vec3::Zero(), box_hi = Vec3::Zero();  // m, the box interior: x-range, floor (lo.y), rim (hi.y)
  double count_top = 0;                    // m, top of the "in the box" region; 0 = rim + interior width
  double bin_width = 0.002;                // m, profile bin width
  std::optional<std::array<double, 2>> profile_range;  // m, x-range of the profile; default the box x-range
  double rest_speed = 0.05;                // m/s, particles faster than this are not part of the pile
  long overlap_every = 1000;               // steps between samples of the largest overlap / R (0 = never)
};

struct ProbesConfig {
  PileProbeConfig pile;
};

// `stop.at_rest`: end the run once the kinetic energy per particle stays below a threshold.
struct AtRestConfig {
  bool enabled = false;
  double after = 0;                        // s, only from this time on (e.g. after the lid opened)
  double energy_per_particle = 0;          // J
  double hold = 0.05;                      // s, for at least this long
  long every = 100;                        // steps between checks
};

struct StopConfig {
  AtRestConfig at_rest;
};

// `effects.air_drag` (cases/README.md, "Effects"): one-way drag of a prescribed gas field on the particles.
struct GasFieldConfig {
  std::string kind = "uniform";            // "uniform" or "jet"
  Vec3 velocity = Vec3::Zero();            // uniform: m/s
  // jet: planar jet from a slot (in the x-y plane; in 3-D the slot is infinitely long in z)
  Vec3 slot_center = Vec3::Zero();         // m, centre of the slot
  double slot_width = 0;                   // m
  Vec3 direction = Vec3(0, -1, 0);         // unit, jet axis (normalised on reading)
  double speed = 0;                        // m/s at the slot
  double spread = 0;                       // degrees, half-angle of the jet's width growth
  std::string profile = "top_hat";         // "top_hat" or "gaussian"
  double length = std::numeric_limits<double>::infinity();  // m, slot to floor along the axis
  double vent_band = 0;                    // m, the axial velocity falls linearly to 0 over this band above the floor
  // both: time modulation
  double start = 0;                        // s, gas on from here
  double ramp = 0;                         // s, linear rise to full speed
  double end = std::numeric_limits<double>::infinity();  // s, gas off from here
};

struct AirDragConfig {
  bool enabled = false;                    // true when `effects.air_drag` is given (and not enabled: false)
  double gas_density = 1.2;                // kg/m^3
  double gas_viscosity = 1.8e-5;           // Pa s
  std::string law = "di_felice";
  double porosity = 1.0;                   // voidage eps in the law (a constant: one-way coupling)
  GasFieldConfig field;
};

struct EffectsConfig {
  AirDragConfig air_drag;
};

struct CaseConfig {
  std::string file;                        // where it came from (for messages)
  std::string text;                        // the resolved case as YAML text (for checkpoints and `check`)
  int dimension = 3;
  DomainConfig domain;
  TimeConfig time;
  Vec3 gravity = Vec3(0, -9.81, 0);
  std::vector<MaterialConfig> materials;
  std::vector<InteractionConfig> interactions;
  contact::ModelOptions model;
  std::vector<WallConfig> walls;
  std::vector<ParticleBlockConfig> particles;
  NeighborConfig neighbor;
  std::vector<SourceConfig> sources;        // `sources:` (cases)
  ProbesConfig probes;                     // `probes:` (cases)
  StopConfig stop;                         // `stop:` (cases)
  EffectsConfig effects;                   // `effects:` (air drag)
  BalanceConfig balance;
  OutputConfig output;
  bool deterministic = false;              // sum forces in global-id order: bitwise identical for any rank count
  std::uint64_t seed = 12345;

  int material_index(const std::string& name) const;  // -1 if absent
  // The interaction of two materials in either order; nullptr if the case defines none.
  const InteractionConfig* interaction(const std::string& a, const std::string& b) const;
};

// One override from the command line: "time.end=0.5" (dotted path into the YAML tree).
struct Override {
  std::string path;
  std::string value;
};

// Read, apply overrides, validate. Throws ConfigError.
CaseConfig load_case(const std::string& path, const std::vector<Override>& overrides = {});
// The same from YAML text (tests); `name` stands in for the file name in messages.
CaseConfig parse_case(const std::string& yaml_text, const std::string& name, const std::vector<Override>& overrides = {});
Override parse_override(const std::string& assignment);  // "a.b=c"; throws ConfigError

}  // namespace sandshot::io
