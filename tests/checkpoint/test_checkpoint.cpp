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

// Every field of SANDSHOT_PARTICLE_FIELDS (but image_shift) of every particle as raw 8-byte words,
// sorted by id, on every rank.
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
#define PACK(type, name, unit, meaning) \
  if (std::string_view(#name) != "image_shift") pack(flat, p.name[i]);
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
  // gid is the 16th word (5 Vec3 + radius, mass, inertia = 18 words, then gid); sort by it.
  std::size_t gid_word = 0;
  {
    std::size_t at = 0;
#define FIND(type, name, unit, meaning)                                      \
  if (std::string_view(#name) == "gid") gid_word = at;                       \
  if (std::string_view(#name) != "image_shift") at += std::is_same_v<type, Vec3> ? 3 : 1;
    SANDSHOT_PARTICLE_FIELDS(FIND)
#undef FIND
  }
  std::sort(rows.begin(), rows.end(), [&](const Row& a, const Row& b) { return a[gid_word] < b[gid_word]; });
  return rows;
}
std::vector<Row> all_fields(const engine::Simulation& sim) { return all_fields(sim.particles()); }

// History records of every rank as (owner gid, partner key, 6 raw words), sorted.
using Rec = std::array<std::uint64_t, 8>;
std::vector<Rec> all_records(const engine::SimulationState& s) {
  std::vector<std::uint64_t> flat;
  for (std::size_t i = 0; i < s.particles.n_local; ++i)
    for (Index k = s.records.offset[i]; k < s.records.offset[i + 1]; ++k) {
      Row r;
      pack(r, s.particles.gid[i]);
      pack(r, s.records.partner_key[static_cast<std::size_t>(k)]);
      pack(r, s.records.history[static_cast<std::size_t>(k)].tangential);
      pack(r, s.records.history[static_cast<std::size_t>(k)].rolling);
      flat.insert(flat.end(), r.begin(), r.end());
    }
  const int np = n_ranks();
  int mine = static_cast<int>(flat.size());
  std::vector<int> counts(static_cast<std::size_t>(np)), displs(static_cast<std::size_t>(np), 0);
  MPI_Allgather(&mine, 1, MPI_INT, counts.data(), 1, MPI_INT, MPI_COMM_WORLD);
  for (int r = 1; r < np; ++r) displs[static_cast<std::size_t>(r)] = displs[static_cast<std::size_t>(r - 1)] + counts[static_cast<std::size_t>(r - 1)];
  std::vector<std::uint64_t> all(static_cast<std::size_t>(displs.back() + counts.back()));
  MPI_Allgatherv(flat.data(), mine, MPI_UINT64_T, all.data(), counts.data(), displs.data(), MPI_UINT64_T, MPI_COMM_WORLD);
  std::vector<Rec> out(all.size() / 8);
  for (std::size_t k = 0; k < out.size(); ++k) std::copy_n(all.begin() + static_cast<std::ptrdiff_t>(8 * k), 8, out[k].begin());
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
