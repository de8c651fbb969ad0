#pragma once
// Snapshots for visualisation: <out>/snapshots/snap-<step>.h5 (the particle datasets of
// io::write_particles_h5: x, v, omega, radius, id, rank, ...) and an XDMF 3 time series
// <out>/snapshots.xdmf (Polyvertex topology, XYZ geometry and attributes pointing into the .h5
// files) that ParaView and VisIt open ("Xdmf3ReaderS"). The .xdmf is rewritten after every
// snapshot, so it is valid also when a run is killed. A second temporal collection, "walls", holds
// the case's walls at each snapshot time (moved by their velocity, removed ones left out) as inline
// XML data: segments as Polyline, triangles and polygons (fanned) as Triangle, and planes as the
// square of their trace through the domain box (ParaView shows them beside the particles).
#include <sandshot/core/particles.hpp>
#include <sandshot/geometry/walls.hpp>

#include <array>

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
  // Write the snapshot of this step and rewrite the .xdmf (collective).
  void write(const ParticleStore& p, double time, long step);
  // The walls drawn in the series (none by default).
  void set_walls(WallGeometry walls) { walls_ = std::move(walls); }
  const std::vector<SnapshotEntry>& entries() const { return entries_; }

 private:
  void write_xdmf() const;
  std::string out_dir_;
  MPI_Comm comm_;
  int rank_ = 0;
  std::vector<SnapshotEntry> entries_;
  WallGeometry walls_;
};

// XDMF text of a series (for tests); walls are written when `walls` is given and has any.
std::string xdmf_text(const std::vector<SnapshotEntry>& entries, const WallGeometry* walls = nullptr);

}  // namespace sandshot::io
