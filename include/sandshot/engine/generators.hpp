#pragma once
// Initial particles from the case's `particles:` blocks. Every rank generates the same global
// list (same seeds), so ids and states do not depend on the rank count; each keeps its own.
#include <sandshot/io/config.hpp>

#include <vector>

namespace sandshot::engine {

struct ParticleSeed {
  Vec3 x = Vec3::Zero();
  Vec3 v = Vec3::Zero();
  Vec3 omega = Vec3::Zero();
  double radius = 0;
  int material = 0;
};

// Throws io::ConfigError (naming the block) when a generator cannot do what it was asked.
std::vector<ParticleSeed> generate_particles(const io::CaseConfig& c);

}  // namespace sandshot::engine
