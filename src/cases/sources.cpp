#include <sandshot/cases/sources.hpp>

#include <mpi.h>

#include <cmath>
#include <stdexcept>

namespace sandshot::cases {

LineSource::LineSource(io::SourceConfig config, const io::CaseConfig& case_config) : c_(std::move(config)) {
  material_ = case_config.material_index(c_.material);
  dimension_ = case_config.dimension;
  // Auto: the time a particle at the injection speed needs to clear its own diameter (plus 10 %).
  interval_ = c_.interval > 0 ? c_.interval : 2.2 * c_.radius / c_.velocity.norm();
  rng_.state = c_.seed * 0x2545F4914F6CDD1Dull + 0x632BE59BD9B4E019ull;
  next_round_ = c_.start;
}

std::vector<Vec3> LineSource::points() const {
  std::vector<Vec3> out;
  const long n = c_.points;
  for (long k = 0; k < n; ++k) {
    const double s = n == 1 ? 0.0 : static_cast<double>(k) / static_cast<double>(n - 1);
    out.push_back(c_.from + s * (c_.to - c_.from));
  }
  return out;
}

void LineSource::save(engine::Simulation& sim) const {
  sim.extra_state()["source." + c_.name] = {static_cast<double>(injected_),
                                            static_cast<double>(rng_.state >> 32),
                                            static_cast<double>(rng_.state & 0xFFFFFFFFull),
                                            next_round_,
                                            static_cast<double>(rounds_),
                                            static_cast<double>(blocked_)};
}

void LineSource::attach(engine::Simulation& sim) {
  auto& extra = sim.extra_state();
  const auto it = extra.find("source." + c_.name);
  if (it != extra.end() && it->second.size() == 6) {  // continuing a checkpoint
    const auto& s = it->second;
    injected_ = static_cast<std::size_t>(s[0]);
    rng_.state = (static_cast<std::uint64_t>(s[1]) << 32) | static_cast<std::uint64_t>(s[2]);
    next_round_ = s[3];
    rounds_ = static_cast<long>(s[4]);
    blocked_ = static_cast<long>(s[5]);
  } else {
    save(sim);
  }
  if (interval_ < 2.0 * sim.dt())
    throw std::runtime_error("source '" + c_.name + "': injection interval " + std::to_string(interval_) +
                             " s is shorter than two time steps (" + std::to_string(2.0 * sim.dt()) + " s)");
  sim.add_hook([this](engine::Simulation& s) {
    if (finished() || s.time() + 1e-12 * interval_ < next_round_) return;
    round(s);
    while (next_round_ <= s.time()) next_round_ += interval_;
    save(s);
  });
}

void LineSource::round(engine::Simulation& sim) {
  ++rounds_;
  const double t = sim.time() - c_.start;
  const auto target = std::min<std::size_t>(c_.count, static_cast<std::size_t>(std::floor(c_.rate * t + 1e-9)) + 1);
  if (target <= injected_) return;
  std::size_t want = target - injected_;
  const std::vector<Vec3> pts = points();
  const std::size_t n = pts.size();
  // A point is blocked when a particle (any rank's) overlaps a new particle there.
  std::vector<int> blocked(n, 0);
  const auto& p = sim.particles();
  const double R = c_.radius;
  const Vec3 lo = pts.front().cwiseMin(pts.back()), hi = pts.front().cwiseMax(pts.back());
  for (std::size_t i = 0; i < p.n_local; ++i) {
    const Vec3& x = p.x[i];
    const double reach = p.radius[i] + R;
    if ((x - x.cwiseMax(lo).cwiseMin(hi)).norm() >= reach) continue;  // far from the segment's bounding box
    for (std::size_t k = 0; k < n; ++k)
      if (!blocked[k] && (x - pts[k]).squaredNorm() < reach * reach) blocked[k] = 1;
  }
  MPI_Allreduce(MPI_IN_PLACE, blocked.data(), static_cast<int>(n), MPI_INT, MPI_MAX, sim.comm());
  std::vector<std::size_t> free;
  for (std::size_t k = 0; k < n; ++k)
    if (!blocked[k]) free.push_back(k);
  // Random order (Fisher-Yates from the shared stream: the same on every rank).
  for (std::size_t k = free.size(); k > 1; --k) std::swap(free[k - 1], free[rng_.below(k)]);
  std::vector<engine::ParticleSeed> seeds;
  for (std::size_t k : free) {
    if (seeds.size() == want) break;
    bool ok = true;
    for (const auto& s : seeds)
      if ((s.x - pts[k]).squaredNorm() < 4 * R * R) {
        ok = false;
        break;
      }
    if (!ok) continue;
    engine::ParticleSeed s;
    s.x = pts[k];
    s.v = c_.velocity;
    s.radius = R;
    s.material = material_;
    seeds.push_back(s);
  }
  if (seeds.empty()) {
    ++blocked_;
    return;
  }
  sim.add_particles(seeds);
  injected_ += seeds.size();
  (void)dimension_;
  (void)want;
}

}  // namespace sandshot::cases
