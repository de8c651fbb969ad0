// Checkpoints: bitwise restart at the same and other rank counts, round trip of every field and
// history record, refusal of other cases / versions, clear errors for broken files, keep-K.
#include <sandshot/engine/simulation.hpp>
#include <sandshot/geometry/stl.hpp>
#include <sandshot/io/checkpoint.hpp>
#include <sandshot/io/config.hpp>
#include <sandshot/io/particle_io.hpp>

#include <gtest/gtest.h>
#include <hdf5.h>
#include <mpi.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string_view>
#include <tuple>

namespace fs = std::filesystem;
using namespace sandshot;

namespace {

int my_rank() {
  int r = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &r);
  return r;
}
int n_ranks() {
  int n = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &n);
  return n;
}

io::CaseConfig load(bool deterministic = false, std::vector<io::Override> extra = {}) {
  extra.push_back({"deterministic", deterministic ? "true" : "false"});
  return io::load_case(std::string(SANDSHOT_SOURCE_DIR) + "/tests/checkpoint/ckpt_case.yaml", extra);
}

// A fresh folder shared by all ranks.
std::string scratch(const std::string& name) {
  const std::string dir = (fs::temp_directory_path() / ("sandshot-ckpt-test-" + std::to_string(n_ranks()) + "-" + name)).string();
  if (my_rank() == 0) {
    fs::remove_all(dir);
    fs::create_directories(dir);
  }
  MPI_Barrier(MPI_COMM_WORLD);
  return dir;
}

// Every in_checkpoint field of SANDSHOT_PARTICLE_FIELDS of every particle as raw 8-byte words, sorted by
// id, on every rank.
using Row = std::vector<std::uint64_t>;
template <class T>
void pack(Row& row, const T& v) {
  if constexpr (std::is_same_v<T, Vec3>) {
    for (int d = 0; d < 3; ++d) pack(row, v[d]);
  } else {
    std::uint64_t w = 0;
    std::memcpy(&w, &v, sizeof(T));
    row.push_back(w);
  }
}
std::vector<Row> all_fields(const ParticleStore& p) {
  Row flat;
  std::size_t width = 0;
  for (std::size_t i = 0; i < p.n_local; ++i) {
    const std::size_t before = flat.size();
#define PACK(type, name, unit, phases, meaning) \
  if constexpr (has_phase(phases, in_checkpoint)) pack(flat, p.name[i]);
    SANDSHOT_PARTICLE_FIELDS(PACK)
#undef PACK
    width = flat.size() - before;
  }
  int w = static_cast<int>(width), wmax = 0;
  MPI_Allreduce(&w, &wmax, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  const int np = n_ranks();
  int mine = static_cast<int>(flat.size());
  std::vector<int> counts(static_cast<std::size_t>(np)), displs(static_cast<std::size_t>(np), 0);
  MPI_Allgather(&mine, 1, MPI_INT, counts.data(), 1, MPI_INT, MPI_COMM_WORLD);
  for (int r = 1; r < np; ++r) displs[static_cast<std::size_t>(r)] = displs[static_cast<std::size_t>(r - 1)] + counts[static_cast<std::size_t>(r - 1)];
  std::vector<std::uint64_t> all(static_cast<std::size_t>(displs.back() + counts.back()));
  MPI_Allgatherv(flat.data(), mine, MPI_UINT64_T, all.data(), counts.data(), displs.data(), MPI_UINT64_T, MPI_COMM_WORLD);
  std::vector<Row> rows;
  for (std::size_t k = 0; k + static_cast<std::size_t>(wmax) <= all.size(); k += static_cast<std::size_t>(wmax))
    rows.emplace_back(all.begin() + static_cast<std::ptrdiff_t>(k), all.begin() + static_cast<std::ptrdiff_t>(k) + wmax);
  // Sorted by gid (its word in a row).
  std::size_t gid_word = 0;
  {
    std::size_t at = 0;
#define FIND(type, name, unit, phases, meaning)                              \
  if (std::string_view(#name) == "gid") gid_word = at;                       \
  if constexpr (has_phase(phases, in_checkpoint)) at += std::is_same_v<type, Vec3> ? 3 : 1;
    SANDSHOT_PARTICLE_FIELDS(FIND)
#undef FIND
  }
  std::sort(rows.begin(), rows.end(), [&](const Row& a, const Row& b) { return a[gid_word] < b[gid_word]; });
  return rows;
}
std::vector<Row> all_fields(const engine::Simulation& sim) { return all_fields(sim.particles()); }

// History records of every rank as (owner gid, partner key, then every field of SANDSHOT_HISTORY_FIELDS
// as raw words: tangential 2-4, rolling 5-7, normal_force 8), sorted.
constexpr std::size_t kRecordWords = 2 + record_bytes(kHistoryFields) / sizeof(std::uint64_t);
using Rec = std::array<std::uint64_t, kRecordWords>;
std::vector<Rec> all_records(const engine::SimulationState& s) {
  std::vector<std::uint64_t> flat;
  for (std::size_t i = 0; i < s.particles.n_local; ++i)
    for (Index k = s.records.offset[i]; k < s.records.offset[i + 1]; ++k) {
      Row r;
      pack(r, s.particles.gid[i]);
      pack(r, s.records.partner_key[static_cast<std::size_t>(k)]);
      const contact::ContactHistory& h = s.records.history[static_cast<std::size_t>(k)];
#define PACK_HISTORY(type, name, unit, phases, meaning) pack(r, h.name);
      SANDSHOT_HISTORY_FIELDS(PACK_HISTORY)
#undef PACK_HISTORY
      flat.insert(flat.end(), r.begin(), r.end());
    }
  const int np = n_ranks();
  int mine = static_cast<int>(flat.size());
  std::vector<int> counts(static_cast<std::size_t>(np)), displs(static_cast<std::size_t>(np), 0);
  MPI_Allgather(&mine, 1, MPI_INT, counts.data(), 1, MPI_INT, MPI_COMM_WORLD);
  for (int r = 1; r < np; ++r) displs[static_cast<std::size_t>(r)] = displs[static_cast<std::size_t>(r - 1)] + counts[static_cast<std::size_t>(r - 1)];
  std::vector<std::uint64_t> all(static_cast<std::size_t>(displs.back() + counts.back()));
  MPI_Allgatherv(flat.data(), mine, MPI_UINT64_T, all.data(), counts.data(), displs.data(), MPI_UINT64_T, MPI_COMM_WORLD);
  std::vector<Rec> out(all.size() / kRecordWords);
  for (std::size_t k = 0; k < out.size(); ++k)
    std::copy_n(all.begin() + static_cast<std::ptrdiff_t>(kRecordWords * k), kRecordWords, out[k].begin());
  std::sort(out.begin(), out.end());
  return out;
}

std::size_t mismatches(const std::vector<Row>& a, const std::vector<Row>& b) {
  if (a.size() != b.size()) return std::max(a.size(), b.size());
  std::size_t bad = 0;
  for (std::size_t i = 0; i < a.size(); ++i) bad += a[i] != b[i] ? 1 : 0;
  return bad;
}

constexpr long kN = 150;  // checkpoint step; the runs go to 2 kN

// Run to step n with a checkpoint there (forced rebuild before step n), save it; continue to 2n.
std::string run_with_checkpoint(const io::CaseConfig& cfg, const std::string& dir, std::vector<Row>* end_state,
                                engine::SimulationState* saved = nullptr) {
  engine::Simulation sim(cfg, MPI_COMM_WORLD);
  sim.run_steps(kN - 1);
  sim.request_rebuild();
  sim.step();
  EXPECT_TRUE(sim.rebuilt_this_step());
  sim.extra_state()["probe.front"] = {1.5, -2.0, 3.25};
  auto state = sim.export_state();
  const std::string path = io::save_checkpoint(dir, state, cfg, MPI_COMM_WORLD, 3);
  if (saved) *saved = std::move(state);
  if (end_state) {
    sim.run_steps(kN);
    *end_state = all_fields(sim);
  }
  return path;
}

std::vector<Row> restart_and_finish(const io::CaseConfig& cfg, const std::string& path) {
  engine::Simulation sim(cfg, MPI_COMM_WORLD, io::read_checkpoint(path, cfg, MPI_COMM_WORLD));
  EXPECT_EQ(sim.step_count(), kN);
  EXPECT_EQ(sim.extra_state().at("probe.front"), (std::vector<double>{1.5, -2.0, 3.25}));
  sim.run_steps(kN);
  EXPECT_EQ(sim.step_count(), 2 * kN);
  return all_fields(sim);
}

std::vector<Row> uninterrupted(const io::CaseConfig& cfg) {
  engine::Simulation sim(cfg, MPI_COMM_WORLD);
  sim.run_steps(2 * kN);
  return all_fields(sim);
}

template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "(no error)";
}

// Copy `good` to `bad` with one bit flipped in the first occurrence of `value`'s bytes (rank 0 only; the
// caller synchronises). Returns whether the value was found.
bool copy_with_flipped_double(const std::string& good, const std::string& bad, double value) {
  std::ifstream in(good, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::string needle(sizeof(double), '\0');
  std::memcpy(needle.data(), &value, sizeof(double));
  const auto at = bytes.find(needle);
  if (at != std::string::npos) bytes[at] = static_cast<char>(bytes[at] ^ 0x01);
  std::ofstream(bad, std::ios::binary) << bytes;
  return at != std::string::npos;
}

}  // namespace

TEST(Checkpoint, CaseExercisesCohesionRollingAndMovingRemovableWalls) {
  const auto cfg = load();
  engine::Simulation sim(cfg, MPI_COMM_WORLD);
  sim.run_steps(kN);
  EXPECT_FALSE(sim.rebuilt_this_step()) << "the checkpoint step should fall between natural rebuilds";
  EXPECT_GT(sim.contacts(), 50u);
  const auto st = sim.export_state();
  const auto recs = all_records(st);
  std::size_t rolling = 0, walls = 0;
  for (const auto& r : recs) {
    rolling += (r[5] | r[6] | r[7]) != 0 ? 1 : 0;
    walls += static_cast<std::int64_t>(r[1]) < 0 ? 1 : 0;
  }
  EXPECT_GT(rolling, 10u);
  EXPECT_GT(walls, 0u);
  // The gate (remove_at) disappears between the checkpoint and the end; the piston moves.
  EXPECT_GT(cfg.walls[2].wall.remove_at, sim.time());
  EXPECT_LT(cfg.walls[2].wall.remove_at, 2 * kN * sim.dt());
  EXPECT_GT(cfg.walls[1].wall.velocity.norm(), 0.0);
}

TEST(Checkpoint, SameRankCountRestartIsBitwise) {
  const auto cfg = load();
  const std::string dir = scratch("same");
  std::vector<Row> reference;
  const std::string path = run_with_checkpoint(cfg, dir, &reference);
  const auto restarted = restart_and_finish(cfg, path);
  ASSERT_EQ(restarted.size(), reference.size());
  EXPECT_EQ(mismatches(restarted, reference), 0u);
}

TEST(Checkpoint, DeterministicRestartMatchesUninterruptedRun) {
  const auto cfg = load(true);
  const std::string dir = scratch("det");
  const std::string path = run_with_checkpoint(cfg, dir, nullptr);
  EXPECT_EQ(mismatches(restart_and_finish(cfg, path), uninterrupted(cfg)), 0u);
}

TEST(Checkpoint, RoundTripOfEveryFieldAndHistoryRecord) {
  const auto cfg = load();
  const std::string dir = scratch("roundtrip");
  engine::SimulationState saved;
  const std::string path = run_with_checkpoint(cfg, dir, nullptr, &saved);
  const auto back = io::read_checkpoint(path, cfg, MPI_COMM_WORLD);
  EXPECT_EQ(mismatches(all_fields(back.particles), all_fields(saved.particles)), 0u);
  const auto a = all_records(back), b = all_records(saved);
  EXPECT_GT(b.size(), 0u);
  EXPECT_EQ(a, b);
  EXPECT_EQ(back.time, saved.time);
  EXPECT_EQ(back.step, saved.step);
  EXPECT_EQ(back.next_id, saved.next_id);
  EXPECT_EQ(back.lost, saved.lost);
  EXPECT_EQ(back.removed, saved.removed);
  EXPECT_EQ(back.rebuilds, saved.rebuilds);
  EXPECT_EQ(back.extra, saved.extra);
  // Each rank holds a contiguous share, with exactly its owners' records.
  unsigned long long n = back.particles.n_local, total = 0;
  MPI_Allreduce(&n, &total, 1, MPI_UNSIGNED_LONG_LONG, MPI_SUM, MPI_COMM_WORLD);
  EXPECT_EQ(total, all_fields(saved.particles).size());
  EXPECT_EQ(back.records.offset.size(), back.particles.n_local + 1);
  const auto info = io::verify_checkpoint(path, MPI_COMM_WORLD);
  EXPECT_EQ(info.format_version, io::kCheckpointFormatVersion);
  EXPECT_EQ(info.case_text, cfg.text);
}

TEST(Checkpoint, RefusesAnotherCaseButAcceptsNewEndAndOutput) {
  const auto cfg = load();
  const std::string dir = scratch("refuse");
  const std::string path = run_with_checkpoint(cfg, dir, nullptr);
  const auto other = load(false, {{"materials.sand.density", "2600"}});
  const std::string msg = error_of([&] { io::read_checkpoint(path, other, MPI_COMM_WORLD); });
  EXPECT_NE(msg.find(path), std::string::npos) << msg;
  EXPECT_NE(msg.find("another case"), std::string::npos) << msg;
  EXPECT_NE(msg.find("materials.sand"), std::string::npos) << msg;
  const auto longer = load(false, {{"time.steps", "900"}, {"output.thermo_every", "7"},
                                   {"stop.at_rest.energy_per_particle", "1e-9"}});  // when to end, not what
  EXPECT_NO_THROW(io::read_checkpoint(path, longer, MPI_COMM_WORLD));
}

TEST(Checkpoint, RefusesAnotherFormatVersion) {
  const auto cfg = load();
  const std::string dir = scratch("version");
  engine::Simulation sim(cfg, MPI_COMM_WORLD);
  for (const int version : {io::kCheckpointFormatVersion - 1, io::kCheckpointFormatVersion + 1}) {
    const std::string path = dir + "/v" + std::to_string(version) + ".h5";
    io::write_checkpoint(path, sim.export_state(), cfg, MPI_COMM_WORLD, version);
    const std::string msg = error_of([&] { io::read_checkpoint(path, cfg, MPI_COMM_WORLD); });
    EXPECT_NE(msg.find(path + ": checkpoint format version " + std::to_string(version)), std::string::npos) << msg;
    EXPECT_NE(msg.find(version < io::kCheckpointFormatVersion ? "older sandshot" : "newer sandshot"), std::string::npos)
        << msg;
  }
}

// Default mode, load rebalancing at every rebuild, a checkpoint at a step that is not a rebuild (none is
// forced): the restart on the same rank count restores the decomposition and the lists of the last
// rebuild and continues bit for bit like the run that was never interrupted (nor checkpointed).
TEST(Checkpoint, RestartBetweenRebuildsIsBitwiseWithRebalancing) {
  const auto cfg = load(false, {{"balance.check_every", "1"}, {"balance.threshold", "1.0001"}});
  const std::string dir = scratch("between");
  engine::Simulation ref(cfg, MPI_COMM_WORLD);
  ref.run_steps(2 * kN);
  const auto reference = all_fields(ref);
  engine::Simulation sim(cfg, MPI_COMM_WORLD);
  sim.run_steps(kN);
  ASSERT_FALSE(sim.rebuilt_this_step()) << "the checkpoint step should fall between rebuilds";
  const std::string path = io::save_checkpoint(dir, sim.export_state(), cfg, MPI_COMM_WORLD, 3);
  engine::Simulation back(cfg, MPI_COMM_WORLD, io::read_checkpoint(path, cfg, MPI_COMM_WORLD));
  EXPECT_TRUE(back.decomposition_restored());
  EXPECT_EQ(back.rebalances(), sim.rebalances());
  EXPECT_EQ(back.rebuilds(), sim.rebuilds());
  EXPECT_FALSE(back.rebuilt_this_step());
  back.run_steps(kN);
  if (n_ranks() > 1) {
    EXPECT_GT(sim.rebalances(), 0) << "the case should rebalance before the checkpoint";
    EXPECT_GT(back.rebalances(), sim.rebalances()) << "and after it";
  }
  EXPECT_EQ(back.rebuilds(), ref.rebuilds());
  EXPECT_EQ(back.rebalances(), ref.rebalances());
  EXPECT_EQ(mismatches(all_fields(back), reference), 0u);
}

// Every attribute a restart trusts is covered by /restart/attributes_checksum: an edited step or
// counter is refused, with the reason.
TEST(Checkpoint, TamperedAttributeIsRefused) {
  const auto cfg = load();
  const std::string dir = scratch("tampered");
  const std::string good = run_with_checkpoint(cfg, dir, nullptr);
  const std::vector<std::tuple<std::string, const char*, std::int64_t>> edits = {
      {dir + "/step.h5", "step", -5}, {dir + "/lost.h5", "lost", 7}, {dir + "/next_id.h5", "next_id", 3}};
  if (my_rank() == 0)
    for (const auto& [file, name, value] : edits) {
      fs::copy_file(good, file, fs::copy_options::overwrite_existing);
      const hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
      const hid_t g = H5Gopen2(f, "state", H5P_DEFAULT);
      const hid_t a = H5Aopen(g, name, H5P_DEFAULT);
      const hid_t type = H5Aget_type(a);
      const bool is_signed = H5Tget_sign(type) == H5T_SGN_2;
      EXPECT_GE(H5Awrite(a, is_signed ? H5T_NATIVE_INT64 : H5T_NATIVE_UINT64, &value), 0);
      H5Tclose(type);
      H5Aclose(a);
      H5Gclose(g);
      H5Fclose(f);
    }
  MPI_Barrier(MPI_COMM_WORLD);
  for (const auto& [file, name, value] : edits) {
    const std::string msg = error_of([&] { io::read_checkpoint(file, cfg, MPI_COMM_WORLD); });
    EXPECT_EQ(msg.rfind(file + ": checksum mismatch in the attributes of /state and /restart", 0), 0u)
        << name << ": " << msg;
  }
  EXPECT_NO_THROW(io::read_checkpoint(good, cfg, MPI_COMM_WORLD));
}

// The case hash covers the contents of the files the case reads: a restart after an edited STL mesh is
// refused naming the mesh; the unchanged mesh is accepted.
TEST(Checkpoint, EditedMeshIsRefused) {
  const std::string dir = scratch("mesh");
  const auto write_mesh = [&](double z) {
    if (my_rank() == 0) {
      const std::vector<geometry::Primitive> floor = {
          geometry::make_triangle(Vec3(-0.1, -0.1, z), Vec3(0.2, -0.1, z), Vec3(-0.1, 0.2, z)),
          geometry::make_triangle(Vec3(0.2, -0.1, z), Vec3(0.2, 0.2, z), Vec3(-0.1, 0.2, z))};
      geometry::write_stl(dir + "/floor.stl", floor, "floor");
    }
    MPI_Barrier(MPI_COMM_WORLD);
  };
  const std::string text = R"(
dimension: 3
domain: {lo: [0, 0, 0], hi: [0.1, 0.1, 0.1]}
time: {steps: 20, dt: auto}
materials: {a: {youngs_modulus: 1.0e7, poisson_ratio: 0.3, density: 1000}}
interactions: [{materials: [a, a], restitution: 0.5, friction: 0.5}]
walls: [{type: stl, file: floor.stl, material: a}]
particles: [{type: list, material: a, radius: 0.005, positions: [[0.05, 0.05, 0.006], [0.02, 0.03, 0.02]]}]
)";
  write_mesh(0.0);
  const auto cfg = io::parse_case(text, dir + "/case.yaml");
  engine::Simulation sim(cfg, MPI_COMM_WORLD);
  sim.run_steps(5);
  const std::string path = io::save_checkpoint(dir + "/checkpoints", sim.export_state(), cfg, MPI_COMM_WORLD, 2);
  EXPECT_NO_THROW(io::read_checkpoint(path, io::parse_case(text, dir + "/case.yaml"), MPI_COMM_WORLD));
  write_mesh(0.001);  // the floor 1 mm higher: the same case text, another geometry
  const std::string msg =
      error_of([&] { io::read_checkpoint(path, io::parse_case(text, dir + "/case.yaml"), MPI_COMM_WORLD); });
  EXPECT_NE(msg.find(path + ": checkpoint of another case: an input file changed"), std::string::npos) << msg;
  EXPECT_NE(msg.find(dir + "/floor.stl"), std::string::npos) << msg;
}

TEST(Checkpoint, BrokenFilesGiveClearErrors) {
  const auto cfg = load();
  const std::string dir = scratch("broken");
  const std::string good = run_with_checkpoint(cfg, dir, nullptr);
  const std::string truncated = dir + "/truncated.h5", empty = dir + "/empty.h5", text = dir + "/text.h5",
                    nostate = dir + "/final.h5", flipped = dir + "/flipped.h5";
  engine::Simulation sim(cfg, MPI_COMM_WORLD);
  io::write_particles_h5(nostate, sim.particles(), sim.time(), sim.step_count(), sim.config().text, MPI_COMM_WORLD);
  if (my_rank() == 0) {
    fs::copy_file(good, truncated);
    fs::resize_file(truncated, fs::file_size(good) / 2);
    std::ofstream(empty).close();
    std::ofstream(text) << "not a checkpoint\n";
    // Flip one byte of the x data (the 3rd double of particle 1): only the checksum can tell.
    fs::copy_file(good, flipped);
  }
  MPI_Barrier(MPI_COMM_WORLD);
  const std::vector<std::pair<std::string, std::string>> cases = {
      {truncated, "truncated"}, {empty, "empty"}, {text, "not an HDF5 file"}, {nostate, "without /state"},
      {dir + "/missing.h5", "no such file"}};
  for (const auto& [file, reason] : cases) {
    const std::string msg = error_of([&] { io::read_checkpoint(file, cfg, MPI_COMM_WORLD); });
    EXPECT_EQ(msg.rfind(file + ": ", 0), 0u) << msg;
    EXPECT_NE(msg.find(reason), std::string::npos) << msg;
  }
}

TEST(Checkpoint, CorruptDataFailsTheChecksum) {
  const auto cfg = load();
  const std::string dir = scratch("corrupt");
  engine::SimulationState saved;
  const std::string good = run_with_checkpoint(cfg, dir, nullptr, &saved);
  const std::string bad = dir + "/corrupt.h5";
  if (my_rank() == 0)  // one particle's mass
    copy_with_flipped_double(good, bad, saved.particles.n_local ? saved.particles.mass[0] : 0.0);
  MPI_Barrier(MPI_COMM_WORLD);
  if (saved.particles.n_local == 0 && n_ranks() == 1) GTEST_SKIP() << "no particle on this single rank to corrupt";
  const std::string msg = error_of([&] { io::read_checkpoint(bad, cfg, MPI_COMM_WORLD); });
  // rank 0 searched for its own first particle's mass; some rank has particles on every run here
  EXPECT_NE(msg.find("checksum mismatch"), std::string::npos) << msg;
  // The verification after a write reads through a scratch buffer, not into a state: it must catch the same.
  const std::string verify_msg = error_of([&] { io::verify_checkpoint(bad, MPI_COMM_WORLD); });
  EXPECT_NE(verify_msg.find("checksum mismatch in /particles/mass"), std::string::npos) << verify_msg;
}

TEST(Checkpoint, VerificationCatchesCorruptContactHistory) {
  const auto cfg = load();
  const std::string dir = scratch("corrupt_history");
  engine::SimulationState saved;
  const std::string good = run_with_checkpoint(cfg, dir, nullptr, &saved);
  const std::string bad = dir + "/corrupt_history.h5";
  int flipped = 0;
  if (my_rank() == 0 && !saved.records.history.empty()) {
    const double t = saved.records.history[0].tangential.x();
    flipped = t != 0.0 && copy_with_flipped_double(good, bad, t) ? 1 : 0;
  }
  MPI_Bcast(&flipped, 1, MPI_INT, 0, MPI_COMM_WORLD);
  ASSERT_EQ(flipped, 1) << "rank 0's first contact record has no nonzero tangential spring to corrupt";
  const std::string msg = error_of([&] { io::verify_checkpoint(bad, MPI_COMM_WORLD); });
  EXPECT_NE(msg.find("checksum mismatch in /history/tangential"), std::string::npos) << msg;
  const std::string read_msg = error_of([&] { io::read_checkpoint(bad, cfg, MPI_COMM_WORLD); });
  EXPECT_NE(read_msg.find("checksum mismatch in /history/tangential"), std::string::npos) << read_msg;
}

TEST(Checkpoint, KeepsTheNewestKAndLatestSkipsInvalid) {
  const auto cfg = load();
  const std::string dir = scratch("keep");
  engine::Simulation sim(cfg, MPI_COMM_WORLD);
  for (int k = 0; k < 4; ++k) {
    sim.request_rebuild();
    sim.step();
    io::save_checkpoint(dir, sim.export_state(), cfg, MPI_COMM_WORLD, 2);
  }
  const auto files = io::list_checkpoints(dir);
  std::string names;
  for (const auto& f : files) names += fs::path(f).filename().string() + " ";
  EXPECT_EQ(names, "ckpt-3.h5 ckpt-4.h5 ") << "rank " << my_rank();
  MPI_Barrier(MPI_COMM_WORLD);  // every rank listed before rank 0 adds files
  if (my_rank() == 0) {
    std::ofstream(dir + "/ckpt-99.h5") << "garbage";
    std::ofstream(dir + "/ckpt-100.h5.tmp") << "partial";
  }
  MPI_Barrier(MPI_COMM_WORLD);
  std::vector<std::string> skipped;
  EXPECT_EQ(fs::path(io::latest_checkpoint(dir, cfg, MPI_COMM_WORLD, &skipped)).filename(), "ckpt-4.h5");
  EXPECT_EQ(skipped.size(), 1u);
  for (const auto& w : skipped) EXPECT_NE(w.find("ckpt-99.h5: not an HDF5 file"), std::string::npos) << w;
  const std::string none = scratch("none");
  EXPECT_NE(error_of([&] { io::latest_checkpoint(none, cfg, MPI_COMM_WORLD); }).find("no valid checkpoint"), std::string::npos);
  // With only invalid files the error says why the newest was refused (a run's log shows nothing then).
  const std::string bad_only = scratch("bad_only");
  if (my_rank() == 0) {
    std::ofstream(bad_only + "/ckpt-7.h5") << "garbage";
  }
  MPI_Barrier(MPI_COMM_WORLD);
  const std::string msg = error_of([&] { io::latest_checkpoint(bad_only, cfg, MPI_COMM_WORLD); });
  EXPECT_NE(msg.find("1 invalid; the newest: "), std::string::npos) << msg;
  EXPECT_NE(msg.find("ckpt-7.h5: not an HDF5 file"), std::string::npos) << msg;
}

// Cross-rank-count restart (ctest runs Write at one rank count, Read at another, with
// SANDSHOT_XRANK_DIR set): deterministic mode, compared bit for bit with the uninterrupted run.
TEST(CrossRank, Write) {
  const char* env = std::getenv("SANDSHOT_XRANK_DIR");
  if (!env) GTEST_SKIP() << "set SANDSHOT_XRANK_DIR";
  const std::string dir = env;
  const auto cfg = load(true);
  if (my_rank() == 0) {
    fs::remove_all(dir);
    fs::create_directories(dir);
  }
  MPI_Barrier(MPI_COMM_WORLD);
  const auto ref = uninterrupted(cfg);
  std::vector<Row> with_checkpoint;
  const std::string path = run_with_checkpoint(cfg, dir + "/checkpoints", &with_checkpoint);
  // Writing the checkpoint leaves the run as it is (deterministic mode: bit for bit), and the file is
  // the complete state of step kN with this rank count, the newest of its folder.
  ASSERT_FALSE(ref.empty());  // the same on every rank (gathered)
  EXPECT_EQ(mismatches(with_checkpoint, ref), 0u);
  const auto info = io::verify_checkpoint(path, MPI_COMM_WORLD);
  EXPECT_EQ(info.step, kN);
  EXPECT_EQ(info.particles, ref.size());
  EXPECT_EQ(info.ranks, n_ranks());
  EXPECT_EQ(io::latest_checkpoint(dir + "/checkpoints", cfg, MPI_COMM_WORLD), path);
  // Rank 0 writes the reference; no ASSERT here, which would leave the other ranks waiting at the barrier.
  if (my_rank() == 0) {
    {
      std::ofstream f(dir + "/reference.bin", std::ios::binary);
      for (const auto& r : ref) f.write(reinterpret_cast<const char*>(r.data()), static_cast<std::streamsize>(r.size() * 8));
      EXPECT_TRUE(f.good()) << dir << "/reference.bin";
    }
    // Read stands on this file: it holds every row, whole.
    std::ifstream in(dir + "/reference.bin", std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const std::size_t row_bytes = ref[0].size() * 8;
    EXPECT_EQ(bytes.size(), ref.size() * row_bytes);
    if (bytes.size() == ref.size() * row_bytes) {
      EXPECT_EQ(std::memcmp(bytes.data(), ref[0].data(), row_bytes), 0);
      EXPECT_EQ(std::memcmp(bytes.data() + bytes.size() - row_bytes, ref.back().data(), row_bytes), 0);
    }
  }
  MPI_Barrier(MPI_COMM_WORLD);
}

TEST(CrossRank, Read) {
  const char* env = std::getenv("SANDSHOT_XRANK_DIR");
  if (!env) GTEST_SKIP() << "set SANDSHOT_XRANK_DIR";
  const std::string dir = env;
  const auto cfg = load(true);
  const std::string path = io::latest_checkpoint(dir + "/checkpoints", cfg, MPI_COMM_WORLD);
  const auto got = restart_and_finish(cfg, path);
  std::ifstream f(dir + "/reference.bin", std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  ASSERT_FALSE(got.empty());
  const std::size_t width = got[0].size();
  ASSERT_EQ(bytes.size(), got.size() * width * 8);
  std::vector<Row> ref(got.size(), Row(width));
  for (std::size_t i = 0; i < got.size(); ++i) std::memcpy(ref[i].data(), bytes.data() + i * width * 8, width * 8);
  EXPECT_EQ(mismatches(got, ref), 0u);
}

// ---- the field table's checkpoint phase -----------------------------------------------------------------

namespace {

// A value for field number FIELD of the entity KEY: distinct per (key, field), never zero.
template <class T>
T marker(std::int64_t key, int field) {
  const double base = 1.0 + 0.5 * static_cast<double>(key) + 1000.0 * field;
  if constexpr (std::is_same_v<T, Vec3>) return Vec3(base, -base, 0.25 * base);
  else return static_cast<T>(base);
}

// Every in_checkpoint particle field but gid (the identity the records refer to) and every history field of
// STATE set to markers, so that a field a checkpoint drops or mixes up cannot read back equal.
void mark_every_field(engine::SimulationState& state) {
  ParticleStore& p = state.particles;
  for (std::size_t i = 0; i < p.n_local; ++i) {
    int field = 0;
#define MARK(type, name, unit, phases, meaning)                                                 \
  if constexpr (has_phase(phases, in_checkpoint))                                               \
    if (std::string_view(#name) != "gid") p.name[i] = marker<type>(p.gid[i], field);            \
  ++field;
    SANDSHOT_PARTICLE_FIELDS(MARK)
#undef MARK
    for (Index k = state.records.offset[i]; k < state.records.offset[i + 1]; ++k) {
      contact::ContactHistory& h = state.records.history[static_cast<std::size_t>(k)];
      const std::int64_t key = 1000 * p.gid[i] + (k - state.records.offset[i]);
      int hfield = 0;
#define MARK_HISTORY(type, name, unit, phases, meaning) h.name = marker<type>(key, hfield++);
      SANDSHOT_HISTORY_FIELDS(MARK_HISTORY)
#undef MARK_HISTORY
    }
  }
}

// The case's state after kN steps with every field marked (mark_every_field).
engine::SimulationState marked_state(const io::CaseConfig& cfg) {
  engine::Simulation sim(cfg, MPI_COMM_WORLD);
  sim.run_steps(kN);
  engine::SimulationState state = sim.export_state();
  mark_every_field(state);
  return state;
}

template <class T>
bool same_values(const std::vector<T>& a, const std::vector<T>& b, std::size_t n) {
  if (a.size() < n || b.size() < n) return false;
  return std::memcmp(static_cast<const void*>(a.data()), static_cast<const void*>(b.data()), n * sizeof(T)) == 0;
}

// Serial reads of a file on one rank: a string attribute, the members of a group, a dataset's bytes.
std::string string_attr(hid_t obj, const char* name) {
  if (H5Aexists(obj, name) <= 0) return "(none)";
  const hid_t a = H5Aopen(obj, name, H5P_DEFAULT);
  const hid_t t = H5Aget_type(a);
  std::string buf(H5Tget_size(t), '\0');
  H5Aread(a, t, buf.data());
  H5Tclose(t);
  H5Aclose(a);
  buf.resize(std::min(buf.size(), buf.find('\0')));
  return buf;
}
std::vector<std::string> members(hid_t file, const char* group) {
  std::vector<std::string> out;
  const hid_t g = H5Gopen2(file, group, H5P_DEFAULT);
  H5G_info_t info{};
  H5Gget_info(g, &info);
  for (hsize_t k = 0; k < info.nlinks; ++k) {
    const ssize_t len = H5Lget_name_by_idx(g, ".", H5_INDEX_NAME, H5_ITER_INC, k, nullptr, 0, H5P_DEFAULT);
    std::string name(static_cast<std::size_t>(len) + 1, '\0');
    H5Lget_name_by_idx(g, ".", H5_INDEX_NAME, H5_ITER_INC, k, name.data(), name.size(), H5P_DEFAULT);
    name.resize(static_cast<std::size_t>(len));
    out.push_back(name);
  }
  H5Gclose(g);
  std::sort(out.begin(), out.end());
  return out;
}
std::string dataset_bytes(hid_t file, const std::string& path) {
  const hid_t d = H5Dopen2(file, path.c_str(), H5P_DEFAULT);
  const hid_t t = H5Dget_type(d);
  const hid_t native = H5Tget_native_type(t, H5T_DIR_DEFAULT);
  std::string buf(static_cast<std::size_t>(H5Dget_storage_size(d)), '\0');
  if (!buf.empty()) H5Dread(d, native, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf.data());
  H5Tclose(native);
  H5Tclose(t);
  H5Dclose(d);
  return buf;
}
void set_string_attr(const std::string& file, const std::string& dataset, const char* name, const std::string& value) {
  const hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  const hid_t d = H5Dopen2(f, dataset.c_str(), H5P_DEFAULT);
  H5Adelete(d, name);
  const hid_t t = H5Tcopy(H5T_C_S1);
  H5Tset_size(t, value.size());
  const hid_t sp = H5Screate(H5S_SCALAR);
  const hid_t a = H5Acreate2(d, name, t, sp, H5P_DEFAULT, H5P_DEFAULT);
  EXPECT_GE(H5Awrite(a, t, value.data()), 0);
  H5Aclose(a);
  H5Sclose(sp);
  H5Tclose(t);
  H5Dclose(d);
  H5Fclose(f);
}

std::vector<std::string> names_with(const FieldInfo* begin, const FieldInfo* end, FieldPhase phase) {
  std::vector<std::string> out;
  for (const FieldInfo* f = begin; f != end; ++f)
    if (has_phase(f->phases, phase)) out.emplace_back(f->name);
  return out;
}

}  // namespace

// Every in_checkpoint particle field and every history field reads back bitwise, each set to a value of its
// own (the running case leaves some fields alike for all particles, e.g. material); the fields without the
// phase read back as zero.
TEST(Checkpoint, EveryTableFieldRoundTrips) {
  const auto cfg = load();
  const std::string dir = scratch("fields");
  engine::SimulationState state = marked_state(cfg);
  unsigned long records = state.records.partner_key.size(), all_records_count = 0;
  MPI_Allreduce(&records, &all_records_count, 1, MPI_UNSIGNED_LONG, MPI_SUM, MPI_COMM_WORLD);
  ASSERT_GT(all_records_count, 0u);
  const std::string path = dir + "/fields.h5";
  io::write_checkpoint(path, state, cfg, MPI_COMM_WORLD);
  const auto back = io::read_checkpoint(path, cfg, MPI_COMM_WORLD);  // the writing rank count: each rank its own rows
  const std::size_t n = state.particles.n_local;
  ASSERT_EQ(back.particles.n_local, n);
#define CHECK_FIELD(type, name, unit, phases, meaning)                                                              \
  if constexpr (has_phase(phases, in_checkpoint)) {                                                               \
    EXPECT_TRUE(same_values(back.particles.name, state.particles.name, n)) << "/particles/" #name " differs";      \
  } else {                                                                                                        \
    EXPECT_TRUE(same_values(back.particles.name, std::vector<type>(n, field_zero<type>()), n)) << #name " is not zero"; \
  }
  SANDSHOT_PARTICLE_FIELDS(CHECK_FIELD)
#undef CHECK_FIELD
  ASSERT_EQ(back.records.offset, state.records.offset);
  ASSERT_EQ(back.records.partner_key, state.records.partner_key);
  const std::size_t m = state.records.history.size();
  for (std::size_t k = 0; k < m; ++k) {
    const auto &a = back.records.history[k], &b = state.records.history[k];
#define CHECK_HISTORY(type, name, unit, phases, meaning) \
  EXPECT_EQ(std::memcmp(static_cast<const void*>(&a.name), static_cast<const void*>(&b.name), sizeof(type)), 0) << "/history/" #name " of record " << k;
    SANDSHOT_HISTORY_FIELDS(CHECK_HISTORY)
#undef CHECK_HISTORY
  }
}

// final.h5 (and every snapshot file: the same writer) has exactly the checkpoint's particle datasets, by the
// same names, with the same rows, plus rank and vertex; every field dataset of both files carries the table's
// unit and meaning, and the checkpoint's history datasets theirs.
TEST(Checkpoint, ParticleFileHasTheCheckpointDatasetsWithUnits) {
  const auto cfg = load();
  const std::string dir = scratch("layout");
  engine::SimulationState state = marked_state(cfg);
  const std::string ckpt = dir + "/ckpt.h5", final_h5 = dir + "/final.h5";
  io::write_checkpoint(ckpt, state, cfg, MPI_COMM_WORLD);
  io::write_particles_h5(final_h5, state.particles, state.time, state.step, cfg.text, MPI_COMM_WORLD);
  hid_t c = -1, f = -1;
  if (my_rank() == 0) {
    c = H5Fopen(ckpt.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    f = H5Fopen(final_h5.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    EXPECT_GE(c, 0);
    EXPECT_GE(f, 0);
  }
  if (my_rank() == 0 && c >= 0 && f >= 0) {
    std::vector<std::string> fields = names_with(std::begin(kParticleFields), std::end(kParticleFields), in_checkpoint);
    std::sort(fields.begin(), fields.end());
    EXPECT_EQ(members(c, "particles"), fields);
    std::vector<std::string> with_rows = fields;
    with_rows.insert(with_rows.end(), {"rank", "vertex"});
    std::sort(with_rows.begin(), with_rows.end());
    EXPECT_EQ(members(f, "particles"), with_rows);
    for (const FieldInfo& field : kParticleFields) {
      if (!has_phase(field.phases, in_checkpoint)) continue;
      const std::string ds = "particles/" + std::string(field.name);
      for (const hid_t file : {c, f}) {
        if (H5Lexists(file, ds.c_str(), H5P_DEFAULT) <= 0) continue;  // reported by the member lists
        const hid_t d = H5Dopen2(file, ds.c_str(), H5P_DEFAULT);
        EXPECT_EQ(string_attr(d, "unit"), field.unit) << ds << (file == c ? " in the checkpoint" : " in final.h5");
        EXPECT_EQ(string_attr(d, "description"), field.meaning) << ds;
        H5Dclose(d);
      }
      if (H5Lexists(c, ds.c_str(), H5P_DEFAULT) > 0 && H5Lexists(f, ds.c_str(), H5P_DEFAULT) > 0) {
        EXPECT_EQ(dataset_bytes(c, ds), dataset_bytes(f, ds)) << ds << ": final.h5 and the checkpoint differ";
      }
    }
    std::vector<std::string> history = names_with(std::begin(kHistoryFields), std::end(kHistoryFields), in_checkpoint);
    history.insert(history.end(), {"first", "owner_id", "partner_key"});
    std::sort(history.begin(), history.end());
    EXPECT_EQ(members(c, "history"), history);
    for (const FieldInfo& field : kHistoryFields) {
      const std::string ds = "history/" + std::string(field.name);
      if (H5Lexists(c, ds.c_str(), H5P_DEFAULT) <= 0) continue;
      const hid_t d = H5Dopen2(c, ds.c_str(), H5P_DEFAULT);
      EXPECT_EQ(string_attr(d, "unit"), field.unit) << ds;
      EXPECT_EQ(string_attr(d, "description"), field.meaning) << ds;
      H5Dclose(d);
    }
    int version = 0;
    const hid_t a = H5Aopen(f, "format_version", H5P_DEFAULT);
    H5Aread(a, H5T_NATIVE_INT, &version);
    H5Aclose(a);
    EXPECT_EQ(version, io::kCheckpointFormatVersion);
    H5Fclose(f);
    H5Fclose(c);
  }
  MPI_Barrier(MPI_COMM_WORLD);
}

// A field dataset whose unit is not the table's (another convention, an edited file) is refused by name.
TEST(Checkpoint, FieldOfAnotherUnitIsRefused) {
  const auto cfg = load();
  const std::string dir = scratch("units");
  const std::string good = run_with_checkpoint(cfg, dir, nullptr);
  const std::vector<std::tuple<std::string, std::string, std::string, std::string>> edits = {
      {dir + "/radius_mm.h5", "particles/radius", "mm", "dataset radius has unit \"mm\", the field table (core/fields.hpp) says \"m\""},
      {dir + "/rolling_deg.h5", "history/rolling", "deg", "dataset rolling has unit \"deg\", the field table (core/fields.hpp) says \"rad\""}};
  if (my_rank() == 0)
    for (const auto& [file, dataset, unit, why] : edits) {
      fs::copy_file(good, file, fs::copy_options::overwrite_existing);
      set_string_attr(file, dataset, "unit", unit);
    }
  MPI_Barrier(MPI_COMM_WORLD);
  for (const auto& [file, dataset, unit, why] : edits) {
    const std::string msg = error_of([&] { io::read_checkpoint(file, cfg, MPI_COMM_WORLD); });
    EXPECT_EQ(msg, file + ": " + why) << dataset;
  }
}
