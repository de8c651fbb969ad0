// Filling probes across ranks (issue 3: "a probe that fires on any rank fires once, with the right
// time"): discs fall from rest into a region that straddles rank boundaries; the first to enter is
// owned by a rank other than 0. The event times (first particle, threshold, robust variants) equal the
// 1-rank reference exactly and the first-particle time equals free fall t = sqrt(2 h / g) within one
// step; the fill-fraction series is bitwise identical to the 1-rank one.
#include "mpi_test_util.hpp"

#include <sandshot/cases/filling.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

namespace {

using namespace sandshot;
using namespace sandshot::mpitest;

constexpr double kDt = 1e-4, kG = 9.81;
constexpr int kDiscs = 12;

// Discs (R = 2 mm, 6 mm apart in x, never touching: all fall alike) at x = 0.065 + 0.006 k, the lowest
// (y = 0.06) at the largest x; the region spans x [0.06, 0.14) of the 0.2 m wide domain, across the
// slab boundaries of 2, 3 and 4 ranks (balance: none, so the slabs stay where they are).
io::CaseConfig fall_case() {
  std::string positions;
  for (int k = 0; k < kDiscs; ++k)
    positions += (k ? ", [" : "[") + std::to_string(0.065 + 0.006 * k) + ", " + std::to_string(0.06 + 0.004 * (kDiscs - 1 - k)) + "]";
  auto c = parse(R"(
dimension: 2
domain: {lo: [0, 0], hi: [0.2, 0.15]}
time: {steps: 1000, dt: 1.0e-4, force_dt: true}
balance: {method: none}
materials:
  sand: {youngs_modulus: 1.0e7, poisson_ratio: 0.3, density: 2500}
interactions:
  - {materials: [sand, sand], restitution: 0.5, friction: 0.5}
particles:
  - {type: list, material: sand, radius: 0.002, positions: [)" + positions + R"(]}
probes:
  regions:
    band: {lo: [0.06, 0.0], hi: [0.14, 0.05]}
    left: {lo: [0.06, 0.0], hi: [0.1, 0.05]}
  filling:
    sample_every: 0.002
    packing_reference: 0.5
    robust_fraction: 0.03
    robust_hold: 0.001
    events:
      t_first: {region: band}
      t_left: {region: left}
      t_half: {region: band, fill_fraction: 0.05}
)");
  return c;
}

struct Result {
  std::vector<double> events;  // t_first, t_first_robust, t_left, ..., NaN = not fired
  std::vector<double> times;
  std::vector<double> fill;    // band then left
};

Result run(const io::CaseConfig& c, MPI_Comm comm) {
  engine::Simulation sim(c, comm);
  cases::FillingProbe probe(c);
  probe.attach(sim);
  sim.run_steps(sim.total_steps());
  Result r;
  for (const char* e : {"t_first", "t_left", "t_half"})
    for (const std::string v : {"", "_robust"}) r.events.push_back(probe.fired_at(e + v));
  r.times = probe.sample_times();
  for (std::size_t k = 0; k < 2; ++k) r.fill.insert(r.fill.end(), probe.fill_series(k).begin(), probe.fill_series(k).end());
  return r;
}

bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0);
}

TEST(MpiFilling, EventFiresOnceOnEveryRankWithTheOneRankTime) {
  const auto c = fall_case();
  // Where the ranks' boundaries are: owners of the region's ends and of the first disc to enter.
  {
    engine::Simulation sim(c, MPI_COMM_WORLD);
    const auto& dec = sim.decomposition();
    const int own_lo = dec.owner(dec.block_of(Vec3(0.0601, 0.04, 0))), own_hi = dec.owner(dec.block_of(Vec3(0.1399, 0.04, 0)));
    const auto own = owner_ranks(sim, kDiscs);
    note("region owners at its ends: " + std::to_string(own_lo) + " / " + std::to_string(own_hi) + ", first disc owned by " +
         std::to_string(own[kDiscs - 1]));
    if (world_size() > 1) {
      EXPECT_NE(own_lo, own_hi) << "the region should straddle a rank boundary";
      EXPECT_NE(own[kDiscs - 1], 0) << "the first disc to enter should be on a rank other than 0";
    }
  }
  const Result par = run(c, MPI_COMM_WORLD);
  // The same answer on every rank: compare with rank 0's (the max and min over ranks agree bitwise).
  std::vector<double> lo = par.events, hi = par.events;
  for (auto& v : lo) v = std::isnan(v) ? -1 : v;
  for (auto& v : hi) v = std::isnan(v) ? -1 : v;
  std::vector<double> mn(lo.size()), mx(hi.size());
  MPI_Allreduce(lo.data(), mn.data(), static_cast<int>(lo.size()), MPI_DOUBLE, MPI_MIN, MPI_COMM_WORLD);
  MPI_Allreduce(hi.data(), mx.data(), static_cast<int>(hi.size()), MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
  EXPECT_TRUE(same_bits(mn, mx)) << "event times differ between ranks";
  // Analytic: the lowest disc (y0 = 0.06) enters y < 0.05 at sqrt(2 h / g), h = 0.01 m.
  const double ta = std::sqrt(2 * 0.01 / kG);
  EXPECT_GE(par.events[0], ta - 1e-12);
  EXPECT_LT(par.events[0], ta + kDt + 1e-12);
  // The left half: its lowest disc is k = 5 (x = 0.095, y0 = 0.084).
  const double tl = std::sqrt(2 * (0.06 + 0.004 * (kDiscs - 1 - 5) - 0.05) / kG);
  EXPECT_GE(par.events[2], tl - 1e-12);
  EXPECT_LT(par.events[2], tl + kDt + 1e-12);
  for (std::size_t k = 0; k < par.events.size(); ++k) EXPECT_TRUE(std::isfinite(par.events[k])) << "event " << k;
  // The 1-rank reference (rank 0, MPI_COMM_SELF), compared bit for bit.
  int same = 0;
  std::string what;
  if (world_rank() == 0) {
    const Result ref = run(c, MPI_COMM_SELF);
    const bool ev = same_bits(ref.events, par.events), ti = same_bits(ref.times, par.times), fi = same_bits(ref.fill, par.fill);
    same = ev && ti && fi && !ref.times.empty();
    what = std::string("events ") + (ev ? "equal" : "DIFFER") + ", times " + (ti ? "equal" : "DIFFER") + ", fill " +
           (fi ? "equal" : "DIFFER") + " (" + std::to_string(ref.times.size()) + " samples, final band fill " +
           std::to_string(ref.fill.empty() ? 0.0 : ref.fill[ref.times.size() - 1]) + ")";
  }
  idle_barrier();
  MPI_Bcast(&same, 1, MPI_INT, 0, MPI_COMM_WORLD);
  note("against 1 rank: " + what);
  EXPECT_EQ(same, 1) << what;
  EXPECT_EQ(par.times.size(), 51u);  // 0 to 0.1 s every 2 ms
}

}  // namespace
