#pragma once
// The case reader's parts, shared by the files that read each module's keys (internal to src/io). The
// typed case (include/sandshot/io/config.hpp) stays in io, below the engine, the effects and the cases
// that are built from it; so their keys are read here too, each module's in its own file:
//   config.cpp            the file as a whole, overrides, and the core keys (domain, time, materials,
//                         contact, interactions, neighbor, balance, output) and the checks across sections
//   config_geometry.cpp   walls (geometry/)
//   config_particles.cpp  particle blocks and radius distributions (engine/generators, engine/radius)
//   config_effects.cpp    effects.air_drag and its gas field (effects/)
//   config_cases.cpp      sources, probes, stop (cases/)
// ARCHITECTURE.md, "Add a case key", says where a new key goes.
#include <sandshot/io/checked_yaml.hpp>
#include <sandshot/io/config.hpp>

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace sandshot::io::case_reader {

namespace fs = std::filesystem;

using checked::describe;
using checked::join;
using checked::Map;
using checked::non_negative;
using checked::non_negative_long;
using checked::positive;
using checked::positive_long;
using checked::require;
using checked::Value;

int used_axes(int dimension);
const char* axis_name(int k);
// hi > lo on every axis the run uses.
void check_box(const Value& hi_value, const Vec3& lo, const Vec3& hi, int dimension);
// A `{lo: [...], hi: [...]}` map of `dimension` coordinates each, hi > lo on every axis the run uses.
std::pair<Vec3, Vec3> read_box(const Value& v, int dimension);

// Reads one case file into a CaseConfig; its mistakes are recorded in the File (checked_yaml.hpp).
class CaseParser {
 public:
  explicit CaseParser(checked::File& src) : src_(src) {}
  CaseConfig parse(const YAML::Node& root_node);

 private:
  checked::File& src_;
  int dim_ = 3;
  std::string contact_preset_;  // contact.preset as given (it may imply the 2-D body)
  std::vector<Value> block_values_;  // particles.N, kept for messages of the cross-block checks
  std::vector<Value> wall_values_;

  // config.cpp
  bool base_sections(const Map& root, CaseConfig& cfg);
  void tuning_sections(const Map& root, CaseConfig& cfg);
  void dependent_sections(const Map& root, CaseConfig& cfg, std::optional<Value>& inter);
  DomainConfig domain(const Value& v);
  TimeConfig time(const Value& v);
  std::vector<MaterialConfig> materials(const Value& v);
  contact::ModelOptions model(const Value& v);
  std::string material_name(const Value& v, const CaseConfig& cfg);
  InteractionConfig interaction(const Value& v, const CaseConfig& cfg);
  static BoxXY box_xy(const Value& v, std::optional<Value>* hi_value = nullptr);
  fs::path resolve(const std::string& file) const;
  OutputConfig output(const Value& v);
  static std::string plain_name(const Value& where, const std::string& name);
  static std::array<double, 2> range2(const Value& r, const std::string& what);
  static std::string known_list(const std::vector<std::string>& names);
  void check_pairs(const CaseConfig& cfg, const std::optional<Value>& inter, const Map& root) const;
  void check_list_particles(const CaseConfig& cfg) const;

  // config_geometry.cpp
  WallConfig wall(const Value& v, const CaseConfig& cfg);

  // config_particles.cpp
  void region(const Map& block, ParticleBlockConfig& b, const CaseConfig& cfg);
  ParticleBlockConfig particle_block(const Value& v, const CaseConfig& cfg);
  RadiusDistribution radius_distribution(const Value& v);
  void sieve_table(const Map& m, RadiusDistribution& d);

  // config_effects.cpp
  EffectsConfig effects(const Value& v);
  AirDragConfig air_drag(const Value& v);
  GasFieldConfig gas_field(const Value& v);
  DarcyFieldConfig darcy_field(const Map& m);

  // config_cases.cpp
  SourceConfig source(const Value& v, std::size_t index, const CaseConfig& cfg);
  void line_source(const Map& m, const Value& v, SourceConfig& s);
  Vec3 slot_point(const Value& v);
  void slot_source(const Map& m, const Value& v, SourceConfig& s, const CaseConfig& cfg);
  std::vector<RegionConfig> regions(const Value& v, const CaseConfig& cfg);
  FillingConfig filling(const Value& v, const ProbesConfig& p);
  FlowFrontConfig flow_front(const Value& v, const ProbesConfig& p, const CaseConfig& cfg);
  ProbesConfig probes(const Value& v, const CaseConfig& cfg);
  void pile(const Map& m, ProbesConfig& p);
  StopConfig stop(const Value& v, const CaseConfig& cfg, bool probes_ok);
  void after_event(const Map& m, StopConfig& s, const CaseConfig& cfg, bool probes_ok);
  void at_rest(const Map& m, StopConfig& s);
};

}  // namespace sandshot::io::case_reader
