#pragma once
// Snapshots for visualisation: <out>/snapshots/snap-<step>.h5 (the particle datasets of
// io::write_particles_h5: x, v, omega, radius, id, rank, ...) and an XDMF 3 time series
// <out>/snapshots.xdmf (Polyvertex topology, XYZ geometry and attributes pointing into the .h5
// files) that ParaView and VisIt open ("Xdmf3ReaderS"). The .xdmf is rewritten after every
// snapshot, so it is valid also when a run is killed.
#include <sandshot/core/particles.hpp>

#include <mpi.h>

#include <string>
#include <vector>

namespace sandshot::io {

struct SnapshotEntry {
  long step = 0;
  double time = 0;
  unsigned long long particles = 0;
  std::string file;  // relative to the output folder, e.g. "snapshots/snap-100.h5"
};

class SnapshotSeries {
 public:
  // A series in OUT_DIR; on a restart at step `from_step` the snapshots already in
  // OUT_DIR/snapshots up to that step are kept in the series (later ones are dropped).
  SnapshotSeries(std::string out_dir, MPI_Comm comm, long from_step = -1);
  // Write the snapshot of this step and rewrite the .xdmf (collective).
  void write(const ParticleStore& p, double time, long step);
  const std::vector<SnapshotEntry>& entries() const { return entries_; }

 private:
  void write_xdmf() const;
  std::string out_dir_;
  MPI_Comm comm_;
  int rank_ = 0;
  std::vector<SnapshotEntry> entries_;
};

// XDMF text of a series (for tests).
std::string xdmf_text(const std::vector<SnapshotEntry>& entries);

}  // namespace sandshot::io
