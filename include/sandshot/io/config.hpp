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
};

struct NeighborConfig {
  double skin = 0;                         // m; 0 = 0.1 * smallest diameter
  double max_radius = 0;                   // m; largest radius that may appear later (sources); 0 = from particles
  double min_radius = 0;                   // m; smallest radius that may appear later (time step); 0 = from particles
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
