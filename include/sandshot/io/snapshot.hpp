#pragma once
// Snapshots for visualisation: <out>/snapshots/snap-<step>.h5 (the particle datasets of
// io::write_particles_h5: x, v, omega, radius, gid, rank, ...) and an XDMF 3 time series
// <out>/snapshots.xdmf (XYZ geometry x, point attributes pointing into the .h5 files: the in_snapshot
// fields of the field table, core/fields.hpp, named as their datasets, and rank; and a Polyvertex
// topology with explicit connectivity, /particles/vertex: ParaView's Xdmf3 readers, which it picks
// for .xdmf, make cells only from a connectivity array, and without cells the default view shows
// nothing). Data paths are relative to the .xdmf, so an output folder can be moved. The .xdmf is
// rewritten after every snapshot, so it is valid also when a run is killed. A second temporal
// collection, "walls", holds the case's walls at each snapshot time (moved by their velocity,
// removed ones left out) as inline XML data: segments as Polyline, triangles and polygons (fanned)
// as Triangle, and planes as the square of their trace through the domain box. A third, "contacts"
// (with output.contacts), holds each snapshot's contact-force network as Polyline cells (one line
// per touching pair between the two centres) with the pair's forces as cell attributes
// (io/contact_network.hpp); steps without a touching pair have no grid there.
#include <sandshot/core/particles.hpp>
#include <sandshot/geometry/walls.hpp>
#include <sandshot/io/contact_network.hpp>

#include <array>

#include <mpi.h>

#include <string>
#include <vector>

namespace sandshot::io {

struct SnapshotEntry {
  long step = 0;
  double time = 0;
  unsigned long long particles = 0;
  long long contacts = -1;  // pairs of the contact network in the file; -1: no network written
  std::string file;  // relative to the output folder, e.g. "snapshots/snap-100.h5"
};

// The walls at one time as a mesh: points, 2-node segments and triangles.
struct WallMesh {
  std::vector<Vec3> points;
  std::vector<std::array<std::size_t, 2>> segments;
  std::vector<std::array<std::size_t, 3>> triangles;
};
// Planes are drawn as the square (3-D) or segment (2-D) of their trace through [lo, hi].
WallMesh wall_mesh(const std::vector<geometry::Wall>& walls, double time, const Vec3& lo, const Vec3& hi, int dimension);

struct WallGeometry {
  std::vector<geometry::Wall> walls;
  Vec3 lo = Vec3::Zero(), hi = Vec3::Zero();
  int dimension = 3;
};

class SnapshotSeries {
 public:
  // A series in OUT_DIR; on a restart at step `from_step` the snapshots already in
  // OUT_DIR/snapshots up to that step are kept in the series (later ones are dropped).
  SnapshotSeries(std::string out_dir, MPI_Comm comm, long from_step = -1);
  // Write the snapshot of this step and rewrite the .xdmf (collective); with `contacts` (this rank's
  // share of the step's contact network) the file also holds /contacts.
  void write(const ParticleStore& p, double time, long step, const std::vector<ContactPair>* contacts = nullptr);
  // The walls drawn in the series (none by default).
  void set_walls(WallGeometry walls) { walls_ = std::move(walls); }
  // The resolved case text stored in every snapshot file.
  void set_case_text(std::string text) { case_text_ = std::move(text); }
  const std::vector<SnapshotEntry>& entries() const { return entries_; }

 private:
  void write_xdmf() const;
  std::string out_dir_;
  MPI_Comm comm_;
  int rank_ = 0;
  std::vector<SnapshotEntry> entries_;
  WallGeometry walls_;
  std::string case_text_;
};

// XDMF text of a series (for tests); walls are written when `walls` is given and has any.
std::string xdmf_text(const std::vector<SnapshotEntry>& entries, const WallGeometry* walls = nullptr);

}  // namespace sandshot::io
