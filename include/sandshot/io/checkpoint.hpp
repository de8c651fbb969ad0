#pragma once
// Checkpoints: one HDF5 file per checkpoint, written and read collectively with MPI-IO (parallel
// HDF5), readable on any rank count.
//
// Layout (format_version 3; the version is shared with the particle files final.h5 and the snapshots,
// whose /particles group, io/particle_io.hpp, is the checkpoint's, dataset for dataset. 2 added the
// per-dataset "unit"/"description" attributes, /particles/vertex, the case text, the code version and
// /contacts; 3 derives every field dataset from the field table, core/fields.hpp: the particle files name
// the global id `gid` like the checkpoints (2 called it `id` there), the snapshot series names its point
// arrays as the datasets, and the reader checks each field's "unit" against the table):
//   /particles/<field>   one dataset per in_checkpoint field of SANDSHOT_PARTICLE_FIELDS, global size N
//                        (N x 3 for Vec3), rank r's locals at its exclusive-scan offset
//   /history/owner_id    int64 [M]: gid of the particle that owns the record (records by owner, in
//                        the particles' file order)
//   /history/partner_key int64 [M]: gid of the partner, or a wall primitive's key (negative)
//   /history/<field>     one dataset per in_checkpoint field of SANDSHOT_HISTORY_FIELDS, [M] or [M x 3]
//                        (tangential, rolling: double [M x 3]; normal_force: double [M])
//   /history/first       int64 [N]: index of particle k's first record (its records end at first[k+1], or M)
//   /extra/<name>        double [n]: SimulationState::extra (hook state)
//   /state               attributes time, step, next_id, lost, removed, rebuilds, particles (N),
//                        records (M), format_version, case_text, case_hash
//   /restart             what an exact restart needs beyond that (ContinuationState), and the
//                        integrity of what the restart trusts:
//     rank_particles     int64 [P]: particles of each rank of the writing run, in file order (the
//                        owner rank of every particle); a restart on P ranks reads each rank's own rows
//     blocks             int32 [3]: the block grid; owners int32 [blocks]: owner rank of each block
//     x_at_rebuild       double [N x 3]: each particle's position at the last neighbour rebuild
//     min_radius         double [materials]: the radii that sized the time step (inf: none)
//     attributes         ranks (P), rebalances, last_imbalance, time_at_rebuild, last_rebuild_step,
//                        max_radius; input_files: one line "fnv1a64-hex bytes path" per file the case
//                        reads (STL meshes, LAMMPS data files); attributes_checksum: FNV-1a-64 over the
//                        names and values of every attribute of /state and /restart
// Every dataset but /extra's (a hook's own state) carries the string attributes "unit" and "description";
// every dataset carries an attribute "checksum" (uint64): the sum modulo 2^64 over its rows of
// FNV-1a-64(row bytes, seeded with the row index), which is position dependent and can be computed
// in parallel on any split of the rows; it is verified on read, as is attributes_checksum.
//
// Safety: save_checkpoint writes "<dir>/ckpt-<step>.h5.tmp", closes it, re-opens and verifies sizes
// and checksums, then rank 0 renames it to "ckpt-<step>.h5" (atomic) and deletes all but the newest K.
#include <sandshot/io/config.hpp>
#include <sandshot/io/simulation_state.hpp>

#include <mpi.h>

#include <cstdint>
#include <string>
#include <vector>

namespace sandshot::io {

inline constexpr int kCheckpointFormatVersion = 3;

// Hash (FNV-1a-64) of the resolved case text without the keys a restart may change: time.end,
// time.steps and the whole output and stop maps.
std::uint64_t case_hash(const std::string& case_text);

// The files CONFIG reads (STL meshes, LAMMPS data files), one line "fnv1a64-hex bytes path" each, by
// content: a restart refuses a checkpoint whose case read other contents. Collective (rank 0 reads
// the files, once per path, size and modification time).
std::string input_files_digest(const CaseConfig& config, MPI_Comm comm);

// Write STATE (each rank its part) to PATH, collectively. `format_version` is for tests.
void write_checkpoint(const std::string& path, const SimulationState& state, const CaseConfig& config,
                      MPI_Comm comm, int format_version = kCheckpointFormatVersion);

// Write to DIR/ckpt-<step>.h5.tmp, verify, rename to DIR/ckpt-<step>.h5 and keep the newest `keep`
// checkpoints of DIR. Returns the final path. Collective. STATE is taken by value and freed before the
// verification re-read, so a checkpoint holds at most one exported copy of the particles.
std::string save_checkpoint(const std::string& dir, SimulationState state, const CaseConfig& config,
                            MPI_Comm comm, long keep);

// Summary of a checkpoint file (same on every rank).
struct CheckpointInfo {
  int format_version = 0;
  long step = 0;
  double time = 0;
  std::uint64_t particles = 0, records = 0;
  std::string case_text;
  std::uint64_t case_hash = 0;
  std::string input_files;  // input_files_digest() of the case that wrote it
  int ranks = 0;            // ranks of the run that wrote it
};

// Open PATH and check that it is a complete sandshot checkpoint whose datasets match their sizes
// and checksums (collective: each rank checks a share). Throws std::runtime_error("PATH: reason").
CheckpointInfo verify_checkpoint(const std::string& path, MPI_Comm comm);

// Read PATH for a run of CONFIG: refuses another format version, a field whose unit is not the field
// table's, or another case (by case_hash,
// naming the keys that differ, or by the contents of the files it reads, naming the file). On the
// rank count that wrote it each rank gets its own particles back; on another, a contiguous share.
// Either way with exactly their history records; Simulation(config, comm, state) redistributes them.
// Collective.
SimulationState read_checkpoint(const std::string& path, const CaseConfig& config, MPI_Comm comm);

// Checkpoint files DIR/ckpt-<step>.h5 by increasing step (complete names only, no .tmp).
std::vector<std::string> list_checkpoints(const std::string& dir);

// The newest checkpoint in DIR that verifies and belongs to CONFIG; invalid ones are skipped and
// described in `skipped` ("FILE: reason"). Throws if there is none. Collective.
std::string latest_checkpoint(const std::string& dir, const CaseConfig& config, MPI_Comm comm,
                              std::vector<std::string>* skipped = nullptr);

}  // namespace sandshot::io
