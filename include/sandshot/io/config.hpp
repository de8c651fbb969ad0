#pragma once
// The case file: a typed, validated description of one simulation. Parsed from YAML by the case reader
// (src/io/config.cpp, each module's keys in src/io/config_<module>.cpp); every key is documented with unit and default in cases/README.md. Unknown or
// misspelt keys, wrong types and out-of-range values are errors naming file, key (and line) and reason;
// every mistake of a file is reported at once (io/checked_yaml.hpp).
#include <sandshot/contact/hertz_mindlin.hpp>
#include <sandshot/core/particles.hpp>
#include <sandshot/core/vec.hpp>
#include <sandshot/geometry/walls.hpp>
#include <sandshot/io/config_error.hpp>

#include <array>
#include <limits>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace sandshot::io {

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

// Radius distribution of injected or generated particles (`radius_distribution:`); kind "none" = the fixed `radius`.
struct RadiusDistribution {
  std::string kind = "none";               // "none", "uniform" (min..max), "lognormal" (median, sigma; truncated to
                                           // min..max), "sieve" (mass fractions per class; cases/README.md)
  double min = 0, max = 0;                 // m (sieve: the outer edges of the classes that hold mass)
  double median = 0;                       // m (lognormal: exp of the mean of ln r)
  double sigma = 0;                        // sd of ln r (lognormal)
  std::vector<double> classes;             // m, sieve: class edges as radii, increasing (class k: [classes[k], classes[k+1]])
  std::vector<double> mass_fractions;      // sieve: mass fraction of each class, >= 0, summing to 1
};

struct ParticleBlockConfig {               // one entry of `particles:`
  std::string kind;                        // "list", "lattice", "random_fill", "lammps_data"
  std::string material;
  double radius = 0;                       // m (lattice/random_fill; with a distribution its largest radius)
  RadiusDistribution radius_distribution;  // lattice/random_fill: alternative to `radius`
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
  bool contacts = false;                   // contact-force network in every snapshot (needs snapshot_every > 0)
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
  double threshold = 1.15;                 // rebalance when max/mean of the ranks' counted work (Simulation::maybe_rebalance) exceeds this
};


// A speed given at knots, piecewise linear between them, constant outside (first / last value).
struct SpeedTable {
  std::vector<double> times;               // s (simulation time), strictly increasing
  std::vector<double> values;              // m/s, >= 0
};

// `sources:` (cases/README.md): particles injected while the run goes (src/cases/sources.cpp).
struct SourceConfig {
  std::string kind = "line";               // "line": injection points evenly spaced on a segment; "slot": the DISAMATIC sand slot
  std::string name;                        // for output and checkpoint state; default source<index>
  std::string material;
  double radius = 0;                       // m (fixed radius; 0 when radius_distribution is given)
  RadiusDistribution radius_distribution;  // alternative to `radius`
  Vec3 from = Vec3::Zero(), to = Vec3::Zero();  // m, the segment's end points
  long points = 1;                         // line: number of injection points on the segment (ends included)
  double rate = 0;                         // line: particles/s (target mean rate)
  Vec3 velocity = Vec3::Zero();            // line: m/s, initial velocity of injected particles
  std::size_t count = 0;                   // total to inject (slot: 0 = no limit, `end` given)
  double start = 0;                        // s, first injection round
  double interval = 0;                     // line: s between injection rounds; 0 = auto (2.2 R / |velocity|)
  std::uint64_t seed = 1;                  // random stream (choice of free points, radii, velocity noise)
  // slot only
  double end = std::numeric_limits<double>::infinity();  // s, stop injecting
  std::array<double, 2> depth{0, 0};       // m, z-range of the slot (3-D)
  Vec3 direction = Vec3(0, -1, 0);         // unit inflow direction
  SpeedTable speed;                        // m/s, mean inflow speed over time
  double packing_fraction = 0;             // solid fraction of the incoming stream
  double along_sd = 0;                     // m/s, sd of the normal velocity noise along `direction`
  double along_truncate = 0;               // m/s, resample beyond +-this; 0 = not truncated
  double across_max = 0;                   // m/s, uniform noise in [-max, max] across (each transverse axis)
  std::string profile = "flat";            // "flat" or "power" (u(s) = U (n+1)/n (1 - |2s/W - 1|^n))
  double profile_exponent = 2;             // n of the power profile

  double min_radius() const { return radius_distribution.kind == "none" ? radius : radius_distribution.min; }
  double max_radius() const { return radius_distribution.kind == "none" ? radius : radius_distribution.max; }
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
  double hang_up_fraction = 0.01;          // pile_hung_up when more than this fraction of the mass is above the box
};

// An axis-aligned box in x-y (in 3-D spanning the whole depth); a point is inside when lo <= x < hi.
struct BoxXY {
  std::array<double, 2> lo{0, 0}, hi{0, 0};  // m
  bool contains(double x, double y) const { return x >= lo[0] && x < hi[0] && y >= lo[1] && y < hi[1]; }
};

// `probes.regions`: named axis-aligned boxes in x-y (in 3-D spanning the domain's whole z range).
struct RegionConfig : BoxXY {
  std::string name;
};

// One entry of `probes.filling.events`.
struct FillEventConfig {
  std::string name;
  std::string region;                      // a name in ProbesConfig::regions
  std::optional<double> fill_fraction;     // threshold event: fill fraction first >= this; else first particle
};

// `probes.filling`: fill fraction time series per region and filling-time events (src/cases/filling.cpp).
struct FillingConfig {
  bool enabled = false;
  double sample_every = 0.005;             // s, interval of the fill-fraction time series
  double packing_reference = 0;            // solid fraction that counts as full (required)
  double robust_fraction = 0.10;           // robust variant of a first-particle event: fill fraction >= this
  double robust_hold = 0.01;               // s, robust variant of a threshold event: stays >= threshold this long
  std::vector<FillEventConfig> events;
};

// One entry of `probes.flow_front.at`: an event name (robust variants allowed) or a time.
struct FrontAtConfig {
  std::string label;                       // output name front_<label>: the event name or the time as written
  std::string event;                       // empty for a time
  double time = 0;                         // s (time entries)
};

// `probes.flow_front`: front height per column at events or times.
struct FlowFrontConfig {
  bool enabled = false;
  std::vector<FrontAtConfig> at;
  std::array<double, 2> x_range{0, 0};     // m; default the domain's x range
  double bin_width = 0.02;                 // m, column width
  double cell_height = 0.01;               // m, scan cell height
  double solid_fraction = 0.3;             // the front is the bottom of the first cell below this
  // m/s; only grains slower than this count: a dense falling stream under the slot is not deposit.
  double max_speed = std::numeric_limits<double>::infinity();
  double floor = 0;                        // m, where the scan starts; default the domain's lo y
  double top = 0;                          // m, where it ends: the domain's hi y
};

struct ProbesConfig {
  PileProbeConfig pile;
  std::vector<RegionConfig> regions;
  FillingConfig filling;
  FlowFrontConfig flow_front;
  const RegionConfig* region(const std::string& name) const {
    for (const auto& r : regions)
      if (r.name == name) return &r;
    return nullptr;
  }
  // Index of an event in filling.events by name, and whether the name is its robust variant; -1 if none.
  int event_index(const std::string& name, bool* robust = nullptr) const {
    for (std::size_t i = 0; i < filling.events.size(); ++i) {
      const std::string& e = filling.events[i].name;
      if (name == e || name == e + "_robust") {
        if (robust) *robust = name != e;
        return static_cast<int>(i);
      }
    }
    return -1;
  }
};

// `stop.at_rest`: end the run once the kinetic energy per particle stays below a threshold.
struct AtRestConfig {
  bool enabled = false;
  double after = 0;                        // s, only from this time on (e.g. after the lid opened)
  double energy_per_particle = 0;          // J
  // `energy: translational` leaves rotation out: the contact law has no twisting resistance, so a sphere
  // held by one cohesive contact can spin about its normal without loss and keep a resting 3-D pile above
  // any total-energy threshold (cases/README.md, `stop`). Default `total` (translational + rotational).
  bool translational_only = false;
  double hold = 0.05;                      // s, for at least this long
  long every = 100;                        // steps between checks
};

// `stop.after_event`: end the run `delay` seconds after a filling event fired.
struct AfterEventConfig {
  bool enabled = false;
  std::string event;                       // a name in probes.filling.events (or <name>_robust)
  double delay = 0;                        // s
};

struct StopConfig {
  // An overlap beyond this fraction of the smaller radius means a broken state (a time step far too
  // large, coincident particles): the run ends with an error naming the step and the pair.
  double max_overlap = 0.5;
  AtRestConfig at_rest;
  AfterEventConfig after_event;
};

// field kind darcy: the gas solved on square cells in x-y through the local porosity (cases/README.md
// "Air drag"); the gas enters the inlet cells through their upper faces at `speed` over the inlet's width
// and leaves through the vent cells (pressure 0); solid cells and the grid's sides are impermeable.
struct DarcyFieldConfig {
  BoxXY grid;                              // m, the cells' extent (a whole number of cells per side)
  double cell = 0;                         // m, cell side
  BoxXY inlet;                             // cells whose centres lie inside get the inflow
  std::vector<BoxXY> vents, solids;
  double update_interval = 1e-4;           // s between solves (the bed moves little in between)
};

// `effects.air_drag.field` (cases/README.md, "Air drag"): a prescribed gas field, or the darcy solve.
struct GasFieldConfig {
  std::string kind = "uniform";            // "uniform", "jet" or "darcy"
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
  // darcy: `speed` is the superficial gas speed through the inlet's width
  DarcyFieldConfig darcy;
  // every kind: time modulation (the shot valve)
  double start = 0;                        // s, gas on from here
  double ramp = 0;                         // s, linear rise to full speed
  double end = std::numeric_limits<double>::infinity();  // s, gas off from here
};

// `effects.air_drag` (cases/README.md, "Effects"): Di Felice drag of the gas on the particles.
struct AirDragConfig {
  bool enabled = false;                    // true when `effects.air_drag` is given (and not enabled: false)
  double gas_density = 1.2;                // kg/m^3
  double gas_viscosity = 1.8e-5;           // Pa s
  std::string law = "di_felice";
  double porosity = 1.0;                   // voidage eps in the law (a constant) for uniform and jet fields;
                                           // a darcy field uses its cells' porosity (two-way)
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
  // How the pair loop evaluates the contact law: simd (contact_batch.hpp, bitwise the scalar law) or the scalar law.
  enum class PairKernel { simd, scalar } pair_kernel = PairKernel::simd;
  sandshot::TwoDBody two_d_body = TwoDBody::cylinder;  // the body of a 2-D particle (mass and inertia)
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
// Every --set of a command line (the one place overrides are parsed); throws ConfigError.
std::vector<Override> parse_overrides(const std::vector<std::string>& assignments);

}  // namespace sandshot::io
