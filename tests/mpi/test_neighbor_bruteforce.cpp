// Neighbour lists against O(N^2) brute force, after every rebuild of a moving system:
//  - per rank: neighbor::list_entries == neighbor::brute_force_pairs over its locals and ghosts;
//  - globally: every pair within the cutoff (minimum image, corner images included) is listed exactly
//    once as a local-local pair or exactly twice as local-ghost pairs (once per side), and nothing else.
// A 3-D box periodic on all three axes (polydisperse), and a 2-D box periodic along x only.
#include "mpi_test_util.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <map>
#include <random>
#include <tuple>

namespace {

using namespace sandshot;
using namespace sandshot::mpitest;

using Key = std::tuple<GlobalId, GlobalId, int, int, int>;  // lo id, hi id, periods from lo to hi's image

struct EntryRecord {
  GlobalId lo, hi;
  std::int32_t k[3];
  std::int32_t ghost;
};

// Number of list/brute-force mismatches on this rank (per-rank check) and globally (rank 0), summed.
std::size_t check_lists(const engine::Simulation& sim, std::string& what) {
  const auto& p = sim.particles();
  std::size_t bad = 0;
  // Per rank: the cell-list result equals brute force over the same locals and ghosts.
  const auto listed = neighbor::list_entries(p, sim.pair_list());
  const auto brute = neighbor::brute_force_pairs(p, sim.skin(), 0.0);
  if (listed != brute) {
    ++bad;
    what += "rank " + std::to_string(sim.rank()) + ": list has " + std::to_string(listed.size()) + " entries, brute force " +
            std::to_string(brute.size()) + "; ";
  }
  // Globally: entries of all ranks against all pairs of the gathered particles.
  const Vec3 len = sim.decomposition().length();
  const auto& per = sim.decomposition().periodic();
  const int dims = sim.config().dimension == 2 ? 2 : 3;
  std::vector<EntryRecord> mine;
  for (std::size_t i = 0; i < p.n_local; ++i)
    for (Index e = sim.pair_list().offset[i]; e < sim.pair_list().offset[i + 1]; ++e) {
      const auto j = static_cast<std::size_t>(sim.pair_list().partner[static_cast<std::size_t>(e)]);
      std::size_t a = i, b = j;
      if (p.gid[b] < p.gid[a]) std::swap(a, b);
      EntryRecord r{p.gid[a], p.gid[b], {0, 0, 0}, j >= p.n_local ? 1 : 0};
      for (int d = 0; d < dims; ++d)
        r.k[d] = static_cast<std::int32_t>(std::lround((p.image_shift[b][d] - p.image_shift[a][d]) / len[d]));
      mine.push_back(r);
    }
  int nranks = 1;
  MPI_Comm_size(sim.comm(), &nranks);
  const int bytes = static_cast<int>(mine.size() * sizeof(EntryRecord));
  std::vector<int> counts(static_cast<std::size_t>(nranks)), displs(static_cast<std::size_t>(nranks) + 1, 0);
  MPI_Allgather(&bytes, 1, MPI_INT, counts.data(), 1, MPI_INT, sim.comm());
  for (int r = 0; r < nranks; ++r) displs[r + 1] = displs[r] + counts[r];
  std::vector<EntryRecord> all(static_cast<std::size_t>(displs[nranks]) / sizeof(EntryRecord));
  MPI_Allgatherv(mine.data(), bytes, MPI_BYTE, all.data(), counts.data(), displs.data(), MPI_BYTE, sim.comm());
  const auto state = sim.gather();
  unsigned long global_bad = 0;
  if (sim.rank() == 0) {
    std::map<Key, std::pair<int, int>> seen;  // key -> (local-local entries, local-ghost entries)
    for (const auto& r : all) {
      auto& c = seen[Key{r.lo, r.hi, r.k[0], r.k[1], r.k[2]}];
      (r.ghost ? c.second : c.first) += 1;
    }
    std::map<Key, bool> want;
    const double skin = sim.skin();
    for (std::size_t m = 0; m < state.size(); ++m)
      for (std::size_t q = m + 1; q < state.size(); ++q) {
        const auto &lo = state[m], &hi = state[q];  // id-sorted: lo.id < hi.id
        const double reach = lo.radius + hi.radius + skin;
        for (int kz = -1; kz <= 1; ++kz)
          for (int ky = -1; ky <= 1; ++ky)
            for (int kx = -1; kx <= 1; ++kx) {
              const int k[3] = {kx, ky, kz};
              bool ok = true;
              Vec3 shift = Vec3::Zero();
              for (int d = 0; d < 3; ++d) {
                if (k[d] != 0 && (d >= dims || !per[static_cast<std::size_t>(d)])) ok = false;
                shift[d] = k[d] * len[d];
              }
              if (!ok) continue;
              const Vec3 dx = lo.x - (hi.x + shift);
              if (dx.squaredNorm() < reach * reach) want[Key{lo.id, hi.id, kx, ky, kz}] = true;
            }
      }
    for (const auto& [key, c] : seen)
      if (!want.count(key) || !((c.first == 1 && c.second == 0) || (c.first == 0 && c.second == 2))) {
        if (global_bad < 3)
          what += "pair (" + std::to_string(std::get<0>(key)) + ", " + std::to_string(std::get<1>(key)) + ") image [" +
                  std::to_string(std::get<2>(key)) + " " + std::to_string(std::get<3>(key)) + " " + std::to_string(std::get<4>(key)) +
                  "]: listed " + std::to_string(c.first) + " local + " + std::to_string(c.second) + " ghost, within cutoff " +
                  (want.count(key) ? "yes" : "no") + "; ";
        ++global_bad;
      }
    for (const auto& [key, w] : want)
      if (!seen.count(key)) {
        if (global_bad < 3)
          what += "pair (" + std::to_string(std::get<0>(key)) + ", " + std::to_string(std::get<1>(key)) + ") image [" +
                  std::to_string(std::get<2>(key)) + " " + std::to_string(std::get<3>(key)) + " " + std::to_string(std::get<4>(key)) +
                  "] within the cutoff but not listed; ";
        ++global_bad;
      }
  }
  unsigned long total = bad + global_bad;
  MPI_Allreduce(MPI_IN_PLACE, &total, 1, MPI_UNSIGNED_LONG, MPI_SUM, sim.comm());
  return total;
}

// Random non-overlapping polydisperse particles (minimum image on periodic axes), same on every rank.
void random_particles(io::CaseConfig& c, std::size_t n, double r_lo, double r_hi, double speed, std::uint64_t seed) {
  const int dims = c.dimension == 2 ? 2 : 3;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  auto& blk = c.particles[0];
  blk.positions.clear();
  blk.radii.clear();
  blk.velocities.clear();
  const Vec3 lo = c.domain.lo, len = c.domain.hi - c.domain.lo;
  while (blk.positions.size() < n) {
    const double r = r_lo + (r_hi - r_lo) * u(rng);
    Vec3 x = Vec3::Zero(), v = Vec3::Zero();
    for (int d = 0; d < dims; ++d) {
      const double margin = c.domain.periodic[static_cast<std::size_t>(d)] ? 0.0 : r;
      x[d] = lo[d] + margin + (len[d] - 2 * margin) * u(rng);
      v[d] = speed * (2 * u(rng) - 1);
    }
    bool free = true;
    for (std::size_t m = 0; m < blk.positions.size() && free; ++m) {
      Vec3 d = x - blk.positions[m];
      for (int a = 0; a < dims; ++a)
        if (c.domain.periodic[static_cast<std::size_t>(a)]) d[a] -= len[a] * std::round(d[a] / len[a]);
      free = d.norm() > r + blk.radii[m] + 1e-6;
    }
    if (!free) continue;
    blk.positions.push_back(x);
    blk.radii.push_back(r);
    blk.velocities.push_back(v);
  }
}

void run_and_check(const io::CaseConfig& c, long steps, const std::string& name, int z_blocks = 0) {
  engine::Simulation sim(c, MPI_COMM_WORLD);
  const auto nb = sim.decomposition().blocks();
  if (z_blocks > 0) {
    EXPECT_EQ(nb[2], z_blocks);
  }
  std::string what;
  long checks = 1;
  std::size_t bad = check_lists(sim, what);
  long last = sim.rebuilds();
  auto log = watch(sim, 25);
  sim.add_hook([&](engine::Simulation& s) {
    if (s.step_count() % 25 == 0) s.request_rebuild();
    if (s.rebuilds() == last) return;
    last = s.rebuilds();
    ++checks;
    bad += check_lists(s, what);
  });
  sim.run_steps(steps);
  note(name + ": " + std::to_string(sim.global_count()) + " particles, blocks " + std::to_string(nb[0]) + "x" +
       std::to_string(nb[1]) + "x" + std::to_string(nb[2]) + ", " + std::to_string(checks) + " rebuilds checked, " +
       std::to_string(bad) + " mismatches");
  EXPECT_EQ(bad, 0u) << what;
  EXPECT_GE(checks, steps / 25);
  EXPECT_EQ(sim.lost(), 0u);
  EXPECT_TRUE(log->failures.empty()) << failures(*log);
}

TEST(NeighborBruteForce, Periodic3dBoxAllAxes) {
  auto c = parse(R"(
dimension: 3
domain: {lo: [0, 0, 0], hi: [0.009, 0.0075, 0.0045], periodic: [true, true, true]}
time: {steps: 300, dt: auto, max_impact_speed: 2}
gravity: [0, 0, 0]
materials:
  sand: {youngs_modulus: 1.0e6, poisson_ratio: 0.3, density: 2500}
interactions:
  - {materials: [sand, sand], restitution: 0.5, friction: 0.5}
neighbor: {skin: 0.0003}
particles:
  - {type: list, material: sand, radius: 0.001, positions: [[0.004, 0.004, 0.004]]}
)");
  random_particles(c, 90, 0.0004, 0.0009, 2.0, 21);  // 4 x 3 x 2 blocks: z has two
  // Along z each of the two blocks is the other's neighbour on both sides (directly and across the seam).
  run_and_check(c, 300, "3-D periodic box", 2);
}

TEST(NeighborBruteForce, TwoDimensionalBoxPeriodicAlongX) {
  auto c = parse(R"(
dimension: 2
domain: {lo: [0, 0], hi: [0.012, 0.008], periodic: [true, false]}
time: {steps: 300, dt: auto, max_impact_speed: 2}
gravity: [0, 0]
materials:
  sand: {youngs_modulus: 1.0e6, poisson_ratio: 0.3, density: 2500}
interactions:
  - {materials: [sand, sand], restitution: 0.5, friction: 0.5}
walls:
  - {type: plane, name: bottom, point: [0, 0], normal: [0, 1], material: sand}
  - {type: plane, name: top, point: [0, 0.008], normal: [0, -1], material: sand}
neighbor: {skin: 0.0003}
stop: {max_overlap: 1.0}  # a stress test of the lists: soft discs at 2 m/s overlap by half a radius
particles:
  - {type: list, material: sand, radius: 0.001, positions: [[0.004, 0.004]]}
)");
  random_particles(c, 60, 0.0003, 0.0008, 2.0, 5);
  run_and_check(c, 300, "2-D box periodic in x");
}

}  // namespace

namespace {

// The smallest periodic box: two blocks per axis, so every block is its neighbours' neighbour on both
// sides (one direct copy and one across the seam, to the same rank), and at 3-4 ranks some ranks own
// no block at all.
TEST(NeighborBruteForce, TinyPeriodicBoxTwoBlocksPerAxis) {
  auto c = parse(R"(
dimension: 3
domain: {lo: [0, 0, 0], hi: [0.0045, 0.0044, 0.0043], periodic: [true, true, true]}
time: {steps: 300, dt: auto, max_impact_speed: 2}
gravity: [0, 0, 0]
materials:
  sand: {youngs_modulus: 1.0e6, poisson_ratio: 0.3, density: 2500}
interactions:
  - {materials: [sand, sand], restitution: 0.5, friction: 0.5, cohesion_energy: 0.05}
neighbor: {skin: 0.0003}
particles:
  - {type: list, material: sand, radius: 0.001, positions: [[0.002, 0.002, 0.002]]}
)");
  random_particles(c, 18, 0.0004, 0.0009, 2.0, 8);
  run_and_check(c, 300, "tiny periodic box", 2);
}

}  // namespace

namespace {

// A rebuild reorders the locals by cell with ParticleStore::permute_locals, in place: every field of new
// local k must be old local order[k]'s, for fixed points, short and long cycles alike.
TEST(ParticleStorePermute, InPlaceEqualsGather) {
  using namespace sandshot;
  ParticleStore p;
  const std::size_t n = 257;
  for (std::size_t i = 0; i < n; ++i) {
    const double s = static_cast<double>(i);
    p.add_local(Vec3(s, 2 * s, 3 * s), Vec3(-s, 0.5, s), Vec3(s, s, -s), 1.0 + s, 2.0 + s, 3.0 + s,
                static_cast<GlobalId>(1000 + i), static_cast<std::int32_t>(i % 7));
    p.force[i] = Vec3(4 * s, 0, 1);
    p.torque[i] = Vec3(0, 5 * s, 2);
    p.image_shift[i] = Vec3(0, 0, 6 * s);
  }
  std::vector<Index> order(n);
  for (std::size_t k = 0; k < n; ++k) order[k] = static_cast<Index>(k);
  std::mt19937 rng(5);
  std::shuffle(order.begin() + 100, order.end(), rng);  // long cycles; the first 100 stay or swap
  for (std::size_t k = 10; k < 30; k += 2) std::swap(order[k], order[k + 1]);
  const ParticleStore before = p;
  p.permute_locals(order);
  ASSERT_EQ(p.n_local, n);
  for (std::size_t k = 0; k < n; ++k) {
    const auto o = static_cast<std::size_t>(order[k]);
#define SANDSHOT_CHECK_FIELD(type, name, unit, phases, meaning) EXPECT_EQ(p.name[k], before.name[o]) << #name << " of " << k;
    SANDSHOT_PARTICLE_FIELDS(SANDSHOT_CHECK_FIELD)
#undef SANDSHOT_CHECK_FIELD
  }
}

}  // namespace
