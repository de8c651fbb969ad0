#pragma once
// Sources: particles injected while the run goes. The line injector (the paper's 2-D hopper fill,
// Section 4.4: "injected from a line above the hopper with 100 points") places particles at free
// points of a segment in rounds, at a mean rate, until a total count. Which free points a round uses
// is drawn from a seeded random stream whose state, with the counters, lives in the Simulation's
// extra_state() under "source.<name>", so a checkpoint continues the same sequence.
#include <sandshot/engine/simulation.hpp>
#include <sandshot/io/config.hpp>

#include <cstdint>
#include <vector>

namespace sandshot::cases {

// splitmix64: a tiny, portable random stream with a 64-bit state (saved exactly in checkpoints).
struct SplitMix64 {
  std::uint64_t state = 0;
  std::uint64_t next() {
    std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  std::uint64_t below(std::uint64_t n) { return next() % n; }  // n small: the bias is negligible
};

class LineSource {
 public:
  LineSource(io::SourceConfig config, const io::CaseConfig& case_config);
  // Registers the injection hook; restores the state from sim.extra_state() when present.
  void attach(engine::Simulation& sim);

  const io::SourceConfig& config() const { return c_; }
  std::size_t injected() const { return injected_; }
  bool finished() const { return injected_ >= c_.count; }
  long rounds() const { return rounds_; }
  long blocked_rounds() const { return blocked_; }  // rounds that wanted particles but found no free point
  double interval() const { return interval_; }
  // Positions of the injection points.
  std::vector<Vec3> points() const;

 private:
  void round(engine::Simulation& sim);
  void save(engine::Simulation& sim) const;

  io::SourceConfig c_;
  int material_ = 0;
  int dimension_ = 3;
  double interval_ = 0;
  SplitMix64 rng_;
  std::size_t injected_ = 0;
  double next_round_ = 0;
  long rounds_ = 0, blocked_ = 0;
};

}  // namespace sandshot::cases
