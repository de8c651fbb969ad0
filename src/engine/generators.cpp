#include <sandshot/engine/generators.hpp>
#include <sandshot/core/random.hpp>
#include <sandshot/engine/radius.hpp>
#include <sandshot/io/lammps_data.hpp>

#include <cmath>
#include <sstream>
#include <unordered_map>

namespace sandshot::engine {
namespace {

[[noreturn]] void fail(const io::CaseConfig& c, std::size_t block, const std::string& why) {
  std::ostringstream msg;
  msg << c.file << ": key 'particles." << block << "': " << why;
  throw io::ConfigError(msg.str());
}

// Radii of a generated block: the fixed radius, or draws from its radius_distribution on a stream of
// its own (seeded from the block's seed), so that the position stream is the same either way.
struct BlockRadii {
  const io::ParticleBlockConfig& blk;
  SplitMix64 rng{0x243F6A8885A308D3ull ^ blk.seed};
  double next() { return blk.radius_distribution.kind == "none" ? blk.radius : draw_radius(rng, blk.radius_distribution, blk.radius); }
};

// Random sequential addition without overlaps, accelerated by a hash grid of cell size 2 R_max. With a
// radius distribution each particle's radius is drawn first and then positions are tried until it fits, so
// the placed radii follow the distribution (retrying with another radius would favour the small ones).
void random_fill(const io::CaseConfig& c, std::size_t b, const io::ParticleBlockConfig& blk,
                 std::vector<ParticleSeed>& out) {
  SplitMix64 rng{blk.seed};
  BlockRadii radii{blk};
  const int dims = c.dimension == 2 ? 2 : 3;
  const double r_max = blk.radius, cell = 2 * r_max;
  std::unordered_map<long long, std::vector<std::pair<Vec3, double>>> grid;
  auto key = [&](const Vec3& x, int ox, int oy, int oz) {
    const long long i = static_cast<long long>(std::floor(x[0] / cell)) + ox;
    const long long j = static_cast<long long>(std::floor(x[1] / cell)) + oy;
    const long long k = dims == 3 ? static_cast<long long>(std::floor(x[2] / cell)) + oz : 0;
    return (i * 73856093LL) ^ (j * 19349663LL) ^ (k * 83492791LL);
  };
  for (int d = 0; d < dims; ++d)
    if (blk.region_hi[d] - blk.region_lo[d] < 2 * r_max) fail(c, b, "region is narrower than one particle diameter");
  std::size_t placed = 0, attempts = 0;
  const std::size_t max_attempts = 200 * blk.count + 100000;
  const int zr = dims == 3 ? 1 : 0;
  double r = radii.next();
  while (placed < blk.count) {
    if (++attempts > max_attempts)
      fail(c, b, "random_fill placed only " + std::to_string(placed) + " of " + std::to_string(blk.count) +
                     " particles without overlap; enlarge the region or lower count");
    const Vec3 lo = blk.region_lo + Vec3::Constant(r), hi = blk.region_hi - Vec3::Constant(r);
    Vec3 x = Vec3::Zero();
    for (int d = 0; d < dims; ++d) x[d] = lo[d] + (hi[d] - lo[d]) * rng.uniform();
    bool ok = true;
    for (int oz = -zr; oz <= zr && ok; ++oz)
      for (int oy = -1; oy <= 1 && ok; ++oy)
        for (int ox = -1; ox <= 1 && ok; ++ox) {
          auto it = grid.find(key(x, ox, oy, oz));
          if (it == grid.end()) continue;
          for (const auto& [y, ry] : it->second)
            if ((x - y).squaredNorm() < (r + ry) * (r + ry)) {
              ok = false;
              break;
            }
        }
    if (!ok) continue;
    grid[key(x, 0, 0, 0)].emplace_back(x, r);
    ParticleSeed s;
    s.x = x;
    s.v = blk.velocity;
    s.radius = r;
    s.material = c.material_index(blk.material);
    out.push_back(s);
    ++placed;
    r = radii.next();
  }
}

}  // namespace

std::vector<ParticleSeed> generate_particles(const io::CaseConfig& c) {
  std::vector<ParticleSeed> out;
  const int dims = c.dimension == 2 ? 2 : 3;
  for (std::size_t b = 0; b < c.particles.size(); ++b) {
    const auto& blk = c.particles[b];
    const int mat = c.material_index(blk.material);
    if (blk.kind == "list") {
      for (std::size_t k = 0; k < blk.positions.size(); ++k) {
        ParticleSeed s;
        s.x = blk.positions[k];
        s.v = k < blk.velocities.size() ? blk.velocities[k] : Vec3::Zero();
        s.radius = k < blk.radii.size() ? blk.radii[k] : blk.radius;
        s.material = mat;
        out.push_back(s);
      }
    } else if (blk.kind == "lattice") {
      SplitMix64 rng{blk.seed};
      BlockRadii radii{blk};  // the sites stay those of the largest radius
      int n[3] = {1, 1, 1};
      for (int d = 0; d < dims; ++d)
        n[d] = std::max(0, static_cast<int>(std::floor((blk.region_hi[d] - blk.region_lo[d] - 2 * blk.radius) / blk.spacing)) + 1);
      if (static_cast<double>(n[0]) * n[1] * n[2] > 5e7) fail(c, b, "lattice would hold more than 5e7 particles");
      for (int k = 0; k < n[2]; ++k)
        for (int j = 0; j < n[1]; ++j)
          for (int i = 0; i < n[0]; ++i) {
            ParticleSeed s;
            s.x = blk.region_lo + Vec3::Constant(blk.radius) + blk.spacing * Vec3(i, j, dims == 3 ? k : 0);
            if (dims == 2) s.x[2] = 0;
            if (blk.jitter > 0)
              for (int d = 0; d < dims; ++d) s.x[d] += blk.jitter * (2 * rng.uniform() - 1);  // in [-jitter, jitter)
            s.v = blk.velocity;
            s.radius = radii.next();
            s.material = mat;
            out.push_back(s);
          }
    } else if (blk.kind == "random_fill") {
      random_fill(c, b, blk, out);
    } else if (blk.kind == "lammps_data") {
      io::LammpsData data;
      try {
        data = io::read_lammps_data(blk.path);
        io::check_no_coincident_atoms(data, blk.path);
      } catch (const std::runtime_error& e) {
        fail(c, b, std::string("file: ") + e.what());
      }
      out.reserve(out.size() + data.x.size());
      for (std::size_t k = 0; k < data.x.size(); ++k) {
        ParticleSeed s;
        s.x = data.x[k];
        s.v = data.v[k];
        s.omega = data.omega[k];
        s.radius = 0.5 * data.diameter[k];
        s.material = mat;
        out.push_back(s);
      }
    } else {
      fail(c, b, "unknown particle block type '" + blk.kind + "'");
    }
  }
  if (dims == 2)
    for (auto& s : out) {
      s.x[2] = 0;
      s.v[2] = 0;
      s.omega[0] = s.omega[1] = 0;
    }
  return out;
}

}  // namespace sandshot::engine
